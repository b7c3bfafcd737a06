//! Mechanisms with kinematic loops (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 8, in planar
//! vectors): a spanning tree, which is a [`Model`], and loop joints that pin a point of one body to a
//! point of another.
//!
//! ## The equations
//! Each planar revolute loop joint k holds two points together: φ_k(q) = x_a(q) - x_b(q) = 0, two
//! equations. The tree's joints split into the *independent* ones y (joint 1, the passive support, and
//! the actuated joints) and the *dependent* ones z, two per loop joint, which the loops move. With K the
//! constraint Jacobian (K q̇ = 0) and k = K̇ q̇ its bias (K q̈ + k = 0):
//!
//! - q̇ = G ẏ with G = [I; -K_z⁻¹ K_y] (rows in the tree's joint order),
//! - q̈ = G ÿ + g with g = [0; -K_z⁻¹ k],
//! - H_y ÿ + C_y = τ_y with H_y = Gᵀ H G and C_y = Gᵀ (C + H g) (book Eqs 8.14-8.17),
//!
//! where H and C are the tree's (Eq 8, joint 0 first) at (q, G ẏ). The motors sit on the independent
//! joints, so τ_y is the vector of their torques (G's rows of the independent joints are unit rows).
//!
//! ## The balance model
//! A robot on one point of support has no loop through the ground (a second support would be one), so
//! every loop lies above joint 1 and its shape depends on relative angles only: turning the whole robot
//! about the support point (q1) or sliding it (the fictitious joint 0) moves no dependent joint. G's
//! columns 0 and 1 are then unit vectors, and rows 0 and 1 of H_y are rows 0 and 1 of H times G. The
//! balance model of §3 and §6 follows from those two rows as for a tree ([`Balance::update_loops`]),
//! with y2..ym as the actuated joints, and the CoM, L and L̇ = -m g c_x of the tree at (q, q̇). This is
//! the paper's appendix in other words: p_i = s_iᵀ h_ν(i) holds for a joint in no kinematic loop, and
//! joints 0 and 1 are in none.
//!
//! ## Assembly
//! A model's q = 0 is its assembled configuration: every loop must close there (within [`CLOSURE_TOL`]
//! of the model's size). Other configurations are found by Newton's method on φ(y, z) = 0 from the
//! last solution, and [`LoopModel::assemble`] walks to a far y in small steps from q = 0, so that the
//! mechanism stays on the branch (the assembly mode) that q = 0 is on.
#![allow(non_snake_case)]

use crate::balance::{Balance, BalanceMotion};
use crate::balance_torques::{Demand, Eq49};
use crate::error::{Error, Result};
use crate::kinematics::{point_world, position_kinematics, summary, velocity_kinematics, Summary};
use crate::model::Model;
use crate::model_file::{from_value, json_value, number, read_value, toml_value, unknown_key};
use crate::rnea::h_and_c;
use crate::spatial::{Force, Motion};
use crate::workspace::Workspace;
use nalgebra::{DMatrix, DVector};
use serde_json::Value;
use std::path::Path;

/// Largest loop-closure error accepted, relative to the model's size (the largest distance in it, at
/// least 1 m): 1e-10 of a 1 m robot is 0.1 nm.
pub const CLOSURE_TOL: f64 = 1e-10;

/// Newton's iterations allowed for one closure.
const MAX_NEWTON: usize = 50;

/// Smallest ratio of K_z's smallest to its largest singular value: below it the dependent joints
/// cannot follow the independent ones (a dead-centre or toggle position), and G does not exist.
pub const SINGULAR_RATIO: f64 = 1e-9;

/// A revolute loop joint: point `at[0]` of body `bodies[0]` and point `at[1]` of body `bodies[1]` (each
/// in its body's frame, m) are pinned together and turn freely about each other.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopJoint {
    /// Unique name, for messages.
    pub name: String,
    /// The two bodies' indices in the tree (1..=n).
    pub bodies: [usize; 2],
    /// The pinned point in each body's frame (m).
    pub at: [[f64; 2]; 2],
}

/// A planar robot with kinematic loops: its spanning tree, the loop joints, and which tree joints the
/// loops move (see the module docs).
#[derive(Clone, Debug)]
pub struct LoopModel {
    /// The spanning tree.
    pub tree: Model,
    /// The loop joints.
    pub loops: Vec<LoopJoint>,
    /// Tree joint numbers (1-based, ascending) of the independent coordinates y1..ym; `independent[0]`
    /// is joint 1.
    pub independent: Vec<usize>,
    /// Tree joint numbers (ascending) of the dependent joints, two per loop joint.
    pub dependent: Vec<usize>,
    /// For each loop joint and each of its two bodies, whether joint j (0..=n) is on the path from the
    /// ground to that body.
    on_path: Vec<[Vec<bool>; 2]>,
    /// The model's size (m): the largest distance given in it, at least 1.
    scale: f64,
}

