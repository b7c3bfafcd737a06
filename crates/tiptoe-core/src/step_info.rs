//! Step-response characteristics in the terms of python-control's `step_info` and MATLAB's
//! `stepinfo`: rise time (10% to 90% of the final value), settling time (last entry into the 2%
//! band), settling min/max (after the rise), overshoot and undershoot (% of the final value), peak
//! (largest |y|) and its time, and the steady-state value (the DC gain).
//!
//! Computed on sampled responses by the same sample-based rules as python-control 0.10 (no
//! interpolation between samples), so that feeding the same time grid to `control.step_info`
//! gives the same numbers; the grid of [`StepInfo::of_transfer_function`] is written beside the
//! result (`t_end`, `samples`) for that purpose.
#![allow(non_snake_case)]

use serde::Serialize;

use crate::design::TransferFunction;
use crate::state_space::StateSpace;
use crate::{Error, Result};

/// The 10% and 90% levels of the rise time, as fractions of the final value.
pub const RISE_TIME_LIMITS: (f64, f64) = (0.1, 0.9);
/// The settling band, as a fraction of the final value (2%).
pub const SETTLING_TIME_THRESHOLD: f64 = 0.02;
/// Samples of the response in [`StepInfo::of_transfer_function`].
pub const STEP_SAMPLES: usize = 20_000;

/// Step-response characteristics of a stable system with a nonzero final value. Times in s;
/// values in the output's units per unit of input; overshoot and undershoot in percent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepInfo {
    /// Time from the first sample at 10% of the final value to the first at 90%, s.
    pub rise_time: f64,
    /// First time after which the response stays within 2% of the final value, s.
    pub settling_time: f64,
    /// Smallest value after the rise (at most the final value).
    pub settling_min: f64,
    /// Largest value after the rise (at least the final value).
    pub settling_max: f64,
    /// Overshoot beyond the final value, % of the final value (0 if none).
    pub overshoot: f64,
    /// Largest excursion to the side opposite the final value, % of the final value (0 if none):
    /// the wrong-way motion of a non-minimum-phase loop (Eq 38's zero at +1/Tc).
    pub undershoot: f64,
    /// Largest |y|.
    pub peak: f64,
    /// Time of the peak, s.
    pub peak_time: f64,
    /// The final value (the DC gain).
    pub steady_state_value: f64,
    /// End of the sampled time grid, s (samples at `k t_end / samples`, k = 0..=samples).
    pub t_end: f64,
    /// Number of intervals of the sampled time grid.
    pub samples: usize,
}

fn step_err(reason: impl Into<String>) -> Error {
    Error::Design {
        reason: reason.into(),
    }
}

impl StepInfo {
    /// The characteristics of the sampled response `y` at times `t` (uniform or not) with final
    /// value `final_value`, the response starting from 0 at `t[0]`. Errors: mismatched or empty
    /// samples, a zero or non-finite final value, a response that never reaches 90% of it.
    pub fn from_response(t: &[f64], y: &[f64], final_value: f64) -> Result<StepInfo> {
        StepInfo::from_step(t, y, 0.0, final_value)
    }

