//! LQR balancing (kind `"lqr"`): the balancing half of Spong (1995), "The swing up control problem for
//! the acrobot" (IEEE Control Systems 15(1)), on any robot of tiptoe's, with its own model.
//!
//! ## The law
//! The state is x = (q1..qn, q̇1..q̇n) and the input τ2..τn. For a commanded configuration of the
//! actuated joints q_c = (q2c..qnc) the law regulates the robot to the balanced equilibrium of q_c:
//! x* = (q1*(q_c), q_c, q̇1*, q̇_c), where q1* puts the CoM above the support (c_x = 0) and
//! q̇1* = -Σ H0j q̇jc / H01 keeps c_x = 0 to first order while the command moves
//! ([`super::common::equilibrium`]); τ* holds the equilibrium against gravity. Then
//!
//! `τ = τ* - K(q2c) (x - x*)`,
//!
//! with `K = R⁻¹ Bᵀ P` from the continuous algebraic Riccati equation (CARE) of the linearisation
//! (A, B) at the equilibrium, for the cost `∫ (x - x*)ᵀ Q (x - x*) + (τ - τ*)ᵀ R (τ - τ*) dt`,
//! Q = diag(`q_weights`) (units 1/rad² and s²/rad²), R = diag(`r_weights`) (1/(N m)²).
//!
//! ## What is Spong's and what is ours
//! Spong designs one K at the upright equilibrium of the acrobot with Q = 1 (identity) and R = 1 and
//! switches to it when the swing-up brings the robot near that point; his balancing task has one target.
//! The race of Fig 12 commands a new q2, so here K is *scheduled* on the commanded q2: at construction
//! the CARE is solved at `schedule_points` balanced configurations evenly spread over the range the q2
//! command sweeps, and the output interpolates K linearly in q2c (the end points, e.g. the step's target,
//! are nodes, so there K is exact). The other commanded joints (q3..qn) enter x* but not the schedule
//! (their design values are their commands' initial values). The velocity feed-forward q̇* is ours too
//! (Spong's regulator has a fixed target): for a step it is zero.
//!
//! ## Linearisation
//! A and B are central differences of tiptoe's forward dynamics (joint 0 held, joint 1 passive) at
//! x*, τ*: `ẋ = (q̇, FD(q, q̇, (0, τ)))`, step 1e-6 in each coordinate (truncation ~1e-12, rounding
//! ~ε/1e-6 ≈ 2e-10 relative: far below the 1e-4 to which the gains are quoted).
//!
//! The CARE solver is [`crate::riccati::solve_care`] (matrix sign function and Newton–Kleinman on
//! nalgebra; its docs say why ours).
//!
//! ## Signals
//! `q1_eq` (rad): the balanced q1 of the commanded configuration; `tau2_eq` (N m): the holding torque
//! of joint 2 there.
#![allow(non_snake_case)]

use super::common::{check_input, check_output, command_range, equilibrium, next_breakpoint_after};
use super::{ControlFailure, ControlLaw, Sensed};
use crate::command::Command;
use crate::fd::forward_dynamics;
use crate::model::Model;
use crate::riccati::{solve_care, CareSolution};
use crate::workspace::Workspace;
use crate::{Error, Result};
use nalgebra::DMatrix;

/// The kind name of this law in scenarios.
pub const KIND: &str = "lqr";

/// How the LQR is designed.
#[derive(Clone, Debug, PartialEq)]
pub struct LqrSettings {
    /// Diagonal of Q over (q1..qn, q̇1..q̇n): 2n non-negative weights (1/rad², s²/rad²).
    pub q_weights: Vec<f64>,
    /// Diagonal of R over τ2..τn: n-1 positive weights (1/(N m)²).
    pub r_weights: Vec<f64>,
    /// Number of configurations over the q2 command's range at which the CARE is solved (≥ 2; a constant
    /// command needs one).
    pub schedule_points: usize,
}

impl LqrSettings {
    /// Spong's weights, Q = 1 and R = 1, for a robot of `n` joints, scheduled at 33 points.
    pub fn spong(n: usize) -> LqrSettings {
        LqrSettings {
            q_weights: vec![1.0; 2 * n],
            r_weights: vec![1.0; n.saturating_sub(1)],
            schedule_points: 33,
        }
    }
}

