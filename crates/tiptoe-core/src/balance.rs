//! The balance model (paper §3 and §6): from the joint-space inertia matrix, the two gains Y1 and Y2 of
//! the plant `ẏ2 = Y1 L + Y2 L̈ - Y3 ẏ3` (Eqs 11-13, 45-47), the toppling time constant Tc (Eqs 17-20),
//! the linear velocity gain Gv (Eq 24) and the angular velocity gain (§5.5).
//!
//! ## The balance motion
//! The user chooses which motion of the actuated joints balances the robot (§6) as a **direction** W in the
//! space of q2..qn: moving y2 at unit speed with y3 still moves q2..qn at velocity W. The y3 motions are the
//! unit motions of the other actuated joints: all of q2..qn except the first joint with a non-zero weight in
//! W (the *pivot*). These directions are the columns of G (q̇_a = G ẏ), and y = G⁻¹ q_a: y2 = q_p / W_p and
//! y3_j = q_j - W_j y2. For the triple pendulum with W = (1, -1) that gives y2 = q2 and y3 = q2 + q3.
//! D, Y1, Y2 and Gv(y2) depend on W alone, and Gv is linear in W.
#![allow(non_snake_case)]

use crate::error::{Error, Result, Unbalanceable};
use crate::kinematics::support_point;
use crate::model::Model;
use crate::spatial::{Force, Motion};
use crate::workspace::Workspace;
use serde::Serialize;

/// The balance coordinate y2 as a direction W over q2..qn, and the y3 coordinates it leaves (see module
/// docs). Defines the matrix G of Eq 50.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BalanceMotion {
    /// W: joint velocities q̇2..q̇n per unit ẏ2.
    pub W: Vec<f64>,
    /// Index into q2..qn (0-based) of the first joint with non-zero weight.
    pub pivot: usize,
    /// Joint numbers (2..=n) of the y3 coordinates, in order.
    pub y3_joints: Vec<usize>,
}

/// The range of the largest |weight| of a balance motion W: beyond it, D and Y1 (which scale with
/// W and 1/W) come close to underflow or overflow.
pub const W_RANGE: (f64, f64) = (1e-6, 1e6);

impl BalanceMotion {
    /// A balance motion over q2..qn. `W` must have n-1 finite entries, not all zero.
    pub fn new(model: &Model, W: &[f64]) -> Result<BalanceMotion> {
        BalanceMotion::over(model.dof(), &model.source, &model.name, W)
    }

    /// A balance motion over y2..yn of a robot of n coordinates (a tree's joints, or a loop model's
    /// independent coordinates); `source` and `name` name the model in errors.
    pub(crate) fn over(n: usize, source: &str, name: &str, W: &[f64]) -> Result<BalanceMotion> {
        if n < 2 {
            return Err(Error::Unbalanceable {
                cause: Unbalanceable::NoActuatedJoint {
                    source: source.to_string(),
                    model: name.to_string(),
                },
            });
        }
        if W.len() != n - 1 {
            return Err(Error::InvalidState {
                what: "balance motion W (--y2)".into(),
                reason: format!(
                    "has {} weights; the robot has {} actuated joints (q2..q{n})",
                    W.len(),
                    n - 1
                ),
            });
        }
        if W.iter().any(|w| !w.is_finite()) {
            return Err(Error::InvalidState {
                what: "balance motion W (--y2)".into(),
                reason: "weights must be finite".into(),
            });
        }
        let largest = W.iter().fold(0.0f64, |m, w| m.max(w.abs()));
        if largest != 0.0 && !(W_RANGE.0..=W_RANGE.1).contains(&largest) {
            return Err(Error::InvalidState {
                what: "balance motion W (--y2)".into(),
                reason: format!(
                    "the largest weight is {largest:e}; W is a direction whose scale is y2's unit, so \
                     tiptoe accepts a largest weight between {:e} and {:e} (e.g. 1 for y2 = q2)",
                    W_RANGE.0, W_RANGE.1
                ),
            });
        }
        let pivot = W
            .iter()
            .position(|&w| w != 0.0)
            .ok_or_else(|| Error::InvalidState {
                what: "balance motion W (--y2)".into(),
                reason: "all weights are zero: the motion moves nothing".into(),
            })?;
        let y3_joints = (0..n - 1).filter(|&k| k != pivot).map(|k| k + 2).collect();
        Ok(BalanceMotion {
            W: W.to_vec(),
            pivot,
            y3_joints,
        })
    }

