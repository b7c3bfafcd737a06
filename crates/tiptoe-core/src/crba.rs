//! The composite-rigid-body algorithm (book §6.2, Table 6.2), in world coordinates:
//!
//! `I^c_i = I_i + Σ_{children j} I^c_j`,  `H_ii = s_iᵀ I^c_i s_i`,  `H_ij = H_ji = s_jᵀ I^c_i s_i` for every
//! ancestor j of i, and 0 otherwise.
//!
//! In world coordinates the composite inertias are plain sums and each off-diagonal entry is one
//! independent dot product, so the O(n·depth) part has no serial chain of coordinate transforms.
#![allow(non_snake_case)]

use crate::kinematics::position_kinematics;
use crate::model::Model;
use crate::workspace::Workspace;
use nalgebra::DMatrix;

/// The joint-space inertia matrix H (Eq 8 / Eq 41), (n+1)×(n+1) with joint 0 first, into `ws.H`.
pub fn crba<'w>(model: &Model, ws: &'w mut Workspace, q: &[f64]) -> &'w DMatrix<f64> {
    position_kinematics(model, ws, q);
    composite_inertia(model, ws);
    &ws.H
}

/// The CRBA proper, after [`position_kinematics`].
///
/// Entries of H for pairs of joints on different branches are structurally zero: they are zero in a
/// fresh [`Workspace`] and never written, so H is not cleared here.
pub fn composite_inertia(model: &Model, ws: &mut Workspace) {
    let n = model.dof();
    let nb = n + 1;
    ws.IC.copy_from_slice(&ws.I);
    for i in (1..=n).rev() {
        let ic = ws.IC[i];
        ws.IC[model.parent[i]] += ic;
    }
    for i in 0..=n {
        let F = ws.IC[i].mul_motion(ws.S[i]);
        ws.F[i] = F;
        ws.F_c.set(i, F.0);
    }
    let h = ws.H.as_mut_slice(); // column-major: H[(r, c)] = h[r + c nb]
    if model.is_chain() {
        // the descendants of joint i are i+1..=n: column i on and below the diagonal is one contiguous
        // run of dot products H_ji = s_iᵀ F_j, and the row above the diagonal is its mirror image.
        for i in 0..nb {
            let (left, col) = h.split_at_mut(i * nb);
            let (above, below) = col[..nb].split_at_mut(i);
            ws.F_c.dots(ws.S[i].0, i, below);
            for (hji, col_j) in above.iter_mut().zip(left.chunks_exact(nb)) {
                *hji = col_j[i];
            }
        }
    } else {
        for i in (0..=n).rev() {
            let F = ws.F[i];
            h[i + i * nb] = ws.S[i].dot(F);
            let mut j = i;
            while j != 0 {
                j = model.parent[j];
                let hij = ws.S[j].dot(F);
                h[j + i * nb] = hij;
                h[i + j * nb] = hij;
            }
        }
    }
}
