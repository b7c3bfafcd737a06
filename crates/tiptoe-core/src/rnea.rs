//! The recursive Newton-Euler algorithm (book §5.3, in absolute coordinates, Table 5.2 form):
//!
//! ```text
//! v_i = v_λ(i) + s_i q̇_i
//! a_i = a_λ(i) + s_i q̈_i + (v_i ×m s_i) q̇_i            a_0 = [0, 0, g]  (gravity as base acceleration)
//! f_i = I_i a_i + v_i ×f I_i v_i,   then  f_λ(i) += f_i  (leaves to root)
//! τ_i = s_iᵀ f_i
//! ```
//!
//! With q̈ = 0 this gives the bias vector C = RNEA(q, q̇, 0) of Eq 8; `τ_0` is the horizontal force the
//! ground must supply for the fictitious joint 0 to stay put.
#![allow(non_snake_case)]

use crate::crba::{composite_forces, composite_inertia};
use crate::kinematics::{
    body_pose, body_theta, check_sizes, poses, position_kinematics, prismatic_cs, Body,
};
use crate::model::{subtree_sums, Joint, Model};
use crate::spatial::{Force, Inertia, Motion};
use crate::trig::library_cos_sin;
use crate::workspace::Workspace;
use nalgebra::DVector;

/// Inverse dynamics τ = H q̈ + C (n+1 entries, joint 0 first) into `ws.tau`. `q`, `qd`, `qdd` are q1..qn.
///
/// Panics if a slice does not have n entries or `ws` was made for another model;
/// [`crate::try_rnea`] returns the error instead ([`crate::sizes`]).
pub fn rnea<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> &'w DVector<f64> {
    crate::sizes::or_panic(crate::sizes::joint_slice("rnea", "qd", model, qd.len()));
    crate::sizes::or_panic(crate::sizes::joint_slice("rnea", "qdd", model, qdd.len()));
    position_kinematics(model, ws, q);
    newton_euler(model, ws, qd, Some(qdd), model.gravity);
    for ((tau, s), f) in ws.tau.iter_mut().zip(&ws.S).zip(&ws.f) {
        *tau = s.dot(*f);
    }
    &ws.tau
}

/// Both H and C (spatial_v2's `HandC`) with one kinematics pass, into `ws.H` and `ws.C`.
///
/// Panics if a slice does not have n entries or `ws` was made for another model;
/// [`crate::try_h_and_c`] returns the error instead ([`crate::sizes`]).
pub fn h_and_c(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64]) {
    bias_and_inertia("h_and_c", model, ws, q, qd, true);
}

/// The passes of the RNEA after [`position_kinematics`] (velocities included); `qdd = None` means q̈ = 0.
pub(crate) fn newton_euler(
    model: &Model,
    ws: &mut Workspace,
    qd: &[f64],
    qdd: Option<&[f64]>,
    g: f64,
) {
    let nb = model.dof() + 1;
    // slices cut to nb (q̇, q̈ to n) so that indexing by i < nb needs no bounds checks
    let (parent, S, I, qd) = (&model.parent[..nb], &ws.S[..nb], &ws.I[..nb], &qd[..nb - 1]);
    let qdd = qdd.map(|a| &a[..nb - 1]);
    let (v, a, f) = (&mut ws.v[..nb], &mut ws.a[..nb], &mut ws.f[..nb]);
    v[0] = Motion::ZERO;
    a[0] = Motion([0.0, 0.0, g]);
    f[0] = Default::default();
    // the parent's velocity and acceleration from a register where the parent is the body before
    // (every body of a chain), as `subtree_sums` carries its sums, not from the workspace just written
    let (mut v_before, mut a_before) = (v[0], a[0]);
    for i in 1..nb {
        let p = parent[i];
        assert!(p < i); // a valid Model's order (and it spares the bounds checks below)
        let (v_p, a_p) = if p + 1 == i {
            (v_before, a_before)
        } else {
            (v[p], a[p])
        };
        let qdd_i = qdd.map(|a| a[i - 1]);
        let (v_i, a_i, f_i) = body_forward(S[i], &I[i], qd[i - 1], qdd_i, v_p, a_p);
        (v[i], a[i], f[i]) = (v_i, a_i, f_i);
        (v_before, a_before) = (v_i, a_i);
    }
    subtree_sums(parent, f);
}

