//! `tiptoe`: inspect a planar balancing robot, design its balance controller, simulate it, and reproduce
//! the experiments of Featherstone (IJRR 2017).

// Standard output may be a closed pipe (`tiptoe inspect ... | head -1`) or a full disk
// (`> /dev/full`): std's `println!` panics on either. Every command prints through these two macros
// instead (they shadow std's in all the modules below), which end the program as Unix tools do:
// quietly with exit 0 on a closed pipe, with a one-line error and exit 2 on any other write error.
macro_rules! println {
    ($($arg:tt)*) => { $crate::stdout::line(format_args!($($arg)*)) };
}
macro_rules! print {
    ($($arg:tt)*) => { $crate::stdout::text(format_args!($($arg)*)) };
}

mod animate;
mod atlas;
mod design;
mod finite;
mod import;
mod inspect;
mod inspect_common;
mod loops;
mod run;
mod stdout;
mod sweep;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "tiptoe",
    version,
    about = "Balance control for robots on a single point of support (Featherstone, IJRR 2017)"
)]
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
        /// The robot model file (TOML or JSON), or a bundled model's name (flywheel).
        model: PathBuf,
        #[command(flatten)]
        state: StateArgs,
        /// Print one JSON object instead of the summary.
        #[arg(long)]
        json: bool,
        /// Also draw the robot at this state into FILE (.png or .svg; written whole or not at
        /// all): its links, joints and CoM, with the loops closed for a loop model.
        #[arg(long, value_name = "FILE")]
        picture: Option<PathBuf>,
    },
    /// Design the balance controller by pole placement (Eqs 30-33) and analyse the closed loop.
    Design {
        /// The robot model file (TOML or JSON), or a bundled model's name (flywheel).
        model: PathBuf,
        #[command(flatten)]
        state: StateArgs,
        /// The four balance poles, e.g. -1/Tc,-20,-20,-20 (a complex entry a+bi means the pair).
        #[arg(long, allow_hyphen_values = true, required_unless_present = "lqr")]
        poles: Option<String>,
        /// Design the LQR (kind "lqr") at the balanced configuration of --q's q2..qn instead, and print
        /// its gains K (u = -K x, x = (q1..qn, q̇1..q̇n) from the equilibrium).
        #[arg(long, conflicts_with_all = ["poles", "zeros", "no_filter"])]
        lqr: bool,
        /// LQR state weights: the diagonal of Q over q1..qn, q̇1..q̇n (default all 1, Spong's Q = 1).
        #[arg(
            long,
            value_delimiter = ',',
            allow_hyphen_values = true,
            requires = "lqr"
        )]
        q_weights: Option<Vec<f64>>,
        /// LQR input weight: the diagonal of R over τ2..τn, one value for all (default 1).
        #[arg(long, allow_hyphen_values = true, requires = "lqr")]
        r_weight: Option<f64>,
        /// Up to two feedforward zeros, e.g. -20,-20 (Eq 39).
        #[arg(long, default_value = "", allow_hyphen_values = true)]
        zeros: String,
        /// The two poles of the y3 motion controller.
        #[arg(long, default_value = "-20,-20", allow_hyphen_values = true)]
        motion_poles: String,
        /// Report the transfer function without the acausal filter (Eq 38) instead of with it (Eq 40).
        #[arg(long)]
        no_filter: bool,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Import a URDF robot as a tiptoe model file (planar robots only; refuses what is not planar).
    Import {
        /// The URDF file.
        urdf: PathBuf,
        /// The plane the joints turn in: xz (axes along y), xy (along z) or yz (along x); default: found
        /// from the joint axes.
        #[arg(long)]
        plane: Option<String>,
        /// Write the model file here (whole or not at all) instead of printing it.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Simulate one scenario file and write its trajectory, metrics, plots and resolved scenario.
    #[command(after_help = OUT_POLICY)]
    Run {
        /// The scenario file (TOML), or a bundled scenario's name (fig05-tracking).
        scenario: PathBuf,
        /// Output folder (default `out/NAME`, NAME the scenario's name); an earlier run's folder
        /// there is replaced whole (see below).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run even if the run's estimated size passes the limits (2e6 trajectory rows, 2 GiB of
        /// trajectory, 1e7 controller ticks, 1e10 preview-filter samples per variant).
        #[arg(long)]
        allow_large: bool,
        /// Override a key of the scenario, KEY=VALUE with a dotted key (repeatable), e.g.
        /// `--set controller.poles=-1/Tc,-25,-25,-25 --set time.end=5`. Checked like the file itself;
        /// the resolved scenario records the overrides.
        #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
        set: Vec<String>,
    },
    /// Animate a run: the robot, its commanded pose, the CoM and a trace of the signals, as an animated
    /// GIF, a self-contained HTML page or an animated SVG (by the extension of --out), in real time by
    /// default. The HTML and the SVG play in any browser with no server and no network; the SVG needs no
    /// script (SMIL animation). A run of T simulated seconds gives floor(T / (speed · Δ)) + 1 frames,
    /// each shown for Δ = 1/fps rounded to whole hundredths of a second. The file is written whole or
    /// not at all.
    Animate {
        /// A results directory of `tiptoe run` (or `reproduce`), or a scenario file to run.
        input: PathBuf,
        /// The output file, `.gif`, `.html` or `.svg`, or `.png` for one frame (default DIR/animation.gif, or NAME.gif for a scenario).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Simulated seconds per second of playback (1: real time; 0.25: four times slower).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Frames per second (rounded to whole hundredths of a second per frame, as a GIF counts).
        #[arg(long, default_value_t = 25.0)]
        fps: f64,
        /// Width and height in pixels.
        #[arg(long, value_delimiter = ',', default_value = "640,480")]
        size: Vec<u32>,
        /// The variant to animate (its label); default the first.
        #[arg(long)]
        variant: Option<String>,
        /// With --out FILE.png: the simulated time (s) of the one frame to draw.
        #[arg(long, allow_hyphen_values = true)]
        at: Option<f64>,
    },
    /// The balance model (Tc, Gv, Y1, Y2, angular velocity gain) over a grid of balanced configurations:
    /// curves over one joint, heat maps over two, with the impossible (|Gv| small) and ill-posed (c_y ≤ 0)
    /// regions marked; writes atlas.csv, atlas.png and atlas.svg into --out (replaced whole).
    Atlas {
        /// The robot model file (TOML or JSON), or a bundled model's name (flywheel).
        model: PathBuf,
        /// The joints to vary: q2, or q2,q3.
        #[arg(long)]
        over: String,
        /// LO:HI or LO:HI:N per varied joint, comma separated (default -π/2:π/2, 201 points for one joint and
        /// 81 × 81 for two).
        #[arg(long, allow_hyphen_values = true)]
        range: Option<String>,
        /// The balance motion as a direction W over q2..qn (default 1,0,...: y2 = q2).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        y2: Option<Vec<f64>>,
        /// q1..qn for the joints not varied (default zero; q1 is always the balancing angle).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Option<Vec<f64>>,
        /// |Gv| below this (m/rad) counts as impossible (default 5% of the largest |Gv| on the grid).
        #[arg(long)]
        gv_min: Option<f64>,
        /// Draw this run's path on the maps: a results directory or a scenario file (its first variant).
        #[arg(long)]
        path: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "atlas")]
        out: PathBuf,
    },
    /// Run a scenario many times over varied keys (grids, lists, distributions, seeds) on all cores:
    /// one row per run (CSV and Parquet), the stayed-up fraction, metric quantiles and plots.
    /// Finished runs are on disk at once; rerunning the same command skips them.
    Sweep(sweep::SweepArgs),
    /// Run every scenario of the paper's figures and write the plots and RESULTS.md.
    #[command(after_help = OUT_POLICY)]
    Reproduce {
        /// Output folder; an earlier reproduction there is replaced whole (see below).
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Directory of scenario files (default ./scenarios when it is a folder, else the scenarios,
        /// trade-off studies and sweeps built into tiptoe).
        #[arg(long)]
        scenarios: Option<PathBuf>,
        /// Run even if a run's estimated size passes the limits (see `tiptoe run --help`).
        #[arg(long)]
        allow_large: bool,
    },
}

