//! The balance model against the paper's stated values (ERRATA.md lists the checked ones) and against
//! closed forms.
#![allow(non_snake_case)]

use tiptoe_core::{balanced_q1, h_and_c, Balance, BalanceMotion, Error, Model, Workspace};

fn model(f: &str) -> Model {
    Model::from_file(format!("{}/../../models/{f}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn balance_at(m: &Model, q: &[f64], W: &[f64]) -> Result<Balance, Error> {
    let mut ws = Workspace::new(m);
    let qd = vec![0.0; m.dof()];
    h_and_c(m, &mut ws, q, &qd);
    let motion = BalanceMotion::new(m, W)?;
    let mut b = Balance::new(motion.n3());
    b.update(m, &ws, &motion, &qd)?;
    Ok(b)
}

#[test]
fn flywheel_values_of_section_5() {
    let m = model("flywheel.toml");
    for q1 in [0.0, 0.1, -0.2, 0.5] {
        let b = balance_at(&m, &[q1, 0.3], &[1.0]).unwrap();
        // §5: Y1 = 4, Y2 = -0.407747/cos q1, Gv = cos(q1)/8, Tc = 1/sqrt(g cos q1); exact algebra, so only
        // rounding (~1e-15) separates us from the closed forms, and the paper's 6 digits from both.
        let c = q1.cos();
        assert!((b.Y1 - 4.0).abs() < 1e-12, "Y1 {}", b.Y1);
        assert!((b.Y2 * c - (-1.5 / (9.81 * 0.375))).abs() < 1e-12);
        assert!((b.Y2 * c + 0.407747).abs() < 5e-7, "Y2 {}", b.Y2);
        assert!((b.Gv - c / 8.0).abs() < 1e-12);
        assert!((b.Tc - 1.0 / (9.81 * c).sqrt()).abs() < 1e-12);
        if q1 == 0.0 {
            assert!((b.Tc - 0.319275).abs() < 5e-7, "Tc {}", b.Tc);
            assert!(
                (b.angular_velocity_gain + 1.0 / 6.0).abs() < 1e-12,
                "{}",
                b.angular_velocity_gain
            );
        }
        // Eq 20 and Eq 25 tie the gains to Tc and Gv
        assert!((b.Tc * b.Tc + b.Y2 / b.Y1).abs() < 1e-12);
        assert!((b.Y1 - 1.0 / (b.m * b.g * b.Tc * b.Tc * b.Gv)).abs() < 1e-10);
        assert!((b.Y2 + 1.0 / (b.m * b.g * b.Gv)).abs() < 1e-12);
        assert!(b.Y3.is_empty());
    }
}

#[test]
fn table1_robot_tc_at_its_initial_configuration() {
    let m = model("double-pendulum.toml");
    let mut ws = Workspace::new(&m);
    let q2 = -std::f64::consts::FRAC_PI_2;
    let q1 = balanced_q1(&m, &mut ws, &[0.0, q2]).unwrap();
    let b = balance_at(&m, &[q1, q2], &[1.0]).unwrap();
    assert!(b.cx.abs() < 1e-14, "balanced: cx = {}", b.cx);
    // the paper quotes 3 digits (0.213 s); ERRATA's independent check gives 0.2130
    assert!((b.Tc - 0.2130).abs() < 5e-5, "Tc {}", b.Tc);
}

#[test]
fn triple_pendulum_tc_and_the_y2_redefinition() {
    let m = model("triple-pendulum.toml");
    let b = balance_at(&m, &[0.0, 0.0, 0.0], &[1.0, 0.0]).unwrap();
    assert!((b.Tc - 0.2327).abs() < 5e-5, "Tc {}", b.Tc);
    // Gv is linear in the direction W: Gv(q2 - q3) = Gv(q2) - Gv(q3) (§6.1), at any configuration
    let q = [0.1, 0.4, 1.2];
    let g2 = balance_at(&m, &q, &[1.0, 0.0]).unwrap().Gv;
    let g3 = balance_at(&m, &q, &[0.0, 1.0]).unwrap().Gv;
    let g23 = balance_at(&m, &q, &[1.0, -1.0]).unwrap().Gv;
    assert!((g23 - (g2 - g3)).abs() < 1e-14);
    // y-coordinates for W = (1, -1): y2 = q2, y3 = q2 + q3
    let motion = BalanceMotion::new(&m, &[1.0, -1.0]).unwrap();
    let mut y = [0.0; 2];
    motion.y_from_qa(&[0.4, 1.2], &mut y);
    assert_eq!(y, [0.4, 1.6]);
    let mut qa = [0.0; 2];
    motion.qa_from_y(&y, &mut qa);
    assert!((qa[0] - 0.4).abs() < 1e-15 && (qa[1] - 1.2).abs() < 1e-15);
}

#[test]
fn ill_posed_balance_is_an_error_not_nan() {
    let m = model("triple-pendulum.toml");
    // a CoM below the support: c_y < 0, Tc imaginary
    let e = balance_at(&m, &[3.0, 0.0, 0.0], &[1.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("c_y") && e.contains("Tc is not real"), "{e}");
    // a motion that does not move the CoM: a massless-tip wheel spinning about its own CoM
    let text = "[[body]]\nname='s'\nparent='ground'\njoint='revolute'\nmass=1\ncom=[0,0.5]\n[[body]]\nname='w'\nparent='s'\njoint='revolute'\nat=[0,0.5]\nmass=0\ninertia=0\n";
    let m2 = Model::from_toml_str(text, "<t>").unwrap();
    let e = balance_at(&m2, &[0.0, 0.0], &[1.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("D =") && e.contains("cannot balance"), "{e}");
    let e = balance_at(&m, &[0.0; 3], &[0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("all weights are zero"), "{e}");
    let e = balance_at(&m, &[0.0; 3], &[1.0]).unwrap_err().to_string();
    assert!(e.contains("2 actuated joints"), "{e}");
}

/// Eq 45 is an identity of the joint-space momentum, for any velocities of any tree: with L and L̈ from
/// rows 1 and 0 of H q̇ (Eqs 42-43), ẏ2 = Y1 L + Y2 L̈ - Y3·ẏ3. And Eq 24: an impulse on y2 with joint 0
/// and y3 held changes ċx by Gv per unit change of ẏ2 (Eq 22 solved directly).
#[test]
fn eq45_and_the_velocity_gain_hold_on_random_trees() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut checked = 0;
    for seed in 0..200u64 {
        let n = 2 + (seed % 7) as usize;
        let m = Model::random_tree(n, seed).unwrap();
        let q: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let W: Vec<f64> = (0..n - 1)
            .map(|k| {
                if k == 0 {
                    rng.random_range(0.5..1.5)
                } else {
                    rng.random_range(-1.0..1.0)
                }
            })
            .collect();
        let motion = BalanceMotion::new(&m, &W).unwrap();
        let mut ws = Workspace::new(&m);
        let b = match Balance::at(&m, &mut ws, &motion, &q, &qd) {
            Ok(b) => b,
            // c_y ≤ 0 happens on random trees; D = 0 only by accident
            Err(_) => continue,
        };
        let mut y = vec![0.0; n - 1];
        let mut yd = vec![0.0; n - 1];
        motion.y_from_qa(&q[1..], &mut y);
        motion.y_from_qa(&qd[1..], &mut yd);
        let y3_term: f64 = b.Y3.iter().zip(&yd[1..]).map(|(a, v)| a * v).sum();
        let rhs = b.Y1 * b.L + b.Y2 * b.Ldd - y3_term;
        // the identity is exact; rounding is amplified by 1/D (Y1, Y2, Y3 = ·/D), so compare relative to
        // the size of the terms
        let scale = (b.Y1 * b.L).abs() + (b.Y2 * b.Ldd).abs() + y3_term.abs() + yd[0].abs();
        assert!(
            (yd[0] - rhs).abs() <= 1e-9 * scale,
            "seed {seed}: ẏ2 {} vs {rhs}",
            yd[0]
        );
        // Eq 22 directly: Δq̇1 from row 1 with ẏ2 = 1, y3 and joint 0 held; then Δċx = (row 0 of H Δq̇)/m
        let H = &ws.H;
        let dq1 = -b.H12 / b.H11;
        let mut dpx = H[(0, 1)] * dq1;
        for k in 0..n - 1 {
            dpx += H[(0, k + 2)] * W[k];
        }
        assert!(
            (dpx / b.m - b.Gv).abs() <= 1e-12 * (1.0 + b.Gv.abs()),
            "seed {seed}: Gv"
        );
        checked += 1;
    }
    assert!(
        checked > 50,
        "only {checked} random trees had a balance model"
    );
}

/// The logged c_x, c_y and Gv (`com_and_velocity_gain`, what a simulated robot logs) are
/// `Balance::update`'s bit for bit on random trees, states and balance motions, also where the
/// balance model does not exist (c_y ≤ 0, or D = 0 for a motion of a joint that moves no mass
/// sideways); from the poses and composite inertias alone, as the plant computes them.
#[test]
fn the_logged_com_and_velocity_gain_are_those_of_the_balance_model() {
    use rand::{RngExt, SeedableRng};
    use tiptoe_core::balance::com_and_velocity_gain;
    use tiptoe_core::crba::composite_forces;
    use tiptoe_core::kinematics::position_kinematics;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut ok, mut not) = (0, 0);
    for seed in 0..300u64 {
        let n = 2 + (seed % 7) as usize;
        let m = Model::random_tree(n, seed).unwrap();
        let q: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let mut W = vec![0.0; n - 1];
        if seed % 3 == 0 {
            W[rng.random_range(0..n - 1)] = 1.0; // one joint alone, as the plant logs
        } else {
            W.iter_mut().for_each(|w| *w = rng.random_range(-1.0..1.0));
        }
        let Ok(motion) = BalanceMotion::new(&m, &W) else {
            continue;
        };
        let mut full = Workspace::new(&m);
        h_and_c(&m, &mut full, &q, &qd);
        let mut b = Balance::new(motion.n3());
        match b.update(&m, &full, &motion, &qd) {
            Ok(()) => ok += 1,
            Err(_) => not += 1,
        }
        let mut light = Workspace::new(&m);
        position_kinematics(&m, &mut light, &q);
        composite_forces(&m, &mut light);
        let (cx, cy, Gv) = com_and_velocity_gain(&m, &light, &motion);
        let bits = |x: f64| x.to_bits();
        assert_eq!(
            (bits(cx), bits(cy), bits(Gv)),
            (bits(b.cx), bits(b.cy), bits(b.Gv)),
            "seed {seed}: ({cx}, {cy}, {Gv}) against ({}, {}, {})",
            b.cx,
            b.cy,
            b.Gv
        );
    }
    // both kinds of state were met
    assert!(ok > 50 && not > 20, "{ok} balanced, {not} not");
}