/// The forward pass of the RNEA, one body: `v_i`, `a_i` and `I_i a_i + v_i ×f I_i v_i` from the
/// parent's velocity and acceleration (`qdd = None` means q̈_i = 0).
#[inline(always)]
fn body_forward(
    s: Motion,
    I: &Inertia,
    qd: f64,
    qdd: Option<f64>,
    v_p: Motion,
    a_p: Motion,
) -> (Motion, Motion, Force) {
    let vJ = s * qd;
    let v = v_p + vJ;
    // (v_i ×m s_i) q̇_i = v_λ(i) ×m vJ, as vJ ×m vJ = 0
    let mut a = a_p + v_p.cross_motion(vJ);
    if let Some(qdd) = qdd {
        a = a + s * qdd;
    }
    let f = I.mul_motion(a) + v.cross_force(I.mul_motion(v));
    (v, a, f)
}

/// After the kinematics, the RNEA for C (q̈ = 0) into `ws.C`, and the composite inertias and forces
/// (`ws.IC`, `ws.F`) with the whole H (`whole_h`) or without: what [`h_and_c`] and
/// [`crate::momentum_rows`] compute. A chain of up to 4 joints (5 bodies with joint 0) goes through
/// [`short_chain`]: the same operations in the same order, on arrays of a size known when compiling.
///
/// Panics, naming `function`, if `qd` does not have n entries, and as [`position_kinematics`] does.
pub(crate) fn bias_and_inertia(
    function: &'static str,
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    whole_h: bool,
) {
    crate::sizes::or_panic(crate::sizes::joint_slice(function, "qd", model, qd.len()));
    check_sizes(model, ws, q);
    if model.is_chain() {
        match model.dof() + 1 {
            2 => return short_chain::<2>(model, ws, q, qd, whole_h),
            3 => return short_chain::<3>(model, ws, q, qd, whole_h),
            4 => return short_chain::<4>(model, ws, q, qd, whole_h),
            5 => return short_chain::<5>(model, ws, q, qd, whole_h),
            _ => {}
        }
    }
    generic_passes(model, ws, q, qd, whole_h);
}

/// [`bias_and_inertia`] for any tree, after its size checks: the kinematics, the RNEA's passes and
/// the CRBA's, each over the model's parents.
fn generic_passes(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], whole_h: bool) {
    poses(model, ws, q);
    newton_euler(model, ws, qd, None, model.gravity);
    for ((C, s), f) in ws.C.iter_mut().zip(&ws.S).zip(&ws.f) {
        *C = s.dot(*f);
    }
    if whole_h {
        composite_inertia(model, ws);
    } else {
        composite_forces(model, ws);
    }
}

/// [`bias_and_inertia`] for a chain of `NB` bodies: the kinematics, the RNEA and the CRBA of the
/// generic passes, body by body the same functions ([`body_theta`], [`body_pose`], [`body_forward`])
/// and the same sums in the same order, so every result is bit for bit the generic one (tested). With
/// the size and the parents (i - 1) known when compiling, the loops unroll and each body's values pass
/// to the next in registers, not through the workspace; the results are written to the workspace
/// once each, the poses as soon as they are known. Measured with `cargo bench -p tiptoe-core --bench
/// dynamics -- h_and_c/` (idle, 2026-12-15 23:00 UTC, the code before and after, one after the
/// other): the flywheel's H and C from 80 to 50 ns, the double pendulum's from 79 to 53 ns, the
/// triple pendulum's from 98 to 73 ns.
#[inline(never)]
fn short_chain<const NB: usize>(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    whole_h: bool,
) {
    let (q, qd) = (&q[..NB - 1], &qd[..NB - 1]);
    let mut theta = [0.0; NB];
    let mut cs = [(1.0, 0.0); NB];
    // each angle's sine and cosine from the C library as soon as the angle is known: what
    // `sin_cos_into` computes for so few (measured: batched after the angles, in a loop of their
    // own, the flywheel's control period was 10 % longer and the triple pendulum's 7 %)
    for i in 1..NB {
        theta[i] = body_theta(model.joint[i], theta[i - 1], model.angle[i], q[i - 1]);
        cs[i] = if model.joint[i] == Joint::Revolute {
            library_cos_sin(theta[i])
        } else {
            prismatic_cs(cs[i - 1], model.angle_cs[i])
        };
    }
    let mut origin = [[0.0; 2]; NB];
    let mut S = [Motion::ZERO; NB];
    let mut I = [Inertia::default(); NB];
    S[0] = Motion([0.0, 1.0, 0.0]);
    for i in 1..NB {
        let b = Body::of(model, i);
        (origin[i], S[i], I[i]) = body_pose(&b, cs[i - 1], origin[i - 1], cs[i], q[i - 1]);
    }
    // the poses out now, well before a caller reads them (a load that straddles two stores still on
    // their way to the cache waits for them: the balance model's reads of the axes did, a tenth of
    // the triple pendulum's control period, when every result went out at the end)
    out(&mut ws.theta, &theta);
    out(&mut ws.cs, &cs);
    out(&mut ws.origin, &origin);
    out(&mut ws.S, &S);
    out(&mut ws.I, &I);
    let mut v = [Motion::ZERO; NB];
    let mut a = [Motion::ZERO; NB];
    let mut f = [Force::default(); NB];
    a[0] = Motion([0.0, 0.0, model.gravity]);
    for i in 1..NB {
        (v[i], a[i], f[i]) = body_forward(S[i], &I[i], qd[i - 1], None, v[i - 1], a[i - 1]);
    }
    // subtree sums of a chain: each body's to its parent, leaves first
    for i in (1..NB).rev() {
        f[i - 1] += f[i];
    }
    let mut IC = I;
    for i in (1..NB).rev() {
        IC[i - 1] += IC[i];
    }
    let mut F = [Force::default(); NB];
    for i in 0..NB {
        F[i] = IC[i].mul_motion(S[i]);
    }
    if whole_h {
        // the CRBA's entries, H_ji = s_jᵀ F_i for every ancestor j < i of i (all of them in a chain)
        let h = ws.H.as_mut_slice();
        for i in 0..NB {
            h[i + i * NB] = S[i].dot(F[i]);
            for j in 0..i {
                let hji = S[j].dot(F[i]);
                h[j + i * NB] = hji;
                h[i + j * NB] = hji;
            }
        }
    }
    let mut C = [0.0; NB];
    for i in 0..NB {
        C[i] = S[i].dot(f[i]);
    }
    out(ws.C.as_mut_slice(), &C);
    out(&mut ws.v, &v);
    out(&mut ws.a, &a);
    out(&mut ws.f, &f);
    out(&mut ws.IC, &IC);
    out(&mut ws.F, &F);
}