/// Buffers for [`LoopModel::at`] (the tree's workspace and the loop quantities).
#[derive(Clone, Debug)]
pub struct LoopWorkspace {
    /// The tree's workspace at (q, q̇): kinematics, H, C and the composite inertias.
    pub tree: Workspace,
    /// The tree's joint positions q1..qn (the last closure found).
    pub q: Vec<f64>,
    /// The tree's joint velocities q̇ = G ẏ.
    pub qd: Vec<f64>,
    /// The constraint Jacobian K (2 per loop × n).
    pub K: DMatrix<f64>,
    /// The constraint's bias k = K̇ q̇ (m/s²).
    pub k: DVector<f64>,
    /// q̇ = G ẏ (n × m).
    pub G: DMatrix<f64>,
    /// q̈ = G ÿ + g (n).
    pub g: DVector<f64>,
    /// The loop-closed inertia matrix Gᵀ H G over y1..ym (m × m).
    pub H: DMatrix<f64>,
    /// The loop-closed bias Gᵀ (C + H g) over y1..ym (N m).
    pub C: DVector<f64>,
    /// Rows 0 and 1 of H times G, column j as the force Σ_i F_i G_ij (index 0 is joint 0), for the
    /// balance model ([`Balance::update_loops`]).
    pub F: Vec<Force>,
    /// The bias of the fictitious joint 0 (the horizontal ground force at q̈ = 0, N), C_0 + H_0· g:
    /// with row 0 of H_y (`s_0ᵀ F`) the horizontal row of the loop-closed equation of motion, which
    /// Eq 49 ([`LoopModel::eq49`]) reads.
    pub C0: f64,
    /// Bias accelerations of the bodies (q̈ = 0), world coordinates.
    bias: Vec<Motion>,
}

impl LoopModel {
    /// A loop model from its spanning tree, its loop joints and the tree joints they move. Checks that
    /// the loops pin two different bodies of the tree (neither the ground: a second support point is no
    /// loop of this model), that the dependent joints are two per loop and not joint 1, and that the
    /// loops close at q = 0 with a Jacobian that lets the dependent joints follow.
    pub fn new(tree: Model, loops: Vec<LoopJoint>, dependent: Vec<usize>) -> Result<LoopModel> {
        let n = tree.dof();
        let source = tree.source.clone();
        let bad = |reason: String| Error::InvalidModel {
            source_name: source.clone(),
            reason,
        };
        if loops.is_empty() {
            return Err(bad("a loop model needs at least one [[loop]] joint".into()));
        }
        for (k, l) in loops.iter().enumerate() {
            if loops[..k].iter().any(|o| o.name == l.name) {
                return Err(bad(format!(
                    "loop {:?}: two loop joints have this name",
                    l.name
                )));
            }
            for &b in &l.bodies {
                if b == 0 || b > n {
                    return Err(bad(format!(
                        "loop {:?}: body {b} is not a body of the tree (1..={n}); a loop to the ground \
                         would be a second support point, which this model does not have",
                        l.name
                    )));
                }
            }
            if l.bodies[0] == l.bodies[1] {
                return Err(bad(format!(
                    "loop {:?}: both ends are on body {:?}; a loop joint pins two different bodies",
                    l.name, tree.names[l.bodies[0]]
                )));
            }
            for p in l.at.iter().flatten() {
                if !p.is_finite() || p.abs() > crate::model::MAX_LENGTH {
                    return Err(bad(format!(
                        "loop {:?}: `at` has {p}, expected finite coordinates within ±{} m",
                        l.name,
                        crate::model::MAX_LENGTH
                    )));
                }
            }
        }
        let mut dependent = dependent;
        dependent.sort_unstable();
        dependent.dedup();
        if let Some(&j) = dependent.iter().find(|&&j| j < 2 || j > n) {
            return Err(bad(format!(
                "joint {j} cannot be passive: joint 1 is the support (an independent coordinate) and \
                 the tree has joints 1..={n}"
            )));
        }
        if dependent.len() != 2 * loops.len() {
            let names: Vec<&str> = dependent.iter().map(|&j| tree.names[j].as_str()).collect();
            return Err(bad(format!(
                "{} loop joint(s) fix {} coordinates, so exactly {} bodies must be `passive = true` \
                 (their joints move with the loops); found {}: [{}]",
                loops.len(),
                2 * loops.len(),
                2 * loops.len(),
                dependent.len(),
                names.join(", ")
            )));
        }
        let independent: Vec<usize> = (1..=n).filter(|j| !dependent.contains(j)).collect();
        if independent.len() < 2 {
            return Err(bad(
                "no actuated joint is left: every joint but joint 1 is passive".into(),
            ));
        }
        let path = |b: usize| {
            let mut on = vec![false; n + 1];
            let mut i = b;
            while i != 0 {
                on[i] = true;
                i = tree.parent[i];
            }
            on[0] = true;
            on
        };
        let on_path = loops
            .iter()
            .map(|l| [path(l.bodies[0]), path(l.bodies[1])])
            .collect();
        let mut scale = 1.0f64;
        for i in 1..=n {
            for p in [tree.at[i], tree.com[i], tree.tip[i]] {
                scale = scale.max(p[0].hypot(p[1]));
            }
        }
        for l in &loops {
            for p in l.at {
                scale = scale.max(p[0].hypot(p[1]));
            }
        }
        let lm = LoopModel {
            tree,
            loops,
            independent,
            dependent,
            on_path,
            scale,
        };
        // assembled at q = 0, with a Jacobian that lets the dependent joints follow
        let mut lws = LoopWorkspace::new(&lm);
        let open = lm.closure(&mut lws);
        if open.1 > CLOSURE_TOL * lm.scale {
            return Err(bad(format!(
                "loop {:?} is open by {:.3e} m at q = 0; tiptoe takes q = 0 as the assembled mechanism, \
                 so put the two points of each loop joint at the same place there",
                lm.loops[open.0].name, open.1
            )));
        }
        lm.jacobian(&mut lws);
        lm.check_follow(&lws, "q = 0")?;
        Ok(lm)
    }