/// How `--out` is written, for `run --help` and `reproduce --help`.
const OUT_POLICY: &str = "\
Results folder (--out): the results are written into a hidden folder beside it and put in its place
whole when the run ends, so the folder holds one run's complete results or is left as it was.
An existing --out folder that tiptoe wrote (it holds .tiptoe-results, metrics.json or RESULTS.md)
is REPLACED WHOLE: files of the earlier run that this run does not write are deleted with it.
A folder with other content, or a file, is refused before anything runs. Runs writing to one folder
at the same time each succeed; the folder ends with the complete results of the last to finish.
Hidden .NAME.partial-PID-N folders left by killed runs are deleted by the next run into the place.";

fn animate_command(
    input: PathBuf,
    out: Option<PathBuf>,
    speed: f64,
    fps: f64,
    size: &[u32],
    variant: Option<&str>,
    at: Option<f64>,
) -> anyhow::Result<ExitCode> {
    let &[width, height] = size else {
        anyhow::bail!("--size: give WIDTH,HEIGHT in pixels, e.g. 640,480");
    };
    let a = animate::AnimateArgs {
        input: &input,
        out,
        variant,
        at,
        settings: tiptoe_sim::animate::AnimationSettings {
            fps,
            speed,
            width,
            height,
        },
    };
    animate::run(&a).map(|()| ExitCode::SUCCESS)
}

