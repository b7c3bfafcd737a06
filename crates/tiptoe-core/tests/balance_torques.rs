//! Eq 49 in O(n) (`balance_torques.rs`) against the whole-H path and against inverse dynamics, on random
//! trees with random balance motions; and a tick's dynamics allocate nothing (counted by a global
//! allocator).
#![allow(non_snake_case)]

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::alloc::{GlobalAlloc, Layout, System};
use tiptoe_core::{
    balance_torques, eq49, h_and_c, momentum_rows, rnea, Balance, BalanceMotion, Demand, Model,
    TorquePath, Workspace,
};

/// Counts the allocations of the current thread only (tests run in parallel threads).
struct Counting;
thread_local! {
    static ALLOCS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
}
#[global_allocator]
static A: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

/// A random state, balance motion and demand for `model`: q in ±1.5 rad, q̇ in ±2 rad/s, W with about
/// one weight in three zero (so the pivot is often not q2) and the others in ±2, L⃛ in ±50 N m/s², ÿ3 in
/// ±20 rad/s².
struct Case {
    q: Vec<f64>,
    qd: Vec<f64>,
    motion: BalanceMotion,
    Lddd: f64,
    y3dd: Vec<f64>,
}

fn case(model: &Model, seed: u64) -> Case {
    let n = model.dof();
    let mut r = ChaCha8Rng::seed_from_u64(seed ^ 0xba1a);
    let q = (0..n).map(|_| r.random_range(-1.5..1.5)).collect();
    let qd = (0..n).map(|_| r.random_range(-2.0..2.0)).collect();
    let mut W: Vec<f64> = (0..n - 1)
        .map(|_| {
            if r.random_range(0..3) == 0 {
                0.0
            } else {
                r.random_range(-2.0..2.0)
            }
        })
        .collect();
    if W.iter().all(|&w| w == 0.0) {
        W[n - 2] = 1.0;
    }
    let motion = BalanceMotion::new(model, &W).unwrap();
    let y3dd = (0..motion.n3())
        .map(|_| r.random_range(-20.0..20.0))
        .collect();
    Case {
        q,
        qd,
        motion,
        Lddd: r.random_range(-50.0..50.0),
        y3dd,
    }
}

/// The torques and accelerations of Eq 49 on one path, or None where D = 0 (no solution).
fn solve(model: &Model, c: &Case, path: TorquePath) -> Option<(Vec<f64>, f64, f64, Vec<f64>)> {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let mut b = Balance::new(c.motion.n3());
    momentum_rows(model, &mut ws, &c.q, &c.qd, path);
    if b.update(model, &ws, &c.motion, &c.qd).is_err() && !b.Y1.is_finite() {
        return None;
    }
    let mut tau = vec![0.0; n - 1];
    let demand = Demand {
        Lddd: c.Lddd,
        y3dd: &c.y3dd,
    };
    let s = eq49(model, &mut ws, &c.motion, &b, &demand, path, &mut tau);
    Some((tau, s.q1dd, s.y2dd, ws.qdd.as_slice().to_vec()))
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Both paths compute rows 0 and 1 of H and C with the same operations, so q̈1 and ÿ2 agree exactly;
/// the torques differ only in how the same sums are rounded: τ_i = C_i + Σ_j H_ij q̈_j on one path,
/// C_i + s_iᵀ Σ_k I_k a_k on the other. Rounding is relative to the size of the terms, so the scale is
/// the largest `|C_i| + Σ_j |H_ij q̈_j|`: 1e-12 of it is ~5e3 ε, room for the O(n·depth) sums of trees of
/// 24 bodies (20 000 random trees of up to 41 bodies gave at most 4e-15). Relative to ‖τ‖∞ alone the
/// difference can be larger where the terms cancel (5.7e-13 once in those 20 000, with a torque 1.4e4
/// times smaller than its terms).
fn check_paths_agree(model: &Model, seed: u64) -> bool {
    let c = case(model, seed);
    let Some((full, q1_full, y2_full, qdd)) = solve(model, &c, TorquePath::FullH) else {
        return false;
    };
    let (rec, q1_rec, y2_rec, _) = solve(model, &c, TorquePath::Recursive).unwrap();
    assert_eq!((q1_full, y2_full), (q1_rec, y2_rec), "{}", model.name);
    let n = model.dof();
    let mut ws = Workspace::new(model);
    h_and_c(model, &mut ws, &c.q, &c.qd);
    let terms = |i: usize| {
        ws.C[i].abs()
            + (1..=n)
                .map(|j| (ws.H[(i, j)] * qdd[j - 1]).abs())
                .sum::<f64>()
    };
    let scale = (2..=n).map(terms).fold(0.0, f64::max);
    for (k, (a, b)) in full.iter().zip(&rec).enumerate() {
        assert!(
            (a - b).abs() <= 1e-12 * scale,
            "{} seed {seed}: τ{} full-H {a} vs recursive {b} (terms up to {scale:e}, q̈ {qdd:?})",
            model.name,
            k + 2
        );
    }
    true
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn recursive_equals_full_h_on_random_trees(n in 2usize..24, tree in any::<u64>(), seed in any::<u64>()) {
        let model = Model::random_tree(n, tree).unwrap();
        check_paths_agree(&model, seed);
    }
}

#[test]
fn recursive_equals_full_h_on_chains_and_the_papers_robots() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let mut models: Vec<Model> = ["flywheel", "double-pendulum", "triple-pendulum"]
        .iter()
        .map(|f| Model::from_file(format!("{root}{f}.toml")).unwrap())
        .collect();
    for n in [8, 16, 64] {
        models.push(Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).unwrap());
    }
    for m in &models {
        let solved = (0..20).filter(|&s| check_paths_agree(m, s)).count();
        assert!(
            solved >= 15,
            "{}: only {solved} of 20 states solvable",
            m.name
        );
    }
}