    /// The number m of independent coordinates (joint 1 and the actuated joints).
    pub fn dof(&self) -> usize {
        self.independent.len()
    }

    /// A balance motion over the actuated joints y2..ym (W has m - 1 weights).
    pub fn balance_motion(&self, W: &[f64]) -> Result<BalanceMotion> {
        BalanceMotion::over(self.dof(), &self.tree.source, &self.tree.name, W)
    }

    /// The default balance motion: y2 = the first actuated independent coordinate, y3 = the others
    /// (as [`BalanceMotion::default_for`] a tree).
    pub fn default_motion(&self) -> Result<BalanceMotion> {
        BalanceMotion::default_over(self.dof(), &self.tree.source, &self.tree.name)
    }

    /// The names of the independent coordinates' bodies, y1..ym.
    pub fn independent_names(&self) -> Vec<&str> {
        self.independent
            .iter()
            .map(|&j| self.tree.names[j].as_str())
            .collect()
    }

    /// The loop-closed dynamics at (y, ẏ): closes the loops by Newton's method from the last closure in
    /// `lws` (or q = 0), then fills `lws` (q, q̇, K, k, G, g, H, C, F and the tree's workspace). Errors
    /// where the loops cannot close at y or the dependent joints cannot follow (a singular K_z); the
    /// last closure is then left in `lws.q`, to start the next call from.
    pub fn at(&self, lws: &mut LoopWorkspace, y: &[f64], yd: &[f64]) -> Result<()> {
        self.check("LoopModel::at", y, yd)?;
        let last = lws.q.clone();
        for (&j, &v) in self.independent.iter().zip(y) {
            lws.q[j - 1] = v;
        }
        let closed = self.newton(lws, y).and_then(|()| self.fill(lws, yd));
        if closed.is_err() {
            lws.q.copy_from_slice(&last);
        }
        closed
    }

    /// As [`LoopModel::at`], walking from q = 0 to y in steps of at most 0.05 rad (or m) per
    /// coordinate, so that the closure found is on the branch of q = 0.
    pub fn assemble(&self, lws: &mut LoopWorkspace, y: &[f64], yd: &[f64]) -> Result<()> {
        self.check("LoopModel::assemble", y, yd)?;
        lws.q.iter_mut().for_each(|q| *q = 0.0);
        let largest = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let steps = ((largest / 0.05).ceil() as usize).clamp(1, 100_000);
        let mut ys = vec![0.0; y.len()];
        for s in 1..=steps {
            let f = s as f64 / steps as f64;
            for (yi, &v) in ys.iter_mut().zip(y) {
                *yi = if s == steps { v } else { v * f };
            }
            for (&j, &v) in self.independent.iter().zip(&ys) {
                lws.q[j - 1] = v;
            }
            if let Err(e) = self.newton(lws, &ys) {
                let reached: Vec<f64> = y
                    .iter()
                    .map(|v| v * (s - 1) as f64 / steps as f64)
                    .collect();
                let why = match e {
                    Error::InvalidState { reason, .. } => reason,
                    other => other.to_string(),
                };
                return Err(self.state_error(
                    y,
                    format!(
                        "out of reach of the mechanism assembled at q = 0: walking there in a straight \
                         line, the loops close at y = {reached:?} but not at y = {ys:?}: {why}"
                    ),
                ));
            }
        }
        self.fill(lws, yd)
    }

    /// The y1 (= q1) that puts the CoM straight above the support point for the given y2..ym (`y[0]`
    /// is ignored): turning the whole robot about the support moves no loop, so the loops are closed
    /// at y1 = 0 ([`LoopModel::assemble`], which leaves that closure in `lws`) and the tree's
    /// [`balanced_q1`](crate::balanced_q1) is taken there.
    pub fn balanced_y1(&self, lws: &mut LoopWorkspace, y: &[f64]) -> Result<f64> {
        let mut y0 = y.to_vec();
        if let Some(first) = y0.first_mut() {
            *first = 0.0;
        }
        self.assemble(lws, &y0, &vec![0.0; y0.len()])?;
        crate::balance::balanced_q1(&self.tree, &mut lws.tree, &lws.q)
    }

