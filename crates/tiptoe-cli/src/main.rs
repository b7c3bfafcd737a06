//! `tiptoe`: inspect a planar balancing robot, design its balance controller, simulate it, and reproduce
//! the experiments of Featherstone (IJRR 2017).

mod inspect;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "tiptoe", version, about = "Balance control for robots on a single point of support (Featherstone, IJRR 2017)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Joint-space values on the command line: `--q=0.1,-0.2`.
#[derive(clap::Args, Debug, Clone)]
pub struct StateArgs {
    /// Joint positions q1..qn (rad or m), comma separated; default zero.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub q: Option<Vec<f64>>,
    /// Joint velocities q̇1..q̇n, comma separated; default zero.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub qd: Option<Vec<f64>>,
    /// Replace q1 by the angle that puts the CoM straight above the support (c_x = 0).
    #[arg(long)]
    pub balanced: bool,
    /// The balance motion as a direction W over q2..qn (default 1,0,...,0: y2 = q2).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub y2: Option<Vec<f64>>,
}

#[derive(Subcommand)]
enum Command {
    /// Equation of motion (H, C) and the balance model (Y1, Y2, Y3, Tc, Gv) of a robot at one state.
    Inspect {
        /// The robot model file (TOML or JSON).
        model: PathBuf,
        #[command(flatten)]
        state: StateArgs,
        /// Print one JSON object instead of the summary.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect { model, state, json } => inspect::run(&model, &state, json),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
