//! The conformance checks of `controllers::conformance` on the paper's controller (on both torque
//! paths) and on the blend of two of them: output is pure, update does not see how often output ran,
//! and a control period (output + update, online preview filters included) allocates nothing.
//!
//! This binary installs the counting allocator, which counts per thread.
#![allow(non_snake_case)]

use tiptoe_core::command::{CommandSpec, Segment};
use tiptoe_core::controllers::conformance::{
    check_allocation_free, check_failure_leaves_tau, check_output_is_pure,
    check_update_ignores_output, CountingAllocator,
};
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::{
    Blend, ControlLaw, DriftCompensation, Featherstone, FeatherstoneSettings, FilterKind,
    FilterSettings, GainSchedule, Model, Plan, PlanSpec, Redefinition, Sensed, TorquePath,
};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator::new();

fn model(f: &str) -> Model {
    Model::from_file(format!("{}/../../models/{f}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// The triple pendulum with y2 redefined at t = 0.05 s, ramps on both coordinates, and the given filter
/// (the online one at 1 kHz, or the exact one).
fn plan(m: &Model, kind: FilterKind) -> Plan {
    let ramp = |at: f64, to: f64| CommandSpec {
        initial: 0.0,
        segments: vec![Segment::RampTo {
            at,
            to,
            duration: 0.5,
        }],
    };
    let spec = PlanSpec {
        commands: vec![ramp(0.02, 0.3), ramp(0.01, 1.0)],
        W: vec![1.0, 0.0],
        redefinitions: vec![Redefinition {
            at: 0.05,
            W: vec![1.0, -1.0],
        }],
        start: 0.0,
        end: 1.0,
        filter: FilterSettings {
            kind,
            Tc: Some(0.23),
            Tc_scale: 1.0,
            horizon: None,
            dt: 1e-3,
        },
    };
    Plan::new(m, &spec).unwrap()
}

fn law(kind: FilterKind, keep_y2_from: Option<f64>) -> Featherstone {
    let m = model("triple-pendulum.toml");
    let p = plan(&m, kind);
    Featherstone::new(
        m,
        p,
        &FeatherstoneSettings {
            poles: PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
            zeros: ZeroSet::parse("-20,-20").unwrap(),
            motion: MotionGains::parse("-20,-20").unwrap(),
            schedule: GainSchedule::EveryTick,
            drift: Some(DriftCompensation {
                rate: 0.3,
                dt: 1e-3,
            }),
            keep_y2_from,
        },
    )
    .unwrap()
}

/// The same law on the torque path it does not pick for the triple pendulum, so that both paths are
/// checked.
fn law_other_path(kind: FilterKind, keep_y2_from: Option<f64>) -> Featherstone {
    let l = law(kind, keep_y2_from);
    let other = match l.torque_path() {
        TorquePath::FullH => TorquePath::Recursive,
        TorquePath::Recursive => TorquePath::FullH,
    };
    l.with_torque_path(other)
}

fn blend(kind: FilterKind) -> Blend<Featherstone, Featherstone> {
    Blend::new(law(kind, Some(0.05)), law(kind, None), 0.05, 0.08).unwrap()
}

/// Sensed states near balance over 0.1 s at 1 kHz (the robot leaning and moving a little).
fn states() -> Vec<(f64, Vec<f64>, Vec<f64>)> {
    (0..100)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let s = (7.0 * t).sin();
            (
                t,
                vec![0.02 * s, 0.3 + 0.1 * s, 0.2 - 0.05 * s],
                vec![0.1 * s, -0.2, 0.3 * s],
            )
        })
        .collect()
}

fn sensed(v: &[(f64, Vec<f64>, Vec<f64>)]) -> Vec<Sensed<'_>> {
    v.iter().map(|(t, q, qd)| Sensed { t: *t, q, qd }).collect()
}

/// Drive a law through the states with its events crossed, checking purity at each.
fn pure_along(l: &mut dyn ControlLaw) {
    let v = states();
    let mut last = f64::NEG_INFINITY;
    for s in sensed(&v) {
        while let Some(te) = l.next_event_after(last).filter(|&te| te <= s.t) {
            l.cross_event(te).unwrap();
            last = te;
        }
        check_output_is_pure(l, &s).unwrap();
        l.update(&s, 1e-3).unwrap();
    }
}

#[test]
fn featherstone_output_is_pure() {
    for kind in [FilterKind::Online, FilterKind::Exact, FilterKind::None] {
        pure_along(&mut law(kind, None));
        pure_along(&mut law(kind, Some(0.05)));
        pure_along(&mut law_other_path(kind, None));
    }
}

#[test]
fn blend_output_is_pure() {
    for kind in [FilterKind::Online, FilterKind::Exact] {
        pure_along(&mut blend(kind));
    }
}

