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
/// of length and mass 1/N; for a name that is neither, or a robot without an actuated joint to
/// command, an error that says so.
pub fn robot(name: &str) -> Result<Model, String> {
    let m = match name.strip_prefix("chain-") {
        Some(n) => {
            let n: usize = n
                .parse()
                .map_err(|_| "chain-N needs N, a whole number of links".to_string())?;
            Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).map_err(|e| e.to_string())?
        }
        None => Model::from_file(format!(
            "{}/../../models/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .map_err(|e| format!("{e} (ROBOT is a file of models/ without .toml, or chain-N)"))?,
    };
    if m.dof() < 2 {
        return Err(format!(
            "{} joint(s); the law needs the balance joint and at least one actuated joint",
            m.dof()
        ));
    }
    Ok(m)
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
    try_law(m, commands).unwrap()
}

/// [`law`], or why it cannot be made for `m`.
pub fn try_law(m: Model, commands: Commands) -> Result<Featherstone, String> {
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
    let plan = Plan::new(&m, &spec).map_err(|e| format!("the plan: {e}"))?;
    Featherstone::new(m, plan, &settings).map_err(|e| format!("the law: {e}"))
}

/// The fixed leaning, moving state (q, q̇) of [`period`] for `n` joints (rad, rad/s).
pub fn state(n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (0..n).map(|i| 0.05 + 0.01 * i as f64).collect();
    let qd = (0..n).map(|i| 0.1 - 0.01 * i as f64).collect();
    (q, qd)
}

/// One control period of `law` at [`period`]'s state at t = 0, for a caller to learn before timing
/// whether the law can act there (it advances the law's filters by one sample).
pub fn try_period(law: &mut Featherstone) -> Result<(), String> {
    let (q, qd) = state(law.dof());
    let mut tau = vec![0.0; law.dof() - 1];
    let mut signals = vec![0.0; law.signal_names().len()];
    let s = Sensed {
        t: 0.0,
        q: &q,
        qd: &qd,
    };
    law.output(&s, &mut tau, &mut signals)
        .and_then(|()| law.update(&s, 1e-3))
        .map_err(|e| format!("the law fails at the benchmark's state: {e}"))
}

/// Times one control period (output, then update) of `law` at a fixed leaning, moving state, time
/// advancing by 1 ms per period.
pub fn period(law: &mut Featherstone) -> impl FnMut() -> f64 + '_ {
    let n = law.dof();
    let (q, qd) = state(n);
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
