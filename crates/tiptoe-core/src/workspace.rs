//! The preallocated workspace (Pinocchio's `Data`): every per-body buffer the algorithms write, made once
//! from a [`Model`] by [`Workspace::new`]. No algorithm allocates after that.
#![allow(non_snake_case)]

use crate::model::Model;
use crate::spatial::{Components, Force, Inertia, Motion};
use nalgebra::{DMatrix, DVector};

/// Buffers for the dynamics algorithms, indexed like the model (0 = the fictitious joint 0).
/// All spatial quantities are in world coordinates with the origin at the ground frame's origin.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// Absolute angle of each body frame (rad).
    pub theta: Vec<f64>,
    /// Cosine and sine of each body frame's absolute angle.
    pub cs: Vec<(f64, f64)>,
    /// World position of each body frame's origin (m).
    pub origin: Vec<[f64; 2]>,
    /// Joint axes `s_i` in world coordinates.
    pub S: Vec<Motion>,
    /// The joint axes again, stored by component for the CRBA's vectorised dot products.
    pub S_c: Components,
    /// Body inertias in world coordinates.
    pub I: Vec<Inertia>,
    /// Composite inertias `I^c_i` of the subtrees (CRBA).
    pub IC: Vec<Inertia>,
    /// `I^c_i s_i` (CRBA); its x component is `H_0i`, the x momentum per unit `q̇_i`.
    pub F: Vec<Force>,
    /// `F` again, stored by component for the CRBA's vectorised dot products.
    pub F_c: Components,
    /// Body velocities.
    pub v: Vec<Motion>,
    /// Body accelerations (RNEA), including the fictitious gravity acceleration of the base.
    pub a: Vec<Motion>,
    /// Subtree forces (RNEA).
    pub f: Vec<Force>,
    /// The joint-space inertia matrix H of Eq 8 / Eq 41, (n+1)×(n+1), joint 0 first.
    pub H: DMatrix<f64>,
    /// The bias vector C of Eq 8 / Eq 41 (Coriolis, centrifugal and gravity), n+1 entries, joint 0 first.
    pub C: DVector<f64>,
    /// Joint forces from inverse dynamics, n+1 entries (`tau[0]` is the horizontal ground reaction τ0).
    pub tau: DVector<f64>,
    /// Cholesky factor of H without joint 0 (forward dynamics).
    pub(crate) chol: DMatrix<f64>,
    /// Joint accelerations q̈1..q̈n: from forward dynamics, or those Eq 49 plans
    /// ([`eq49`](crate::balance_torques::eq49)).
    pub qdd: DVector<f64>,
    /// The parent of each body of the model this workspace was made for, so that the algorithms can
    /// refuse a workspace of another model ([`crate::sizes`]).
    pub(crate) parent: Vec<usize>,
    /// Whether that tree is a chain: two chains of as many bodies have the same tree, so the check
    /// needs no comparison of the parents.
    pub(crate) chain: bool,
}

impl Workspace {
    /// Buffers sized for `model`.
    pub fn new(model: &Model) -> Workspace {
        let nb = model.dof() + 1;
        Workspace {
            theta: vec![0.0; nb],
            cs: vec![(1.0, 0.0); nb],
            origin: vec![[0.0; 2]; nb],
            S: vec![Motion::ZERO; nb],
            S_c: Components::zeros(nb),
            I: vec![Inertia::default(); nb],
            IC: vec![Inertia::default(); nb],
            F: vec![Force::default(); nb],
            F_c: Components::zeros(nb),
            v: vec![Motion::ZERO; nb],
            a: vec![Motion::ZERO; nb],
            f: vec![Force::default(); nb],
            H: DMatrix::zeros(nb, nb),
            C: DVector::zeros(nb),
            tau: DVector::zeros(nb),
            chol: DMatrix::zeros(nb - 1, nb - 1),
            qdd: DVector::zeros(nb - 1),
            parent: model.parent.clone(),
            chain: model.is_chain(),
        }
    }
}
