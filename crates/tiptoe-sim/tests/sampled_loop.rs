//! The conventions of the sampled loop (see `tiptoe_sim::servo`), at the level of whole runs: a tick
//! that lands on a command's breakpoint sees the new segment (issue 14), a row at an event time shows its
//! right side, and what the actuators hold before the first delayed output arrives.
#![allow(non_snake_case)]

use std::path::PathBuf;
use tiptoe_sim::runner::run_set;
use tiptoe_sim::scenario::ScenarioSet;
use tiptoe_sim::sim::{Outcome, RunResult};

fn run_fixture(name: &str) -> Vec<(String, RunResult)> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    let set = ScenarioSet::load(path).unwrap_or_else(|e| panic!("{e}"));
    let run = run_set(&set, false).unwrap_or_else(|e| panic!("{e}"));
    run.variants
        .into_iter()
        .map(|v| (v.label, v.result))
        .collect()
}

fn result<'a>(runs: &'a [(String, RunResult)], label: &str) -> &'a RunResult {
    let r = &runs
        .iter()
        .find(|(l, _)| l == label)
        .unwrap_or_else(|| panic!("no variant {label:?}"))
        .1;
    assert_eq!(r.outcome, Outcome::Completed, "{label}: {:?}", r.outcome);
    r
}

/// The value of a column at the row whose time is exactly `t` (the output grid is computed from the
/// row's index, so a row meant for t = 1.005 is at the double 1.005).
fn at(r: &RunResult, name: &str, t: f64) -> f64 {
    let tr = &r.trajectory;
    let k = tr
        .t()
        .iter()
        .position(|&x| x == t)
        .unwrap_or_else(|| panic!("no row at t = {t}"));
    tr.col(name).unwrap_or_else(|| panic!("no column {name}"))[k]
}

fn max_diff(a: &RunResult, b: &RunResult, name: &str) -> f64 {
    let (x, y) = (
        a.trajectory.col(name).unwrap(),
        b.trajectory.col(name).unwrap(),
    );
    assert_eq!(a.trajectory.t(), b.trajectory.t());
    x.iter()
        .zip(y)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// Issue 14: the ramp starts at t = 1.0, on a tick. The tick at 1.0 must see the ramp (its right
/// limit: q̈f jumps there), so the saturating torque it asks for reaches the actuator at 1.005, one
/// delay later; before the fix it saw the pre-ramp value (0.17 N m) and the saturation came at 1.015.
/// Starting the ramp 1e-9 s earlier removes any doubt about which side a tick sees: the two runs must
/// agree everywhere to far better than one tick's worth of the ramp (20 rad/s × 5 ms = 0.1 rad of
/// q2), for the exact filter and the online one.
#[test]
fn a_tick_on_a_breakpoint_sees_the_new_segment() {
    let runs = run_fixture("breakpoint-tick.toml");
    for (on, before) in [
        ("on the tick", "just before"),
        ("online filter, on the tick", "online filter, just before"),
    ] {
        let (a, b) = (result(&runs, on), result(&runs, before));
        // the output of the tick at 0.995 (pre-ramp) acts at 1.0, that of the tick at 1.0 at 1.005
        // (the online filter's samples are a tick apart, so its tick at 0.995 already sees the knee
        // at 1.0 smeared over one sample; it is held to the agreement below only)
        let (held_1000, held_1005) = (at(a, "tau_cmd2", 1.0), at(a, "tau_cmd2", 1.005));
        assert!(
            on.starts_with("online") || held_1000.abs() < 5.0,
            "{on}: the request acting from t = 1.0 is the pre-ramp one, got {held_1000} N m"
        );
        assert!(
            held_1005.abs() > 40.0 && at(a, "sat2", 1.005) == 1.0,
            "{on}: the tick at t = 1.0 saw the ramp and asks for more than the 40 N m limit, got \
             {held_1005} N m"
        );
        for name in ["q1", "q2", "qd2", "tau_cmd2"] {
            let d = max_diff(a, b, name);
            let tol = if name == "tau_cmd2" { 1e-2 } else { 1e-5 };
            assert!(
                d < tol,
                "{on}: {name} differs by {d} from the run whose ramp starts 1e-9 s earlier"
            );
        }
    }
}

/// Before the first output arrives (the first 20 ms), "hold" holds the first tick's output: the
/// torque that keeps the bent double pendulum where it is, so it stays at rest; "zero" gives none, and
/// the elbow sags until the output arrives. A row at the arrival time (t = 0.02) shows the right side:
/// the arrived output.
#[test]
fn before_the_first_output_the_actuators_hold_the_first_ticks_output() {
    let runs = run_fixture("first-output.toml");
    let (hold, zero) = (result(&runs, "hold"), result(&runs, "zero"));
    let first = at(hold, "tau_cmd2", 0.0);
    assert!(
        first.abs() > 1e-3,
        "holding the bent elbow needs a torque, got {first}"
    );
    for t in [0.0, 0.005, 0.01, 0.015] {
        assert_eq!(at(hold, "tau_cmd2", t), first, "hold, t = {t}");
        assert_eq!(at(zero, "tau_cmd2", t), 0.0, "zero, t = {t}");
    }
    // at 0.02 the tick-0 output has arrived in both
    assert_eq!(at(zero, "tau_cmd2", 0.02), first);
    // held: the robot stays at rest to the accuracy of the balance; zero: the elbow has moved
    let q2_hold = (at(hold, "q2", 0.02) - 0.5).abs();
    let q2_zero = (at(zero, "q2", 0.02) - 0.5).abs();
    assert!(
        q2_zero > 100.0 * q2_hold.max(1e-9),
        "hold {q2_hold}, zero {q2_zero}"
    );
}

/// A diverged run reports the time of its last good state and its cause as data (issue 8): Fig 5's
/// scenario with all four poles at -1e5 rad/s is too stiff for the adaptive integrator, which runs out
/// of steps a few ms after the start, not at the end of the run.
#[test]
fn a_diverged_run_reports_when_and_why() {
    use tiptoe_sim::overrides::Override;
    use tiptoe_sim::sim::DivergeCause;
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/fig05-tracking.toml");
    let ov = [
        Override::parse("controller.poles=-1e5,-1e5,-1e5,-1e5").unwrap(),
        Override::parse("controller.zeros=").unwrap(),
    ];
    let set = ScenarioSet::load_with(path, &ov).unwrap_or_else(|e| panic!("{e}"));
    let run = run_set(&set, false).unwrap_or_else(|e| panic!("{e}"));
    let r = &run.variants[0].result;
    match &r.outcome {
        Outcome::Diverged { t, cause, reason } => {
            assert!(
                *t > -2.0 && *t < -1.9,
                "diverged at {t}, the run starts at -2"
            );
            assert!(
                matches!(
                    cause,
                    DivergeCause::TooManySteps | DivergeCause::StepSizeTooSmall
                ),
                "{cause:?}"
            );
            assert!(reason.contains(&format!("{t}")), "{reason}");
            // the trajectory ends where the run did
            let last = *r.trajectory.t().last().unwrap();
            assert!(
                last <= *t + 1e-12,
                "a row at {last} after the divergence at {t}"
            );
            assert_eq!(r.outcome.end_time(), Some(*t));
        }
        other => panic!("expected a divergence, got {other:?}"),
    }
}