/// A model argument: a file, or the bare name of a bundled model (`flywheel`).
fn model_arg(p: PathBuf) -> PathBuf {
    tiptoe_sim::bundled::by_name(&p, "models", "toml")
}

/// A scenario argument: a file, or the bare name of a bundled scenario (`fig05-tracking`).
fn scenario_arg(p: PathBuf) -> PathBuf {
    tiptoe_sim::bundled::by_name(&p, "scenarios", "toml")
}

fn main() -> ExitCode {
    let mut cli = Cli::parse();
    // bare names of bundled files (see tiptoe_sim::bundled for the lookup order)
    match &mut cli.command {
        Command::Inspect { model, .. }
        | Command::Design { model, .. }
        | Command::Atlas { model, .. } => *model = model_arg(std::mem::take(model)),
        Command::Import { urdf, .. } => {
            *urdf = tiptoe_sim::bundled::by_name(urdf, "models/urdf", "urdf")
        }
        Command::Run { scenario, .. } => *scenario = scenario_arg(std::mem::take(scenario)),
        Command::Animate { input, .. } => *input = scenario_arg(std::mem::take(input)),
        Command::Sweep(a) => {
            if let Some(f) = a.file.take() {
                let named = tiptoe_sim::bundled::by_name(&f, "sweeps", "toml");
                a.file = Some(if named == f { scenario_arg(f) } else { named });
            }
        }
        Command::Reproduce { .. } => {}
    }
    let result = match cli.command {
        Command::Inspect {
            model,
            state,
            json,
            picture,
        } => inspect::run(&model, &state, json, picture.as_deref()),
        Command::Design {
            model,
            state,
            poles,
            zeros,
            motion_poles,
            no_filter,
            lqr,
            q_weights,
            r_weight,
            json,
        } => {
            if lqr {
                let w = design::LqrArgs {
                    q_weights,
                    r_weight,
                };
                return finish(
                    design::run_lqr(&model, &state, &w, json).map(|()| ExitCode::SUCCESS),
                );
            }
            let poles = poles.unwrap_or_default();
            let d = design::DesignArgs {
                poles: &poles,
                zeros: &zeros,
                motion_poles: &motion_poles,
                no_filter,
            };
            design::run(&model, &state, &d, json).map(|()| ExitCode::SUCCESS)
        }
        Command::Import { urdf, plane, out } => {
            import::run(&urdf, plane.as_deref(), out.as_deref()).map(|()| ExitCode::SUCCESS)
        }
        Command::Run {
            scenario,
            out,
            set,
            allow_large,
        } => run::run(&scenario, out, &set, allow_large).map(|()| ExitCode::SUCCESS),
        Command::Sweep(a) => sweep::run(a).map(|()| ExitCode::SUCCESS),
        Command::Animate {
            input,
            out,
            speed,
            fps,
            size,
            variant,
            at,
        } => animate_command(input, out, speed, fps, &size, variant.as_deref(), at),
        Command::Atlas {
            model,
            over,
            range,
            y2,
            q,
            gv_min,
            path,
            out,
        } => atlas::run(&atlas::AtlasArgs {
            model: &model,
            over: &over,
            range: range.as_deref(),
            y2,
            q,
            gv_min,
            path,
            out,
        })
        .map(|()| ExitCode::SUCCESS),
        Command::Reproduce {
            out,
            scenarios,
            allow_large,
        } => run::reproduce(out, scenarios, allow_large).map(|()| ExitCode::SUCCESS),
    };
    finish(result)
}

fn finish(result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
