//! The rival laws (LQR, Azad–Featherstone 2016, Grizzle–Moog–Chevallereau 2005) through the
//! `ControlLaw` interface: pure and allocation-free outputs, closed-loop poles of the linearised loop
//! equal to the designed ones, the Fig 12 step brought home, and the derivations' identities.
#![allow(non_snake_case)]

use tiptoe_core::command::Command;
use tiptoe_core::controllers::azad2016::{Azad2016, Azad2016Settings};
use tiptoe_core::controllers::conformance::{
    check_allocation_free, check_failure_leaves_tau, check_output_is_pure,
    check_update_ignores_output, CountingAllocator,
};
use tiptoe_core::controllers::grizzle2005::{Grizzle2005, Grizzle2005Settings};
use tiptoe_core::controllers::lqr::{design_at, Lqr, LqrSettings};
use tiptoe_core::design::{ramp_tracking_alpha1, LinearPlant, PoleSet};
use tiptoe_core::{
    balanced_q1, forward_dynamics, Balance, BalanceMotion, ControlLaw, Model, Sensed, Workspace,
};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator::new();

fn table1() -> Model {
    Model::from_file(format!(
        "{}/../../models/double-pendulum.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

const HALF_PI: f64 = std::f64::consts::FRAC_PI_2;

/// Fig 12's command: q2 from -π/2 to 0 by a step at t = 0.
fn fig12_step() -> Command {
    Command::builder(-HALF_PI).step(0.0, 0.0).build().unwrap()
}

fn laws(m: &Model, c: &Command) -> Vec<Box<dyn ControlLaw>> {
    vec![
        Box::new(Lqr::new(m.clone(), vec![c.clone()], &LqrSettings::spong(2)).unwrap()),
        Box::new(Azad2016::new(m.clone(), c.clone(), &Azad2016Settings::default()).unwrap()),
        Box::new(Grizzle2005::new(m.clone(), c.clone(), &Grizzle2005Settings::default()).unwrap()),
    ]
}

/// Sensed states of the Table 1 double pendulum around Fig 12's step (t from -0.05 to 0.05 s at 1 kHz,
/// the robot leaning and moving a little about the start pose).
fn states() -> Vec<(f64, [f64; 2], [f64; 2])> {
    (0..100)
        .map(|k| {
            let t = -0.05 + k as f64 * 1e-3;
            let s = (9.0 * t).sin();
            (
                t,
                [0.05 + 0.02 * s, -0.4 + 0.1 * s],
                [0.3 * s, -1.2 + 0.5 * s],
            )
        })
        .collect()
}

/// The conformance checks every law passes (`controllers::conformance`): output pure at every state,
/// update blind to extra outputs, a control period allocation-free, and a failed output writes no
/// torque and leaves the law able to go on.
#[test]
fn the_rivals_pass_the_conformance_checks() {
    let m = table1();
    let v = states();
    let s: Vec<Sensed> = v.iter().map(|(t, q, qd)| Sensed { t: *t, q, qd }).collect();
    for k in 0..laws(&m, &fig12_step()).len() {
        let make = || laws(&m, &fig12_step()).swap_remove(k);
        let mut law = make();
        for si in &s {
            check_output_is_pure(&mut *law, si).unwrap();
            law.update(si, 1e-3).unwrap();
        }
        check_failure_leaves_tau(&mut *make(), &s[10]).unwrap();
        check_update_ignores_output(make, &s, 1e-3).unwrap();
        check_allocation_free(&mut *make(), &s, 1e-3, &ALLOC).unwrap();
    }
}

#[test]
fn bad_input_is_a_failure_not_a_panic() {
    let m = table1();
    for mut law in laws(&m, &fig12_step()) {
        let mut tau = [0.0];
        let mut sig = vec![0.0; law.signal_names().len()];
        let s = Sensed {
            t: 0.0,
            q: &[f64::NAN, 0.0],
            qd: &[0.0, 0.0],
        };
        assert!(
            law.output(&s, &mut tau, &mut sig).is_err(),
            "{}",
            law.kind()
        );
        let s = Sensed {
            t: 0.0,
            q: &[0.0],
            qd: &[0.0, 0.0],
        };
        assert!(
            law.output(&s, &mut tau, &mut sig).is_err(),
            "{}",
            law.kind()
        );
    }
    assert!(Azad2016::new(
        Model::from_file(format!(
            "{}/../../models/triple-pendulum.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap(),
        fig12_step(),
        &Azad2016Settings::default()
    )
    .is_err());
}

/// ẋ of the robot under a law, x = (q, q̇).
fn closed_loop(
    m: &Model,
    ws: &mut Workspace,
    law: &mut dyn ControlLaw,
    t: f64,
    x: &[f64],
) -> Vec<f64> {
    let mut tau = [0.0];
    let mut sig = vec![0.0; law.signal_names().len()];
    law.output(
        &Sensed {
            t,
            q: &x[..2],
            qd: &x[2..],
        },
        &mut tau,
        &mut sig,
    )
    .unwrap();
    let qdd = forward_dynamics(m, ws, &x[..2], &x[2..], &[0.0, tau[0]]).unwrap();
    vec![x[2], x[3], qdd[0], qdd[1]]
}

/// Eigenvalues of the closed loop linearised (central differences) at the balanced state of q2.
fn closed_loop_poles(m: &Model, law: &mut dyn ControlLaw, q2: f64) -> Vec<nalgebra::Complex<f64>> {
    let mut ws = Workspace::new(m);
    let q1 = balanced_q1(m, &mut ws, &[0.0, q2]).unwrap();
    let x0 = [q1, q2, 0.0, 0.0];
    let f0 = closed_loop(m, &mut ws, law, 5.0, &x0);
    assert!(f0.iter().all(|v| v.abs() < 1e-9), "equilibrium: {f0:?}");
    let h = 1e-6;
    let mut J = nalgebra::DMatrix::zeros(4, 4);
    for j in 0..4 {
        let (mut xp, mut xm) = (x0, x0);
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (
            closed_loop(m, &mut ws, law, 5.0, &xp),
            closed_loop(m, &mut ws, law, 5.0, &xm),
        );
        for i in 0..4 {
            J[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let mut e: Vec<_> = J.complex_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| a.re.partial_cmp(&b.re).unwrap());
    e
}

fn assert_poles(e: &[nalgebra::Complex<f64>], want: &[f64], what: &str) {
    // distinct poles, central differences with h = 1e-6: the eigenvalues move by ~1e-6 at most
    for (z, w) in e.iter().zip(want) {
        assert!(
            (z.re - w).abs() < 1e-4 && z.im.abs() < 1e-4,
            "{what}: poles {e:?}, want {want:?}"
        );
    }
}

#[test]
fn grizzle_closed_loop_has_the_three_poles_and_the_zero_dynamics_pole() {
    let m = table1();
    for q2 in [0.0, -HALF_PI, 0.7] {
        let mut g = Grizzle2005::new(
            m.clone(),
            Command::constant(q2),
            &Grizzle2005Settings {
                poles: [-5.0, -6.0, -9.0],
                zero_dynamics_pole: -3.0,
            },
        )
        .unwrap();
        let e = closed_loop_poles(&m, &mut g, q2);
        assert_poles(
            &e,
            &[-9.0, -6.0, -5.0, -3.0],
            &format!("grizzle at q2 = {q2}"),
        );
    }
}

#[test]
fn azad_closed_loop_has_the_placed_poles() {
    let m = table1();
    for q2 in [0.0, -HALF_PI] {
        let mut a = Azad2016::new(
            m.clone(),
            Command::constant(q2),
            &Azad2016Settings {
                poles: PoleSet::parse("-5,-6,-7,-8").unwrap(),
            },
        )
        .unwrap();
        let e = closed_loop_poles(&m, &mut a, q2);
        assert_poles(&e, &[-8.0, -7.0, -6.0, -5.0], &format!("azad at q2 = {q2}"));
    }
}

#[test]
fn lqr_closed_loop_is_the_riccati_closed_loop() {
    let m = table1();
    let s = LqrSettings::spong(2);
    let (_, sol) = design_at(&m, &[0.0], &s).unwrap();
    let mut l = Lqr::new(m.clone(), vec![Command::constant(0.0)], &s).unwrap();
    let e = closed_loop_poles(&m, &mut l, 0.0);
    let mut ws = Workspace::new(&m);
    let q1 = balanced_q1(&m, &mut ws, &[0.0, 0.0]).unwrap();
    let (A, B) =
        tiptoe_core::controllers::lqr::linearise(&m, &mut ws, &[q1, 0.0], &[0.0, 0.0], &[0.0])
            .unwrap();
    let mut want: Vec<_> = (&A - &B * &sol.K)
        .complex_eigenvalues()
        .iter()
        .copied()
        .collect();
    want.sort_by(|a, b| a.re.partial_cmp(&b.re).unwrap());
    for (z, w) in e.iter().zip(&want) {
        assert!((z - w).norm() < 1e-4, "{e:?} vs {want:?}");
        assert!(z.re < 0.0);
    }
}

#[test]
fn azad_desired_momentum_is_the_ramp_tracking_alpha1() {
    // kL (L - L_d) + kq (q2 - qc) with L_d = q̇c/Y1 equals Eq 27 with u = qc + α1 q̇c, α1 = a1/a0
    let m = table1();
    let poles = PoleSet::parse("-7,-7,-7,-7").unwrap();
    let ramp = Command::builder(0.0).ramp(0.0, 0.8, 10.0).build().unwrap();
    let mut a = Azad2016::new(
        m.clone(),
        ramp.clone(),
        &Azad2016Settings {
            poles: poles.clone(),
        },
    )
    .unwrap();
    let (q, qd) = ([0.02, 0.3], [0.1, 0.5]);
    let t = 0.4;
    let mut tau = [0.0];
    let mut sig = [0.0; 2];
    a.output(&Sensed { t, q: &q, qd: &qd }, &mut tau, &mut sig)
        .unwrap();
    let mut ws = Workspace::new(&m);
    let b = Balance::at(
        &m,
        &mut ws,
        &BalanceMotion::default_for(&m).unwrap(),
        &q,
        &qd,
    )
    .unwrap();
    let coeffs = poles.placement().coefficients(b.Tc).unwrap();
    let k = poles
        .placement()
        .gains(&LinearPlant::with_Tc(b.Y1, b.Y2, b.Tc))
        .unwrap();
    let alpha1 = ramp_tracking_alpha1(&coeffs).unwrap();
    let c = ramp.eval(t);
    let u = c.q + alpha1 * c.qd;
    let eq27 = k.kdd * b.Ldd + k.kd * b.Ld + k.kL * b.L + k.kq * (q[1] - u);
    assert!(
        (sig[1] - eq27).abs() < 1e-9 * eq27.abs().max(1.0),
        "{} vs {eq27}",
        sig[1]
    );
    assert!(
        (alpha1 - 4.0 / 7.0).abs() < 1e-12,
        "a1/a0 = 4·7³/7⁴ = 4/7 s: {alpha1}"
    );
}

#[test]
fn grizzle_gamma_derivative_is_L_over_H11() {
    // γ̇ = L/H11 along any motion (the partial integration of the conjugate momentum)
    let m = table1();
    let mut g = Grizzle2005::new(
        m.clone(),
        Command::constant(0.3),
        &Grizzle2005Settings::default(),
    )
    .unwrap();
    let (q, qd) = ([0.1, -0.8], [0.7, -1.9]);
    let gamma = |g: &mut Grizzle2005, h: f64| {
        let qq = [q[0] + h * qd[0], q[1] + h * qd[1]];
        let mut tau = [0.0];
        let mut sig = [0.0; 2];
        g.output(
            &Sensed {
                t: 1.0,
                q: &qq,
                qd: &qd,
            },
            &mut tau,
            &mut sig,
        )
        .unwrap();
        sig[1]
    };
    let h = 1e-6;
    let rate = (gamma(&mut g, h) - gamma(&mut g, -h)) / (2.0 * h);
    let mut ws = Workspace::new(&m);
    let b = Balance::at(
        &m,
        &mut ws,
        &BalanceMotion::default_for(&m).unwrap(),
        &q,
        &qd,
    )
    .unwrap();
    assert!(
        (rate - b.L / b.H11).abs() < 1e-7,
        "{rate} vs {}",
        b.L / b.H11
    );
}

/// RK4 of the robot under a law from the balanced state at q2 = -π/2, t from -0.5 s to `end`.
fn simulate(m: &Model, law: &mut dyn ControlLaw, end: f64) -> (f64, f64) {
    let mut ws = Workspace::new(m);
    let q1 = balanced_q1(m, &mut ws, &[0.0, -HALF_PI]).unwrap();
    let mut x = vec![q1, -HALF_PI, 0.0, 0.0];
    let dt = 2e-4;
    let mut t = -0.5;
    let mut worst_q1: f64 = 0.0;
    while t < end {
        let k1 = closed_loop(m, &mut ws, law, t, &x);
        let x2: Vec<f64> = (0..4).map(|i| x[i] + 0.5 * dt * k1[i]).collect();
        let k2 = closed_loop(m, &mut ws, law, t + 0.5 * dt, &x2);
        let x3: Vec<f64> = (0..4).map(|i| x[i] + 0.5 * dt * k2[i]).collect();
        let k3 = closed_loop(m, &mut ws, law, t + 0.5 * dt, &x3);
        let x4: Vec<f64> = (0..4).map(|i| x[i] + dt * k3[i]).collect();
        let k4 = closed_loop(m, &mut ws, law, t + dt, &x4);
        for i in 0..4 {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        t += dt;
        worst_q1 = worst_q1.max(x[0].abs());
    }
    (x[1], worst_q1)
}

#[test]
fn every_rival_brings_the_fig12_step_home() {
    let m = table1();
    // LQR with Spong's Q = 1, R = 1 has a closed-loop pole near -1 rad/s on this robot: give it 9 s
    for (mut law, end) in laws(&m, &fig12_step()).into_iter().zip([9.0, 4.0, 4.0]) {
        let (q2, worst_q1) = simulate(&m, law.as_mut(), end);
        assert!(q2.abs() < 1e-3, "{}: q2 = {q2} at t = {end} s", law.kind());
        assert!(worst_q1 < 1.5, "{}: leaned {worst_q1} rad", law.kind());
    }
}

#[test]
fn lqr_speed_is_bounded_by_the_toppling_zero() {
    // Cheap control (R → 0) on the angles: two closed-loop poles go to infinity and two to -1/Tc, the
    // mirror image of the non-minimum-phase zero +1/Tc of q2/τ2 and the zero -1/Tc itself (§4.2): no
    // choice of R makes this LQR faster than the robot topples.
    let m = table1();
    let mut ws = Workspace::new(&m);
    let q1 = balanced_q1(&m, &mut ws, &[0.0, 0.0]).unwrap();
    let b = Balance::at(
        &m,
        &mut ws,
        &BalanceMotion::default_for(&m).unwrap(),
        &[q1, 0.0],
        &[0.0, 0.0],
    )
    .unwrap();
    let s = LqrSettings {
        q_weights: vec![0.0, 1.0, 0.0, 0.0],
        r_weights: vec![1e-4],
        schedule_points: 1,
    };
    let (q, sol) = design_at(&m, &[0.0], &s).unwrap();
    let (A, B) =
        tiptoe_core::controllers::lqr::linearise(&m, &mut ws, &q, &[0.0, 0.0], &[0.0]).unwrap();
    let mut e: Vec<_> = (&A - &B * &sol.K)
        .complex_eigenvalues()
        .iter()
        .copied()
        .collect();
    e.sort_by(|a, b| b.re.partial_cmp(&a.re).unwrap());
    // the slowest pair: within 1 % of -1/Tc
    for z in &e[..2] {
        assert!(
            (z.re + 1.0 / b.Tc).abs() < 0.01 / b.Tc && z.im.abs() < 0.05 / b.Tc,
            "{e:?}, 1/Tc = {}",
            1.0 / b.Tc
        );
    }
    assert!(e[2].re < -10.0 / b.Tc, "{e:?}");
}
