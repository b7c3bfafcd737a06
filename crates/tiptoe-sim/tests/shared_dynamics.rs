//! A law with the robot's model, sensing exactly, computes on the plant's dynamics (one `h_and_c` per
//! integrator stage for both, `ControlLaw::output_on`): the run must be bit for bit the run in which
//! the law computes its own. The second run hides `output_on` behind a wrapper that forwards only
//! `output`, so the simulator cannot share.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use tiptoe_core::{ControlFailure, ControlLaw, Model, Sensed, Workspace};
use tiptoe_sim::controller::build;
use tiptoe_sim::plant::{FallWatch, TreePlant};
use tiptoe_sim::scenario::{Scenario, ScenarioSet};
use tiptoe_sim::sim::{initial_state, simulate, RunResult};

/// A law as it is, without `output_on` and `dynamics_model`: it computes its own dynamics.
struct Alone(Box<dyn ControlLaw>);

/// A law as it is, counting the outputs it computes on the caller's dynamics.
struct Counted(Box<dyn ControlLaw>, Arc<AtomicUsize>);

macro_rules! forward {
    () => {
        fn kind(&self) -> &'static str {
            self.0.kind()
        }
        fn dof(&self) -> usize {
            self.0.dof()
        }
        fn signal_names(&self) -> &[String] {
            self.0.signal_names()
        }
        fn output(
            &mut self,
            s: &Sensed,
            tau: &mut [f64],
            sig: &mut [f64],
        ) -> Result<(), ControlFailure> {
            self.0.output(s, tau, sig)
        }
        fn update(&mut self, s: &Sensed, dt: f64) -> Result<(), ControlFailure> {
            self.0.update(s, dt)
        }
        fn next_event_after(&self, t: f64) -> Option<f64> {
            self.0.next_event_after(t)
        }
        fn cross_event(&mut self, t: f64) -> Result<(), ControlFailure> {
            self.0.cross_event(t)
        }
        fn record_names(&self) -> &[String] {
            self.0.record_names()
        }
        fn record(&self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
            self.0.record(t, q, qd, out)
        }
    };
}

impl ControlLaw for Alone {
    forward!();
}

impl ControlLaw for Counted {
    forward!();
    fn dynamics_model(&self) -> Option<&Model> {
        self.0.dynamics_model()
    }
    fn output_on(
        &mut self,
        s: &Sensed,
        ws: &mut Workspace,
        tau: &mut [f64],
        sig: &mut [f64],
    ) -> Result<(), ControlFailure> {
        self.1.fetch_add(1, Ordering::Relaxed);
        self.0.output_on(s, ws, tau, sig)
    }
}

fn scenario(file: &str, variant: usize) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(file);
    let set = ScenarioSet::load(&path).unwrap_or_else(|e| panic!("{e}"));
    set.variants[variant].clone()
}

/// The run, and how many of its law's outputs were computed on the plant's dynamics.
fn run(s: &Scenario, share: bool) -> (RunResult, usize) {
    let x0 = initial_state(s).unwrap();
    let law = build(s, &x0).unwrap().law;
    let shared = Arc::new(AtomicUsize::new(0));
    let mut law: Box<dyn ControlLaw> = if share {
        Box::new(Counted(law, shared.clone()))
    } else {
        Box::new(Alone(law))
    };
    let watch = FallWatch {
        max_lean: s.spec.fall.max_lean,
        ground: s.spec.fall.ground,
    };
    let mut plant = TreePlant::new(s.robot.clone(), watch).unwrap();
    let r = simulate(s, &mut plant, &mut *law, x0, |_| {}).unwrap();
    (r, shared.load(Ordering::Relaxed))
}

/// The shared run equals the run alone bit for bit, and shared at every stage and row.
fn assert_same_run(s: &Scenario) {
    let ((a, shared), (b, none)) = (run(s, true), run(s, false));
    assert_eq!(none, 0);
    // every integrator stage and every logged row was computed on the plant's dynamics
    assert_eq!(
        shared,
        a.stats.evaluations + a.trajectory.len(),
        "{shared} shared outputs"
    );
    assert_same_bits(&a, &b);
}

fn assert_same_bits(a: &RunResult, b: &RunResult) {
    assert_eq!(a.outcome, b.outcome);
    assert_eq!(a.stats.evaluations, b.stats.evaluations);
    assert_eq!(a.trajectory.columns, b.trajectory.columns);
    for (name, (x, y)) in a
        .trajectory
        .columns
        .iter()
        .zip(a.trajectory.data.iter().zip(&b.trajectory.data))
    {
        assert_eq!(x.len(), y.len(), "{name}");
        for (k, (u, v)) in x.iter().zip(y).enumerate() {
            assert!(
                u.to_bits() == v.to_bits() || (u.is_nan() && v.is_nan()),
                "{name}[{k}]: {u:e} shared against {v:e} alone"
            );
        }
    }
}

#[test]
fn fig05_on_the_plants_dynamics_is_bit_for_bit_the_same_run() {
    assert_same_run(&scenario("fig05-tracking.toml", 0));
}

#[test]
fn the_triple_pendulum_with_its_y2_redefinition_is_the_same_run() {
    // Fig 14: three joints, a balance motion redefined while moving
    let mut s = scenario("fig14-triple-pendulum.toml", 0);
    s.spec.time.end = 11.0;
    assert_same_run(&s);
}

#[test]
fn a_law_with_another_model_or_a_biased_sensor_computes_its_own() {
    // Fig 9: the controller's model differs from the robot; Fig 8: the q1 reading is biased
    for (file, variant) in [("fig09-model-error.toml", 0), ("fig08-imu-bias.toml", 0)] {
        let s = scenario(file, variant);
        let ((a, shared), (b, _)) = (run(&s, true), run(&s, false));
        assert_eq!(shared, 0, "{file} variant {variant}");
        assert_same_bits(&a, &b);
    }
}