    /// The default: y2 = q2, y3 = (q3, ..., qn).
    pub fn default_for(model: &Model) -> Result<BalanceMotion> {
        BalanceMotion::default_over(model.dof(), &model.source, &model.name)
    }

    /// [`BalanceMotion::default_for`] a robot of n coordinates (see [`BalanceMotion::over`]).
    pub(crate) fn default_over(n: usize, source: &str, name: &str) -> Result<BalanceMotion> {
        let mut w = vec![0.0; n.saturating_sub(1)];
        if let Some(first) = w.first_mut() {
            *first = 1.0;
        }
        BalanceMotion::over(n, source, name, &w)
    }

    /// Number of y3 coordinates (n - 2).
    pub fn n3(&self) -> usize {
        self.y3_joints.len()
    }

    /// y = G⁻¹ q_a: `y[0]` = y2, `y[1..]` = y3, from the actuated joint values `qa` = q2..qn.
    ///
    /// Panics if `qa` or `y` does not have n - 1 entries ([`crate::sizes`]).
    pub fn y_from_qa(&self, qa: &[f64], y: &mut [f64]) {
        self.check_lengths("y_from_qa", qa.len(), y.len());
        let y2 = qa[self.pivot] / self.W[self.pivot];
        y[0] = y2;
        for (k, &j) in self.y3_joints.iter().enumerate() {
            y[k + 1] = qa[j - 2] - self.W[j - 2] * y2;
        }
    }

    /// q_a = G y, the inverse of [`BalanceMotion::y_from_qa`]; works for velocities and accelerations too.
    ///
    /// Panics if `y` or `qa` does not have n - 1 entries ([`crate::sizes`]).
    pub fn qa_from_y(&self, y: &[f64], qa: &mut [f64]) {
        self.qa_from_y2_y3(y[0], &y[1..], qa);
    }

    /// q_a = G (y2, y3), with y2 and the y3 coordinates given apart (as Eq 49 finds ÿ2 for a given ÿ3).
    pub fn qa_from_y2_y3(&self, y2: f64, y3: &[f64], qa: &mut [f64]) {
        self.check_lengths("qa_from_y", qa.len(), 1 + y3.len());
        for (k, w) in self.W.iter().enumerate() {
            qa[k] = w * y2;
        }
        for (&j, y3) in self.y3_joints.iter().zip(y3) {
            qa[j - 2] += y3;
        }
    }
}

impl BalanceMotion {
    #[track_caller]
    fn check_lengths(&self, function: &str, qa: usize, y: usize) {
        let n1 = self.W.len();
        if qa != n1 || y != n1 {
            panic!(
                "BalanceMotion::{function}: arguments `qa` and `y` have lengths {qa} and {y}, expected \
                 {n1} (the motion's W has {n1} weights over q2..qn)"
            );
        }
    }
}

