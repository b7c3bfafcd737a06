//! Forward dynamics of the robot standing on its support point: joint 0 is held (q̈0 = 0, the foot neither
//! slips nor lifts), so q̈1..q̈n solve `H' q̈ = τ - C'` where H', C' drop joint 0's row and column.
//! H' is symmetric positive definite (book §6.1); we factor it with an in-place Cholesky decomposition
//! into the workspace, which allocates nothing (book §6.4 gives the sparsity-exploiting LTL variant;
//! for the sizes of balancing robots the dense factorisation is simplest and fast enough).

use crate::error::{Error, Result};
use crate::model::Model;
use crate::rnea::h_and_c;
use crate::workspace::Workspace;

/// q̈1..q̈n for joint forces `tau` (τ1..τn; τ1 is normally 0, the passive joint), into `ws.qdd`.
/// Also leaves H and C of this state in the workspace.
///
/// Errors: a slice without n entries or a workspace of another model ([`Error::Size`]); H not
/// positive definite (a massless leaf body: the error names the joint and the body).
pub fn forward_dynamics<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<&'w [f64]> {
    crate::sizes::workspace("forward_dynamics", model, ws)?;
    crate::sizes::joint_slice("forward_dynamics", "q", model, q.len())?;
    crate::sizes::joint_slice("forward_dynamics", "qd", model, qd.len())?;
    crate::sizes::joint_slice("forward_dynamics", "tau", model, tau.len())?;
    h_and_c(model, ws, q, qd);
    forward_dynamics_from_h_and_c(model, ws, tau)
}

/// q̈1..q̈n for joint forces `tau` (τ1..τn) from the H and C already in `ws` (by [`h_and_c`] at the
/// state in question), into `ws.qdd`: the second half of [`forward_dynamics`], for a caller that has
/// H and C of this state already (a simulator that computed them once for the plant and a controller
/// with the robot's model). Reads only `ws.H` and `ws.C`; writes `ws.chol` and `ws.qdd`.
///
/// Errors: `tau` without n entries or a workspace of another model; H not positive definite.
pub fn forward_dynamics_from_h_and_c<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    tau: &[f64],
) -> Result<&'w [f64]> {
    crate::sizes::workspace("forward_dynamics", model, ws)?;
    crate::sizes::joint_slice("forward_dynamics", "tau", model, tau.len())?;
    let n = model.dof();
    // H' = H without joint 0's row and column, into the lower triangle of `chol` (column-major
    // slices: no index arithmetic per entry beyond the offsets)
    let (nb, h) = (n + 1, ws.H.as_slice());
    let chol = ws.chol.as_mut_slice();
    for j in 0..n {
        chol[j + j * n..(j + 1) * n].copy_from_slice(&h[(j + 1) + (j + 1) * nb..(j + 2) * nb]);
    }
    for (i, (qdd, tau)) in ws.qdd.iter_mut().zip(&tau[..n]).enumerate() {
        *qdd = tau - ws.C[i + 1];
    }
    cholesky_solve_in_place(&mut ws.chol, ws.qdd.as_mut_slice()).map_err(|j| {
        Error::InvalidState {
            what: "H".into(),
            reason: format!(
            "the inertia matrix is singular (not positive definite) at joint {j}, body {:?}: a \
             massless body, or one whose joint moves no mass (a massless leaf with a free joint)",
            model.names[j]
        ),
        }
    })?;
    Ok(ws.qdd.as_slice())
}

/// Factor the lower triangle of `a` (overwritten by L with A = L Lᵀ) and solve A x = b in place.
/// Errors with the joint number (1-based) at which `a` is found not positive definite. On the
/// column-major entries (`a[(i, j)]` is `m[i + j n]`) with the columns as slices, so the inner sums
/// run over contiguous memory without per-entry index checks.
fn cholesky_solve_in_place(
    a: &mut nalgebra::DMatrix<f64>,
    b: &mut [f64],
) -> std::result::Result<(), usize> {
    let n = b.len();
    let m = &mut a.as_mut_slice()[..n * n];
    // row j of L to the left of the diagonal is l_jk = m[j + k n], k < j; column j below it m[i + j n]
    for j in 0..n {
        let mut d = m[j + j * n];
        for k in 0..j {
            let l = m[j + k * n];
            d -= l * l;
        }
        if d.is_nan() || d <= 0.0 {
            return Err(j + 1);
        }
        let d = d.sqrt();
        m[j + j * n] = d;
        for i in j + 1..n {
            let mut s = m[i + j * n];
            for k in 0..j {
                s -= m[i + k * n] * m[j + k * n];
            }
            m[i + j * n] = s / d;
        }
    }
    // L y = b (forward), then Lᵀ x = y (backward: column i of L is row i of Lᵀ, contiguous)
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= m[i + k * n] * b[k];
        }
        b[i] = s / m[i + i * n];
    }
    for i in (0..n).rev() {
        let col = &m[i * n..(i + 1) * n];
        let mut s = b[i];
        for k in i + 1..n {
            s -= col[k] * b[k];
        }
        b[i] = s / col[i];
    }
    Ok(())
}