/// `x[..NB] = y`, body by body.
#[inline(always)]
fn out<T: Copy, const NB: usize>(x: &mut [T], y: &[T; NB]) {
    for (x, y) in x[..NB].iter_mut().zip(y) {
        *x = *y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Joint;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The fixed-size passes of a short chain give what the generic passes give, bit for bit, on
    /// random chains of 1 to 4 joints (prismatic ones among them) at random states.
    #[test]
    fn short_chains_compute_bit_for_bit_what_the_generic_passes_compute() {
        let (mut chains, mut prismatic) = (0, 0);
        for seed in 0..3000 {
            let n = 1 + (seed % 4) as usize;
            let model = Model::random_tree(n, seed).unwrap();
            if !model.is_chain() {
                continue;
            }
            chains += 1;
            prismatic += model.joint.iter().skip(2).any(|j| *j != Joint::Revolute) as usize;
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let q: Vec<f64> = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
            let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
            for whole_h in [true, false] {
                let mut fixed = Workspace::new(&model);
                bias_and_inertia("test", &model, &mut fixed, &q, &qd, whole_h);
                let mut generic = Workspace::new(&model);
                generic_passes(&model, &mut generic, &q, &qd, whole_h);
                let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                let what = format!("{} joints, seed {seed}, whole H {whole_h}", n);
                assert_eq!(
                    bits(fixed.H.as_slice()),
                    bits(generic.H.as_slice()),
                    "H, {what}"
                );
                assert_eq!(
                    bits(fixed.C.as_slice()),
                    bits(generic.C.as_slice()),
                    "C, {what}"
                );
                let flat = |w: &Workspace| {
                    let mut x = w.theta.clone();
                    for i in 0..=n {
                        x.extend([w.cs[i].0, w.cs[i].1, w.origin[i][0], w.origin[i][1]]);
                        x.extend(w.S[i].0.iter().chain(&w.v[i].0).chain(&w.a[i].0));
                        x.extend(w.f[i].0.iter().chain(&w.F[i].0));
                        for I in [w.I[i], w.IC[i]] {
                            x.extend([I.m, I.h[0], I.h[1], I.I_o]);
                        }
                    }
                    x
                };
                assert_eq!(
                    bits(&flat(&fixed)),
                    bits(&flat(&generic)),
                    "poses, inertias, {what}"
                );
            }
        }
        // enough chains of each kind were compared
        assert!(
            chains > 1000 && prismatic > 100,
            "{chains} chains, {prismatic} with a prismatic joint"
        );
    }
}
