//! The fastest of many blocks of control periods of the paper's controller: the tick benchmark's
//! law and state (`benches/common/tick_law.rs`), timed for comparing two builds when criterion's means
//! are disturbed by outside load. Outside load only ever lengthens a block, so the fastest block of
//! each build, with the two builds run alternately a few times, compares them where means of a
//! disturbed half-minute do not.
//!
//! Run: `cargo run --release -p tiptoe-core --example tick_blocks -- ROBOT [ramp] [full|recursive]
//! [TICKS]`: ROBOT a file of `models/` without `.toml` or `chain-N`; sine commands (as `control_tick/`)
//! unless `ramp` (as `control_tick_path/`); the torque path the law picks unless given; 1,000,000
//! periods in 100 blocks unless TICKS. Prints the fastest block's time per period (µs).

#[path = "../benches/common/tick_law.rs"]
mod tick_law;

use tick_law::{period, robot, try_law, try_period, Commands};
use tiptoe_core::TorquePath;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(name) = args.first() else {
        eprintln!("usage: tick_blocks ROBOT [ramp] [full|recursive] [TICKS]");
        std::process::exit(2);
    };
    let commands = if args.iter().any(|a| a == "ramp") {
        Commands::Ramp
    } else {
        Commands::Sine
    };
    let fail = |e: String| -> ! {
        eprintln!("tick_blocks: {name}: {e}");
        std::process::exit(2);
    };
    let mut l = robot(name)
        .and_then(|m| try_law(m, commands))
        .unwrap_or_else(|e| fail(e));
    if args.iter().any(|a| a == "full") {
        l = l.with_torque_path(TorquePath::FullH);
    } else if args.iter().any(|a| a == "recursive") {
        l = l.with_torque_path(TorquePath::Recursive);
    }
    let ticks: usize = args
        .iter()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    let blocks = 100;
    let per_block = (ticks / blocks).max(1);
    try_period(&mut l).unwrap_or_else(|e| fail(e));
    let mut p = period(&mut l);
    let mut fastest = f64::INFINITY;
    let mut sum = 0.0;
    for _ in 0..blocks {
        let start = std::time::Instant::now();
        for _ in 0..per_block {
            sum += p();
        }
        fastest = fastest.min(start.elapsed().as_secs_f64() / per_block as f64);
    }
    std::hint::black_box(sum);
    println!(
        "{name}: {:.4} µs per control period (the fastest of {blocks} blocks of {per_block})",
        fastest * 1e6
    );
}
