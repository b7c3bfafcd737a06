//! Transfer functions as data (Eqs 35-40): polynomials in s, descending coefficients.
#![allow(non_snake_case)]

use std::ops::Mul;

use nalgebra::{DMatrix, SMatrix, SVector};
use serde::{Serialize, Serializer};

use super::*;
use crate::error::Result;

// ---------------------------------------------------------------------------------------------
// Transfer functions as data (Eqs 35-40)
// ---------------------------------------------------------------------------------------------

/// A real polynomial in `s`, held in ascending powers (`c[0] + c[1] s + c[2] s² + ...`), trailing
/// zero coefficients trimmed (the zero polynomial is `[0]`).
///
/// **Serialized in descending powers** (highest first: `[c_n, ..., c_1, c_0]`), the order of
/// python-control's and scipy.signal's `tf(num, den)` and MATLAB's `tf`, so that the JSON lists
/// can be passed to them as they are ([`Polynomial::descending`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    pub(super) coeffs: Vec<f64>,
}

impl Polynomial {
    /// From ascending coefficients; trailing zeros are trimmed.
    pub fn new(mut coeffs: Vec<f64>) -> Polynomial {
        while coeffs.len() > 1 && coeffs.last() == Some(&0.0) {
            coeffs.pop();
        }
        if coeffs.is_empty() {
            coeffs.push(0.0);
        }
        Polynomial { coeffs }
    }

    /// The monic polynomial `Π (s - r)` with the given roots (rad/s), which must be closed under
    /// conjugation (checked as in [`characteristic_coefficients`]).
    pub fn from_roots(roots: &[C64]) -> Result<Polynomial> {
        let (c, e) = expand_roots(roots);
        Ok(Polynomial::new(real_coefficients(&c, &e, "the roots")?))
    }

    /// The polynomial `Π (1 - s/r)` (value 1 at s = 0) with the given nonzero roots, closed under
    /// conjugation: the "time-constant form" used for a transfer function's factors.
    pub fn from_roots_unit_dc(roots: &[C64]) -> Result<Polynomial> {
        if let Some(r) = roots.iter().find(|r| r.norm() == 0.0) {
            return Err(design_err(format!(
                "root {r} at s = 0 has no time-constant form"
            )));
        }
        // With u = 1/r: Π (1 - u s) = s^n Π (1/s - u), so its coefficient of s^k is that of
        // x^(n-k) in Π (x - u): the reversed coefficients.
        let inv: Vec<C64> = roots.iter().map(|r| r.inv()).collect();
        let (c, e) = expand_roots(&inv);
        let mut rc = real_coefficients(&c, &e, "the roots")?;
        rc.reverse();
        Ok(Polynomial::new(rc))
    }

    /// The coefficients, ascending powers.
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// The coefficients in descending powers (highest first), as python-control, scipy.signal and
    /// MATLAB take them.
    pub fn descending(&self) -> Vec<f64> {
        self.coeffs.iter().rev().copied().collect()
    }

    /// The degree (0 for a constant, including the zero polynomial).
    pub fn degree(&self) -> usize {
        self.coeffs.len() - 1
    }

    /// Whether this is the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.coeffs.len() == 1 && self.coeffs[0] == 0.0
    }

    /// The value at the complex frequency `s` (Horner).
    pub fn eval(&self, s: C64) -> C64 {
        self.coeffs
            .iter()
            .rev()
            .fold(C64::new(0.0, 0.0), |acc, &c| acc * s + c)
    }

    /// The derivative `d/ds`.
    pub fn derivative(&self) -> Polynomial {
        if self.coeffs.len() <= 1 {
            return Polynomial::new(vec![0.0]);
        }
        Polynomial::new(
            self.coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, c)| k as f64 * c)
                .collect(),
        )
    }

    /// The roots (rad/s), as the eigenvalues of the balanced companion matrix. A constant has
    /// none. Errors: non-finite coefficients; the zero polynomial; no convergence.
    pub fn roots(&self) -> Result<Vec<C64>> {
        if self.coeffs.iter().any(|c| !c.is_finite()) {
            return Err(design_err("polynomial with a non-finite coefficient"));
        }
        if self.is_zero() {
            return Err(design_err("the zero polynomial has no well-defined roots"));
        }
        let n = self.degree();
        let lead = self.coeffs[n];
        let m = DMatrix::from_fn(n, n, |i, j| {
            if j == n - 1 {
                -self.coeffs[i] / lead
            } else if i == j + 1 {
                1.0
            } else {
                0.0
            }
        });
        eigenvalues(m)
    }
}

impl Serialize for Polynomial {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.descending().serialize(s)
    }
}

impl Mul<&Polynomial> for &Polynomial {
    type Output = Polynomial;
    fn mul(self, rhs: &Polynomial) -> Polynomial {
        let mut out = vec![0.0; self.coeffs.len() + rhs.coeffs.len() - 1];
        for (i, a) in self.coeffs.iter().enumerate() {
            for (j, b) in rhs.coeffs.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        Polynomial::new(out)
    }
}

/// A rational transfer function `num(s)/den(s)` (Eq 36). Serialized as `{"num": [...], "den":
/// [...]}` in descending powers of s, ready for python-control's `tf(num, den)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransferFunction {
    /// Numerator (held in ascending powers of s; serialized descending).
    pub num: Polynomial,
    /// Denominator (held in ascending powers of s; serialized descending).
    pub den: Polynomial,
}

impl TransferFunction {
    /// From numerator and denominator. Errors: zero denominator.
    pub fn new(num: Polynomial, den: Polynomial) -> Result<TransferFunction> {
        if den.is_zero() {
            return Err(design_err("transfer function with a zero denominator"));
        }
        Ok(TransferFunction { num, den })
    }