/// The balance model at one state. Entries `H0y`/`H1y` are rows 0 and 1 of H in y-coordinates (Eq 41).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Balance {
    /// Total mass m (kg).
    pub m: f64,
    /// Gravity g (m/s²).
    pub g: f64,
    /// CoM x relative to the support point (m).
    pub cx: f64,
    /// CoM y relative to the support point (m).
    pub cy: f64,
    /// Angular momentum about the support point (kg m²/s), Eq 42.
    pub L: f64,
    /// L̇ = -m g c_x (Eq 3), N m.
    pub Ld: f64,
    /// L̈ = -g p_0 (Eq 43), N m/s.
    pub Ldd: f64,
    /// H_01 = -m c_y (kg m).
    pub H01: f64,
    /// H_11 = I, the inertia about the support point (kg m²).
    pub H11: f64,
    /// H_02 in y-coordinates: Σ_k H_0k W_k.
    pub H02: f64,
    /// H_12 in y-coordinates: Σ_k H_1k W_k.
    pub H12: f64,
    /// H_03 (one entry per y3 coordinate).
    pub H03: Vec<f64>,
    /// H_13 (one entry per y3 coordinate).
    pub H13: Vec<f64>,
    /// D = H12 H01 - H11 H02 (Eq 13).
    pub D: f64,
    /// Y1 = H01 / D (Eq 12), 1/(kg m²) per rad.
    pub Y1: f64,
    /// Y2 = H11 / (g D) (Eq 12).
    pub Y2: f64,
    /// E = H13 H01 - H11 H03 (Eq 47).
    pub E: Vec<f64>,
    /// Y3 = E / D (Eq 46).
    pub Y3: Vec<f64>,
    /// Natural time constant of toppling, Tc² = -H11/(g H01) = I/(m g c_y) (Eqs 17, 19), s.
    pub Tc: f64,
    /// Linear velocity gain Gv = Δċ_x/Δẏ2 = -D/(m H11) (Eq 24), m/rad.
    pub Gv: f64,
    /// Angular velocity gain: change of the CoM's angular velocity about the support per change of ẏ2,
    /// both caused by an impulse on y2 with y3 held (§5.5; Δq̇1/Δq̇2 = -1/6 for the flywheel).
    pub angular_velocity_gain: f64,
}

/// Relative size below which D counts as zero: D is a difference of two products, each computed with
/// relative error ~ε, so |D| ≤ 1000 ε (|H12 H01| + |H11 H02|) is indistinguishable from rounding.
const D_ZERO: f64 = 1000.0 * f64::EPSILON;

impl Balance {
    /// Storage for a balance motion with `n3` y3 coordinates (allocates once; [`Balance::update`] does not).
    pub fn new(n3: usize) -> Balance {
        Balance {
            H03: vec![0.0; n3],
            H13: vec![0.0; n3],
            E: vec![0.0; n3],
            Y3: vec![0.0; n3],
            ..Default::default()
        }
    }

    /// The balance model of `model` at (q, q̇): H and C into `ws`, then [`Balance::update`]. Allocates the
    /// result (for design and analysis, not for a control tick).
    pub fn at(
        model: &Model,
        ws: &mut Workspace,
        motion: &BalanceMotion,
        q: &[f64],
        qd: &[f64],
    ) -> Result<Balance> {
        crate::sizes::try_h_and_c(model, ws, q, qd).map_err(|e| rename(e, "Balance::at"))?;
        let mut b = Balance::new(motion.n3());
        b.update(model, ws, motion, qd)?;
        Ok(b)
    }

    /// Compute the balance model from rows 0 and 1 of H (after [`crba`](crate::crba()),
    /// [`h_and_c`](crate::h_and_c) or [`momentum_rows`](crate::balance_torques::momentum_rows) at q) and
    /// the joint velocities. The rows are read as `H_0j = s_0ᵀ F_j`, `H_1j = s_1ᵀ F_j` from the CRBA's
    /// `ws.F` (the same products, bit for bit, that fill `ws.H`), so the whole H need not exist.
    /// Errors where the model does not exist: D = 0 (the motion does not move the CoM, so balancing is
    /// physically impossible, §3.2) or c_y ≤ 0 (Tc is not real: the robot is not above its support).
    /// The fields are filled as far as they are defined even when an error is returned.
    pub fn update(
        &mut self,
        model: &Model,
        ws: &Workspace,
        motion: &BalanceMotion,
        qd: &[f64],
    ) -> Result<()> {
        crate::sizes::workspace("Balance::update", model, ws)?;
        crate::sizes::motion("Balance::update", model, motion)?;
        crate::sizes::balance("Balance::update", motion, self)?;
        crate::sizes::joint_slice("Balance::update", "qd", model, qd.len())?;
        let n = model.dof();
        let mc = mass_and_com(model, ws);
        self.fill(
            model.gravity,
            mc,
            ws.S[0],
            ws.S[1],
            &ws.F[..n + 1],
            qd,
            motion,
        )
    }

