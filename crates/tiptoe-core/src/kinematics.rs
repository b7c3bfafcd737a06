//! Forward kinematics in world coordinates, and the whole-robot quantities the balance model uses:
//! total mass, CoM relative to the support point, its velocity, the angular momentum L about the support
//! point, linear momentum, kinetic and potential energy.
#![allow(non_snake_case)]

use crate::model::{Joint, Model};
use crate::spatial::{rotate, Force, Inertia, Motion};
use crate::trig::sin_cos_into;
use crate::workspace::Workspace;
use serde::Serialize;

/// Body poses, joint axes `s_i` and body inertias, all in world coordinates, for q = (q1..qn); q0 = 0.
///
/// Body i's joint frame is the parent's frame moved by `at_i` and turned by `angle_i`. A revolute joint at
/// world point p has axis `s = [1, p_y, -p_x]`; a prismatic joint along the unit world direction d has
/// `s = [0, d_x, d_y]` (book §2.16). Absolute angles are sums, `θ_i = θ_λ(i) + (angle_i (+ q_i))`, so each
/// revolute body costs one sine and cosine (all of them in one batch, [`crate::trig`]) and no product
/// of rotations.
///
/// Panics if `q` does not have n entries or `ws` was made for another model ([`crate::sizes`]).
pub fn position_kinematics(model: &Model, ws: &mut Workspace, q: &[f64]) {
    check_sizes(model, ws, q);
    poses(model, ws, q);
}

/// [`position_kinematics`] after [`check_sizes`].
#[inline]
pub(crate) fn poses(model: &Model, ws: &mut Workspace, q: &[f64]) {
    let nb = model.dof() + 1;
    // every per-body slice cut to nb, and q to n, so that indexing by i < nb needs no bounds checks
    let (parent, joint, angle, angle_cs, q) = (
        &model.parent[..nb],
        &model.joint[..nb],
        &model.angle[..nb],
        &model.angle_cs[..nb],
        &q[..nb - 1],
    );
    let (theta, cs, origin) = (&mut ws.theta[..nb], &mut ws.cs[..nb], &mut ws.origin[..nb]);
    let (S, I) = (&mut ws.S[..nb], &mut ws.I[..nb]);
    theta[0] = 0.0;
    cs[0] = (1.0, 0.0);
    origin[0] = [0.0, 0.0];
    S[0] = Motion([0.0, 1.0, 0.0]);
    I[0] = Inertia::default();
    // The angles first, then their sines and cosines in one batch (`trig.rs`: no library call per
    // body), then everything else, whose loop runs without calls and keeps its values in registers.
    if model.is_chain() {
        // each angle from the one before, in a register (a chain's angles are a running sum, one
        // addition long per body)
        let mut before = 0.0;
        for i in 1..nb {
            before = body_theta(joint[i], before, angle[i], q[i - 1]);
            theta[i] = before;
        }
    } else {
        for i in 1..nb {
            let p = parent[i];
            assert!(p < i); // a valid Model's order (and it spares the bounds checks below)
            theta[i] = body_theta(joint[i], theta[p], angle[i], q[i - 1]);
        }
    }
    sin_cos_into(&theta[1..], &mut cs[1..]);
    for i in 1..nb {
        if joint[i] != Joint::Revolute {
            cs[i] = prismatic_cs(cs[parent[i]], angle_cs[i]);
        }
    }
    for i in 1..nb {
        let p = parent[i];
        assert!(p < i);
        (origin[i], S[i], I[i]) = body_pose(&Body::of(model, i), cs[p], origin[p], cs[i], q[i - 1]);
    }
}

/// The sizes [`position_kinematics`] needs: `ws` made for `model`, and n entries in `q`. Panics
/// otherwise ([`crate::sizes`]).
#[inline]
pub(crate) fn check_sizes(model: &Model, ws: &Workspace, q: &[f64]) {
    crate::sizes::or_panic(crate::sizes::workspace("position_kinematics", model, ws));
    crate::sizes::or_panic(crate::sizes::joint_slice(
        "position_kinematics",
        "q",
        model,
        q.len(),
    ));
}

/// Body i's absolute angle θ_i, from its parent's θ, its fixed joint angle and its joint variable
/// q_i: `θ_λ(i) + (angle_i + q_i)` for a revolute joint, `θ_λ(i) + angle_i` for a prismatic one. The
/// first pass of [`position_kinematics`], one body; the (cos, sin) of the revolute bodies' angles
/// follow in one batch ([`sin_cos_into`]), a prismatic body's from [`prismatic_cs`].
#[inline(always)]
pub(crate) fn body_theta(joint: Joint, theta_p: f64, angle: f64, q: f64) -> f64 {
    // θ_λ(i) + (angle_i + q_i): the parent's angle enters by one addition, the whole of the chain of
    // dependent operations from body to body (the robots of `models/` have no fixed joint angles,
    // and with angle_i = 0 the two orders of the sum are the same number)
    match joint {
        Joint::Revolute => theta_p + (angle + q),
        Joint::PrismaticX | Joint::PrismaticY => theta_p + angle,
    }
}

