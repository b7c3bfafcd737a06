//! The balance controller's torques in O(n) for a kinematic tree: Eq 49 from rows 0 and 1 of H, then
//! inverse dynamics for the actuated joints.
//!
//! Eq 49 reads only rows 0 and 1 of the equation of motion H q̈ + C = τ (Eq 41), with τ0 = -L⃛/g and
//! τ1 = 0, in the y-coordinates of the balance motion (q̈a = G ÿ):
//!
//! ```text
//! [H01 H02] [q̈1]   [-L⃛/g - C0 - H03 ÿ3]        H0j = s0ᵀ I^c_j s_j   (x momentum per unit q̇j)
//! [H11 H12] [ÿ2] = [     - C1 - H13 ÿ3]        H1j = s1ᵀ I^c_j s_j   (angular momentum about the support)
//! ```
//!
//! Joints 0 and 1 are ancestors of every body, so rows 0 and 1 are the momenta of the subtrees: one
//! composite inertia `I^c_j` per body, O(n) ([`composite_forces`](crate::crba::composite_forces)). C = RNEA(q, q̇, 0) is O(n). With
//! q̈ = (0, q̈1, G ÿ) the actuated torques are rows 2..n of τ = H q̈ + C, which inverse dynamics gives in
//! O(n) without forming H (book §5.3, Table 5.2, with the velocity and gravity terms already in C):
//!
//! ```text
//! a_i = a_λ(i) + s_i q̈_i        a_0 = 0
//! f_i = I_i a_i + Σ_children f_j
//! τ_i = C_i + s_iᵀ f_i           i = 2..n
//! ```
//!
//! So a tick costs O(n), where the CRBA's whole H costs O(n·depth) and the product H q̈ O(n²). The
//! whole-H path ([`TorquePath::FullH`]) is kept: it is the reference the recursive one is tested against
//! (equal to 1e-12 relative on random trees, `tests/balance_torques.rs`, and in the paper's controller,
//! which computes on either, `tests/featherstone_paths.rs`), and [`TorquePath::for_model`] picks it for
//! robots so small that forming H costs no more than the second pass. (Models are trees; a
//! mechanism with kinematic loops would need the whole H of the loop-closed system, and would take the
//! full path.)
#![allow(non_snake_case)]

use crate::balance::{Balance, BalanceMotion};
use crate::model::{subtree_sums, Model};
use crate::rnea::bias_and_inertia;
use crate::spatial::{Force, Motion};
use crate::workspace::Workspace;
use crate::Result;

/// How the actuated torques of Eq 49 are computed; both give the same torques to rounding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorquePath {
    /// The whole H by the CRBA, then τa = rows 2..n of H q̈ + C: O(n²).
    FullH,
    /// Rows 0 and 1 of H from the composite inertias, then a recursive inverse-dynamics pass: O(n).
    Recursive,
}

/// Below this many joints the whole H is the faster path, or as fast (measured on the paper's
/// controller's whole control period with `cargo bench -p tiptoe-core --bench tick --
/// control_tick_path`, and on the dynamics alone with `--bench tick_over_n`: see the README's
/// benchmarks).
pub const RECURSIVE_FROM_DOF: usize = 4;

impl TorquePath {
    /// The faster path for `model`: [`TorquePath::FullH`] below [`RECURSIVE_FROM_DOF`] joints,
    /// [`TorquePath::Recursive`] from there on.
    pub fn for_model(model: &Model) -> TorquePath {
        if model.dof() < RECURSIVE_FROM_DOF {
            TorquePath::FullH
        } else {
            TorquePath::Recursive
        }
    }
}

/// What the control laws ask of Eq 49: the balance controller's L⃛ and the motion controller's ÿ3.
#[derive(Clone, Copy, Debug)]
pub struct Demand<'a> {
    /// L⃛, the control law's output (Eq 48; N m/s²); τ0 = -L⃛/g.
    pub Lddd: f64,
    /// ÿ3, one per y3 coordinate (rad/s² or m/s²).
    pub y3dd: &'a [f64],
}

/// The two accelerations Eq 49 solves for.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Eq49 {
    /// q̈1, the acceleration of the passive joint the controller expects (rad/s²).
    pub q1dd: f64,
    /// ÿ2, the acceleration of the balance coordinate the controller commands (rad/s²).
    pub y2dd: f64,
}

/// Everything of the robot's dynamics at (q, q̇) that [`Balance::update`] and [`eq49`] read, into `ws`:
/// body poses, axes and inertias, C (all n+1 entries, in `ws.C`), the composite inertias and
/// `F_j = I^c_j s_j` (rows 0 and 1 of H), and with [`TorquePath::FullH`] the whole H. O(n) with
/// [`TorquePath::Recursive`]. `q`, `qd` are q1..qn.
pub fn momentum_rows(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], path: TorquePath) {
    bias_and_inertia("momentum_rows", model, ws, q, qd, path == TorquePath::FullH);
}