    /// [`Balance::update`] from rows 0 and 1 of H as `H_rj = s_rᵀ F_j` (j = 0..=n, F's index 0 is joint
    /// 0), the mass and CoM (m, c_x, c_y) and the velocities `qd` (n entries): a tree's (`ws.F`), or a
    /// loop model's in its independent coordinates ([`Balance::update_loops`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn fill(
        &mut self,
        g: f64,
        (m, cx, cy): (f64, f64, f64),
        s0: Motion,
        s1: Motion,
        F: &[Force],
        qd: &[f64],
        motion: &BalanceMotion,
    ) -> Result<()> {
        let n = F.len() - 1;
        let H = |r: usize, j: usize| if r == 0 { s0.dot(F[j]) } else { s1.dot(F[j]) };
        self.m = m;
        self.g = g;
        self.cx = cx;
        self.cy = cy;
        // one pass over the rows for the momenta (L = H_1· q̇, p_0 = H_0· q̇) and for H02, H12 = H_0· W,
        // H_1· W (each sum in the order of j, as separate passes would add them)
        let (mut L, mut p0) = (0.0, 0.0);
        let (mut H02, mut H12) = (0.0, 0.0);
        let (qd, W) = (&qd[..n], &motion.W[..n - 1]);
        let (h01, h11) = (s0.dot(F[1]), s1.dot(F[1]));
        L += h11 * qd[0];
        p0 += h01 * qd[0];
        for j in 2..=n {
            let (h0, h1) = (s0.dot(F[j]), s1.dot(F[j]));
            L += h1 * qd[j - 1];
            p0 += h0 * qd[j - 1];
            H02 += h0 * W[j - 2];
            H12 += h1 * W[j - 2];
        }
        self.L = L;
        self.Ld = -m * g * self.cx;
        self.Ldd = -g * p0;
        self.H01 = h01;
        self.H11 = h11;
        self.H02 = H02;
        self.H12 = H12;
        let (D, Gv) = d_and_velocity_gain(self.H01, self.H11, H02, H12, m);
        self.D = D;
        let (H01, H11) = (self.H01, self.H11);
        for (((&j, h03), h13), e) in motion
            .y3_joints
            .iter()
            .zip(self.H03.iter_mut())
            .zip(self.H13.iter_mut())
            .zip(self.E.iter_mut())
        {
            (*h03, *h13) = (H(0, j), H(1, j));
            *e = *h13 * H01 - H11 * *h03;
        }
        self.Gv = Gv;
        self.angular_velocity_gain = self.angular_gain(F, motion);
        let scale = (H12 * self.H01).abs() + (self.H11 * H02).abs();
        // NaN (from a NaN state) counts as zero too
        if D.is_nan() || scale.is_nan() || D.abs() <= D_ZERO * scale {
            self.Y1 = f64::NAN;
            self.Y2 = f64::NAN;
            self.Tc = f64::NAN;
            return Err(Error::Unbalanceable {
                cause: Unbalanceable::NoHorizontalGain {
                    D,
                    W: motion.W.clone(),
                },
            });
        }
        self.Y1 = self.H01 / D;
        self.Y2 = self.H11 / (g * D);
        // one loop without bounds checks, which divides two at a time
        for (y3, e) in self.Y3.iter_mut().zip(&self.E) {
            *y3 = e / D;
        }
        let tc2 = -self.H11 / (g * self.H01);
        if !(self.cy > 0.0 && tc2 > 0.0) {
            self.Tc = f64::NAN;
            return Err(Error::Unbalanceable {
                cause: Unbalanceable::CoMNotAbove {
                    cy: self.cy,
                    Tc2: tc2,
                },
            });
        }
        self.Tc = tc2.sqrt();
        Ok(())
    }

    fn angular_gain(&self, F: &[Force], motion: &BalanceMotion) -> f64 {
        // impulse on y2 with joint 0 and y3 held: row 1 of Eq 22 gives Δq̇1 = -H12/H11 per unit Δẏ2.
        let dq1 = -self.H12 / self.H11;
        let mut px = F[1].0[1] * dq1;
        let mut py = F[1].0[2] * dq1;
        for (k, w) in motion.W.iter().enumerate() {
            px += F[k + 2].0[1] * w;
            py += F[k + 2].0[2] * w;
        }
        // ċ = p/m, and the angular velocity of c about the support point is (c_x ċ_y - c_y ċ_x)/|c|²:
        // one division (of a chain of three in a tick's balance model)
        let r2 = self.cx * self.cx + self.cy * self.cy;
        (self.cx * py - self.cy * px) / (self.m * r2)
    }
}