/// The torques solve the equation of motion: inverse dynamics (rnea.rs, an independent code path) of the
/// planned q̈ gives τ0 = -L⃛/g, τ1 = 0 (rows 0 and 1, Eq 49) and the returned τ2..τn. Tolerance as in
/// `check_paths_agree`, against the largest of τ0 and the torques.
#[test]
fn torques_are_inverse_dynamics_of_the_planned_accelerations() {
    let mut solved = 0;
    for seed in 0..100 {
        let model = Model::random_tree(2 + (seed as usize % 20), seed).unwrap();
        let c = case(&model, seed);
        for path in [TorquePath::FullH, TorquePath::Recursive] {
            let Some((tau, _, _, qdd)) = solve(&model, &c, path) else {
                continue;
            };
            solved += 1;
            let mut ws = Workspace::new(&model);
            let id = rnea(&model, &mut ws, &c.q, &c.qd, &qdd).as_slice().to_vec();
            let tau0 = -c.Lddd / model.gravity;
            let scale = max_abs(&tau).max(tau0.abs()).max(max_abs(&id));
            assert!(
                (id[0] - tau0).abs() <= 1e-11 * scale,
                "row 0: {} vs {tau0}",
                id[0]
            );
            assert!(id[1].abs() <= 1e-11 * scale, "row 1: {}", id[1]);
            for (k, (a, b)) in id[2..].iter().zip(&tau).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-11 * scale,
                    "{path:?} τ{}: {a} vs {b}",
                    k + 2
                );
            }
        }
    }
    assert!(solved > 150, "only {solved} solvable cases");
}

#[test]
fn path_is_chosen_by_size() {
    let small = Model::chain(TORQUE_SMALL, 0.5, 1.0).unwrap();
    let big = Model::chain(64, 1.0 / 64.0, 1.0 / 64.0).unwrap();
    assert_eq!(TorquePath::for_model(&small), TorquePath::FullH);
    assert_eq!(TorquePath::for_model(&big), TorquePath::Recursive);
}
const TORQUE_SMALL: usize = tiptoe_core::balance_torques::RECURSIVE_FROM_DOF - 1;

#[test]
fn balance_torques_allocates_nothing() {
    for model in [
        Model::chain(64, 1.0 / 64.0, 1.0 / 64.0).unwrap(),
        Model::chain(2, 0.5, 1.0).unwrap(),
        Model::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/triple-pendulum.toml"
        ))
        .unwrap(),
    ] {
        // near upright, where the balance model exists (an error's message would be allocated)
        let mut c = case(&model, 3);
        c.q.iter_mut().for_each(|q| *q *= 0.05);
        let mut ws = Workspace::new(&model);
        let mut b = Balance::new(c.motion.n3());
        let mut tau = vec![0.0; model.dof() - 1];
        let demand = Demand {
            Lddd: c.Lddd,
            y3dd: &c.y3dd,
        };
        let before = allocations();
        let r = balance_torques(
            &model, &mut ws, &mut b, &c.motion, &c.q, &c.qd, &demand, &mut tau,
        );
        let after = allocations();
        assert!(r.is_ok(), "{}: {r:?}", model.name);
        assert_eq!(after - before, 0, "{} allocated", model.name);
        assert!(tau.iter().all(|t| t.is_finite()));
    }
}

#[test]
fn no_solution_where_d_is_zero() {
    // A slider on top of an upright stick, moving along the stick: at q1 = 0 it moves the CoM only
    // vertically, so H02 = H12 = 0 (no x momentum, no moment about the support), D = 0 and Gv = 0.
    let model = Model::from_toml_str(
        r#"
[[body]]
name = "stick"
parent = "ground"
joint = "revolute"
mass = 1.0
com = [0.0, 0.5]
[[body]]
name = "slider"
parent = "stick"
joint = "prismatic-y"
at = [0.0, 1.0]
mass = 1.0
"#,
        "slider.toml",
    )
    .unwrap();
    let motion = BalanceMotion::default_for(&model).unwrap();
    let mut ws = Workspace::new(&model);
    let mut b = Balance::new(0);
    let mut tau = [0.0];
    let demand = Demand {
        Lddd: 1.0,
        y3dd: &[],
    };
    let r = balance_torques(
        &model,
        &mut ws,
        &mut b,
        &motion,
        &[0.0, 0.0],
        &[0.0, 0.0],
        &demand,
        &mut tau,
    );
    assert!(r.is_err(), "{r:?}");
}
