//! The paper's controller as the tick benchmark (`benches/tick.rs`) and the `tick_blocks` example
//! run it: the law for a robot with sine or ramp commands, and one control period of it at a fixed
//! state. Shared by both (each includes this file as a module), so that they time the same thing.
#![allow(non_snake_case, dead_code)]

use tiptoe_core::command::{CommandSpec, Segment};
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::{
    ControlLaw, Featherstone, FeatherstoneSettings, FilterKind, FilterSettings, GainSchedule,
    Model, Plan, PlanSpec, Sensed,
};

/// A robot of `models/` by its file name (without `.toml`), or `chain-N`, a planar chain of N links
/// of length and mass 1/N.
pub fn robot(name: &str) -> Model {
    match name.strip_prefix("chain-") {
        Some(n) => chain(n.parse().expect("chain-N: N a number of links")),
        None => model(name),
    }
}

pub fn model(file: &str) -> Model {
    Model::from_file(format!(
        "{}/../../models/{file}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

pub fn chain(n: usize) -> Model {
    Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).unwrap()
}

/// The commands of a benchmark: a sine on every coordinate, or a slow ramp.
#[derive(Clone, Copy)]
pub enum Commands {
    Sine,
    Ramp,
}

/// The paper's controller for `m` with y2 = q2, poles -1/Tc,-20,-20,-20, zeros -20,-20, and 1 kHz
/// online preview filters with a 4 Tc horizon (Tc = 0.25 s), one per commanded coordinate.
pub fn law(m: Model, commands: Commands) -> Featherstone {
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
pub fn period(law: &mut Featherstone) -> impl FnMut() -> f64 + '_ {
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
            q: std::hint::black_box(&q),
            qd: std::hint::black_box(&qd),
        };
        law.output(&s, &mut tau, &mut signals).unwrap();
        law.update(&s, 1e-3).unwrap();
        std::hint::black_box(tau[0])
    }
}