    /// A new workspace holding the mechanism closed at (y, ẏ) from q = 0 ([`LoopModel::assemble`]),
    /// with y1 first replaced by [`LoopModel::balanced_y1`] when `balanced`; and the y it holds,
    /// and that y1 when it was chosen. What `tiptoe inspect` and Python's `LoopModel.inspect` start
    /// from.
    pub fn closed_at(
        &self,
        y: &[f64],
        yd: &[f64],
        balanced: bool,
    ) -> Result<(LoopWorkspace, Vec<f64>, Option<f64>)> {
        let mut lws = LoopWorkspace::new(self);
        let mut y = y.to_vec();
        let mut chosen = None;
        if balanced {
            let y1 = self.balanced_y1(&mut lws, &y)?;
            y[0] = y1;
            chosen = Some(y1);
        }
        self.assemble(&mut lws, &y, yd)?;
        Ok((lws, y, chosen))
    }

    /// The tree's mass, CoM, momenta and energies at the state of the last [`LoopModel::at`].
    pub fn summary(&self, lws: &LoopWorkspace) -> Summary {
        summary(&self.tree, &lws.tree)
    }

    /// Forward dynamics ÿ = H_y⁻¹ (τ_y - C_y) at the state of the last [`LoopModel::at`], with `tau` the
    /// motors' torques on y2..ym (m - 1 entries; y1 is the passive support). Errors where H_y is not
    /// positive definite.
    pub fn forward_dynamics(&self, lws: &LoopWorkspace, tau: &[f64]) -> Result<DVector<f64>> {
        let m = self.dof();
        if tau.len() != m - 1 {
            return Err(Error::InvalidState {
                what: "tau".into(),
                reason: format!("has {} entries, expected {} (y2..y{m})", tau.len(), m - 1),
            });
        }
        let mut rhs = -lws.C.clone();
        for (r, t) in rhs.iter_mut().skip(1).zip(tau) {
            *r += t;
        }
        let chol = lws
            .H
            .clone()
            .cholesky()
            .ok_or_else(|| Error::InvalidState {
                what: "loop-closed inertia matrix".into(),
                reason: "Gᵀ H G is not positive definite at this configuration".into(),
            })?;
        Ok(chol.solve(&rhs))
    }

    /// Eq 49 on the loop-closed equation of motion: ÿ1 and ÿ2 from its rows 0 and 1 for the
    /// [`Demand`] (L⃛ and ÿ3; τ0 = -L⃛/g, τ1 = 0), then the motors' torques τ2..τm into `tau`
    /// (N m or N) as rows 2..m of H_y ÿ + C_y. Call after [`LoopModel::at`] and
    /// [`Balance::update_loops`] at the same state with `motion`, with `b.D ≠ 0` (otherwise the
    /// accelerations are not finite). `ydd` receives ÿ1..ÿm, the accelerations the law plans.
    /// The same equations as [`crate::balance_torques::eq49`] on a tree's whole H.
    #[allow(clippy::too_many_arguments)]
    pub fn eq49(
        &self,
        lws: &LoopWorkspace,
        motion: &BalanceMotion,
        b: &Balance,
        demand: &Demand,
        ydd: &mut [f64],
        tau: &mut [f64],
    ) -> Result<Eq49> {
        let m = self.dof();
        if ydd.len() != m || tau.len() != m - 1 || demand.y3dd.len() != motion.n3() {
            return Err(Error::InvalidState {
                what: "LoopModel::eq49".into(),
                reason: format!(
                    "ÿ has {}, τ {} and ÿ3 {} entries; expected {m}, {} and {} for this loop model \
                     and motion",
                    ydd.len(),
                    tau.len(),
                    demand.y3dd.len(),
                    m - 1,
                    motion.n3()
                ),
            });
        }
        let Demand { Lddd, y3dd } = *demand;
        // [H01 H02; H11 H12] [ÿ1; ÿ2] = [-L⃛/g - C0 - H03 ÿ3; -C1 - H13 ÿ3] (Cramer, det D)
        let (mut r0, mut r1) = (-Lddd / self.tree.gravity - lws.C0, -lws.C[0]);
        for ((h03, h13), y3dd) in b.H03.iter().zip(&b.H13).zip(y3dd) {
            r0 -= h03 * y3dd;
            r1 -= h13 * y3dd;
        }
        let y1dd = (r0 * b.H12 - b.H02 * r1) / b.D;
        let y2dd = (b.H01 * r1 - b.H11 * r0) / b.D;
        ydd[0] = y1dd;
        motion.qa_from_y2_y3(y2dd, y3dd, &mut ydd[1..]);
        for (k, t) in tau.iter_mut().enumerate() {
            let mut v = lws.C[k + 1];
            for (j, a) in ydd.iter().enumerate() {
                v += lws.H[(k + 1, j)] * a;
            }
            *t = v;
        }
        Ok(Eq49 { q1dd: y1dd, y2dd })
    }

