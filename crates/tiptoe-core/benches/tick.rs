//! One full control period of the paper's controller (`featherstone-2017`): its output (the
//! controller's dynamics, balance model, gains from the poles, the control law and Eq 49's torques)
//! and its update (the online preview filter of every commanded coordinate advances one sample).
//!
//! - `control_tick/<robot>`: the paper's robots and a 32-link chain on the path the law picks, with
//!   sine commands (each tick evaluates a sine per command for the filters' newest sample, and one per
//!   y3 command);
//! - `control_tick_path/<path>/<robot>`: the paper's robots and planar chains of 8 to 256 links on each
//!   torque path (`FullH`, `Recursive`), with slow ramp commands (no trigonometry in the commands, so
//!   the time is the controller's): the tick-over-n plot of the README, and the measurement behind
//!   [`tiptoe_core::balance_torques::RECURSIVE_FROM_DOF`].
//!
//! Run: `cargo bench -p tiptoe-core --bench tick` (one group: `-- control_tick/`); plot:
//! `cargo run --release -p tiptoe-sim --example bench_report -- tick`.

#![allow(non_snake_case)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use tiptoe_core::{Model, TorquePath};

#[path = "common/tick_law.rs"]
mod tick_law;
use tick_law::{chain, law, model, period, Commands};

/// The chain lengths of the tick-over-n plot.
const LINKS: [usize; 6] = [8, 16, 32, 64, 128, 256];

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("control_tick");
    for name in ["flywheel", "double-pendulum", "triple-pendulum", "chain-32"] {
        let m = match name {
            "chain-32" => chain(32),
            f => model(f),
        };
        let mut law = law(m, Commands::Sine);
        let mut p = period(&mut law);
        g.bench_function(name, |b| b.iter(&mut p));
    }
    g.finish();

    let mut g = c.benchmark_group("control_tick_path");
    let mut robots: Vec<(String, Model)> = ["flywheel", "double-pendulum", "triple-pendulum"]
        .iter()
        .map(|f| (f.to_string(), model(f)))
        .collect();
    robots.push(("chain-4".into(), chain(4)));
    robots.extend(LINKS.iter().map(|&n| (format!("chain-{n}"), chain(n))));
    for (name, m) in robots {
        for path in [TorquePath::FullH, TorquePath::Recursive] {
            let mut law = law(m.clone(), Commands::Ramp).with_torque_path(path);
            let mut p = period(&mut law);
            g.bench_function(BenchmarkId::new(format!("{path:?}"), &name), |b| {
                b.iter(&mut p)
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