    /// `k Π(1 - s/z) / Π(1 - s/p)`: DC gain `k`, zeros and poles (rad/s, nonzero, each set closed
    /// under conjugation).
    pub fn from_zeros_poles(k: f64, zeros: &[C64], poles: &[C64]) -> Result<TransferFunction> {
        let num = Polynomial::from_roots_unit_dc(zeros)?;
        let num = Polynomial::new(num.coeffs.iter().map(|c| k * c).collect());
        TransferFunction::new(num, Polynomial::from_roots_unit_dc(poles)?)
    }

    /// The denominator `s⁴ + a3 s³ + a2 s² + a1 s + a0` of Eqs 37, 38, 40.
    fn quartic(a: &[f64; 4]) -> Polynomial {
        Polynomial::new(vec![a[0], a[1], a[2], a[3], 1.0])
    }

    /// Eq 37, from `u` to `q2` under the Eq 33 gains: `a0 (1 - Tc² s²) / (s⁴ + a3 s³ + a2 s² +
    /// a1 s + a0)`, `Tc` in s. The mechanism's zeros are at ±1/Tc.
    pub fn u_to_q2(a: &[f64; 4], Tc: f64) -> TransferFunction {
        TransferFunction {
            num: Polynomial::new(vec![a[0], 0.0, -a[0] * Tc * Tc]),
            den: Self::quartic(a),
        }
    }

    /// Eq 38, from `qc` to `q2` without the acausal filter (u from Eq 28): Eq 37 times
    /// `1 + α1 s + α2 s²`.
    pub fn qc_to_q2(a: &[f64; 4], Tc: f64, ff: &FeedforwardGains) -> TransferFunction {
        let tf = Self::u_to_q2(a, Tc);
        TransferFunction {
            num: &tf.num * &ff.polynomial(),
            den: tf.den,
        }
    }

    /// Eq 40, from `qc` to `q2` with the acausal filter `1/(1 - Tc s)` (u from Eq 39):
    /// `a0 (1 + Tc s)(1 + α1 s + α2 s²) / (s⁴ + a3 s³ + a2 s² + a1 s + a0)`.
    pub fn qc_to_q2_filtered(a: &[f64; 4], Tc: f64, ff: &FeedforwardGains) -> TransferFunction {
        let num = Polynomial::new(vec![a[0], a[0] * Tc]);
        TransferFunction {
            num: &num * &ff.polynomial(),
            den: Self::quartic(a),
        }
    }

    /// `C (s 1 - A)⁻¹ B` (Eqs 35-36) as polynomials, by the Faddeev-LeVerrier recursion:
    /// `det(s 1 - A) = Σ c_k s^k` and `adj(s 1 - A) = Σ_{k=1..N} M_k s^(N-k)` with `M_1 = 1`,
    /// `M_k = A M_(k-1) + c_(N-k+1) 1`, `c_(N-k) = -tr(A M_k)/k`. Errors: non-finite result.
    pub fn from_state_space<const N: usize>(
        A: &SMatrix<f64, N, N>,
        B: &SVector<f64, N>,
        C: &SMatrix<f64, 1, N>,
    ) -> Result<TransferFunction> {
        let mut den = vec![0.0; N + 1];
        den[N] = 1.0;
        let mut num = vec![0.0; N.max(1)];
        let I = SMatrix::<f64, N, N>::identity();
        let mut M = I;
        for k in 1..=N {
            if k > 1 {
                M = A * M + I * den[N - k + 1];
            }
            num[N - k] = (C * M * B)[(0, 0)];
            den[N - k] = -(A * M).trace() / k as f64;
        }
        if num.iter().chain(&den).any(|c| !c.is_finite()) {
            return Err(design_err("state-space transfer function is not finite"));
        }
        TransferFunction::new(Polynomial::new(num), Polynomial::new(den))
    }

    /// The value at the complex frequency `s` (rad/s).
    pub fn eval(&self, s: C64) -> C64 {
        self.num.eval(s) / self.den.eval(s)
    }

    /// The frequency response `G(iω)` at `omega` rad/s.
    pub fn frequency_response(&self, omega: f64) -> C64 {
        self.eval(C64::new(0.0, omega))
    }

    /// The DC gain `G(0) = N(0)/D(0)` (infinite or NaN if `D(0) = 0`). For the balance controller
    /// it is 1: N(0) = D(0) = a0 (Eqs 37-40).
    pub fn dc_gain(&self) -> f64 {
        self.num.coeffs[0] / self.den.coeffs[0]
    }

    /// The ramp delay (s): the steady lag of the response to a ramp, `τ = D'(0)/D(0) - N'(0)/N(0)`
    /// = `-G'(0)/G(0)`. A ramp `r t` gives `q2(t) → G(0) r (t - τ)` once the transients have died
    /// out (stable poles); with `G(0) = 1` this is the delay of Fig 4 / §5.2. `None` if
    /// `N(0) = 0` or `D(0) = 0` (not finite).
    pub fn ramp_delay(&self) -> Option<f64> {
        let n = &self.num.coeffs;
        let d = &self.den.coeffs;
        let n1 = n.get(1).copied().unwrap_or(0.0);
        let d1 = d.get(1).copied().unwrap_or(0.0);
        let tau = d1 / d[0] - n1 / n[0];
        tau.is_finite().then_some(tau)
    }

    /// The poles (roots of the denominator), rad/s.
    pub fn poles(&self) -> Result<Vec<C64>> {
        self.den.roots()
    }

    /// The zeros (roots of the numerator), rad/s.
    pub fn zeros(&self) -> Result<Vec<C64>> {
        self.num.roots()
    }
}