/// The robot's mass m (kg) and its CoM relative to the support point, c_x and c_y (m), from the
/// composite inertias in `ws` (after `composite_forces`, or any pass that computes them).
pub(crate) fn mass_and_com(model: &Model, ws: &Workspace) -> (f64, f64, f64) {
    let m = ws.IC[0].m;
    let sp = support_point(model);
    (m, ws.IC[0].h[0] / m - sp[0], ws.IC[0].h[1] / m - sp[1])
}

/// D = H12 H01 - H11 H02 (Eq 22's determinant) and Gv = -D/(m H11).
fn d_and_velocity_gain(H01: f64, H11: f64, H02: f64, H12: f64, m: f64) -> (f64, f64) {
    let D = H12 * H01 - H11 * H02;
    (D, -D / (m * H11))
}

/// What a robot's log shows of the balance model of `motion`, without the rest of
/// [`Balance::update`]: c_x and c_y (m, relative to the support point) and the velocity gain Gv
/// (m/s per unit ẏ2), bit for bit `update`'s (also where the model does not exist). Reads the
/// poses and composite inertias in `ws` (`position_kinematics`, then `composite_forces`). Panics if
/// `motion` or `ws` is of another model.
pub fn com_and_velocity_gain(
    model: &Model,
    ws: &Workspace,
    motion: &BalanceMotion,
) -> (f64, f64, f64) {
    let n = model.dof();
    let (m, cx, cy) = mass_and_com(model, ws);
    let (S, F, W) = (&ws.S[..n + 1], &ws.F[..n + 1], &motion.W[..n - 1]);
    let (H01, H11) = (S[0].dot(F[1]), S[1].dot(F[1]));
    // H02 and H12 summed in the order of j, as `update` sums them
    let (mut H02, mut H12) = (0.0, 0.0);
    for j in 2..=n {
        H02 += S[0].dot(F[j]) * W[j - 2];
        H12 += S[1].dot(F[j]) * W[j - 2];
    }
    let (_, Gv) = d_and_velocity_gain(H01, H11, H02, H12, m);
    (cx, cy, Gv)
}

/// The q1 that puts the CoM straight above the support point (c_x = 0, c_y > 0) for the given q2..qn.
/// Joint 1 turns the whole robot about the support point, so with c = (c_x, c_y) at q1 = 0 the answer is
/// atan2(c_x, c_y). `q[0]` is ignored.
///
/// Errors: `q` without n entries or a workspace of another model ([`Error::Size`]); the CoM at the
/// support point.
pub fn balanced_q1(model: &Model, ws: &mut Workspace, q: &[f64]) -> Result<f64> {
    crate::sizes::workspace("balanced_q1", model, ws)?;
    crate::sizes::joint_slice("balanced_q1", "q", model, q.len())?;
    let mut q0 = q.to_vec();
    q0[0] = 0.0;
    crate::kinematics::position_kinematics(model, ws, &q0);
    let (mut mx, mut my, mut m) = (0.0, 0.0, 0.0);
    for i in 1..=model.dof() {
        mx += ws.I[i].h[0];
        my += ws.I[i].h[1];
        m += ws.I[i].m;
    }
    let sp = support_point(model);
    let (cx, cy) = (mx / m - sp[0], my / m - sp[1]);
    if cx.hypot(cy) <= 1e-12 {
        return Err(Error::Unbalanceable {
            cause: Unbalanceable::CoMAtSupport,
        });
    }
    Ok(cx.atan2(cy))
}

/// The error of a checked call made on behalf of `function`, named after it.
fn rename(e: Error, function: &'static str) -> Error {
    match e {
        Error::Size {
            argument,
            expected,
            found,
            why,
            ..
        } => Error::Size {
            function,
            argument,
            expected,
            found,
            why,
        },
        other => other,
    }
}