    fn check(&self, function: &str, y: &[f64], yd: &[f64]) -> Result<()> {
        let m = self.dof();
        for (what, v) in [("y", y), ("yd", yd)] {
            if v.len() != m {
                return Err(Error::InvalidState {
                    what: format!("{function}: {what}"),
                    reason: format!(
                        "has {} entries, expected {m} (the independent joints {})",
                        v.len(),
                        self.independent_names().join(", ")
                    ),
                });
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(Error::InvalidState {
                    what: format!("{function}: {what}"),
                    reason: format!(
                        "entry {} ({}) is {}",
                        i + 1,
                        self.independent_names()[i],
                        v[i]
                    ),
                });
            }
        }
        Ok(())
    }

    /// Newton's method on φ(y, z) = 0 for the dependent joints z, from `lws.q`: on until a step no
    /// longer shrinks the closure error, so that the loops close to rounding, not just to
    /// [`CLOSURE_TOL`] (which the result must meet).
    fn newton(&self, lws: &mut LoopWorkspace, y: &[f64]) -> Result<()> {
        let tol = CLOSURE_TOL * self.scale;
        let mut open = self.closure(lws);
        for _ in 0..MAX_NEWTON {
            if open.1 == 0.0 {
                break;
            }
            self.jacobian(lws);
            let Kz = self.columns(&lws.K, &self.dependent);
            let phi = self.residual(lws);
            // LU, not an iterative factorisation, so that no input can keep it from ending
            let dz = Kz.lu().solve(&phi).ok_or_else(|| self.singular(y))?;
            if dz.iter().any(|v| !v.is_finite()) {
                return Err(self.singular(y));
            }
            let before: Vec<f64> = self.dependent.iter().map(|&j| lws.q[j - 1]).collect();
            for (&j, d) in self.dependent.iter().zip(dz.iter()) {
                lws.q[j - 1] -= d;
            }
            let next = self.closure(lws);
            if open.1 <= tol && (next.1 >= open.1 || next.1.is_nan()) {
                // at rounding: keep the better of the last two
                for (&j, b) in self.dependent.iter().zip(before) {
                    lws.q[j - 1] = b;
                }
                self.closure(lws);
                break;
            }
            open = next;
        }
        if open.1 <= tol {
            return Ok(());
        }
        Err(self.state_error(
            y,
            format!(
                "the loops do not close: after {MAX_NEWTON} Newton steps loop {:?} is still open by \
                 {:.3e} m (y is out of the mechanism's reach, or far from the last closure: \
                 LoopModel::assemble walks there from q = 0)",
                self.loops[open.0].name, open.1
            ),
        ))
    }

    /// Kinematics at `lws.q`; returns the loop with the largest closure error and that error (m).
    fn closure(&self, lws: &mut LoopWorkspace) -> (usize, f64) {
        position_kinematics(&self.tree, &mut lws.tree, &lws.q);
        let mut worst = (0, 0.0f64);
        for (k, l) in self.loops.iter().enumerate() {
            let [a, b] = self.ends(&lws.tree, l);
            let e = (a[0] - b[0]).hypot(a[1] - b[1]);
            if e > worst.1 || e.is_nan() {
                worst = (k, e);
            }
        }
        worst
    }

    fn ends(&self, ws: &Workspace, l: &LoopJoint) -> [[f64; 2]; 2] {
        [
            point_world(ws, l.bodies[0], l.at[0]),
            point_world(ws, l.bodies[1], l.at[1]),
        ]
    }

    /// φ = x_a - x_b, two rows per loop.
    fn residual(&self, lws: &LoopWorkspace) -> DVector<f64> {
        let mut phi = DVector::zeros(2 * self.loops.len());
        for (k, l) in self.loops.iter().enumerate() {
            let [a, b] = self.ends(&lws.tree, l);
            phi[2 * k] = a[0] - b[0];
            phi[2 * k + 1] = a[1] - b[1];
        }
        phi
    }

    /// K (into `lws.K`): column j of loop k's rows is the velocity of x_a minus that of x_b per unit
    /// q̇_j, `(s_x - s_ω p_y, s_y + s_ω p_x)` for each end on whose path joint j is.
    fn jacobian(&self, lws: &mut LoopWorkspace) {
        let n = self.tree.dof();
        lws.K.fill(0.0);
        for (k, l) in self.loops.iter().enumerate() {
            let ends = self.ends(&lws.tree, l);
            for (side, (p, sign)) in ends.iter().zip([1.0, -1.0]).enumerate() {
                for j in 1..=n {
                    if self.on_path[k][side][j] {
                        let [sw, sx, sy] = lws.tree.S[j].0;
                        lws.K[(2 * k, j - 1)] += sign * (sx - sw * p[1]);
                        lws.K[(2 * k + 1, j - 1)] += sign * (sy + sw * p[0]);
                    }
                }
            }
        }
    }

    fn columns(&self, K: &DMatrix<f64>, joints: &[usize]) -> DMatrix<f64> {
        DMatrix::from_fn(K.nrows(), joints.len(), |r, c| K[(r, joints[c] - 1)])
    }

