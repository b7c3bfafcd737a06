//! Mechanisms with kinematic loops: the loop-closed dynamics against a closed form, physical identities
//! and finite differences, on the bundled loop models and on random ones; the balance model's plant
//! identity; the model file's errors.
#![allow(non_snake_case)]

use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tiptoe_core::kinematics::point_world;
use tiptoe_core::{
    Balance, BodySpec, Error, LoopJoint, LoopModel, LoopWorkspace, Model, Unbalanceable, Workspace,
};

fn bundled(name: &str) -> LoopModel {
    let path = format!("{}/../../models/loops/{name}", env!("CARGO_MANIFEST_DIR"));
    LoopModel::from_file(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn rot(t: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = t.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

/// The parallelogram hip written out by hand: each body's CoM in the world and its absolute angle, as
/// functions of (q1, q2) alone (the torso stays at angle q1, both bars at q1 + q2).
fn parallelogram_by_hand(y: [f64; 2]) -> [([f64; 2], f64); 4] {
    let [q1, q2] = y;
    let front = rot(q1, [-0.1, 1.0]);
    let rear = rot(q1, [0.1, 1.0]);
    let torso = add(front, rot(q1 + q2, [0.0, 0.4]));
    [
        (rot(q1, [0.0, 0.5]), q1),
        (add(front, rot(q1 + q2, [0.0, 0.2])), q1 + q2),
        (add(torso, rot(q1, [0.1, 0.15])), q1),
        (add(rear, rot(q1 + q2, [0.0, 0.2])), q1 + q2),
    ]
}

#[test]
fn the_parallelogram_closes_as_its_geometry_says_and_has_the_inertia_of_its_hand_written_kinematics(
) {
    let lm = bundled("parallelogram.toml");
    assert_eq!(lm.independent, vec![1, 2]);
    assert_eq!(lm.dependent, vec![3, 4]);
    let mass = [2.0, 0.4, 3.0, 0.4];
    let inertia = [0.1, 0.005, 0.05, 0.005];
    let mut lws = LoopWorkspace::new(&lm);
    for y in [[0.0, 0.0], [0.1, 0.3], [-0.4, 1.2], [0.3, -1.4]] {
        let yd = [0.7, -1.3];
        lm.assemble(&mut lws, &y, &yd).unwrap();
        // the closure: q3 = -q2, q4 = q2; G and g of the same linear map
        assert!(
            (lws.q[2] + y[1]).abs() < 1e-14 && (lws.q[3] - y[1]).abs() < 1e-14,
            "{:?}",
            lws.q
        );
        let G = [[1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [0.0, 1.0]];
        for (r, row) in G.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                assert!((lws.G[(r, c)] - v).abs() < 1e-13, "G at {y:?}:\n{}", lws.G);
            }
            assert!(lws.g[r].abs() < 1e-12, "g at {y:?}: {}", lws.g);
        }
        // H_y = Σ m J_cᵀ J_c + I J_θᵀ J_θ with the Jacobians by central differences of the hand-written
        // positions (error ~1e-10)
        let h = 1e-5;
        let mut H = [[0.0; 2]; 2];
        let mut dV = [0.0; 2];
        let mut J = [[[0.0; 2]; 3]; 4]; // per body, rows cx, cy, θ; columns y1, y2
        for c in 0..2 {
            let (mut yp, mut ym) = (y, y);
            yp[c] += h;
            ym[c] -= h;
            let (p, m) = (parallelogram_by_hand(yp), parallelogram_by_hand(ym));
            for b in 0..4 {
                J[b][0][c] = (p[b].0[0] - m[b].0[0]) / (2.0 * h);
                J[b][1][c] = (p[b].0[1] - m[b].0[1]) / (2.0 * h);
                J[b][2][c] = (p[b].1 - m[b].1) / (2.0 * h);
                dV[c] += 9.81 * mass[b] * J[b][1][c];
            }
        }
        for (r, row) in H.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                for b in 0..4 {
                    *v += mass[b] * (J[b][0][r] * J[b][0][c] + J[b][1][r] * J[b][1][c])
                        + inertia[b] * J[b][2][r] * J[b][2][c];
                }
            }
        }
        for r in 0..2 {
            for c in 0..2 {
                let e = (lws.H[(r, c)] - H[r][c]).abs();
                assert!(
                    e < 1e-8 * H[0][0],
                    "H_y at {y:?}: {} against {:?}",
                    lws.H,
                    H
                );
            }
        }
        // at rest, C_y is the gradient of the potential energy
        lm.at(&mut lws, &y, &[0.0, 0.0]).unwrap();
        for r in 0..2 {
            assert!(
                (lws.C[r] - dV[r]).abs() < 1e-8 * dV[0].abs().max(1.0),
                "C_y {} against {dV:?}",
                lws.C
            );
        }
    }
}

