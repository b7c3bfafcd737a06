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

use crate::crba::composite_inertia;
use crate::kinematics::{position_kinematics, velocity_kinematics};
use crate::model::Model;
use crate::spatial::Motion;
use crate::workspace::Workspace;
use nalgebra::DVector;

/// Inverse dynamics τ = H q̈ + C (n+1 entries, joint 0 first) into `ws.tau`. `q`, `qd`, `qdd` are q1..qn.
pub fn rnea<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> &'w DVector<f64> {
    position_kinematics(model, ws, q);
    velocity_kinematics(model, ws, qd);
    newton_euler(model, ws, qd, Some(qdd), model.gravity);
    for i in 0..=model.dof() {
        ws.tau[i] = ws.S[i].dot(ws.f[i]);
    }
    &ws.tau
}

/// Both H and C (spatial_v2's `HandC`) with one kinematics pass, into `ws.H` and `ws.C`.
pub fn h_and_c(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64]) {
    position_kinematics(model, ws, q);
    velocity_kinematics(model, ws, qd);
    newton_euler(model, ws, qd, None, model.gravity);
    for i in 0..=model.dof() {
        ws.C[i] = ws.S[i].dot(ws.f[i]);
    }
    composite_inertia(model, ws);
}

/// The passes of the RNEA after the kinematics; `qdd = None` means q̈ = 0.
pub(crate) fn newton_euler(
    model: &Model,
    ws: &mut Workspace,
    qd: &[f64],
    qdd: Option<&[f64]>,
    g: f64,
) {
    let n = model.dof();
    ws.a[0] = Motion([0.0, 0.0, g]);
    ws.f[0] = Default::default();
    for i in 1..=n {
        let (s, v) = (ws.S[i], ws.v[i]);
        let qdd_i = qdd.map_or(0.0, |a| a[i - 1]);
        ws.a[i] = ws.a[model.parent[i]] + s * qdd_i + v.cross_motion(s) * qd[i - 1];
        let I = ws.I[i];
        ws.f[i] = I.mul_motion(ws.a[i]) + v.cross_force(I.mul_motion(v));
    }
    for i in (1..=n).rev() {
        let fi = ws.f[i];
        ws.f[model.parent[i]] += fi;
    }
}