    fn check_follow(&self, lws: &LoopWorkspace, at: &str) -> Result<()> {
        let Kz = self.columns(&lws.K, &self.dependent);
        if Kz.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidState {
                what: format!("{}: loop closure at {at}", self.tree.source),
                reason: "the loops' Jacobian is not finite".into(),
            });
        }
        let sv = Kz.singular_values();
        let (lo, hi) = (sv.min(), sv.max());
        if lo <= SINGULAR_RATIO * hi || lo.is_nan() || hi.is_nan() {
            return Err(Error::InvalidState {
                what: format!("{}: loop closure at {at}", self.tree.source),
                reason: format!(
                    "the passive joints [{}] cannot follow the others here: the loops' Jacobian for them \
                     is singular (smallest singular value {lo:.3e} of {hi:.3e}), a dead-centre or toggle \
                     position",
                    self.dependent.iter().map(|&j| self.tree.names[j].as_str()).collect::<Vec<_>>().join(", ")
                ),
            });
        }
        Ok(())
    }

    fn singular(&self, y: &[f64]) -> Error {
        self.state_error(
            y,
            "the loops' Jacobian for the passive joints is singular (a dead-centre or toggle position)"
                .into(),
        )
    }

    fn state_error(&self, y: &[f64], reason: String) -> Error {
        Error::InvalidState {
            what: format!("{}: loop closure at y = {y:?}", self.tree.source),
            reason,
        }
    }

    /// Everything after the closure: K, G, q̇, the bias k and g, the tree's H and C, and the loop-closed
    /// H_y, C_y and F.
    fn fill(&self, lws: &mut LoopWorkspace, yd: &[f64]) -> Result<()> {
        let n = self.tree.dof();
        let m = self.dof();
        self.jacobian(lws);
        let y: Vec<f64> = self.independent.iter().map(|&j| lws.q[j - 1]).collect();
        self.check_follow(lws, &format!("y = {y:?}"))?;
        let Kz = self.columns(&lws.K, &self.dependent);
        let Ky = self.columns(&lws.K, &self.independent);
        let lu = Kz.lu();
        let follow = lu.solve(&Ky).ok_or_else(|| self.singular(&y))?;
        lws.G.fill(0.0);
        for (c, &j) in self.independent.iter().enumerate() {
            lws.G[(j - 1, c)] = 1.0;
        }
        for (r, &j) in self.dependent.iter().enumerate() {
            for c in 0..m {
                lws.G[(j - 1, c)] = -follow[(r, c)] + 0.0;
            }
        }
        let qd = &lws.G * DVector::from_column_slice(yd);
        lws.qd.copy_from_slice(qd.as_slice());
        // velocities and the bodies' bias accelerations a_i = a_λ(i) + v_i × s_i q̇_i (q̈ = 0)
        velocity_kinematics(&self.tree, &mut lws.tree, &lws.qd);
        lws.bias[0] = Motion::ZERO;
        for i in 1..=n {
            let v = lws.tree.v[i];
            lws.bias[i] =
                lws.bias[self.tree.parent[i]] + v.cross_motion(lws.tree.S[i]) * lws.qd[i - 1];
        }
        // k = K̇ q̇: each end's acceleration at q̈ = 0, (a_x - α p_y, a_y + α p_x) + ω × ṗ
        for (k, l) in self.loops.iter().enumerate() {
            let mut acc = [0.0; 2];
            for (side, sign) in [(0, 1.0), (1, -1.0)] {
                let p = point_world(&lws.tree, l.bodies[side], l.at[side]);
                let [w, vx, vy] = lws.tree.v[l.bodies[side]].0;
                let [al, ax, ay] = lws.bias[l.bodies[side]].0;
                let pd = [vx - w * p[1], vy + w * p[0]];
                acc[0] += sign * (ax - al * p[1] - w * pd[1]);
                acc[1] += sign * (ay + al * p[0] + w * pd[0]);
            }
            lws.k[2 * k] = acc[0];
            lws.k[2 * k + 1] = acc[1];
        }
        let gz = lu.solve(&lws.k).ok_or_else(|| self.singular(&y))?;
        lws.g.fill(0.0);
        for (r, &j) in self.dependent.iter().enumerate() {
            lws.g[j - 1] = -gz[r] + 0.0;
        }
        // the tree's H and C at (q, q̇), then Gᵀ H G and Gᵀ (C + H g) without joint 0
        let (q, qdv) = (lws.q.clone(), lws.qd.clone());
        h_and_c(&self.tree, &mut lws.tree, &q, &qdv);
        let H = lws.tree.H.view((1, 1), (n, n));
        let C = lws.tree.C.rows(1, n);
        lws.H = lws.G.transpose() * H * &lws.G;
        // symmetric by construction; the two triangles may differ in rounding
        for r in 0..m {
            for c in 0..r {
                let s = 0.5 * (lws.H[(r, c)] + lws.H[(c, r)]);
                lws.H[(r, c)] = s;
                lws.H[(c, r)] = s;
            }
        }
        lws.C = lws.G.transpose() * (C + H * &lws.g);
        lws.C0 = lws.tree.C[0] + (lws.tree.H.view((0, 1), (1, n)) * &lws.g)[0];
        // F_y (joint 0 and the columns of G): momentum per unit ẏ_j
        lws.F[0] = lws.tree.F[0];
        for c in 0..m {
            let mut f = Force::default();
            for i in 1..=n {
                let w = lws.G[(i - 1, c)];
                if w != 0.0 {
                    f += lws.tree.F[i] * w;
                }
            }
            lws.F[c + 1] = f;
        }
        Ok(())
    }
}

