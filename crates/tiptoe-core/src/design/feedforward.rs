//! Eqs 28, 39 and §5.2: the feedforward gains α1, α2; §6.1: the motion controller's PD gains.
#![allow(non_snake_case)]

use serde::Serialize;

use super::*;
use crate::error::Result;

// ---------------------------------------------------------------------------------------------
// Eqs 28, 39 and §5.2: feedforward gains; §6.1: motion controller
// ---------------------------------------------------------------------------------------------

/// The feedforward gains of `u = q + α1 q̇ + α2 q̈` (Eq 28 with the raw command `qc`, Eq 39 with
/// the filtered command `qf`), which contribute the factor `1 + α1 s + α2 s²` to the transfer
/// function (Eqs 38, 40).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct FeedforwardGains {
    /// Velocity feedforward gain α1, s.
    pub alpha1: f64,
    /// Acceleration feedforward gain α2, s².
    pub alpha2: f64,
}

impl FeedforwardGains {
    /// The gains whose polynomial `1 + α1 s + α2 s²` has roots at `zeros` (rad/s): none gives
    /// α1 = α2 = 0; one zero z gives α1 = -1/z, α2 = 0; two zeros z1, z2 (real, or a conjugate
    /// pair) give α2 = 1/(z1 z2), α1 = -(z1 + z2)/(z1 z2). Two zeros at -20 give α1 = 0.1 s,
    /// α2 = 0.0025 s² (§6.1).
    ///
    /// Errors: more than two zeros, a zero at 0 or non-finite, a single complex zero, or two zeros
    /// that are not a conjugate pair.
    pub fn from_zeros(zeros: &[C64]) -> Result<FeedforwardGains> {
        let bad = |z: &C64| !(z.re.is_finite() && z.im.is_finite()) || z.norm() == 0.0;
        if let Some(z) = zeros.iter().find(|z| bad(z)) {
            return Err(design_err(format!(
                "zero {z} is not allowed: zeros must be finite and nonzero (Eq 28)"
            )));
        }
        match zeros {
            [] => Ok(FeedforwardGains::default()),
            [z] if z.im == 0.0 => Ok(FeedforwardGains {
                alpha1: -1.0 / z.re,
                alpha2: 0.0,
            }),
            [z] => Err(design_err(format!(
                "a single complex zero {z} needs its conjugate (α1, α2 are real)"
            ))),
            [z1, z2] => {
                let p = z1 * z2;
                let s = z1 + z2;
                // Exact conjugates give exactly real p and s; allow rounding of the inputs.
                let scale = z1.norm() + z2.norm();
                if p.im.abs() > 1e-12 * scale * scale || s.im.abs() > 1e-12 * scale {
                    return Err(design_err(format!(
                        "zeros {z1} and {z2} are not a conjugate pair (α1, α2 are real)"
                    )));
                }
                Ok(FeedforwardGains {
                    alpha1: -s.re / p.re,
                    alpha2: 1.0 / p.re,
                })
            }
            _ => Err(design_err(format!(
                "{} zeros given, at most 2 are possible (Eq 28)",
                zeros.len()
            ))),
        }
    }

    /// The polynomial `1 + α1 s + α2 s²`.
    pub fn polynomial(&self) -> Polynomial {
        Polynomial::new(vec![1.0, self.alpha1, self.alpha2])
    }
}

/// §5.2: the α1 (s) of Eq 28 (no acausal filter) for zero-delay tracking of a ramp: the transfer
/// function `(n0 + n1 s + ...)/(d0 + d1 s + ...)` of Eq 38 needs `n0/d0 = n1/d1`, i.e.
/// `a0/a0 = a0 α1/a1`, so `α1 = a1/a0`. α2 does not affect it (take α2 = 0, or any value).
///
/// Errors: `a0 = 0` or non-finite.
pub fn ramp_tracking_alpha1(a: &[f64; 4]) -> Result<f64> {
    let alpha1 = a[1] / a[0];
    if alpha1.is_finite() {
        Ok(alpha1)
    } else {
        Err(design_err(format!(
            "a0 = {}: no ramp-tracking α1 (a pole at s = 0?)",
            a[0]
        )))
    }
}

/// The same for Eq 39 with the acausal filter (Eq 40's numerator has `n1/n0 = Tc + α1`):
/// `α1 = a1/a0 - Tc`, `Tc` in s. (§5.2 applies the condition to Eq 28; this is its analogue.)
pub fn ramp_tracking_alpha1_filtered(a: &[f64; 4], Tc: f64) -> Result<f64> {
    Ok(ramp_tracking_alpha1(a)? - Tc)
}

/// The PD gains of the motion controller for y3 (§6.1), a computed-torque law
/// `ÿ3 = ÿ3c + kd (ẏ3c - ẏ3) + kp (y3c - y3)` whose error dynamics `s² + kd s + kp` has the chosen
/// two poles. Two poles at -20 rad/s give kp = 400, kd = 40.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotionGains {
    /// Proportional gain, 1/s²: kp = p1 p2.
    pub kp: f64,
    /// Derivative gain, 1/s: kd = -(p1 + p2).
    pub kd: f64,
}

impl MotionGains {
    /// The gains placing poles `p1`, `p2` (rad/s): both real, or a conjugate pair; both stable.
    pub fn from_poles(p1: C64, p2: C64) -> Result<MotionGains> {
        for p in [p1, p2] {
            if !(p.re.is_finite() && p.im.is_finite()) {
                return Err(design_err(format!("motion pole {p} is not finite")));
            }
            if p.re >= 0.0 {
                return Err(design_err(format!(
                    "motion pole {p} is not stable: it must have a negative real part"
                )));
            }
        }
        let prod = p1 * p2;
        let sum = p1 + p2;
        let scale = p1.norm() + p2.norm();
        if prod.im.abs() > 1e-12 * scale * scale || sum.im.abs() > 1e-12 * scale {
            return Err(design_err(format!(
                "motion poles {p1} and {p2} are not a conjugate pair (the gains are real)"
            )));
        }
        Ok(MotionGains {
            kp: prod.re,
            kd: -sum.re,
        })
    }

    /// Parse two poles, e.g. `-20,-20` or `-10+5i` (a pair), same syntax as [`PoleSet::parse`];
    /// `-1/Tc` is not meaningful here and is rejected.
    pub fn parse(s: &str) -> Result<MotionGains> {
        let entries = normalize(parse_list(s, "motion pole")?, "motion pole")?;
        let n: usize = entries.iter().map(Pole::count).sum();
        if n != 2 {
            return Err(design_err(format!(
                "motion pole list '{s}': {n} poles given, the PD motion controller needs exactly 2"
            )));
        }
        if entries.contains(&Pole::MinusInvTc) {
            return Err(design_err(format!(
                "motion pole list '{s}': -1/Tc belongs to the balance controller, not the motion \
                 controller"
            )));
        }
        let mut v = [C64::new(0.0, 0.0); 2];
        let mut k = 0;
        for e in &entries {
            let (vals, m) = e.values(f64::NAN);
            v[k..k + m].copy_from_slice(&vals[..m]);
            k += m;
        }
        MotionGains::from_poles(v[0], v[1])
    }
}