    /// The characteristics of a step from `initial` to `final_value` (MATLAB's `stepinfo(y, t,
    /// yfinal, yinit)`): python-control's rules applied to the change `y − initial`, whose final value
    /// is `final_value − initial`; times are from `t[0]`, the step's instant. The rise and settling
    /// levels, the overshoot, the undershoot and the peak are of the change (the peak is the largest
    /// |y − initial|); the settling extremes and the steady-state value are values of `y`. With
    /// `initial` 0 and `t[0]` 0 this is python-control's `step_info(y, t)`. Errors as
    /// [`StepInfo::from_response`], for the change.
    pub fn from_step(t: &[f64], y: &[f64], initial: f64, final_value: f64) -> Result<StepInfo> {
        if t.len() != y.len() || t.is_empty() {
            return Err(step_err(format!(
                "step info from {} times and {} values: they must match and not be empty",
                t.len(),
                y.len()
            )));
        }
        let change = final_value - initial;
        if !(change.is_finite() && change != 0.0) {
            return Err(step_err(format!(
                "step info needs a finite nonzero change, not {change} (from {initial} to \
                 {final_value})"
            )));
        }
        // the change so far, and the time since the step
        let d = |k: usize| y[k] - initial;
        let since = |k: usize| t[k] - t[0];
        let n = y.len();
        let sgn = change.signum();
        let first_at = |level: f64| (0..n).find(|&k| sgn * (d(k) - level * change) >= 0.0);
        let lower = first_at(RISE_TIME_LIMITS.0);
        let upper = first_at(RISE_TIME_LIMITS.1);
        let (Some(lower), Some(upper)) = (lower, upper) else {
            return Err(step_err(format!(
                "the step response does not reach 90% of its final value {final_value} within \
                 {} s",
                since(n - 1)
            )));
        };
        let outside = (0..n)
            .rev()
            .find(|&k| (d(k) / change - 1.0).abs() >= SETTLING_TIME_THRESHOLD);
        let settled = outside.map_or(0, |k| k + 1);
        let settling_time = if settled < n {
            since(settled)
        } else {
            f64::NAN
        };
        let after = &y[upper..];
        let settling_min = after.iter().copied().fold(final_value, f64::min);
        let settling_max = after.iter().copied().fold(final_value, f64::max);
        let y_os = (0..n).map(|k| sgn * d(k)).fold(f64::NEG_INFINITY, f64::max);
        let dy_os = y_os.abs() - change.abs();
        let overshoot = if dy_os > 0.0 {
            (100.0 * dy_os / change).abs()
        } else {
            0.0
        };
        let us = argmin((0..n).map(|k| sgn * d(k)));
        let undershoot = if sgn * d(us) < 0.0 {
            -100.0 * d(us) / change
        } else {
            0.0
        };
        let pk = argmax((0..n).map(|k| d(k).abs()));
        Ok(StepInfo {
            rise_time: t[upper] - t[lower],
            settling_time,
            settling_min,
            settling_max,
            overshoot,
            undershoot,
            peak: d(pk).abs(),
            peak_time: since(pk),
            steady_state_value: final_value,
            t_end: t[n - 1],
            samples: n - 1,
        })
    }

    /// The step characteristics of a proper, stable transfer function with nonzero DC gain, from
    /// its exact response on [`STEP_SAMPLES`] intervals of `[0, t_end]`, `t_end` = ten time
    /// constants of its slowest pole (the response is then within e⁻¹⁰ of its final value).
    ///
    /// Errors: improper, unstable or marginally stable (a pole with Re ≥ 0), zero DC gain.
    pub fn of_transfer_function(tf: &TransferFunction) -> Result<StepInfo> {
        let ss = StateSpace::from_transfer_function(tf, "u", "y")?;
        let slowest = ss
            .poles()
            .iter()
            .map(|p| p.re)
            .fold(f64::NEG_INFINITY, f64::max);
        if slowest.is_nan() || slowest >= 0.0 {
            return Err(step_err(format!(
                "a pole with real part {slowest} ≥ 0: the step response does not settle"
            )));
        }
        let t_end = 10.0 / -slowest;
        let (t, y) = ss.step_response(t_end, STEP_SAMPLES)?;
        StepInfo::from_response(&t, &y, tf.dc_gain())
    }
}

/// Index of the first largest value.
fn argmax(v: impl Iterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (k, x) in v.enumerate() {
        if x > best.1 {
            best = (k, x);
        }
    }
    best.0
}

