//! Eqs 31-33: pole placement, the balance gains, and Eq 29's closed loop (its matrix and poles).
#![allow(non_snake_case)]

use nalgebra::{DMatrix, Matrix4, RowVector4, Schur, Vector4};
use serde::Serialize;

use super::*;
use crate::error::Result;

// ---------------------------------------------------------------------------------------------
// Eqs 31-33: pole placement
// ---------------------------------------------------------------------------------------------

/// Expand `Π (λ - r)` with complex arithmetic (ascending coefficients, monic), together with the
/// same expansion on the moduli `Π (λ + |r|)`, whose coefficients bound each coefficient's
/// magnitude and so give the scale for the "imaginary parts cancel" check.
pub(super) fn expand_roots(roots: &[C64]) -> (Vec<C64>, Vec<f64>) {
    let mut c = vec![C64::new(1.0, 0.0)];
    let mut e = vec![1.0];
    for r in roots {
        c.push(C64::new(0.0, 0.0));
        e.push(0.0);
        for k in (0..c.len()).rev() {
            let lower = if k > 0 { c[k - 1] } else { C64::new(0.0, 0.0) };
            c[k] = lower - r * c[k];
            let lower_e = if k > 0 { e[k - 1] } else { 0.0 };
            e[k] = lower_e + r.norm() * e[k];
        }
    }
    (c, e)
}

/// Real parts of `c`, after checking that each imaginary part is negligible: ≤ 1e-9 of the
/// coefficient's magnitude bound `e[k]` (rounding in the expansion is ~1e-16 relative to `e[k]`, so
/// anything larger means the roots are not closed under conjugation).
pub(super) fn real_coefficients(c: &[C64], e: &[f64], what: &str) -> Result<Vec<f64>> {
    let mut out = Vec::with_capacity(c.len());
    for (k, (ck, ek)) in c.iter().zip(e).enumerate() {
        if !(ck.re.is_finite() && ck.im.is_finite()) {
            return Err(design_err(format!(
                "{what}: non-finite coefficient of s^{k}"
            )));
        }
        if ck.im.abs() > 1e-9 * ek.max(f64::MIN_POSITIVE) {
            return Err(design_err(format!(
                "{what} are not closed under complex conjugation (the coefficient of s^{k} has \
                 imaginary part {:e}); list a complex pole as one entry, which means its pair",
                ck.im
            )));
        }
        out.push(ck.re);
    }
    Ok(out)
}

/// The coefficients `[a0, a1, a2, a3]` of the desired characteristic polynomial
/// `λ⁴ + a3 λ³ + a2 λ² + a1 λ + a0 = Π (λ - λi)` (Eqs 31-32). `a_k` has units s^(k-4).
///
/// The poles must be closed under conjugation; the imaginary parts of the coefficients then cancel
/// (checked to 1e-9 of each coefficient's scale). Errors: not closed under conjugation, non-finite.
pub fn characteristic_coefficients(poles: &[C64; 4]) -> Result<[f64; 4]> {
    let (c, e) = expand_roots(poles);
    let a = real_coefficients(&c, &e, "the poles")?;
    Ok([a[0], a[1], a[2], a[3]])
}

/// Allocation-free evaluator of `[a0, a1, a2, a3]` (Eqs 31-32) and the gains (Eq 33) for a fixed
/// [`PoleSet`] at a varying Tc: it stores the polynomial of the numeric poles and multiplies it by
/// `(λ + 1/Tc)` once per `-1/Tc` entry. Made by [`PoleSet::placement`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PolePlacement {
    /// Ascending coefficients of the monic polynomial of the numeric (fixed) poles, degree
    /// `4 - n_tc`; higher entries are zero.
    pub(super) fixed: [f64; 5],
    /// How many poles are the symbolic `-1/Tc`.
    pub(super) n_tc: usize,
}

impl PolePlacement {
    /// `[a0, a1, a2, a3]` at toppling time constant `Tc` (s). Allocation-free.
    ///
    /// Errors: `-1/Tc` is used and `Tc` is not positive and finite.
    #[inline]
    pub fn coefficients(&self, Tc: f64) -> Result<[f64; 4]> {
        let mut p = self.fixed;
        if self.n_tc > 0 {
            check_tc(Tc)?;
            let q = [1.0 / Tc];
            for _ in 0..self.n_tc {
                mul_real_poly(&mut p, &q);
            }
        }
        Ok([p[0], p[1], p[2], p[3]])
    }

