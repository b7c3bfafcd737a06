//! The paper's controller computes the same output on its two torque paths (`controllers/featherstone.rs`,
//! *Two paths, one law*): on random trees with random balance motions (y2 redefined once) and random
//! states, the O(n) path and the whole-H path give the same signals and the same planned accelerations
//! bit for bit, and the same torques to 1e-12 of the size of their terms; and each gives its own output
//! bit for bit when it computes on dynamics its caller gives it (`ControlLaw::output_on`).
#![allow(non_snake_case)]

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tiptoe_core::command::{CommandSpec, Segment};
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::{
    h_and_c, ControlLaw, Featherstone, FeatherstoneSettings, FilterKind, FilterSettings,
    GainSchedule, Model, Plan, PlanSpec, Redefinition, Sensed, TorquePath, Workspace,
};

/// A random balance motion over q2..qn: about one weight in three zero (so the pivot is often not q2),
/// the others in ±2, never all zero.
fn random_W(r: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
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
        let k = r.random_range(0..n - 1);
        W[k] = 1.0;
    }
    W
}

/// The paper's controller for `model` on `path` (`None`: the one it picks): a random balance motion redefined to another at
/// t = 0.025 s, ramped commands on every coordinate, the exact preview filter, gains every tick.
fn law(model: &Model, seed: u64, path: Option<TorquePath>) -> Featherstone {
    let n = model.dof();
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let commands = (0..n - 1)
        .map(|_| CommandSpec {
            initial: r.random_range(-0.2..0.2),
            segments: vec![Segment::RampTo {
                at: r.random_range(0.0..0.03),
                to: r.random_range(-0.5..0.5),
                duration: 0.2,
            }],
        })
        .collect();
    let spec = PlanSpec {
        commands,
        W: random_W(&mut r, n),
        redefinitions: vec![Redefinition {
            at: 0.025,
            W: random_W(&mut r, n),
        }],
        start: 0.0,
        end: 0.1,
        filter: FilterSettings {
            kind: FilterKind::Exact,
            Tc: Some(0.25),
            Tc_scale: 1.0,
            horizon: None,
            dt: 1e-3,
        },
    };
    let plan = Plan::new(model, &spec).unwrap();
    let settings = FeatherstoneSettings {
        poles: PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
        zeros: ZeroSet::parse("-20,-20").unwrap(),
        motion: MotionGains::parse("-20,-20").unwrap(),
        schedule: GainSchedule::EveryTick,
        drift: None,
        keep_y2_from: None,
    };
    let law = Featherstone::new(model.clone(), plan, &settings).unwrap();
    match path {
        Some(p) => law.with_torque_path(p),
        None => law,
    }
}

/// What one output gave: the torques, the signals and the planned q̈, or the failure's message.
type Output = Result<(Vec<f64>, Vec<f64>, Vec<f64>), String>;

fn output(law: &mut Featherstone, s: &Sensed) -> Output {
    let n = law.dof();
    let mut tau = vec![0.0; n - 1];
    let mut signals = vec![0.0; law.signal_names().len()];
    law.output(s, &mut tau, &mut signals)
        .map_err(|e| e.to_string())?;
    Ok((tau, signals, law.planned_qdd().to_vec()))
}

/// The same output computed on dynamics given by the caller (`ControlLaw::output_on`, what a simulator
/// whose robot is the law's model does): `h_and_c` at the sensed state into a workspace of the caller's,
/// which the law must leave with its H and C as they were.
fn output_on(law: &mut Featherstone, model: &Model, s: &Sensed) -> Output {
    let n = law.dof();
    let mut ws = Workspace::new(model);
    h_and_c(model, &mut ws, s.q, s.qd);
    let (H, C) = (ws.H.clone(), ws.C.clone());
    let mut tau = vec![0.0; n - 1];
    let mut signals = vec![0.0; law.signal_names().len()];
    let r = law.output_on(s, &mut ws, &mut tau, &mut signals);
    assert!(
        ws.H == H && ws.C == C,
        "output_on changed the caller's H or C"
    );
    r.map_err(|e| e.to_string())?;
    Ok((tau, signals, law.planned_qdd().to_vec()))
}