/// Index of the first smallest value.
fn argmin(v: impl Iterator<Item = f64>) -> usize {
    argmax(v.map(|x| -x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{Design, LinearPlant, PoleSet, ZeroSet, C64};

    #[test]
    fn first_order_lag_has_the_textbook_numbers() {
        // 1/(1 + τ s): rise time τ ln 9, 2% settling τ ln 50, no overshoot
        let tau = 0.05;
        let tf =
            TransferFunction::from_zeros_poles(1.0, &[], &[C64::new(-1.0 / tau, 0.0)]).unwrap();
        let si = StepInfo::of_transfer_function(&tf).unwrap();
        let h = si.t_end / si.samples as f64;
        assert!((si.rise_time - tau * 9f64.ln()).abs() <= h, "{si:?}");
        assert!((si.settling_time - tau * 50f64.ln()).abs() <= h, "{si:?}");
        assert_eq!(si.overshoot, 0.0);
        assert_eq!(si.undershoot, 0.0);
        assert!((si.steady_state_value - 1.0).abs() < 1e-15);
    }

    #[test]
    fn second_order_overshoot_is_the_closed_form() {
        // ωn² / (s² + 2ζωn s + ωn²): overshoot 100 exp(-ζπ/sqrt(1-ζ²)) %
        let (zeta, wn) = (0.3f64, 10.0f64);
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let p = [C64::new(-zeta * wn, wd), C64::new(-zeta * wn, -wd)];
        let tf = TransferFunction::from_zeros_poles(1.0, &[], &p).unwrap();
        let si = StepInfo::of_transfer_function(&tf).unwrap();
        let os = 100.0 * (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((si.overshoot - os).abs() < 1e-3, "{} vs {os}", si.overshoot);
        assert!((si.peak_time - std::f64::consts::PI / wd).abs() <= si.t_end / si.samples as f64);
    }

    #[test]
    fn without_the_filter_the_loop_first_moves_the_wrong_way() {
        // Eq 38 has the mechanism's zero at +1/Tc: undershoot; Eq 40 cancels it (§4.3)
        let (Y1, Y2) = (4.0, -0.407747);
        let Tc = f64::sqrt(-Y2 / Y1);
        let p = PoleSet::parse("-1/Tc,-20,-20,-20").unwrap();
        let z = ZeroSet::parse("-20,-20").unwrap();
        let raw = Design::new_unfiltered(&p, &z, &LinearPlant::with_Tc(Y1, Y2, Tc)).unwrap();
        let filt = Design::new(&p, &z, &LinearPlant::with_Tc(Y1, Y2, Tc)).unwrap();
        let si_raw = StepInfo::of_transfer_function(&raw.tf_without_filter).unwrap();
        let si_filt = StepInfo::of_transfer_function(&filt.tf_with_filter).unwrap();
        assert!(si_raw.undershoot > 1.0, "{si_raw:?}");
        assert_eq!(si_filt.undershoot, 0.0, "{si_filt:?}");
        // with the filter the loop is 1/(1 + 0.05 s) (§6.1)
        assert!(
            (si_filt.rise_time - 0.05 * 9f64.ln()).abs() < 1e-3,
            "{si_filt:?}"
        );
    }

    #[test]
    fn a_step_from_elsewhere_is_the_step_from_zero_moved() {
        // an underdamped response from 0 to 1, then the same from y0 = 2 down to 1.5 starting at t = 3 s
        let t: Vec<f64> = (0..=4000).map(|k| f64::from(k) * 1e-3).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 1.0 - (-2.0 * t).exp() * ((5.0 * t).cos() + 0.4 * (5.0 * t).sin()))
            .collect();
        let (y0, change) = (2.0, -0.5);
        let t2: Vec<f64> = t.iter().map(|x| x + 3.0).collect();
        let y2: Vec<f64> = y.iter().map(|v| y0 + change * v).collect();
        let a = StepInfo::from_response(&t, &y, y[y.len() - 1]).unwrap();
        let b = StepInfo::from_step(&t2, &y2, y0, y2[y2.len() - 1]).unwrap();
        // the same samples cross the same levels: times agree to the rounding of t + 3
        for (x, z) in [
            (a.rise_time, b.rise_time),
            (a.settling_time, b.settling_time),
            (a.peak_time, b.peak_time),
        ] {
            assert!((x - z).abs() < 1e-12, "{a:?}\n{b:?}");
        }
        // percentages and the peak of the change, to the rounding of y0 + change y
        assert!(a.overshoot > 1.0);
        assert!((a.overshoot - b.overshoot).abs() < 1e-9, "{a:?}\n{b:?}");
        assert_eq!(b.undershoot, 0.0);
        assert!((b.peak - 0.5 * a.peak).abs() < 1e-12);
        // the settling extremes and the final value are values of y (the downward step's smallest
        // value is its overshoot)
        assert!((b.settling_min - (y0 + change * a.settling_max)).abs() < 1e-12);
        assert!((b.settling_max - (y0 + change * a.settling_min)).abs() < 1e-12);
        assert_eq!(b.steady_state_value, y2[y2.len() - 1]);
        // no change: an error
        assert!(StepInfo::from_step(&t2, &y2, 1.5, 1.5).is_err());
    }

    #[test]
    fn unstable_or_empty_inputs_are_errors() {
        let tf = TransferFunction::from_zeros_poles(1.0, &[], &[C64::new(1.0, 0.0)]).unwrap();
        assert!(StepInfo::of_transfer_function(&tf)
            .unwrap_err()
            .to_string()
            .contains("does not settle"));
        assert!(StepInfo::from_response(&[], &[], 1.0).is_err());
        assert!(StepInfo::from_response(&[0.0], &[0.0], 0.0).is_err());
    }
}