#[test]
fn a_failed_output_writes_no_torque_and_the_law_goes_on() {
    let v = states();
    let s = sensed(&v);
    for kind in [FilterKind::Online, FilterKind::Exact] {
        check_failure_leaves_tau(&mut law(kind, None), &s[3]).unwrap();
        check_failure_leaves_tau(&mut blend(kind), &s[3]).unwrap();
    }
}

/// Settings that could only fail later are refused when the law is made, naming the setting.
#[test]
fn settings_are_checked_when_the_law_is_made() {
    let m = model("triple-pendulum.toml");
    let good = FeatherstoneSettings {
        poles: PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
        zeros: ZeroSet::parse("-20,-20").unwrap(),
        motion: MotionGains::parse("-20,-20").unwrap(),
        schedule: GainSchedule::EveryTick,
        drift: None,
        keep_y2_from: None,
    };
    let cases: Vec<(FeatherstoneSettings, &str)> = vec![
        (
            FeatherstoneSettings {
                drift: Some(DriftCompensation {
                    rate: f64::NAN,
                    dt: 1e-3,
                }),
                ..good.clone()
            },
            "drift.rate",
        ),
        (
            FeatherstoneSettings {
                drift: Some(DriftCompensation { rate: 0.3, dt: 0.0 }),
                ..good.clone()
            },
            "drift.dt",
        ),
        (
            FeatherstoneSettings {
                motion: MotionGains {
                    kp: f64::INFINITY,
                    kd: 40.0,
                },
                ..good.clone()
            },
            "motion",
        ),
        (
            FeatherstoneSettings {
                keep_y2_from: Some(f64::NAN),
                ..good.clone()
            },
            "keep_y2_from",
        ),
        (
            FeatherstoneSettings {
                schedule: GainSchedule::Fixed {
                    q: vec![0.0, f64::NAN, 0.0],
                },
                ..good.clone()
            },
            "q2",
        ),
    ];
    for (settings, names) in cases {
        let e = Featherstone::new(m.clone(), plan(&m, FilterKind::Exact), &settings)
            .unwrap_err()
            .to_string();
        assert!(e.contains(names), "{names}: {e}");
    }
    assert!(Featherstone::new(m.clone(), plan(&m, FilterKind::Exact), &good).is_ok());
}

#[test]
fn update_does_not_see_outputs() {
    let v = states();
    let s = sensed(&v);
    check_update_ignores_output(|| law(FilterKind::Online, None), &s, 1e-3).unwrap();
    check_update_ignores_output(|| law_other_path(FilterKind::Online, None), &s, 1e-3).unwrap();
    check_update_ignores_output(|| blend(FilterKind::Online), &s, 1e-3).unwrap();
}

/// A check that can fail: a law that changes its output on every call is caught.
#[test]
fn the_purity_check_catches_an_impure_law() {
    struct Counter(f64, Vec<String>);
    impl ControlLaw for Counter {
        fn kind(&self) -> &'static str {
            "counter"
        }
        fn dof(&self) -> usize {
            2
        }
        fn signal_names(&self) -> &[String] {
            &self.1
        }
        fn output(
            &mut self,
            _s: &Sensed,
            tau: &mut [f64],
            _signals: &mut [f64],
        ) -> Result<(), tiptoe_core::ControlFailure> {
            self.0 += 1.0;
            tau[0] = self.0;
            Ok(())
        }
    }
    let s = Sensed {
        t: 0.0,
        q: &[0.0, 0.0],
        qd: &[0.0, 0.0],
    };
    let e = check_output_is_pure(&mut Counter(0.0, vec![]), &s).unwrap_err();
    assert!(e.contains("changed between two calls"), "{e}");
}

/// Every control period of the paper's controller with online preview filters (on both torque paths),
/// and of a blend of two of them, allocates nothing (the redefinition of y2 and the blend window are inside the states).
#[test]
fn a_control_period_allocates_nothing() {
    // the counter counts: a positive control first
    let before = ALLOC.count();
    let b = std::hint::black_box(Box::new(1u64));
    assert!(ALLOC.count() > before, "the counting allocator saw nothing");
    drop(b);
    let v = states();
    let s = sensed(&v);
    let mut f = law(FilterKind::Online, None);
    let mut other = law_other_path(FilterKind::Online, None);
    let mut bl = blend(FilterKind::Online);
    for l in [&mut f as &mut dyn ControlLaw, &mut other, &mut bl] {
        // cross the events first (crossing is not part of a control period), then 100 periods; 5000
        // more make the preview filters rebuild every chunk at least once
        l.cross_event(1.0).unwrap();
        check_allocation_free(l, &s, 1e-3, &ALLOC).unwrap();
        let many: Vec<Sensed> = (0..5000).map(|k| s[k % s.len()]).collect();
        check_allocation_free(l, &many, 1e-3, &ALLOC).unwrap();
    }
}