/// The keys of a `[[loop]]` table.
const LOOP_KEYS: &[&str] = &["name", "bodies", "at"];

impl LoopModel {
    /// Read a model file with `[[loop]]` joints (`.json` as JSON, anything else as TOML):
    ///
    /// ```toml
    /// [[body]]              # the spanning tree, as in any model file, and:
    /// passive = true        # this body's joint is moved by the loops (two per loop joint)
    ///
    /// [[loop]]
    /// name = "pin"
    /// bodies = ["coupler", "rocker"]    # two bodies of the tree (not the ground)
    /// at = [[0.3, 0.0], [0.0, 0.4]]     # the pinned point in each body's frame (m)
    /// ```
    pub fn from_file(path: impl AsRef<Path>) -> Result<LoopModel> {
        let (value, source) = read_value(path.as_ref())?;
        LoopModel::from_value(value, &source)
    }

    /// Parse a TOML loop model; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<LoopModel> {
        LoopModel::from_value(toml_value(text, source)?, source)
    }

    /// Parse a JSON loop model (the TOML schema in JSON); `source` names it in errors.
    pub fn from_json_str(text: &str, source: &str) -> Result<LoopModel> {
        LoopModel::from_value(json_value(text, source)?, source)
    }

    /// Whether a model file's text (JSON if `json`, else TOML) has `[[loop]]` joints; false for text
    /// that does not parse (the tree's reader then says why).
    pub fn text_has_loops(text: &str, json: bool) -> bool {
        let value = if json {
            json_value(text, "")
        } else {
            toml_value(text, "")
        };
        value.is_ok_and(|v| v.get("loop").is_some())
    }

    /// The model as a model file (TOML) that reads back to the same loop model.
    pub fn to_toml_string(&self) -> String {
        let mut s = self.tree.to_toml_string();
        // `passive` goes into the body tables, which end at the next table header
        let mut out = String::new();
        let mut body = 0;
        for (k, part) in s.split("\n[[body]]\n").enumerate() {
            if k > 0 {
                body += 1;
                out.push_str("\n[[body]]\n");
                if self.dependent.contains(&body) {
                    out.push_str("passive = true\n");
                }
            }
            out.push_str(part);
        }
        s = out;
        for l in &self.loops {
            let [a, b] = l.at;
            s.push_str(&format!(
                "\n[[loop]]\nname = {:?}\nbodies = [{:?}, {:?}]\nat = [[{:?}, {:?}], [{:?}, {:?}]]\n",
                l.name,
                self.tree.names[l.bodies[0]],
                self.tree.names[l.bodies[1]],
                a[0],
                a[1],
                b[0],
                b[1]
            ));
        }
        s
    }

    fn from_value(mut v: Value, source: &str) -> Result<LoopModel> {
        let syntax = |location: String, reason: String| Error::Syntax {
            source_name: source.to_string(),
            location,
            reason,
        };
        let Some(top) = v.as_object_mut() else {
            return Err(syntax(
                String::new(),
                "the model must be a table of keys".into(),
            ));
        };
        let loops_v = top.remove("loop");
        let mut passive = Vec::new();
        if let Some(Value::Array(bodies)) = top.get_mut("body") {
            for (k, b) in bodies.iter_mut().enumerate() {
                let Some(o) = b.as_object_mut() else { continue };
                match o.remove("passive") {
                    None | Some(Value::Bool(false)) => {}
                    Some(Value::Bool(true)) => passive.push(k + 1),
                    Some(other) => {
                        return Err(Error::InvalidBody {
                            source_name: source.to_string(),
                            index: k + 1,
                            body: o.get("name").and_then(|n| n.as_str()).unwrap_or("").into(),
                            field: "passive".into(),
                            reason: format!("must be true or false, got {other}"),
                        })
                    }
                }
            }
        }
        let tree = from_value(&v, source)?;
        let items = match loops_v {
            Some(Value::Array(a)) => a,
            None => {
                return Err(syntax(
                    String::new(),
                    "no [[loop]] joints: a mechanism without loops is a kinematic tree, which \
                     tiptoe_core::Model reads (and `tiptoe run` simulates)"
                        .into(),
                ))
            }
            Some(_) => {
                return Err(syntax(
                    String::new(),
                    "`loop` must be an array of tables ([[loop]])".into(),
                ))
            }
        };
        let mut loops = Vec::with_capacity(items.len());
        for (k, item) in items.iter().enumerate() {
            let name = item
                .get("name")
                .and_then(|n| n.as_str())
                .map(str::to_string)
                .unwrap_or_else(|| format!("loop {}", k + 1));
            let location = format!("loop {} ({name:?}): ", k + 1);
            let bad = |field: &str, reason: String| {
                syntax(format!("{location}field `{field}`: "), reason)
            };
            let obj = item
                .as_object()
                .ok_or_else(|| syntax(location.clone(), "each loop must be a table".into()))?;
            for key in obj.keys() {
                if !LOOP_KEYS.contains(&key.as_str()) {
                    return Err(syntax(location.clone(), unknown_key(key, LOOP_KEYS)));
                }
            }
            if let Some(n) = obj.get("name") {
                if !n.is_string() {
                    return Err(bad("name", format!("must be a string, got {n}")));
                }
            }
            let bodies = match obj.get("bodies") {
                Some(Value::Array(a)) if a.len() == 2 => {
                    let mut out = [0; 2];
                    for (o, b) in out.iter_mut().zip(a) {
                        let b = b.as_str().ok_or_else(|| {
                            bad("bodies", format!("must name two bodies, got {b}"))
                        })?;
                        *o = (1..=tree.dof()).find(|&i| tree.names[i] == b).ok_or_else(|| {
                            let why = if b == crate::model::GROUND {
                                "a loop to the ground would be a second support point, which this \
                                 model does not have"
                                    .to_string()
                            } else {
                                format!("the bodies are: {}", tree.names[1..].join(", "))
                            };
                            bad("bodies", format!("no body {b:?}: {why}"))
                        })?;
                    }
                    out
                }
                None => return Err(bad("bodies", "is required".into())),
                Some(other) => {
                    return Err(bad(
                        "bodies",
                        format!("must name two bodies, [\"a\", \"b\"], got {other}"),
                    ))
                }
            };
            let point = |p: &Value| -> Option<[f64; 2]> {
                match p {
                    Value::Array(xy) if xy.len() == 2 => Some([number(&xy[0])?, number(&xy[1])?]),
                    _ => None,
                }
            };
            let at = match obj.get("at") {
                Some(Value::Array(a)) if a.len() == 2 => match (point(&a[0]), point(&a[1])) {
                    (Some(p), Some(q)) => [p, q],
                    _ => {
                        return Err(bad(
                            "at",
                            format!(
                                "must be two points [[x, y], [x, y]] of numbers, got {}",
                                obj["at"]
                            ),
                        ))
                    }
                },
                None => {
                    return Err(bad(
                        "at",
                        "is required (the pinned point on each body)".into(),
                    ))
                }
                Some(other) => {
                    return Err(bad(
                        "at",
                        format!("must be two points [[x, y], [x, y]] of numbers, got {other}"),
                    ))
                }
            };
            loops.push(LoopJoint { name, bodies, at });
        }
        LoopModel::new(tree, loops, passive)
    }
}

