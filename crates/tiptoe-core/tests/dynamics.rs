//! The dynamics algorithms checked against each other, against a closed-form double pendulum and against
//! physical identities, on the paper's robots and on random trees.
#![allow(non_snake_case)]

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tiptoe_core::{
    crba, forward_dynamics, h_and_c, position_kinematics, rnea, summary, velocity_kinematics,
    Model, Workspace,
};

fn random_state(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut r = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut v = |s: f64| (0..n).map(|_| r.random_range(-s..s)).collect::<Vec<f64>>();
    (v(1.5), v(2.0), v(3.0))
}

fn models() -> Vec<Model> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    [
        "flywheel.toml",
        "double-pendulum.toml",
        "triple-pendulum.toml",
    ]
    .iter()
    .map(|f| Model::from_file(format!("{root}{f}")).unwrap())
    .collect()
}

/// Inverse dynamics sums O(n·depth) products of O(1) numbers; over random trees of up to 12 bodies with
/// |q̇| ≤ 2 the terms are ≤ ~1e2, so 1e-10 absolute leaves a wide margin above rounding (~1e-13).
const TOL: f64 = 1e-10;

fn check_hqdd_plus_c(model: &Model, seed: u64) {
    let n = model.dof();
    let (q, qd, qdd) = random_state(n, seed);
    let mut ws = Workspace::new(model);
    h_and_c(model, &mut ws, &q, &qd);
    let (H, C) = (ws.H.clone(), ws.C.clone());
    let tau = rnea(model, &mut ws, &q, &qd, &qdd).clone();
    for i in 0..=n {
        let mut lhs = C[i];
        for j in 1..=n {
            lhs += H[(i, j)] * qdd[j - 1];
        }
        assert!(
            (lhs - tau[i]).abs() < TOL * (1.0 + tau[i].abs()),
            "row {i}: {lhs} vs {}",
            tau[i]
        );
    }
    // H symmetric positive definite (with joint 0: H00 = m > 0 and the carriage adds x freedom)
    for i in 0..=n {
        for j in 0..=n {
            assert_eq!(H[(i, j)], H[(j, i)]);
        }
    }
    assert!(
        H.clone().cholesky().is_some(),
        "H not positive definite for {}",
        model.name
    );
    // columns of H from RNEA: H e_j = RNEA(q, 0, e_j) - RNEA(q, 0, 0)
    let zero = vec![0.0; n];
    let base = rnea(model, &mut ws, &q, &zero, &zero).clone();
    for j in 1..=n {
        let mut e = zero.clone();
        e[j - 1] = 1.0;
        let col = rnea(model, &mut ws, &q, &zero, &e).clone() - &base;
        for i in 0..=n {
            assert!((col[i] - H[(i, j)]).abs() < TOL, "H[{i},{j}]");
        }
    }
    // forward dynamics inverts inverse dynamics (joint 0 held)
    let tau_a: Vec<f64> = (1..=n).map(|i| tau[i]).collect();
    let back = forward_dynamics(model, &mut ws, &q, &qd, &tau_a)
        .unwrap()
        .to_vec();
    for i in 0..n {
        // solving with H, whose condition number for these trees stays below ~1e4: 1e-7 relative is safe
        assert!(
            (back[i] - qdd[i]).abs() < 1e-7 * (1.0 + qdd[i].abs()),
            "fd joint {}: {} vs {}",
            i + 1,
            back[i],
            qdd[i]
        );
    }
    // rows 0 and 1 of H q̇ are the x momentum and the angular momentum about the support (Appendix B, Eq 6, 9)
    position_kinematics(model, &mut ws, &q);
    velocity_kinematics(model, &mut ws, &qd);
    let s = summary(model, &ws);
    let p0: f64 = (1..=n).map(|j| H[(0, j)] * qd[j - 1]).sum();
    let p1: f64 = (1..=n).map(|j| H[(1, j)] * qd[j - 1]).sum();
    assert!((p0 - s.linear_momentum[0]).abs() < TOL);
    assert!((p1 - s.L).abs() < TOL);
    assert!((H[(0, 0)] - s.mass).abs() < TOL);
    assert!(
        (H[(0, 1)] + s.mass * s.com[1]).abs() < TOL,
        "H01 = -m cy (Eq 18)"
    );
}