/// A random tree of `n` bodies with one loop joint between two bodies on different branches, pinned
/// where the two bodies' points meet at q = 0, and the two joints nearest the pin on the cycle
/// passive; None where the tree has no two such bodies or the pair leaves K_z singular.
fn random_loop_model(n: usize, seed: u64) -> Option<LoopModel> {
    let tree = Model::random_tree(n, seed).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let ancestors = |mut i: usize| {
        let mut a = vec![];
        while i != 0 {
            a.push(i);
            i = tree.parent[i];
        }
        a
    };
    for _ in 0..20 {
        let a = rng.random_range(2..=n);
        let b = rng.random_range(2..=n);
        let (pa, pb) = (ancestors(a), ancestors(b));
        if a == b || pa.contains(&b) || pb.contains(&a) {
            continue;
        }
        // the joints on the cycle: each side's path below the common ancestor
        let cycle_a: Vec<usize> = pa.iter().copied().take_while(|j| !pb.contains(j)).collect();
        let cycle_b: Vec<usize> = pb.iter().copied().take_while(|j| !pa.contains(j)).collect();
        if cycle_a.is_empty() || cycle_b.is_empty() {
            continue;
        }
        // a point in the world, expressed in both bodies' frames at q = 0
        let mut ws = Workspace::new(&tree);
        tiptoe_core::position_kinematics(&tree, &mut ws, &vec![0.0; n]);
        let (oa, ob) = (ws.origin[a], ws.origin[b]);
        let pin = [
            0.5 * (oa[0] + ob[0]) + rng.random_range(-0.2..0.2),
            0.5 * (oa[1] + ob[1]) + rng.random_range(-0.2..0.2),
        ];
        let local = |i: usize| {
            let (c, s) = ws.cs[i];
            let d = [pin[0] - ws.origin[i][0], pin[1] - ws.origin[i][1]];
            [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
        };
        let at = [local(a), local(b)];
        assert!((point_world(&ws, a, at[0])[0] - pin[0]).abs() < 1e-12);
        let passive = vec![cycle_a[0], cycle_b[0]];
        let pin_joint = LoopJoint {
            name: "pin".into(),
            bodies: [a, b],
            at,
        };
        if let Ok(lm) = LoopModel::new(tree.clone(), vec![pin_joint], passive) {
            return Some(lm);
        }
    }
    None
}

fn models() -> Vec<(String, LoopModel)> {
    let mut out = vec![
        ("parallelogram".to_string(), bundled("parallelogram.toml")),
        ("four-bar".to_string(), bundled("four-bar.toml")),
    ];
    let mut seed = 1;
    while out.len() < 8 {
        if let Some(lm) = random_loop_model(4 + (seed as usize % 5), seed) {
            out.push((format!("random tree, seed {seed}"), lm));
        }
        seed += 1;
        assert!(seed < 200, "too few random loop models");
    }
    out
}

/// ẏ and ÿ at the state (y, ẏ) under the motors' torques τ.
fn rhs(lm: &LoopModel, lws: &mut LoopWorkspace, x: &[f64], tau: &[f64]) -> Vec<f64> {
    let m = lm.dof();
    lm.at(lws, &x[..m], &x[m..]).unwrap();
    let ydd = lm.forward_dynamics(lws, tau).unwrap();
    x[m..].iter().copied().chain(ydd.iter().copied()).collect()
}

fn rk4(lm: &LoopModel, lws: &mut LoopWorkspace, x: &mut [f64], tau: &[f64], h: f64) {
    let axpy = |x: &[f64], k: &[f64], a: f64| -> Vec<f64> {
        x.iter().zip(k).map(|(x, k)| x + a * k).collect()
    };
    let k1 = rhs(lm, lws, x, tau);
    let k2 = rhs(lm, lws, &axpy(x, &k1, h / 2.0), tau);
    let k3 = rhs(lm, lws, &axpy(x, &k2, h / 2.0), tau);
    let k4 = rhs(lm, lws, &axpy(x, &k3, h), tau);
    for i in 0..x.len() {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

fn energy(lm: &LoopModel, lws: &mut LoopWorkspace, x: &[f64]) -> f64 {
    let m = lm.dof();
    lm.at(lws, &x[..m], &x[m..]).unwrap();
    let s = lm.summary(lws);
    s.kinetic_energy + s.potential_energy
}

#[test]
fn a_passive_loop_mechanism_keeps_its_energy_and_a_driven_one_gains_the_motors_work() {
    for (name, lm) in models() {
        let m = lm.dof();
        let mut lws = LoopWorkspace::new(&lm);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut x: Vec<f64> = (0..m).map(|_| rng.random_range(-0.05..0.05)).collect();
        x.extend((0..m).map(|_| rng.random_range(-0.3..0.3)));
        let (y0, yd0) = (x[..m].to_vec(), x[m..].to_vec());
        lm.assemble(&mut lws, &y0, &yd0).unwrap();
        let e0 = energy(&lm, &mut lws, &x);
        let scale = lm.tree.total_mass() * 9.81;
        let zero = vec![0.0; m - 1];
        for _ in 0..200 {
            rk4(&lm, &mut lws, &mut x, &zero, 1e-3);
        }
        let e1 = energy(&lm, &mut lws, &x);
        assert!(
            (e1 - e0).abs() < 1e-9 * scale,
            "{name}: passive energy {e0} -> {e1}"
        );
        // with constant torques, the energy gained is the motors' work ∫ τ·ẏ2..m dt (trapezoid rule
        // over RK4 steps, both O(h²) at most)
        let tau: Vec<f64> = (0..m - 1).map(|_| rng.random_range(-0.5..0.5)).collect();
        let e0 = energy(&lm, &mut lws, &x);
        let power = |x: &[f64]| tau.iter().zip(&x[m + 1..]).map(|(t, v)| t * v).sum::<f64>();
        let (mut work, h) = (0.0, 1e-4);
        for _ in 0..1000 {
            let p0 = power(&x);
            rk4(&lm, &mut lws, &mut x, &tau, h);
            work += 0.5 * h * (p0 + power(&x));
        }
        let e1 = energy(&lm, &mut lws, &x);
        assert!(
            (e1 - e0 - work).abs() < 1e-7 * scale,
            "{name}: energy gained {} against the motors' work {work}",
            e1 - e0
        );
    }
}

#[test]
fn the_closure_moves_the_tree_joints_by_g_and_g() {
    // q(t) closed at three instants of y(t) = y0 + ẏ0 t + ÿ0 t²/2: central differences against
    // q̇ = G ẏ and q̈ = G ÿ + g
    for (name, lm) in models() {
        let m = lm.dof();
        let n = lm.tree.dof();
        let mut lws = LoopWorkspace::new(&lm);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let y0: Vec<f64> = (0..m).map(|_| rng.random_range(-0.2..0.2)).collect();
        let yd: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
        let ydd: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
        let h = 1e-4;
        let mut q = vec![];
        for t in [-h, 0.0, h] {
            let y: Vec<f64> = (0..m)
                .map(|i| y0[i] + yd[i] * t + 0.5 * ydd[i] * t * t)
                .collect();
            lm.assemble(&mut lws, &y, &yd).unwrap();
            q.push(lws.q.clone());
        }
        lm.assemble(&mut lws, &y0, &yd).unwrap();
        let qd = &lws.G * DVector::from_column_slice(&yd);
        let qdd = &lws.G * DVector::from_column_slice(&ydd) + &lws.g;
        for j in 0..n {
            let v = (q[2][j] - q[0][j]) / (2.0 * h);
            let a = (q[2][j] - 2.0 * q[1][j] + q[0][j]) / (h * h);
            assert!(
                (v - qd[j]).abs() < 1e-6,
                "{name}: q̇{} {v} against G ẏ {}",
                j + 1,
                qd[j]
            );
            assert!(
                (a - qdd[j]).abs() < 1e-4,
                "{name}: q̈{} {a} against G ÿ + g {}",
                j + 1,
                qdd[j]
            );
            assert!((lws.qd[j] - qd[j]).abs() < 1e-15 * (1.0 + qd[j].abs()));
        }
    }
}

#[test]
fn the_loop_balance_model_obeys_its_plant_equation_along_a_driven_motion() {
    // Eq 11 with y3 held (each loop model here is 2-DoF or random, with W = e1 over y2..ym): along a
    // driven motion, L̇ = -m g c_x (Eq 3) and ẏ2 + Y3·ẏ3 = Y1 L + Y2 L̈, with L̈ from the CoM's
    // velocity (the tree's momentum, not the loop-closed rows the model is built from).
    for (name, lm) in models() {
        let m = lm.dof();
        let mut lws = LoopWorkspace::new(&lm);
        let motion = lm.default_motion().unwrap();
        let mut b = Balance::new(motion.n3());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut x: Vec<f64> = (0..m).map(|_| rng.random_range(-0.05..0.05)).collect();
        x.extend((0..m).map(|_| rng.random_range(-0.3..0.3)));
        lm.assemble(&mut lws, &x[..m], &x[m..]).unwrap();
        let tau: Vec<f64> = (0..m - 1).map(|_| rng.random_range(-0.5..0.5)).collect();
        let h = 1e-5;
        for step in 0..3 {
            // 0.3 s in all: the four-bar's crank stays clear of its limit (sin q2 = -0.8)
            for _ in 0..100 {
                rk4(&lm, &mut lws, &mut x, &tau, 1e-3);
            }
            // dL/dt as the central difference of L at x ± h ẋ, against -m g c_x
            let (y, yd) = (x[..m].to_vec(), x[m..].to_vec());
            lm.at(&mut lws, &y, &yd).unwrap();
            // a random tree may hang below its support: Y1 and Y2 exist then, Tc does not
            match b.update_loops(&lm, &lws, &motion, &yd) {
                Ok(()) => assert!(b.Tc > 0.0),
                Err(Error::Unbalanceable {
                    cause: Unbalanceable::CoMNotAbove { .. },
                }) => assert!(b.cy <= 0.0 && b.Tc.is_nan()),
                Err(e) => panic!("{name}: {e}"),
            }
            let s = lm.summary(&lws);
            assert!(
                (b.L - s.L).abs() < 1e-12 * (1.0 + s.L.abs()),
                "{name}: L {} against {}",
                b.L,
                s.L
            );
            assert!((b.H11 - lws.H[(0, 0)]).abs() < 1e-12 * b.H11, "{name}: H11");
            assert!(
                (b.H01 + s.mass * s.com[1]).abs() < 1e-12 * s.mass,
                "{name}: H01 = -m c_y"
            );
            let ydd = lm.forward_dynamics(&lws, &tau).unwrap();
            let x1: Vec<f64> = (0..m)
                .map(|i| y[i] + h * yd[i])
                .chain((0..m).map(|i| yd[i] + h * ydd[i]))
                .collect();
            let x0: Vec<f64> = (0..m)
                .map(|i| y[i] - h * yd[i])
                .chain((0..m).map(|i| yd[i] - h * ydd[i]))
                .collect();
            let L = |x: &[f64], lws: &mut LoopWorkspace| {
                lm.at(lws, &x[..m], &x[m..]).unwrap();
                lm.summary(lws).L
            };
            let Ld = (L(&x1, &mut lws) - L(&x0, &mut lws)) / (2.0 * h);
            let scale = s.mass * 9.81;
            assert!(
                (Ld - b.Ld).abs() < 1e-6 * scale,
                "{name}, step {step}: dL/dt {Ld} against -m g c_x {}",
                b.Ld
            );
            // L̈ = -m g ċ_x with ċ_x from the tree's momentum
            let Ldd = -s.mass * 9.81 * s.com_velocity[0];
            assert!(
                (Ldd - b.Ldd).abs() < 1e-10 * scale,
                "{name}: L̈ {Ldd} against {}",
                b.Ldd
            );
            let y3_rate: f64 =
                b.Y3.iter()
                    .zip(&motion.y3_joints)
                    .map(|(y3, &j)| y3 * yd[j - 1])
                    .sum();
            let plant = b.Y1 * b.L + b.Y2 * Ldd;
            assert!(
                (yd[1] + y3_rate - plant).abs() < 1e-9 * (1.0 + yd[1].abs()),
                "{name}: ẏ2 + Y3·ẏ3 = {} against Y1 L + Y2 L̈ = {plant}",
                yd[1] + y3_rate
            );
            lm.at(&mut lws, &y, &yd).unwrap();
        }
    }
}

#[test]
fn a_loop_model_file_reads_back_from_what_it_writes() {
    for file in ["parallelogram.toml", "four-bar.toml"] {
        let lm = bundled(file);
        let again = LoopModel::from_toml_str(&lm.to_toml_string(), "again.toml").unwrap();
        assert_eq!(again.loops, lm.loops);
        assert_eq!(again.dependent, lm.dependent);
        let (mut a, mut b) = (LoopWorkspace::new(&lm), LoopWorkspace::new(&again));
        lm.assemble(&mut a, &[0.2, 0.4], &[0.1, -0.3]).unwrap();
        again.assemble(&mut b, &[0.2, 0.4], &[0.1, -0.3]).unwrap();
        assert_eq!(a.H, b.H);
        assert_eq!(a.C, b.C);
    }
}

const PARALLELOGRAM: &str = include_str!("../../../models/loops/parallelogram.toml");

fn err(text: &str) -> String {
    LoopModel::from_toml_str(text, "robot.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_loop_models_are_refused_with_the_cause_and_where_it_is() {
    // a tree reader given a loop file, and a loop reader given a tree
    let e = Model::from_toml_str(PARALLELOGRAM, "robot.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("kinematic loops") && e.contains("tiptoe inspect"),
        "{e}"
    );
    let tree = PARALLELOGRAM
        .split("[[loop]]")
        .next()
        .unwrap()
        .replace("passive = true\n", "");
    let e = err(&tree);
    assert!(e.contains("no [[loop]] joints"), "{e}");
    let e = Model::from_toml_str(
        PARALLELOGRAM.split("[[loop]]").next().unwrap(),
        "robot.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("body 3") && e.contains("`passive`") && e.contains("[[loop]]"),
        "{e}"
    );
    // the loop's own fields
    let e = err(&PARALLELOGRAM.replace(
        "bodies = [\"torso\", \"rear bar\"]",
        "bodys = [\"torso\", \"rear bar\"]",
    ));
    assert!(
        e.contains("loop 1 (\"rear hip\")") && e.contains("did you mean `bodies`"),
        "{e}"
    );
    let e = err(&PARALLELOGRAM.replace("[\"torso\", \"rear bar\"]", "[\"torso\", \"ground\"]"));
    assert!(
        e.contains("field `bodies`") && e.contains("second support point"),
        "{e}"
    );
    let e = err(&PARALLELOGRAM.replace("[\"torso\", \"rear bar\"]", "[\"torso\", \"rear bra\"]"));
    assert!(
        e.contains("no body \"rear bra\"") && e.contains("rear bar"),
        "{e}"
    );
    let e = err(&PARALLELOGRAM.replace("at = [[0.2, 0.0], [0.0, 0.4]]", "at = [0.2, 0.0]"));
    assert!(e.contains("field `at`") && e.contains("two points"), "{e}");
    let e = err(&PARALLELOGRAM.replace("[[0.2, 0.0], [0.0, 0.4]]", "[[0.2, 0.0], [0.0, 0.45]]"));
    assert!(
        e.contains("\"rear hip\" is open by 5.000e-2 m at q = 0"),
        "{e}"
    );
    let e = err(&PARALLELOGRAM.replace("[[0.2, 0.0], [0.0, 0.4]]", "[[0.2, 0.0], [0.0, nan]]"));
    assert!(e.contains("loop \"rear hip\"") && e.contains("NaN"), "{e}");
    // which joints the loops move
    let e = err(&PARALLELOGRAM.replacen("passive = true\n", "", 1));
    assert!(
        e.contains("exactly 2 bodies must be `passive = true`") && e.contains("[rear bar]"),
        "{e}"
    );
    let e = err(&PARALLELOGRAM.replacen("passive = true\n", "passive = \"yes\"\n", 1));
    assert!(
        e.contains("body 3 (\"torso\")") && e.contains("true or false"),
        "{e}"
    );
    let lm = bundled("parallelogram.toml");
    let e = LoopModel::new(lm.tree.clone(), lm.loops.clone(), vec![1, 3])
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint 1 cannot be passive"), "{e}");
    // a dead centre at q = 0: the torso and the rear bar in one line through the pin
    let mut specs = lm.tree.body_specs();
    specs[3] = BodySpec {
        at: [0.3, 1.4],
        angle: std::f64::consts::FRAC_PI_2,
        ..specs[3].clone()
    };
    let tree = Model::new("dead centre", 9.81, &specs, "dead.toml").unwrap();
    let pin = LoopJoint {
        name: "pin".into(),
        bodies: [3, 4],
        at: [[0.2, 0.0], [0.0, 0.2]],
    };
    let e = LoopModel::new(tree, vec![pin], vec![3, 4]).unwrap_err();
    assert!(matches!(e, Error::InvalidState { .. }), "{e}");
    assert!(
        e.to_string().contains("dead-centre") && e.to_string().contains("torso, rear bar"),
        "{e}"
    );
}

#[test]
fn bad_states_of_a_loop_model_are_refused() {
    let lm = bundled("four-bar.toml");
    let mut lws = LoopWorkspace::new(&lm);
    let e = lm
        .at(&mut lws, &[0.0, f64::NAN], &[0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("entry 2 (crank) is NaN"), "{e}");
    let e = lm
        .at(&mut lws, &[0.0], &[0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("has 1 entries, expected 2"), "{e}");
    // the four-bar's crank cannot turn a full turn: its tip comes within 0.05 m of the rocker's pivot,
    // which the coupler and the rocker (0.25 and 0.4 m) cannot bridge; the limit is sin q2 = -0.8
    let limit = (-0.8f64).asin();
    lm.assemble(&mut lws, &[0.0, limit + 0.01], &[0.0, 0.0])
        .unwrap();
    let e = lm
        .assemble(&mut lws, &[0.0, limit - 0.01], &[0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("loop closure at y"), "{e}");
    // and the workspace is left able to go on, from the last closure where `at` fails
    lm.assemble(&mut lws, &[0.0, 0.2], &[0.0, 0.0]).unwrap();
    let before = lws.q.clone();
    lm.at(&mut lws, &[0.0, limit - 0.3], &[0.0, 0.0])
        .unwrap_err();
    assert_eq!(lws.q, before);
    lm.at(&mut lws, &[0.0, 0.25], &[0.0, 0.0]).unwrap();
}

#[test]
fn a_loop_model_reads_the_same_from_json() {
    let value: toml::Value = toml::from_str(PARALLELOGRAM).unwrap();
    let json = serde_json::to_string(&value).unwrap();
    let (a, b) = (
        LoopModel::from_toml_str(PARALLELOGRAM, "p.toml").unwrap(),
        LoopModel::from_json_str(&json, "p.json").unwrap(),
    );
    assert_eq!((a.loops, a.dependent), (b.loops, b.dependent));
    assert!(
        LoopModel::text_has_loops(&json, true) && LoopModel::text_has_loops(PARALLELOGRAM, false)
    );
    // a key given twice is refused in JSON too
    let twice = json.replacen(
        "\"bodies\":",
        "\"bodies\":[\"leg\",\"torso\"],\"bodies\":",
        1,
    );
    let e = LoopModel::from_json_str(&twice, "p.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`bodies` is given twice"), "{e}");
}

/// The paper's four-term law (Eq 27) and Eq 49 on the loop-closed dynamics, with the gains designed
/// from the loop balance model at the start: the rates of (y, ẏ) and the torque.
fn closed_loop_rates(
    lm: &LoopModel,
    lws: &mut LoopWorkspace,
    x: &[f64],
    gains: &tiptoe_core::design::BalanceGains,
    u: f64,
) -> (Vec<f64>, f64) {
    use tiptoe_core::balance_torques::Demand;
    let m = lm.dof();
    lm.at(lws, &x[..m], &x[m..]).unwrap();
    let motion = lm.balance_motion(&[1.0]).unwrap();
    let mut b = Balance::new(0);
    b.update_loops(lm, lws, &motion, &x[m..]).unwrap();
    let Lddd = gains.kdd * b.Ldd + gains.kd * b.Ld + gains.kL * b.L + gains.kq * (x[1] - u);
    let (mut planned, mut tau) = (vec![0.0; m], vec![0.0; m - 1]);
    let demand = Demand { Lddd, y3dd: &[] };
    lm.eq49(lws, &motion, &b, &demand, &mut planned, &mut tau)
        .unwrap();
    // the robot does what Eq 49 planned under the torque it computed
    let ydd = lm.forward_dynamics(lws, &tau).unwrap();
    for (a, p) in ydd.iter().zip(&planned) {
        assert!(
            (a - p).abs() < 1e-9 * (1.0 + p.abs()),
            "ÿ {ydd} against Eq 49's {planned:?}"
        );
    }
    (
        x[m..].iter().copied().chain(ydd.iter().copied()).collect(),
        tau[0],
    )
}

#[test]
fn the_design_from_the_loop_balance_model_gives_the_designed_response_on_the_loop_dynamics() {
    // a small step of u at a balanced configuration: the nonlinear loop mechanism under the law
    // follows the linear closed loop of the design (Eq 29) to within 2 % of the step; a balance
    // model that were wrong (a wrong Y1 or Y2) would place the true poles elsewhere
    use tiptoe_core::design::{Design, LinearPlant, PoleSet, ZeroSet};
    use tiptoe_core::state_space::StateSpace;
    for (file, y2) in [("parallelogram.toml", 0.0), ("four-bar.toml", 0.5)] {
        let lm = bundled(file);
        let mut lws = LoopWorkspace::new(&lm);
        let y1 = lm.balanced_y1(&mut lws, &[0.0, y2]).unwrap();
        lm.assemble(&mut lws, &[y1, y2], &[0.0, 0.0]).unwrap();
        let motion = lm.balance_motion(&[1.0]).unwrap();
        let mut b = Balance::new(0);
        b.update_loops(&lm, &lws, &motion, &[0.0, 0.0]).unwrap();
        assert!(b.cx.abs() < 1e-12, "{file}: balanced");
        let poles = PoleSet::parse("-1/Tc,-20,-20,-20").unwrap();
        let design = Design::new_unfiltered(
            &poles,
            &ZeroSet::none(),
            &LinearPlant::with_Tc(b.Y1, b.Y2, b.Tc),
        )
        .unwrap();
        let ss = StateSpace::closed_loop(&design.gains, b.Y1, b.Y2, "rad");
        let step = 0.01;
        let (u, h) = (y2 + step, 2e-4);
        let mut x = vec![y1, y2, 0.0, 0.0];
        let mut z = DVector::<f64>::zeros(4); // the linear closed loop's [L̈, L̇, L, y2 - y2(0)]
        let lin = |z: &DVector<f64>| &ss.A * z + &ss.B * step;
        let mut worst: f64 = 0.0;
        for k in 0..7500 {
            // RK4 of both
            let (k1, _) = closed_loop_rates(&lm, &mut lws, &x, &design.gains, u);
            let x2: Vec<f64> = x.iter().zip(&k1).map(|(a, d)| a + 0.5 * h * d).collect();
            let (k2, _) = closed_loop_rates(&lm, &mut lws, &x2, &design.gains, u);
            let x3: Vec<f64> = x.iter().zip(&k2).map(|(a, d)| a + 0.5 * h * d).collect();
            let (k3, _) = closed_loop_rates(&lm, &mut lws, &x3, &design.gains, u);
            let x4: Vec<f64> = x.iter().zip(&k3).map(|(a, d)| a + h * d).collect();
            let (k4, _) = closed_loop_rates(&lm, &mut lws, &x4, &design.gains, u);
            for i in 0..4 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            let (l1, l2) = (lin(&z), lin(&(&z + &lin(&z) * (0.5 * h))));
            let l3 = lin(&(&z + &l2 * (0.5 * h)));
            let l4 = lin(&(&z + &l3 * h));
            z += (l1 + l2 * 2.0 + l3 * 2.0 + l4) * (h / 6.0);
            let linear = (&ss.C * &z)[0];
            worst = worst.max((x[1] - y2 - linear).abs());
            if k == 7499 {
                assert!(
                    (x[1] - u).abs() < 0.01 * step,
                    "{file}: y2 settles at u: {} against {u}",
                    x[1]
                );
            }
        }
        assert!(
            worst < 0.02 * step,
            "{file}: y2 off the designed response by {worst:e} rad"
        );
        eprintln!(
            "{file}: largest gap from the designed response {worst:.2e} rad for a {step} rad step"
        );
    }
}

#[test]
fn eq49_on_a_loop_model_realises_the_demanded_rate_of_change_of_ldd_and_y3() {
    // at a fast state, the torques of Eq 49 for a random demand (L⃛, ÿ3) make the robot's L̈ change
    // at L⃛ (central difference of L̈ along the motion they cause) and its y3 accelerate at ÿ3
    use tiptoe_core::balance_torques::Demand;
    for (name, lm) in models() {
        let m = lm.dof();
        let mut lws = LoopWorkspace::new(&lm);
        let motion = lm.default_motion().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let y: Vec<f64> = (0..m).map(|_| rng.random_range(-0.1..0.1)).collect();
        let yd: Vec<f64> = (0..m).map(|_| rng.random_range(-2.0..2.0)).collect();
        lm.assemble(&mut lws, &y, &yd).unwrap();
        let mut b = Balance::new(motion.n3());
        // Y1, Y2 and Eq 49 need D ≠ 0 only, not Tc
        let _ = b.update_loops(&lm, &lws, &motion, &yd);
        let Lddd = rng.random_range(-5.0..5.0);
        let y3dd: Vec<f64> = (0..motion.n3())
            .map(|_| rng.random_range(-3.0..3.0))
            .collect();
        let (mut planned, mut tau) = (vec![0.0; m], vec![0.0; m - 1]);
        let demand = Demand { Lddd, y3dd: &y3dd };
        lm.eq49(&lws, &motion, &b, &demand, &mut planned, &mut tau)
            .unwrap();
        let ydd = lm.forward_dynamics(&lws, &tau).unwrap();
        for (&j, a) in motion.y3_joints.iter().zip(&y3dd) {
            assert!(
                (ydd[j - 1] - a).abs() < 1e-9 * (1.0 + a.abs()),
                "{name}: ÿ3"
            );
        }
        let h = 1e-6;
        let Ldd = |sign: f64, lws: &mut LoopWorkspace| {
            let ys: Vec<f64> = (0..m).map(|i| y[i] + sign * h * yd[i]).collect();
            let yds: Vec<f64> = (0..m).map(|i| yd[i] + sign * h * ydd[i]).collect();
            lm.at(lws, &ys, &yds).unwrap();
            let mut bb = Balance::new(motion.n3());
            let _ = bb.update_loops(&lm, lws, &motion, &yds);
            bb.Ldd
        };
        let rate = (Ldd(1.0, &mut lws) - Ldd(-1.0, &mut lws)) / (2.0 * h);
        let scale = lm.tree.total_mass() * 9.81 * 10.0;
        assert!(
            (rate - Lddd).abs() < 1e-6 * scale,
            "{name}: dL̈/dt = {rate} against the demanded L⃛ {Lddd}"
        );
    }
}