impl LoopWorkspace {
    /// Buffers sized for `lm`, with q = 0 (the assembled configuration).
    pub fn new(lm: &LoopModel) -> LoopWorkspace {
        let n = lm.tree.dof();
        let m = lm.dof();
        let c = 2 * lm.loops.len();
        LoopWorkspace {
            tree: Workspace::new(&lm.tree),
            q: vec![0.0; n],
            qd: vec![0.0; n],
            K: DMatrix::zeros(c, n),
            k: DVector::zeros(c),
            G: DMatrix::zeros(n, m),
            g: DVector::zeros(n),
            H: DMatrix::zeros(m, m),
            C: DVector::zeros(m),
            F: vec![Force::default(); m + 1],
            C0: 0.0,
            bias: vec![Motion::ZERO; n + 1],
        }
    }

    /// The independent coordinates y1..ym of the last closure.
    pub fn y(&self, lm: &LoopModel) -> Vec<f64> {
        lm.independent.iter().map(|&j| self.q[j - 1]).collect()
    }
}

impl Balance {
    /// The balance model of a loop model at the state of the last [`LoopModel::at`]: rows 0 and 1 of
    /// the loop-closed H (`lws.F`), the tree's CoM, and ẏ; `motion` is over y2..ym
    /// ([`LoopModel::balance_motion`]). Errors as [`Balance::update`].
    pub fn update_loops(
        &mut self,
        lm: &LoopModel,
        lws: &LoopWorkspace,
        motion: &BalanceMotion,
        yd: &[f64],
    ) -> Result<()> {
        let m = lm.dof();
        if motion.W.len() != m - 1 || yd.len() != m || self.H03.len() != motion.n3() {
            return Err(Error::InvalidState {
                what: "Balance::update_loops".into(),
                reason: format!(
                    "the motion has {} weights, ẏ {} entries and the balance {} y3 entries; the loop \
                     model has {m} independent coordinates",
                    motion.W.len(),
                    yd.len(),
                    self.H03.len()
                ),
            });
        }
        let mc = crate::balance::mass_and_com(&lm.tree, &lws.tree);
        self.fill(
            lm.tree.gravity,
            mc,
            lws.tree.S[0],
            lws.tree.S[1],
            &lws.F,
            yd,
            motion,
        )
    }
}
