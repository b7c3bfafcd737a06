//! Shared by the rival laws: the balanced equilibrium of a commanded configuration, Eq 34 (the torque that
//! realises a commanded L⃛), the range a command sweeps (for gain schedules), and the checks of sensed
//! input. Allocation-free where a tick uses it.
#![allow(non_snake_case)]

use super::{ControlFailure, Sensed};
use crate::command::Command;
use crate::kinematics::{position_kinematics, support_point};
use crate::model::Model;
use crate::rnea::h_and_c;
use crate::workspace::Workspace;
use crate::{Error, Result};

/// Put into `q[0]` the q1 that sets the CoM straight above the support point (c_x = 0, c_y > 0) for the
/// actuated joints `q[1..]` (the same answer as [`crate::balanced_q1`], without allocating): joint 1
/// turns the whole robot about the support, so q1 = atan2(c_x, c_y) of the CoM at q1 = 0.
/// Uses `ws` as scratch.
pub fn balance_q1_in_place(model: &Model, ws: &mut Workspace, q: &mut [f64]) -> Result<()> {
    q[0] = 0.0;
    position_kinematics(model, ws, q);
    let (mut mx, mut my, mut m) = (0.0, 0.0, 0.0);
    for i in 1..=model.dof() {
        mx += ws.I[i].h[0];
        my += ws.I[i].h[1];
        m += ws.I[i].m;
    }
    let sp = support_point(model);
    let (cx, cy) = (mx / m - sp[0], my / m - sp[1]);
    if cx.hypot(cy) <= 1e-12 || !cx.is_finite() || !cy.is_finite() {
        return Err(Error::Unbalanceable {
            cause: crate::error::Unbalanceable::CoMAtSupport,
        });
    }
    q[0] = cx.atan2(cy);
    Ok(())
}

/// The balanced equilibrium of a commanded configuration: q1 from [`balance_q1_in_place`], the torques
/// that hold it (gravity at joints 2..n with q̇ = q̈ = 0), and the q̇1 that keeps c_x = 0 to first order
/// while the actuated joints move at the commanded velocities (ċ_x = Σ H0j q̇j / m = 0, so
/// q̇1 = -Σ_{j≥2} H0j q̇j / H01).
///
/// `q` holds the commanded q2..qn in `q[1..]` and receives q1 in `q[0]`; `qd` holds the commanded
/// q̇2..q̇n in `qd[1..]` and receives q̇1 in `qd[0]`; `tau_eq` (n-1) receives the holding torques.
/// `zeros` is a slice of n zeros. Leaves H and C of the equilibrium in `ws`.
pub fn equilibrium(
    model: &Model,
    ws: &mut Workspace,
    q: &mut [f64],
    qd: &mut [f64],
    zeros: &[f64],
    tau_eq: &mut [f64],
) -> Result<()> {
    balance_q1_in_place(model, ws, q)?;
    h_and_c(model, ws, q, zeros);
    let n = model.dof();
    for i in 2..=n {
        tau_eq[i - 2] = ws.C[i];
    }
    let mut s = 0.0;
    for j in 2..=n {
        s += ws.H[(0, j)] * qd[j - 1];
    }
    qd[0] = -s / ws.H[(0, 1)];
    Ok(())
}

/// The lowest and highest value a command takes: sampled at 64 points over every piece (the last piece
/// over 10 s), plus its initial value. Used to lay out gain schedules.
pub fn command_range(c: &Command) -> (f64, f64) {
    let mut lo = c.initial();
    let mut hi = lo;
    let pieces = c.pieces();
    for (k, p) in pieces.iter().enumerate() {
        let end = pieces.get(k + 1).map_or(p.t + 10.0, |next| next.t);
        for i in 0..=64 {
            let v = p.eval_local((end - p.t) * i as f64 / 64.0).q;
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// Check a sensed state against the law's dof and the torque/signal slices against their lengths.
pub fn check_input(
    s: &Sensed,
    n: usize,
    tau: &[f64],
    signals: &[f64],
    n_signals: usize,
) -> Result<(), ControlFailure> {
    for (what, len, expected) in [
        ("q", s.q.len(), n),
        ("q̇", s.qd.len(), n),
        ("τ", tau.len(), n - 1),
        ("signals", signals.len(), n_signals),
    ] {
        if len != expected {
            return Err(ControlFailure::WrongLength {
                what,
                expected,
                got: len,
            });
        }
    }
    for (what, v) in [("q", s.q), ("q̇", s.qd)] {
        if let Some(j) = v.iter().position(|x| !x.is_finite()) {
            return Err(ControlFailure::NonFiniteInput {
                what,
                joint: j + 1,
                value: v[j],
            });
        }
    }
    if !s.t.is_finite() {
        return Err(ControlFailure::NonFiniteInput {
            what: "t",
            joint: 0,
            value: s.t,
        });
    }
    Ok(())
}

/// Check the computed torques are finite.
pub fn check_output(tau: &[f64]) -> Result<(), ControlFailure> {
    match tau.iter().position(|x| !x.is_finite()) {
        Some(j) => Err(ControlFailure::NonFiniteOutput {
            joint: j + 2,
            value: tau[j],
        }),
        None => Ok(()),
    }
}

/// Eq 34 for a robot of two joints: the accelerations and the torque τ2 (N m) that make the angular
/// momentum's third derivative equal `Lddd` (N m/s²), with τ0 = -L⃛/g. Rows 0 and 1 of Eq 8,
/// `[H01 H02; H11 H12] [q̈1; q̈2] = [-L⃛/g - C0; -C1]` (determinant D, Eq 13), give q̈1 and q̈2; row 2
/// gives τ2 = H21 q̈1 + H22 q̈2 + C2. `ws` holds H and C of the sensed state. Returns (q̈1, q̈2, τ2).
pub fn eq34_two_link(ws: &Workspace, g: f64, Lddd: f64) -> (f64, f64, f64) {
    let H = &ws.H;
    let (r0, r1) = (-Lddd / g - ws.C[0], -ws.C[1]);
    let D = H[(1, 2)] * H[(0, 1)] - H[(1, 1)] * H[(0, 2)];
    let q1dd = (r0 * H[(1, 2)] - H[(0, 2)] * r1) / D;
    let q2dd = (H[(0, 1)] * r1 - H[(1, 1)] * r0) / D;
    (q1dd, q2dd, H[(2, 1)] * q1dd + H[(2, 2)] * q2dd + ws.C[2])
}

/// Check that a law meant for two-joint robots (joint 2 revolute) got one.
pub fn require_two_revolute(model: &Model, law: &str) -> Result<()> {
    if model.dof() != 2 || model.joint[2] != crate::model::Joint::Revolute {
        return Err(Error::Design {
            reason: format!(
                "{law}: is derived for a robot of two revolute joints (a double pendulum on its support point); the model {:?} has {} joints",
                model.name,
                model.dof()
            ),
        });
    }
    Ok(())
}

/// The first breakpoint of any of `commands` strictly after `t` (s): where a command changes its formula
/// (a step jumps), so that an integrator stops there instead of stepping across it.
pub fn next_breakpoint_after<'a>(
    commands: impl IntoIterator<Item = &'a Command>,
    t: f64,
) -> Option<f64> {
    commands
        .into_iter()
        .filter_map(|c| c.breakpoints().find(|&b| b > t))
        .min_by(f64::total_cmp)
}