/// Runs both paths through 50 periods of 1 ms (the redefinition of y2 at 25 ms crossed as its event)
/// at random states near upright (q in ±0.4 rad, q̇ in ±2 rad/s), comparing every output. Returns how
/// many outputs succeeded (both paths fail alike where the balance model does not exist).
///
/// Tolerance: both paths compute rows 0 and 1 of H and C with the same operations, so the signals and
/// q̈ agree exactly; the torques τ_i = C_i + Σ_j H_ij q̈_j (whole H) and C_i + s_iᵀ Σ_k I_k a_k
/// (recursive) differ only in the rounding of the same sums, which is relative to the size of the
/// terms: the scale is the largest |C_i| + Σ_j |H_ij q̈_j| (H and C computed here independently),
/// and 1e-12 of it is ~5e3 ε, room for the O(n·depth) sums of trees of 16 bodies (the same bound as
/// `tests/balance_torques.rs`, whose 20 000 random trees gave at most 4e-15).
fn check_paths_agree(model: &Model, seed: u64) -> usize {
    let n = model.dof();
    let mut full = law(model, seed, Some(TorquePath::FullH));
    let mut rec = law(model, seed, Some(TorquePath::Recursive));
    assert_eq!(full.torque_path(), TorquePath::FullH);
    assert_eq!(rec.torque_path(), TorquePath::Recursive);
    let mut r = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut ws = Workspace::new(model);
    let mut ok = 0;
    for k in 0..50 {
        let t = k as f64 * 1e-3;
        for l in [&mut full, &mut rec] {
            if let Some(te) = l.next_event_after(t - 1e-3).filter(|&te| te <= t) {
                l.cross_event(te).unwrap();
            }
        }
        let q: Vec<f64> = (0..n).map(|_| r.random_range(-0.4..0.4)).collect();
        let qd: Vec<f64> = (0..n).map(|_| r.random_range(-2.0..2.0)).collect();
        let s = Sensed { t, q: &q, qd: &qd };
        let (a, b) = (output(&mut full, &s), output(&mut rec, &s));
        // on the caller's dynamics, each path gives its own output bit for bit
        assert_eq!(
            output_on(&mut full, model, &s),
            a,
            "{} seed {seed} t {t}: whole H, output_on",
            model.name
        );
        assert_eq!(
            output_on(&mut rec, model, &s),
            b,
            "{} seed {seed} t {t}: O(n), output_on",
            model.name
        );
        match (&a, &b) {
            (Ok((tau_f, sig_f, qdd_f)), Ok((tau_r, sig_r, qdd_r))) => {
                assert_eq!(sig_f, sig_r, "{} seed {seed} t {t}: signals", model.name);
                assert_eq!(qdd_f, qdd_r, "{} seed {seed} t {t}: q̈", model.name);
                h_and_c(model, &mut ws, &q, &qd);
                let terms = |i: usize| {
                    ws.C[i].abs()
                        + (1..=n)
                            .map(|j| (ws.H[(i, j)] * qdd_f[j - 1]).abs())
                            .sum::<f64>()
                };
                let scale = (2..=n).map(terms).fold(0.0, f64::max);
                for (j, (x, y)) in tau_f.iter().zip(tau_r).enumerate() {
                    assert!(
                        (x - y).abs() <= 1e-12 * scale,
                        "{} seed {seed} t {t}: τ{} whole-H {x} vs O(n) {y} (terms up to {scale:e})",
                        model.name,
                        j + 2
                    );
                }
                ok += 1;
            }
            _ => assert_eq!(a, b, "{} seed {seed} t {t}: one path failed", model.name),
        }
        full.update(&s, 1e-3).unwrap();
        rec.update(&s, 1e-3).unwrap();
    }
    ok
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn the_law_is_the_same_on_both_paths(n in 2usize..16, tree in any::<u64>(), seed in any::<u64>()) {
        let model = Model::random_tree(n, tree).unwrap();
        check_paths_agree(&model, seed);
    }
}

/// The check is not vacuous: on chains and the paper's robots most outputs succeed.
#[test]
fn the_law_is_the_same_on_both_paths_for_chains_and_the_papers_robots() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let mut models: Vec<Model> = ["flywheel", "double-pendulum", "triple-pendulum"]
        .iter()
        .map(|f| Model::from_file(format!("{root}{f}.toml")).unwrap())
        .collect();
    for n in [4, 8, 32] {
        models.push(Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).unwrap());
    }
    for m in &models {
        let ok: usize = (0..4).map(|seed| check_paths_agree(m, seed)).sum();
        assert!(ok >= 100, "{}: only {ok} of 200 outputs succeeded", m.name);
    }
}

/// The law picks its path by size ([`TorquePath::for_model`]).
#[test]
fn the_law_picks_the_path_by_size() {
    for n in [2, 3, 4, 8, 64] {
        let m = Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).unwrap();
        let picked = law(&m, 1, None).torque_path();
        assert_eq!(picked, TorquePath::for_model(&m), "{n} links");
    }
}
/// On random trees too most outputs succeed (2095 of 3200 when written), so the property above is
/// not checked on failures alone.
#[test]
fn most_outputs_on_random_trees_succeed() {
    let (mut tried, mut ok) = (0, 0);
    for seed in 0..64u64 {
        let m = Model::random_tree(2 + (seed as usize % 14), seed).unwrap();
        tried += 50;
        ok += check_paths_agree(&m, seed);
    }
    assert!(2 * ok > tried, "only {ok} of {tried} outputs succeeded");
}
