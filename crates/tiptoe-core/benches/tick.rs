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

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use tiptoe_core::command::{CommandSpec, Segment};
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::{
    ControlLaw, Featherstone, FeatherstoneSettings, FilterKind, FilterSettings, GainSchedule,
    Model, Plan, PlanSpec, Sensed, TorquePath,
};

/// The chain lengths of the tick-over-n plot.
const LINKS: [usize; 6] = [8, 16, 32, 64, 128, 256];

fn model(file: &str) -> Model {
    Model::from_file(format!(
        "{}/../../models/{file}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn chain(n: usize) -> Model {
    Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).unwrap()
}

/// The commands of a benchmark: a sine on every coordinate, or a slow ramp.
#[derive(Clone, Copy)]
enum Commands {
    Sine,
    Ramp,
}

/// The paper's controller for `m` with y2 = q2, poles -1/Tc,-20,-20,-20, zeros -20,-20, and 1 kHz
/// online preview filters with a 4 Tc horizon (Tc = 0.25 s), one per commanded coordinate.
fn law(m: Model, commands: Commands) -> Featherstone {
    let n = m.dof();
    let settings = FeatherstoneSettings {
        poles: PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
        zeros: ZeroSet::parse("-20,-20").unwrap(),
        motion: MotionGains::parse("-20,-20").unwrap(),
        schedule: GainSchedule::EveryTick,
        drift: None,
        keep_y2_from: None,
    };
    let mut W = vec![0.0; n - 1];
    W[0] = 1.0;
    let spec = PlanSpec {
        commands: (0..n - 1)
            .map(|k| CommandSpec {
                initial: 0.0,
                segments: vec![match commands {
                    Commands::Sine => Segment::Sine {
                        at: 0.0,
                        frequency: 1.0 + 0.1 * k as f64,
                        amplitude: 0.1,
                        duration: 1e6,
                    },
                    Commands::Ramp => Segment::Ramp {
                        at: 0.0,
                        slope: 1e-3 * (1.0 + 0.1 * k as f64),
                        duration: 1e6,
                    },
                }],
            })
            .collect(),
        W,
        redefinitions: vec![],
        start: 0.0,
        end: 1.0,
        filter: FilterSettings {
            kind: FilterKind::Online,
            Tc: Some(0.25),
            Tc_scale: 1.0,
            horizon: None,
            dt: 1e-3,
        },
    };
    let plan = Plan::new(&m, &spec).unwrap();
    Featherstone::new(m, plan, &settings).unwrap()
}

/// Times one control period (output, then update) of `law` at a fixed leaning, moving state, time
/// advancing by 1 ms per period.
fn period(law: &mut Featherstone) -> impl FnMut() -> f64 + '_ {
    let n = law.dof();
    let q: Vec<f64> = (0..n).map(|i| 0.05 + 0.01 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| 0.1 - 0.01 * i as f64).collect();
    let mut tau = vec![0.0; n - 1];
    let mut signals = vec![0.0; law.signal_names().len()];
    let mut t = 0.0;
    move || {
        t += 1e-3;
        let s = Sensed {
            t,
            q: black_box(&q),
            qd: black_box(&qd),
        };
        law.output(&s, &mut tau, &mut signals).unwrap();
        law.update(&s, 1e-3).unwrap();
        black_box(tau[0])
    }
}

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
