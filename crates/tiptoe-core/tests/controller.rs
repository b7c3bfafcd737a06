//! The paper's controller: Eq 49 solved exactly, the paper's gains, closed-loop tracking (the
//! conformance checks, pure output and no allocation, are in `tests/conformance.rs`).
#![allow(non_snake_case)]

use tiptoe_core::command::{CommandSpec, Derivs};
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::{
    forward_dynamics, rnea, ControlLaw, Featherstone, FeatherstoneSettings, FilterKind,
    FilterSettings, GainSchedule, Model, Plan, PlanSpec, Reference, Sensed,
};

#[path = "../benches/common/tick_law.rs"]
mod tick_law;

fn model(f: &str) -> Model {
    Model::from_file(format!("{}/../../models/{f}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn settings(poles: &str, zeros: &str) -> FeatherstoneSettings {
    FeatherstoneSettings {
        poles: PoleSet::parse(poles).unwrap(),
        zeros: ZeroSet::parse(zeros).unwrap(),
        motion: MotionGains::parse("-20,-20").unwrap(),
        schedule: GainSchedule::EveryTick,
        drift: None,
        keep_y2_from: None,
    }
}

/// A plan that holds every coordinate at 0, unfiltered, with balance motion W (None: y2 = q2); the
/// tests give their references explicitly through `output_for`.
fn hold_plan(m: &Model, W: Option<Vec<f64>>) -> Plan {
    let n = m.dof();
    let W = W.unwrap_or_else(|| {
        let mut w = vec![0.0; n - 1];
        w[0] = 1.0;
        w
    });
    let spec = PlanSpec {
        commands: vec![
            CommandSpec {
                initial: 0.0,
                segments: vec![]
            };
            n - 1
        ],
        W,
        redefinitions: vec![],
        start: 0.0,
        end: 1.0,
        filter: FilterSettings {
            kind: FilterKind::None,
            Tc: Some(1.0),
            Tc_scale: 1.0,
            horizon: None,
            dt: 1e-3,
        },
    };
    Plan::new(m, &spec).unwrap()
}

fn controller(m: &Model, W: Option<Vec<f64>>) -> Featherstone {
    let plan = hold_plan(m, W);
    Featherstone::new(m.clone(), plan, &settings("-1/Tc,-20,-20,-20", "-20,-20")).unwrap()
}

fn sensed<'a>(q: &'a [f64], qd: &'a [f64]) -> Sensed<'a> {
    Sensed { t: 0.0, q, qd }
}

#[test]
fn tick_solves_eq49_exactly() {
    for (file, W) in [
        ("flywheel.toml", None),
        ("triple-pendulum.toml", Some(vec![1.0, -1.0])),
        ("triple-pendulum.toml", None),
    ] {
        let m = model(file);
        let n = m.dof();
        let mut c = controller(&m, W);
        let q: Vec<f64> = (0..n).map(|i| 0.05 + 0.2 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.25 * i as f64).collect();
        let y3c = vec![
            Derivs {
                q: 0.3,
                qd: 0.1,
                qdd: -0.2,
                qddd: 0.0
            };
            n - 2
        ];
        let y3d_f = vec![0.05; n - 2];
        let r = Reference {
            y2f: Derivs {
                q: 0.2,
                qd: 0.4,
                qdd: -1.0,
                qddd: 0.0,
            },
            y3c: &y3c,
            y3d_f: &y3d_f,
        };
        let mut tau = vec![0.0; n - 1];
        let s = c.output_for(&sensed(&q, &qd), &r, &mut tau).unwrap();
        // apply the torques to the same model: the accelerations are the ones the controller planned
        let mut ws = tiptoe_core::Workspace::new(&m);
        let full: Vec<f64> = std::iter::once(0.0).chain(tau.iter().copied()).collect();
        let qdd = forward_dynamics(&m, &mut ws, &q, &qd, &full)
            .unwrap()
            .to_vec();
        // and the horizontal ground force is τ0 = -L⃛/g (Eq 34/49). Solving a 4×4 SPD system with
        // condition number < 1e4: 1e-9 relative to the O(10²) accelerations is safe.
        assert!(
            (qdd[0] - s.q1dd).abs() < 1e-9 * (1.0 + s.q1dd.abs()),
            "{file}: q̈1 {} vs {}",
            qdd[0],
            s.q1dd
        );
        let tau_full = rnea(&m, &mut ws, &q, &qd, &qdd).clone();
        assert!(
            (tau_full[0] + s.Lddd / m.gravity).abs() < 1e-8 * (1.0 + s.Lddd.abs()),
            "{file}: τ0"
        );
        assert!(tau_full[1].abs() < 1e-9, "joint 1 is passive");
        // y3 accelerations are the motion controller's: ÿ3 = ÿ3c + kd(ẏ3c - ẏ3) + kp(y3c - y3)
        if n == 3 {
            let mut y = [0.0; 2];
            let mut yd = [0.0; 2];
            c.balance_motion().y_from_qa(&q[1..], &mut y);
            c.balance_motion().y_from_qa(&qd[1..], &mut yd);
            let mut ydd = [0.0; 2];
            c.balance_motion().y_from_qa(&qdd[1..], &mut ydd);
            let want = -0.2 + 40.0 * (0.1 - yd[1]) + 400.0 * (0.3 - y[1]);
            assert!(
                (ydd[1] - want).abs() < 1e-8 * (1.0 + want.abs()),
                "{file}: ÿ3 {} vs {want}",
                ydd[1]
            );
            assert!((ydd[0] - s.y2dd).abs() < 1e-8 * (1.0 + s.y2dd.abs()));
        }
    }
}

#[test]
fn flywheel_gains_and_feedforward_of_the_paper() {
    let m = model("flywheel.toml");
    let mut c = controller(&m, None);
    let mut tau = [0.0];
    let r = Reference {
        y2f: Derivs::constant(0.0),
        y3c: &[],
        y3d_f: &[],
    };
    let s = c
        .output_for(&sensed(&[0.0, 0.0], &[0.0, 0.0]), &r, &mut tau)
        .unwrap();
    let tc: f64 = 1.0 / 9.81f64.sqrt();
    let p = 1.0 / tc;
    // (λ + p)(λ + 20)³: a3 = p + 60, a2 = 60p + 1200, a1 = 1200p + 8000, a0 = 8000p
    let (a0, a1, a2, a3) = (8000.0 * p, 1200.0 * p + 8000.0, 60.0 * p + 1200.0, p + 60.0);
    let (y1, y2) = (4.0, -1.5 / (9.81 * 0.375));
    // Eq 33; closed forms evaluated with the same numbers, so agreement is to rounding (1e-9 relative)
    assert!((s.kdd + a3).abs() < 1e-9 * a3);
    assert!((s.kd - (-a2 + a0 * y2 / y1)).abs() < 1e-9 * a2);
    assert!((s.kL + a1).abs() < 1e-9 * a1);
    assert!((s.kq + a0 / y1).abs() < 1e-9 * a0);
    assert!(
        (c.feedforward().alpha1 - 0.1).abs() < 1e-15
            && (c.feedforward().alpha2 - 0.0025).abs() < 1e-15
    );
    assert!(
        tau[0].abs() < 1e-12,
        "balanced at rest with a zero command: no torque"
    );
}

#[test]
fn nan_sensor_reading_is_an_error_naming_it() {
    let m = model("flywheel.toml");
    let mut c = controller(&m, None);
    let r = Reference {
        y2f: Derivs::constant(0.0),
        y3c: &[],
        y3d_f: &[],
    };
    let e = c
        .output_for(&sensed(&[f64::NAN, 0.0], &[0.0, 0.0]), &r, &mut [0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("q1") && e.contains("NaN"), "{e}");
    let e = c
        .output_for(&sensed(&[0.0, 0.0], &[0.0, f64::INFINITY]), &r, &mut [0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("q̇2"), "{e}");
    // and the law's own output (through its plan) says the same
    let mut sig = vec![0.0; c.signal_names().len()];
    let e = c
        .output(&sensed(&[f64::NAN, 0.0], &[0.0, 0.0]), &mut [0.0], &mut sig)
        .unwrap_err()
        .to_string();
    assert!(e.contains("q1") && e.contains("NaN"), "{e}");
}

/// Closed loop on the flywheel with a small fixed-step RK4 and constant-Tc reference: a slow ramp of
/// y2f must be tracked with the design's transfer function 1/(1 + 0.05 s) (filter included), i.e. q2 lags
/// the raw ramp by 0.05 s once the transients have died out.
#[test]
fn closed_loop_tracks_a_filtered_ramp_with_the_designed_delay() {
    let m = model("flywheel.toml");
    let mut c = controller(&m, None);
    let Tc = 1.0 / 9.81f64.sqrt();
    let slope = 0.5;
    // the exact filtered ramp qc = slope t: qf = slope (t + Tc), q̇f = slope, q̈f = 0
    let reference = |t: f64| Derivs {
        q: slope * (t + Tc),
        qd: slope,
        qdd: 0.0,
        qddd: 0.0,
    };
    let mut ws = tiptoe_core::Workspace::new(&m);
    let mut rhs = |t: f64, x: &[f64; 4]| -> [f64; 4] {
        let r = Reference {
            y2f: reference(t),
            y3c: &[],
            y3d_f: &[],
        };
        let mut tau = [0.0];
        c.output_for(&sensed(&x[..2], &x[2..]), &r, &mut tau)
            .unwrap();
        let qdd = forward_dynamics(&m, &mut ws, &x[..2], &x[2..], &[0.0, tau[0]]).unwrap();
        [x[2], x[3], qdd[0], qdd[1]]
    };
    // start on the steady ramp response (q2 = slope (t - 0.05), q̇2 = slope) from rest-ish: let it settle
    let mut x = [0.0, -0.05 * slope, 0.0, slope];
    let h = 1e-3;
    let mut t = 0.0;
    while t < 2.0 - 1e-12 {
        let k1 = rhs(t, &x);
        let a = |x: &[f64; 4], k: &[f64; 4], s: f64| {
            [
                x[0] + s * k[0],
                x[1] + s * k[1],
                x[2] + s * k[2],
                x[3] + s * k[3],
            ]
        };
        let k2 = rhs(t + h / 2.0, &a(&x, &k1, h / 2.0));
        let k3 = rhs(t + h / 2.0, &a(&x, &k2, h / 2.0));
        let k4 = rhs(t + h, &a(&x, &k3, h));
        for i in 0..4 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        t += h;
    }
    let lag = (slope * t - x[1]) / slope;
    // the plant is nonlinear (Y2 ∝ 1/cos q1) but q1 stays within a few mrad on this slow ramp, so the
    // linear design's 50 ms must hold to a few per cent
    assert!(
        (lag - 0.05).abs() < 2e-3,
        "ramp lag {lag} s, designed 0.05 s"
    );
}

/// The tick benchmark's law (`benches/common/tick_law.rs`: a sine on every coordinate, the online
/// filters), whose y3 commands a plan evaluates in one batch (`Plan::commands_at`), gives the torques
/// of the same reference built one command at a time (`Plan::command`): bit for bit on a 5-link chain
/// (3 y3 commands, below the batch's 8), within 1e-12 of the torques' size on a 12-link one (11
/// commands, whose sines and cosines the batch computes within one unit in the last place), with
/// the online filters ticked between the outputs.
#[test]
fn the_laws_batched_reference_gives_the_torques_of_one_command_at_a_time() {
    use tick_law::{chain, law, Commands};
    for (links, exact) in [(5, true), (12, false)] {
        let mut batched = law(chain(links), Commands::Sine);
        let mut alone = law(chain(links), Commands::Sine);
        let n = batched.dof();
        let q: Vec<f64> = (0..n).map(|i| 0.05 + 0.01 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.1 - 0.01 * i as f64).collect();
        let mut signals = vec![0.0; batched.signal_names().len()];
        let (mut tau_b, mut tau_a) = (vec![0.0; n - 1], vec![0.0; n - 1]);
        for tick in 0..300 {
            let t = tick as f64 * 1e-3;
            let s = Sensed { t, q: &q, qd: &qd };
            batched.output(&s, &mut tau_b, &mut signals).unwrap();
            let p = alone.plan();
            let y3c: Vec<Derivs> = (1..n - 1).map(|k| p.command(k, t)).collect();
            let y3d_f: Vec<f64> = (1..n - 1).map(|k| p.filtered(k, t).qd).collect();
            let r = Reference {
                y2f: p.filtered(0, t),
                y3c: &y3c,
                y3d_f: &y3d_f,
            };
            alone.output_for(&s, &r, &mut tau_a).unwrap();
            let size = tau_a.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            for (j, (b, a)) in tau_b.iter().zip(&tau_a).enumerate() {
                if exact {
                    assert_eq!(
                        b.to_bits(),
                        a.to_bits(),
                        "{links} links, t = {t} s, τ{}",
                        j + 2
                    );
                } else {
                    assert!(
                        (b - a).abs() <= 1e-12 * size,
                        "{links} links, t = {t} s, τ{}: {b} against {a}",
                        j + 2
                    );
                }
            }
            batched.update(&s, 1e-3).unwrap();
            alone.update(&s, 1e-3).unwrap();
        }
    }
}