    /// The gains of Eq 33 for the linearised plant (its Tc resolving `-1/Tc`). Allocation-free
    /// unless it fails. Errors: as [`PolePlacement::coefficients`] and [`BalanceGains::new`].
    #[inline]
    pub fn gains(&self, plant: &LinearPlant) -> Result<BalanceGains> {
        BalanceGains::new(&self.coefficients(plant.Tc)?, plant.Y1, plant.Y2)
    }
}

/// The four feedback gains of the balance control law (Eq 27):
/// `L⃛ = kdd L̈ + kd L̇ + kL L + kq (q2 - u)`, with L in N·m·s and q2, u in rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BalanceGains {
    /// Gain on L̈, 1/s (Eq 33: kdd = -a3).
    pub kdd: f64,
    /// Gain on L̇, 1/s² (Eq 33: kd = -a2 + a0 Y2/Y1).
    pub kd: f64,
    /// Gain on L, 1/s³ (Eq 33: kL = -a1).
    pub kL: f64,
    /// Gain on q2 - u, N·m/(s²·rad) (Eq 33: kq = -a0/Y1).
    pub kq: f64,
}

/// Eq 33 without checks: `kdd = -a3, kd = -a2 + a0 Y2/Y1, kL = -a1, kq = -a0/Y1`, from
/// `a = [a0, a1, a2, a3]` (Eq 31), `Y1` in rad/(N·m·s²) and `Y2` in rad/(N·m) (Eq 12).
///
/// Four flops and a division, no allocation: for the control tick. The caller guarantees
/// `Y1 != 0` and finite inputs (else the gains are infinite or NaN; no panic). [`BalanceGains::new`]
/// is the checked version.
#[inline]
pub fn gains_from_coefficients(a: &[f64; 4], Y1: f64, Y2: f64) -> BalanceGains {
    BalanceGains {
        kdd: -a[3],
        kd: -a[2] + a[0] * Y2 / Y1,
        kL: -a[1],
        kq: -a[0] / Y1,
    }
}

/// Check the plant gains Y1, Y2 (Eq 12) for the design.
pub(super) fn check_plant(Y1: f64, Y2: f64) -> Result<()> {
    if Y1 == 0.0 {
        return Err(design_err(
            "Y1 = 0: c_y = 0, the boundary between stable and unstable equilibrium; no gains \
             place the poles (λ = 0 is a root of Eq 30 whatever the gains, §3.2, §4.1)",
        ));
    }
    if !Y1.is_finite() || !Y2.is_finite() {
        return Err(design_err(format!(
            "Y1 = {Y1}, Y2 = {Y2}: the plant gains must be finite (D = 0? §3.1)"
        )));
    }
    Ok(())
}

impl BalanceGains {
    /// Eq 33, checked: the gains that give the closed loop of Eq 29 the characteristic polynomial
    /// with coefficients `a = [a0, a1, a2, a3]` (Eq 31), for plant gains `Y1` (rad/(N·m·s²)) and
    /// `Y2` (rad/(N·m)). Allocation-free unless it fails.
    ///
    /// Errors: `Y1 = 0` ("c_y = 0, ..."), non-finite inputs, or gains that overflow.
    #[inline]
    pub fn new(a: &[f64; 4], Y1: f64, Y2: f64) -> Result<BalanceGains> {
        check_plant(Y1, Y2)?;
        let g = gains_from_coefficients(a, Y1, Y2);
        if g.kdd.is_finite() && g.kd.is_finite() && g.kL.is_finite() && g.kq.is_finite() {
            Ok(g)
        } else {
            Err(design_err(format!(
                "the gains are not finite (a = {a:?}, Y1 = {Y1}, Y2 = {Y2})"
            )))
        }
    }

    /// Pole placement in one call: the gains placing `poles` (Eqs 31-33) on the linearised plant,
    /// its Tc resolving `-1/Tc`.
    pub fn place(poles: &PoleSet, plant: &LinearPlant) -> Result<BalanceGains> {
        let a = characteristic_coefficients(&poles.resolve(plant.Tc)?)?;
        BalanceGains::new(&a, plant.Y1, plant.Y2)
    }

    /// The coefficients `[a0, a1, a2, a3]` of the closed-loop characteristic polynomial that these
    /// gains produce (Eq 30): `a3 = -kdd, a2 = -(kd + kq Y2), a1 = -kL, a0 = -kq Y1`.
    pub fn characteristic_coefficients(&self, Y1: f64, Y2: f64) -> [f64; 4] {
        [
            -self.kq * Y1,
            -self.kL,
            -(self.kd + self.kq * Y2),
            -self.kdd,
        ]
    }
}

// ---------------------------------------------------------------------------------------------
// Eq 29: the closed loop
// ---------------------------------------------------------------------------------------------

