//! Forward dynamics of the robot standing on its support point: joint 0 is held (q̈0 = 0, the foot neither
//! slips nor lifts), so q̈1..q̈n solve `H' q̈ = τ - C'` where H', C' drop joint 0's row and column.
//! H' is symmetric positive definite (book §6.1); we factor it densely in the workspace, which
//! allocates nothing: for 1 to 4 joints (the balancing robots of the paper) as L D Lᵀ on fixed-size
//! arrays, with no square roots, and above as an in-place Cholesky decomposition (book §6.4 gives the
//! sparsity-exploiting LTL variant; for the sizes of balancing robots the dense factorisation is
//! simplest and fast enough).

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
/// with the robot's model). Reads only `ws.H` and `ws.C`; writes `ws.chol` (the factors of H') and
/// `ws.qdd`.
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
    let (nb, h) = (n + 1, ws.H.as_slice());
    for (i, (qdd, tau)) in ws.qdd.iter_mut().zip(&tau[..n]).enumerate() {
        *qdd = tau - ws.C[i + 1];
    }
    // the balancing robots of the paper have 2 to 4 joints: there H' = L D Lᵀ on arrays of a size
    // known when compiling (unrolled, in registers), with no square roots and one division per joint
    let (chol, qdd) = (ws.chol.as_mut_slice(), ws.qdd.as_mut_slice());
    match n {
        1 => ldlt_solve_fixed::<1>(h, chol, qdd),
        2 => ldlt_solve_fixed::<2>(h, chol, qdd),
        3 => ldlt_solve_fixed::<3>(h, chol, qdd),
        4 => ldlt_solve_fixed::<4>(h, chol, qdd),
        _ => {
            // H' = H without joint 0's row and column, into the lower triangle of `chol`
            // (column-major slices: no index arithmetic per entry beyond the offsets)
            for j in 0..n {
                chol[j + j * n..(j + 1) * n]
                    .copy_from_slice(&h[(j + 1) + (j + 1) * nb..(j + 2) * nb]);
            }
            cholesky_solve_in_place(chol, qdd)
        }
    }
    .map_err(|j| Error::InvalidState {
        what: "H".into(),
        reason: format!(
            "the inertia matrix is singular (not positive definite) at joint {j}, body {:?}: a \
             massless body, or one whose joint moves no mass (a massless leaf with a free joint)",
            model.names[j]
        ),
    })?;
    Ok(ws.qdd.as_slice())
}