#[test]
fn paper_robots_satisfy_the_identities() {
    for (k, m) in models().iter().enumerate() {
        for seed in 0..20 {
            check_hqdd_plus_c(m, seed * 7 + k as u64);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_trees_satisfy_the_identities(n in 1usize..12, seed in 0u64..1_000_000) {
        let m = Model::random_tree(n, seed).unwrap();
        check_hqdd_plus_c(&m, seed);
    }
}

/// Hand-derived equation of motion of a 2R pendulum with links along +y, joint 0 included.
fn closed_form(p: [f64; 7], g: f64, q: [f64; 2], qd: [f64; 2]) -> ([[f64; 3]; 3], [f64; 3]) {
    let [m1, c1, i1, l1, m2, c2, i2] = p;
    let (s1, c1q) = q[0].sin_cos();
    let (s2, c2q) = q[1].sin_cos();
    let (s12, c12) = (q[0] + q[1]).sin_cos();
    let m = m1 + m2;
    let h11 = i1 + m1 * c1 * c1 + i2 + m2 * (l1 * l1 + c2 * c2 + 2.0 * l1 * c2 * c2q);
    let h12 = i2 + m2 * (c2 * c2 + l1 * c2 * c2q);
    let h22 = i2 + m2 * c2 * c2;
    let h01 = -m1 * c1 * c1q - m2 * (l1 * c1q + c2 * c12);
    let h02 = -m2 * c2 * c12;
    let h = [[m, h01, h02], [h01, h11, h12], [h02, h12, h22]];
    let w12 = qd[0] + qd[1];
    let c0 = m1 * c1 * s1 * qd[0] * qd[0] + m2 * (l1 * s1 * qd[0] * qd[0] + c2 * s12 * w12 * w12);
    let cc1 = -m2 * l1 * c2 * s2 * (2.0 * qd[0] * qd[1] + qd[1] * qd[1])
        - g * (m1 * c1 * s1 + m2 * (l1 * s1 + c2 * s12));
    let cc2 = m2 * l1 * c2 * s2 * qd[0] * qd[0] - g * m2 * c2 * s12;
    (h, [c0, cc1, cc2])
}

#[test]
fn double_pendulum_matches_closed_form_on_random_states() {
    let mut r = ChaCha8Rng::seed_from_u64(42);
    for trial in 0..200 {
        let p = [
            r.random_range(0.1..2.0),
            r.random_range(0.0..0.5),
            r.random_range(0.0..0.1),
            r.random_range(0.1..1.0),
            r.random_range(0.1..2.0),
            r.random_range(0.0..0.7),
            r.random_range(0.0..0.1),
        ];
        let text = format!(
            "[[body]]\nname='a'\nparent='ground'\njoint='revolute'\nmass={}\ncom=[0.0,{}]\ninertia={}\n[[body]]\nname='b'\nparent='a'\njoint='revolute'\nat=[0.0,{}]\nmass={}\ncom=[0.0,{}]\ninertia={}\n",
            p[0], p[1], p[2], p[3], p[4], p[5], p[6]
        );
        let model = Model::from_toml_str(&text, "<test>").unwrap();
        let q = [r.random_range(-3.0..3.0), r.random_range(-3.0..3.0)];
        let qd = [r.random_range(-5.0..5.0), r.random_range(-5.0..5.0)];
        let mut ws = Workspace::new(&model);
        h_and_c(&model, &mut ws, &q, &qd);
        let (h, c) = closed_form(p, model.gravity, q, qd);
        for i in 0..3 {
            // terms up to ~1e2 (g·m·l and m l² q̇²): 1e-11 absolute is ~1e3 ulps
            assert!(
                (ws.C[i] - c[i]).abs() < 1e-11,
                "trial {trial} C{i}: {} vs {}",
                ws.C[i],
                c[i]
            );
            for (j, hij) in h[i].iter().enumerate() {
                assert!((ws.H[(i, j)] - hij).abs() < 1e-12, "trial {trial} H{i}{j}");
            }
        }
    }
}

/// State derivative of the passive robot (all τ = 0), for the physical-identity tests.
fn passive_rhs(model: &Model, ws: &mut Workspace, x: &[f64]) -> Vec<f64> {
    let n = model.dof();
    let tau = vec![0.0; n];
    let qdd = forward_dynamics(model, ws, &x[..n], &x[n..], &tau)
        .unwrap()
        .to_vec();
    [x[n..].to_vec(), qdd].concat()
}

fn rk4(model: &Model, ws: &mut Workspace, x: &[f64], h: f64) -> Vec<f64> {
    let add = |a: &[f64], b: &[f64], k: f64| {
        a.iter()
            .zip(b)
            .map(|(x, y)| x + k * y)
            .collect::<Vec<f64>>()
    };
    let k1 = passive_rhs(model, ws, x);
    let k2 = passive_rhs(model, ws, &add(x, &k1, h / 2.0));
    let k3 = passive_rhs(model, ws, &add(x, &k2, h / 2.0));
    let k4 = passive_rhs(model, ws, &add(x, &k3, h));
    (0..x.len())
        .map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
        .collect()
}

fn energy_and_momentum(model: &Model, ws: &mut Workspace, x: &[f64]) -> (f64, f64, f64) {
    let n = model.dof();
    position_kinematics(model, ws, &x[..n]);
    velocity_kinematics(model, ws, &x[n..]);
    let s = summary(model, ws);
    (
        s.kinetic_energy + s.potential_energy,
        s.L,
        -s.mass * model.gravity * s.com[0],
    )
}

#[test]
fn passive_motion_conserves_energy_and_ldot_is_minus_m_g_cx() {
    let mut all = models();
    all.push(Model::random_tree(6, 3).unwrap());
    all.push(Model::chain(5, 0.3, 0.5).unwrap());
    for model in &all {
        let n = model.dof();
        let mut ws = Workspace::new(model);
        let (q, qd, _) = random_state(n, 11);
        let mut x = [q, qd.iter().map(|v| v * 0.3).collect()].concat();
        let (e0, _, _) = energy_and_momentum(model, &mut ws, &x);
        let h = 1e-4;
        for step in 0..2000 {
            if step % 400 == 0 {
                // L̇ by a central difference over ±h: truncation error O(h² L⃛) ~ 1e-8 · O(100)
                let xm = rk4(model, &mut ws, &x, -h);
                let (_, l_minus, _) = energy_and_momentum(model, &mut ws, &xm);
                let xp = rk4(model, &mut ws, &x, h);
                let (_, l_plus, _) = energy_and_momentum(model, &mut ws, &xp);
                let (_, _, ldot) = energy_and_momentum(model, &mut ws, &x);
                let fd = (l_plus - l_minus) / (2.0 * h);
                assert!(
                    (fd - ldot).abs() < 1e-5 * (1.0 + ldot.abs()),
                    "{}: L̇ {fd} vs -m g cx {ldot}",
                    model.name
                );
            }
            x = rk4(model, &mut ws, &x, h);
        }
        let (e1, _, _) = energy_and_momentum(model, &mut ws, &x);
        // RK4 at h = 1e-4 over 0.2 s: local error O(h⁵) per step, energy drift well below 1e-8 J
        assert!(
            (e1 - e0).abs() < 1e-8 * (1.0 + e0.abs()),
            "{}: energy {e0} -> {e1}",
            model.name
        );
    }
}

#[test]
fn crba_alone_equals_h_and_c() {
    let m = Model::random_tree(9, 5).unwrap();
    let (q, qd, _) = random_state(9, 1);
    let mut ws = Workspace::new(&m);
    let h1 = crba(&m, &mut ws, &q).clone();
    h_and_c(&m, &mut ws, &q, &qd);
    assert_eq!(h1, ws.H);
}