/// The closed-loop matrix of Eq 29 on the state `x = [L̈, L̇, L, q2]`:
/// `[[kdd, kd, kL, kq], [1, 0, 0, 0], [0, 1, 0, 0], [Y2, 0, Y1, 0]]`, so that `ẋ = A x + B u`.
pub fn closed_loop_matrix(gains: &BalanceGains, Y1: f64, Y2: f64) -> Matrix4<f64> {
    Matrix4::new(
        gains.kdd, gains.kd, gains.kL, gains.kq, //
        1.0, 0.0, 0.0, 0.0, //
        0.0, 1.0, 0.0, 0.0, //
        Y2, 0.0, Y1, 0.0,
    )
}

/// The input vector of Eq 29, `B = [-kq, 0, 0, 0]ᵀ` (the input u in rad, Eqs 28/39).
pub fn closed_loop_input(gains: &BalanceGains) -> Vector4<f64> {
    Vector4::new(-gains.kq, 0.0, 0.0, 0.0)
}

/// The output row selecting q2 from the state of Eq 29, `C = [0, 0, 0, 1]` (Eq 35).
pub fn closed_loop_output() -> RowVector4<f64> {
    RowVector4::new(0.0, 0.0, 0.0, 1.0)
}

/// The closed-loop poles (rad/s): the eigenvalues of the Eq 29 matrix, sorted by real then
/// imaginary part. Computed numerically (balanced Schur decomposition), independently of Eq 33,
/// so that they check the design.
///
/// Errors: non-finite gains or plant gains; the eigenvalue iteration fails to converge.
pub fn closed_loop_poles(gains: &BalanceGains, Y1: f64, Y2: f64) -> Result<[C64; 4]> {
    let A = closed_loop_matrix(gains, Y1, Y2);
    let m = DMatrix::from_fn(4, 4, |i, j| A[(i, j)]);
    let mut ev = eigenvalues(m)?;
    ev.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    Ok([ev[0], ev[1], ev[2], ev[3]])
}

/// The largest distance from a requested pole to its computed-back partner (matched greedily,
/// nearest first), relative to the largest requested |λ|.
pub fn pole_mismatch(requested: &[C64; 4], computed: &[C64; 4]) -> f64 {
    let scale = requested.iter().fold(0.0f64, |m, p| m.max(p.norm()));
    let mut free = [true; 4];
    let mut worst = 0.0f64;
    for r in requested {
        let best = (0..4).filter(|&k| free[k]).min_by(|&a, &b| {
            (computed[a] - r)
                .norm()
                .total_cmp(&(computed[b] - r).norm())
        });
        if let Some(k) = best {
            free[k] = false;
            worst = worst.max((computed[k] - r).norm());
        }
    }
    if scale > 0.0 {
        worst / scale
    } else {
        worst
    }
}

/// Checks that the closed loop computed back from the gains has the requested poles (within
/// [`POLE_TOLERANCE`], see [`pole_mismatch`]) and is stable; [`Design::new`] calls it.
pub fn check_realised(requested: &[C64; 4], computed: &[C64; 4]) -> Result<()> {
    let mismatch = pole_mismatch(requested, computed);
    let unstable = computed.iter().any(|p| p.re.is_nan() || p.re >= 0.0);
    if mismatch <= POLE_TOLERANCE && !unstable {
        return Ok(());
    }
    let list = |v: &[C64; 4]| {
        v.iter()
            .map(|p| format!("{p:.6e}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    Err(design_err(format!(
        "the gains do not realise the requested poles: the closed loop computed back from them \
         (eigenvalues of Eq 29) has poles {} for the requested {} (off by {:.1e} of the largest, \
         the tolerance is {POLE_TOLERANCE}){}; choose slower poles",
        list(computed),
        list(requested),
        mismatch,
        if unstable {
            ", some of them unstable"
        } else {
            ""
        }
    )))
}

/// Parlett-Reinsch balancing by powers of 2 (a diagonal similarity, so exact and eigenvalue
/// preserving): it equalizes row and column norms, which matters here because Eq 29's first row
/// holds gains of order |λ|⁴ next to ones.
pub(super) fn balance(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    const RADIX: f64 = 2.0;
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for j in 0..n {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Eigenvalues of a real square matrix, balanced first.
pub(super) fn eigenvalues(mut m: DMatrix<f64>) -> Result<Vec<C64>> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(design_err("a matrix entry is not finite; no eigenvalues"));
    }
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    balance(&mut m);
    let schur = Schur::try_new(m, f64::EPSILON, 100_000)
        .ok_or_else(|| design_err("the eigenvalue (Schur) iteration did not converge"))?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}