/// A prismatic body's (cos, sin): its parent's orientation turned by the fixed joint angle, whose
/// (cos, sin) the model holds (no sine or cosine computed).
#[inline(always)]
pub(crate) fn prismatic_cs(cs_p: (f64, f64), angle_cs: (f64, f64)) -> (f64, f64) {
    let (cp, sp) = cs_p;
    let (ca, sa) = angle_cs;
    (cp * ca - sp * sa, sp * ca + cp * sa)
}

/// What of a body the second pass of [`position_kinematics`] reads from the model.
#[derive(Clone, Copy)]
pub(crate) struct Body {
    pub joint: Joint,
    pub at: [f64; 2],
    pub mass: f64,
    pub com: [f64; 2],
    pub inertia: f64,
}

impl Body {
    /// Body i of `model`.
    #[inline(always)]
    pub(crate) fn of(model: &Model, i: usize) -> Body {
        Body {
            joint: model.joint[i],
            at: model.at[i],
            mass: model.mass[i],
            com: model.com[i],
            inertia: model.inertia[i],
        }
    }
}

/// Body i's origin, joint axis `s_i` and inertia in world coordinates, from its parent's pose (cos, sin
/// and origin), its own (cos, sin) and q_i: the second pass of [`position_kinematics`], one body.
#[inline(always)]
pub(crate) fn body_pose(
    b: &Body,
    cs_p: (f64, f64),
    origin_p: [f64; 2],
    cs: (f64, f64),
    q: f64,
) -> ([f64; 2], Motion, Inertia) {
    let (cp, sp) = cs_p;
    let op = origin_p;
    let at = rotate(cp, sp, b.at);
    let pj = [op[0] + at[0], op[1] + at[1]];
    let (c, s) = cs;
    let (o, axis) = match b.joint {
        Joint::Revolute => (pj, Motion([1.0, pj[1], -pj[0]])),
        Joint::PrismaticX | Joint::PrismaticY => {
            let d = if b.joint == Joint::PrismaticX {
                [c, s]
            } else {
                [-s, c]
            };
            (
                [pj[0] + q * d[0], pj[1] + q * d[1]],
                Motion([0.0, d[0], d[1]]),
            )
        }
    };
    let c_b = rotate(c, s, b.com);
    let I = Inertia::from_com(b.mass, [o[0] + c_b[0], o[1] + c_b[1]], b.inertia);
    (o, axis, I)
}

/// Body velocities `v_i = v_λ(i) + s_i q̇_i` (world coordinates); call after [`position_kinematics`].
///
/// Panics if `qd` does not have n entries or `ws` was made for another model ([`crate::sizes`]).
pub fn velocity_kinematics(model: &Model, ws: &mut Workspace, qd: &[f64]) {
    crate::sizes::or_panic(crate::sizes::workspace("velocity_kinematics", model, ws));
    crate::sizes::or_panic(crate::sizes::joint_slice(
        "velocity_kinematics",
        "qd",
        model,
        qd.len(),
    ));
    ws.v[0] = Motion::ZERO;
    for i in 1..=model.dof() {
        ws.v[i] = ws.v[model.parent[i]] + ws.S[i] * qd[i - 1];
    }
}

/// World position of a point given in body i's frame; call after [`position_kinematics`].
pub fn point_world(ws: &Workspace, i: usize, p: [f64; 2]) -> [f64; 2] {
    let (c, s) = ws.cs[i];
    let r = rotate(c, s, p);
    [ws.origin[i][0] + r[0], ws.origin[i][1] + r[1]]
}

/// Whole-robot quantities at one state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Total mass m (kg).
    pub mass: f64,
    /// CoM position `[c_x, c_y]` relative to the support point (m).
    pub com: [f64; 2],
    /// CoM velocity `[ċ_x, ċ_y]` (m/s).
    pub com_velocity: [f64; 2],
    /// Angular momentum about the support point, counter-clockwise (kg m²/s); Eq 6: L = p_1.
    pub L: f64,
    /// Linear momentum `[p_x, p_y]` (kg m/s); `p_x = p_0` of Eq 9.
    pub linear_momentum: [f64; 2],
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Potential energy `m g c_y` relative to the support point's height (J).
    pub potential_energy: f64,
}

/// The position of the support point (joint 1) in world coordinates: `at` of the body on the ground.
pub fn support_point(model: &Model) -> [f64; 2] {
    model.at[1]
}

/// Mass, CoM, momenta and energies; call after [`position_kinematics`] and [`velocity_kinematics`].
pub fn summary(model: &Model, ws: &Workspace) -> Summary {
    let mut total = Inertia::default();
    let mut h = Force::default();
    let mut ke = 0.0;
    for i in 1..=model.dof() {
        let hi = ws.I[i].mul_motion(ws.v[i]);
        ke += 0.5 * ws.v[i].dot(hi);
        h += hi;
        total += ws.I[i];
    }
    let m = total.m;
    let sp = support_point(model);
    let com = [total.h[0] / m - sp[0], total.h[1] / m - sp[1]];
    // h is the momentum about the world origin; about the support point the moment shifts by r × p.
    let L = h.0[0] - (sp[0] * h.0[2] - sp[1] * h.0[1]);
    Summary {
        mass: m,
        com,
        com_velocity: [h.0[1] / m, h.0[2] / m],
        L,
        linear_momentum: [h.0[1], h.0[2]],
        kinetic_energy: ke,
        potential_energy: m * model.gravity * com[1],
    }
}