/// Factor the lower triangle of `a` (overwritten by L with A = L Lᵀ) and solve A x = b in place.
/// Errors with the joint number (1-based) at which `a` is found not positive definite. On the
/// column-major entries (`a[(i, j)]` is `m[i + j n]`) with the columns as slices, so the inner sums
/// run over contiguous memory without per-entry index checks.
fn cholesky_solve_in_place(m: &mut [f64], b: &mut [f64]) -> std::result::Result<(), usize> {
    let n = b.len();
    let m = &mut m[..n * n];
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

/// H' x = b for N joints by H' = L D Lᵀ (L unit lower triangular, D diagonal), reading H' straight
/// from the whole H (`h`, column-major, N + 1 rows) into an array (`m[j][i]` is the entry in row i,
/// column j) and writing the factors into `chol` (D on the diagonal, L below it). Unlike the
/// Cholesky factor, this needs no square root and one division per joint (each pivot's reciprocal):
/// on the balancing robots' 2-4 joints the solve is a chain of dependent square roots and divisions,
/// and this one is about half as long. Both factorisations are backward stable for a symmetric
/// positive definite H' (Higham, *Accuracy and Stability of Numerical Algorithms*, §10.1 and §10.4),
/// and both find the same pivot d_j ≤ 0 where H' is not positive definite (Cholesky's d_j before its
/// root is LDLᵀ's pivot); tested against [`cholesky_solve_in_place`] below.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // the indices of the formulas, as in the general loops
fn ldlt_solve_fixed<const N: usize>(
    h: &[f64],
    chol: &mut [f64],
    b: &mut [f64],
) -> std::result::Result<(), usize> {
    let nb = N + 1;
    let h = &h[..nb * nb];
    let mut m = [[0.0; N]; N];
    for (j, col) in m.iter_mut().enumerate() {
        col[j..].copy_from_slice(&h[(j + 1) + (j + 1) * nb..(j + 2) * nb]);
    }
    let b: &mut [f64; N] = (&mut b[..N]).try_into().expect("N entries");
    // column j: d_j = a_jj - Σ_k l_jk w_jk with w_jk = l_jk d_k, then l_ij = (a_ij - Σ_k l_ik w_jk) / d_j
    let mut r = [0.0; N]; // 1/d_j
    for j in 0..N {
        let mut w = [0.0; N];
        for k in 0..j {
            w[k] = m[k][j] * m[k][k];
        }
        let mut d = m[j][j];
        for k in 0..j {
            d -= m[k][j] * w[k];
        }
        if d.is_nan() || d <= 0.0 {
            return Err(j + 1);
        }
        m[j][j] = d;
        r[j] = 1.0 / d;
        for i in j + 1..N {
            let mut s = m[j][i];
            for k in 0..j {
                s -= m[k][i] * w[k];
            }
            m[j][i] = s * r[j];
        }
    }
    // L y = b, then x = L⁻ᵀ D⁻¹ y
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= m[k][i] * b[k];
        }
        b[i] = s;
    }
    for i in (0..N).rev() {
        let mut s = b[i] * r[i];
        for k in i + 1..N {
            s -= m[i][k] * b[k];
        }
        b[i] = s;
    }
    for (j, col) in m.iter().enumerate() {
        chol[j * N + j..(j + 1) * N].copy_from_slice(&col[j..]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The fixed-size LDLᵀ solve agrees with the general Cholesky solve to rounding (relative to the
    /// solution's size times H's condition number), and fails at the same joint.
    #[test]
    fn fixed_sizes_agree_with_the_general_cholesky() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for trial in 0..2000 {
            let n = 1 + trial % 4;
            let nb = n + 1;
            // H = A Aᵀ (+ a diagonal), joint 0's row and column filled with junk that must be ignored
            let a: Vec<f64> = (0..nb * nb).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut h = vec![0.0; nb * nb];
            for i in 0..nb {
                for j in 0..nb {
                    h[i + j * nb] = (0..nb).map(|k| a[i + k * nb] * a[j + k * nb]).sum::<f64>();
                }
                h[i + i * nb] += if trial % 50 == 0 { -10.0 } else { 1e-3 };
            }
            let rhs: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
            let mut general = vec![0.0; n * n];
            for j in 0..n {
                for i in j..n {
                    general[i + j * n] = h[(i + 1) + (j + 1) * nb];
                }
            }
            let mut x_general = rhs.clone();
            let r_general = cholesky_solve_in_place(&mut general, &mut x_general);
            let mut chol = vec![0.0; n * n];
            let mut x_fixed = rhs.clone();
            let r_fixed = match n {
                1 => ldlt_solve_fixed::<1>(&h, &mut chol, &mut x_fixed),
                2 => ldlt_solve_fixed::<2>(&h, &mut chol, &mut x_fixed),
                3 => ldlt_solve_fixed::<3>(&h, &mut chol, &mut x_fixed),
                _ => ldlt_solve_fixed::<4>(&h, &mut chol, &mut x_fixed),
            };
            assert_eq!(r_general, r_fixed, "trial {trial}");
            if r_general.is_ok() {
                // H' = A' A'ᵀ + δ I: its condition number is at most (|A'|_F² + δ)/δ
                let frob2: f64 = (1..nb)
                    .flat_map(|i| (0..nb).map(move |k| (i, k)))
                    .map(|(i, k)| a[i + k * nb] * a[i + k * nb])
                    .sum();
                let cond = (frob2 + 1e-3) / 1e-3;
                let size = x_general.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                for (g, f) in x_general.iter().zip(&x_fixed) {
                    assert!(
                        (g - f).abs() <= 16.0 * f64::EPSILON * cond * size,
                        "trial {trial}: {g} against {f} (condition number {cond:.3e})"
                    );
                }
                // and x solves H' x = b to rounding: a backward-stable solve leaves a residual of
                // at most a small multiple of n ε |H'|∞ |x|∞ (Higham §10.1)
                let h_norm = (0..n)
                    .map(|i| (0..n).map(|j| h[(i + 1) + (j + 1) * nb].abs()).sum::<f64>())
                    .fold(0.0f64, f64::max);
                let x_norm = x_fixed.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                for i in 0..n {
                    let hx: f64 = (0..n).map(|j| h[(i + 1) + (j + 1) * nb] * x_fixed[j]).sum();
                    assert!(
                        (hx - rhs[i]).abs() <= 8.0 * n as f64 * f64::EPSILON * h_norm * x_norm,
                        "trial {trial}: residual of row {i}"
                    );
                }
            }
        }
    }
}