/// The linearisation `δẋ = A δx + B δτ` of the robot about (q, q̇, τ), with x = (q, q̇) (2n) and
/// τ = τ2..τn (n-1), by central differences of the forward dynamics (see the module docs).
pub fn linearise(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau_a: &[f64],
) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let n = model.dof();
    model.check_vector("linearisation q", q)?;
    model.check_vector("linearisation q̇", qd)?;
    if tau_a.len() != n - 1 {
        return Err(Error::InvalidState {
            what: "linearisation τ".into(),
            reason: format!("expected {} torques, got {}", n - 1, tau_a.len()),
        });
    }
    let h = 1e-6;
    let mut A = DMatrix::zeros(2 * n, 2 * n);
    let mut B = DMatrix::zeros(2 * n, n - 1);
    for i in 0..n {
        A[(i, n + i)] = 1.0;
    }
    let mut x = [q.to_vec(), qd.to_vec()].concat();
    let mut tau = [vec![0.0], tau_a.to_vec()].concat();
    let mut f = |x: &[f64], tau: &[f64], out: &mut Vec<f64>| -> Result<()> {
        let qdd = forward_dynamics(model, ws, &x[..n], &x[n..], tau)?;
        out.clear();
        out.extend_from_slice(qdd);
        Ok(())
    };
    let (mut fp, mut fm) = (Vec::new(), Vec::new());
    for j in 0..2 * n {
        let x0 = x[j];
        x[j] = x0 + h;
        f(&x, &tau, &mut fp)?;
        x[j] = x0 - h;
        f(&x, &tau, &mut fm)?;
        x[j] = x0;
        for i in 0..n {
            A[(n + i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    for j in 0..n - 1 {
        let t0 = tau[j + 1];
        tau[j + 1] = t0 + h;
        f(&x, &tau, &mut fp)?;
        tau[j + 1] = t0 - h;
        f(&x, &tau, &mut fm)?;
        tau[j + 1] = t0;
        for i in 0..n {
            B[(n + i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    Ok((A, B))
}

/// The LQR gains at the balanced equilibrium of the actuated configuration `qa` = q2..qn (at rest):
/// the linearisation there and the CARE's solution. Returns the balanced q (q1 filled in) too.
pub fn design_at(
    model: &Model,
    qa: &[f64],
    settings: &LqrSettings,
) -> Result<(Vec<f64>, CareSolution)> {
    let n = model.dof();
    if n < 2 {
        return Err(Error::Design {
            reason: format!(
                "LQR: the model {:?} has no actuated joint (only joint 1)",
                model.name
            ),
        });
    }
    if qa.len() != n - 1 {
        return Err(Error::InvalidState {
            what: "LQR design configuration".into(),
            reason: format!("expected q2..q{n} ({} values), got {}", n - 1, qa.len()),
        });
    }
    check_weights(n, settings)?;
    let mut ws = Workspace::new(model);
    let mut q = [vec![0.0], qa.to_vec()].concat();
    let mut qd = vec![0.0; n];
    let zeros = vec![0.0; n];
    let mut tau_eq = vec![0.0; n - 1];
    equilibrium(model, &mut ws, &mut q, &mut qd, &zeros, &mut tau_eq)?;
    let (A, B) = linearise(model, &mut ws, &q, &zeros, &tau_eq)?;
    let Q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&settings.q_weights));
    let R = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&settings.r_weights));
    let sol = solve_care(&A, &B, &Q, &R).map_err(|e| Error::Design {
        reason: format!("LQR at q = {q:?}: {e}"),
    })?;
    Ok((q, sol))
}

fn check_weights(n: usize, s: &LqrSettings) -> Result<()> {
    let bad = |reason: String| Err(Error::Design { reason });
    if s.q_weights.len() != 2 * n {
        return bad(format!(
            "LQR: q_weights needs {} entries (q1..q{n}, q̇1..q̇{n}), got {}",
            2 * n,
            s.q_weights.len()
        ));
    }
    if s.r_weights.len() != n - 1 {
        return bad(format!(
            "LQR: r_weights needs {} entries (τ2..τ{n}), got {}",
            n - 1,
            s.r_weights.len()
        ));
    }
    if let Some(w) = s.q_weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
        return bad(format!("LQR: q_weights must be finite and ≥ 0, got {w}"));
    }
    if let Some(w) = s.r_weights.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
        return bad(format!("LQR: r_weights must be finite and > 0, got {w}"));
    }
    if s.schedule_points == 0 || s.schedule_points > 1000 {
        return bad(format!(
            "LQR: schedule_points must be 1..=1000, got {}",
            s.schedule_points
        ));
    }
    Ok(())
}

/// The LQR balance law (see the module docs).
#[derive(Clone, Debug)]
pub struct Lqr {
    model: Model,
    ws: Workspace,
    /// Commands for q2..qn (rad or m).
    commands: Vec<Command>,
    /// q2 values of the schedule's nodes, increasing.
    nodes: Vec<f64>,
    /// K at each node, row-major (n-1)×2n, one block per node.
    gains: Vec<f64>,
    names: Vec<String>,
    // scratch
    q_eq: Vec<f64>,
    qd_eq: Vec<f64>,
    /// τ2..τn before they are handed out.
    tau_out: Vec<f64>,
    zeros: Vec<f64>,
    tau_eq: Vec<f64>,
}

impl Lqr {
    /// The law for `model` (its own copy), following `commands` (one per actuated joint q2..qn).
    pub fn new(model: Model, commands: Vec<Command>, settings: &LqrSettings) -> Result<Lqr> {
        let n = model.dof();
        if n < 2 {
            return Err(Error::Design {
                reason: format!(
                    "LQR: the model {:?} has no actuated joint (only joint 1)",
                    model.name
                ),
            });
        }
        check_weights(n, settings)?;
        if commands.len() != n - 1 {
            return Err(Error::Design {
                reason: format!(
                    "LQR: needs a command for each of q2..q{n} ({}), got {}",
                    n - 1,
                    commands.len()
                ),
            });
        }
        let (lo, hi) = command_range(&commands[0]);
        let m = if hi > lo {
            settings.schedule_points.max(2)
        } else {
            1
        };
        let nodes: Vec<f64> = (0..m)
            .map(|k| {
                if m == 1 {
                    lo
                } else {
                    lo + (hi - lo) * k as f64 / (m - 1) as f64
                }
            })
            .collect();
        let mut gains = Vec::with_capacity(m * (n - 1) * 2 * n);
        let mut qa: Vec<f64> = commands.iter().map(|c| c.initial()).collect();
        for &q2 in &nodes {
            qa[0] = q2;
            let (_, sol) = design_at(&model, &qa, settings)?;
            for r in 0..n - 1 {
                for c in 0..2 * n {
                    gains.push(sol.K[(r, c)]);
                }
            }
        }
        Ok(Lqr {
            ws: Workspace::new(&model),
            commands,
            nodes,
            gains,
            names: vec!["q1_eq".into(), "tau2_eq".into()],
            q_eq: vec![0.0; n],
            qd_eq: vec![0.0; n],
            tau_out: vec![0.0; n - 1],
            zeros: vec![0.0; n],
            tau_eq: vec![0.0; n - 1],
            model,
        })
    }

    /// The q2 values at which the CARE was solved.
    pub fn schedule_nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// Entry (r, c) of K (τ_{r+2} per state c) interpolated at q2c.
    fn gain(&self, q2c: f64, r: usize, c: usize) -> f64 {
        let n = self.model.dof();
        let block = (n - 1) * 2 * n;
        let at = |k: usize| self.gains[k * block + r * 2 * n + c];
        let m = self.nodes.len();
        if m == 1 || q2c <= self.nodes[0] {
            return at(0);
        }
        if q2c >= self.nodes[m - 1] {
            return at(m - 1);
        }
        let k = self.nodes.partition_point(|&v| v <= q2c).clamp(1, m - 1);
        let (a, b) = (self.nodes[k - 1], self.nodes[k]);
        let w = (q2c - a) / (b - a);
        at(k - 1) * (1.0 - w) + at(k) * w
    }
}

impl ControlLaw for Lqr {
    fn kind(&self) -> &'static str {
        KIND
    }

    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn signal_names(&self) -> &[String] {
        &self.names
    }

    fn next_event_after(&self, t: f64) -> Option<f64> {
        next_breakpoint_after(self.commands.iter(), t)
    }

    fn output(
        &mut self,
        s: &Sensed,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        let n = self.model.dof();
        check_input(s, n, tau, signals, self.names.len())?;
        for (k, c) in self.commands.iter().enumerate() {
            let d = c.eval(s.t);
            self.q_eq[k + 1] = d.q;
            self.qd_eq[k + 1] = d.qd;
        }
        equilibrium(
            &self.model,
            &mut self.ws,
            &mut self.q_eq,
            &mut self.qd_eq,
            &self.zeros,
            &mut self.tau_eq,
        )?;
        let q2c = self.q_eq[1];
        for r in 0..n - 1 {
            let mut t = self.tau_eq[r];
            for c in 0..n {
                t -= self.gain(q2c, r, c) * (s.q[c] - self.q_eq[c]);
                t -= self.gain(q2c, r, n + c) * (s.qd[c] - self.qd_eq[c]);
            }
            self.tau_out[r] = t;
        }
        // all finite, or the caller's buffer is left as it was
        check_output(&self.tau_out)?;
        tau.copy_from_slice(&self.tau_out);
        signals[0] = self.q_eq[0];
        signals[1] = self.tau_eq[0];
        Ok(())
    }
}