/// Eq 49: q̈1 and ÿ2 from rows 0 and 1 for the [`Demand`] (L⃛ and ÿ3), then the actuated torques τ2..τn
/// into `tau`
/// (N m or N, `tau.len() == n - 1`). Call after [`momentum_rows`] (with the same `path`) and
/// [`Balance::update`] at the same state, with `b.D ≠ 0` (otherwise the accelerations are not finite).
///
/// Leaves q̈1..q̈n in `ws.qdd`; the recursive path also overwrites `ws.a` and `ws.f` with the
/// accelerations and subtree forces of q̈ alone. Allocates nothing.
pub fn eq49(
    model: &Model,
    ws: &mut Workspace,
    motion: &BalanceMotion,
    b: &Balance,
    demand: &Demand,
    path: TorquePath,
    tau: &mut [f64],
) -> Eq49 {
    let Demand { Lddd, y3dd } = *demand;
    let n = model.dof();
    let g = model.gravity;
    // [H01 H02; H11 H12] [q̈1; ÿ2] = [-L⃛/g - C0 - H03 ÿ3; -C1 - H13 ÿ3], by Cramer's rule (det D)
    let (mut r0, mut r1) = (-Lddd / g - ws.C[0], -ws.C[1]);
    for ((h03, h13), y3dd) in b.H03.iter().zip(&b.H13).zip(y3dd) {
        r0 -= h03 * y3dd;
        r1 -= h13 * y3dd;
    }
    let q1dd = (r0 * b.H12 - b.H02 * r1) / b.D;
    let y2dd = (b.H01 * r1 - b.H11 * r0) / b.D;
    // q̈ = (q̈1, G (ÿ2, ÿ3))
    let qdd = ws.qdd.as_mut_slice();
    qdd[0] = q1dd;
    motion.qa_from_y2_y3(y2dd, y3dd, &mut qdd[1..]);
    match path {
        TorquePath::FullH => {
            for i in 2..=n {
                let mut t = ws.C[i];
                for j in 1..=n {
                    t += ws.H[(i, j)] * qdd[j - 1];
                }
                tau[i - 2] = t;
            }
        }
        TorquePath::Recursive => actuated_inverse_dynamics(model, ws, tau),
    }
    Eq49 { q1dd, y2dd }
}

/// τ2..τn = rows 2..n of H q̈ + C for q̈ = `ws.qdd`, by the recursion of the module docs (q̇ = 0, no
/// gravity, C added at the end).
fn actuated_inverse_dynamics(model: &Model, ws: &mut Workspace, tau: &mut [f64]) {
    let nb = model.dof() + 1;
    // slices cut to nb (q̈ to n) so that indexing by i < nb needs no bounds checks
    let (parent, S, I) = (&model.parent[..nb], &ws.S[..nb], &ws.I[..nb]);
    let qdd = &ws.qdd.as_slice()[..nb - 1];
    let (a, f) = (&mut ws.a[..nb], &mut ws.f[..nb]);
    a[0] = Motion::ZERO;
    f[0] = Force::default();
    // the parent's acceleration from a register where the parent is the body before (as in the
    // RNEA's forward pass)
    let mut a_before = a[0];
    for i in 1..nb {
        let p = parent[i];
        assert!(p < i); // a valid Model's order (and it spares the bounds checks below)
        let a_p = if p + 1 == i { a_before } else { a[p] };
        let a_i = a_p + S[i] * qdd[i - 1];
        a[i] = a_i;
        f[i] = I[i].mul_motion(a_i);
        a_before = a_i;
    }
    subtree_sums(parent, f);
    let C = &ws.C.as_slice()[..nb];
    for (i, t) in (2..nb).zip(tau.iter_mut()) {
        *t = C[i] + S[i].dot(f[i]);
    }
}

/// The whole O(n) computation in one call: [`momentum_rows`], [`Balance::update`] into `b` and
/// [`eq49`], for the [`Demand`] (L⃛ and ÿ3) at the state (q, q̇), on the path [`TorquePath::for_model`]
/// picks. Writes τ2..τn into `tau`. Errors where Eq 49 has no solution (D = 0); a state with
/// c_y ≤ 0 (Tc not real) still has one. Allocates nothing where the balance model exists (D ≠ 0,
/// c_y > 0); [`Balance::update`]'s error messages are allocated.
#[allow(clippy::too_many_arguments)]
pub fn balance_torques(
    model: &Model,
    ws: &mut Workspace,
    b: &mut Balance,
    motion: &BalanceMotion,
    q: &[f64],
    qd: &[f64],
    demand: &Demand,
    tau: &mut [f64],
) -> Result<Eq49> {
    let path = TorquePath::for_model(model);
    momentum_rows(model, ws, q, qd, path);
    if let Err(e) = b.update(model, ws, motion, qd) {
        if !b.Y1.is_finite() {
            return Err(e);
        }
    }
    Ok(eq49(model, ws, motion, b, demand, path, tau))
}
