//! Step information of a response, in python-control's `step_info` terms, for every step command of a
//! run.
//!
//! For a step of coordinate yK at time `at` from y0 to the commanded value, the response is yK(t) on
//! [at, end), where `end` is the start of the command's next segment or the end of the run. As
//! python-control does for data (`step_info(yout, T)`), the steady-state value is the response's last
//! value in the window, and every quantity is measured on the change y − y0, sample by sample (no
//! interpolation between samples), by the one implementation of [`tiptoe_core::step_info`]:
//!
//! | field | python-control | meaning |
//! |---|---|---|
//! | `rise_time` | `RiseTime` | from 10 % to 90 % of the change (s) |
//! | `settling_time` | `SettlingTime` | from `at` until the response stays within 2 % of the change of its final value (s) |
//! | `settling_min`, `settling_max` | `SettlingMin`, `SettlingMax` | extremes after the rise |
//! | `overshoot` | `Overshoot` | the largest excursion past the final value, % of the change |
//! | `undershoot` | `Undershoot` | the largest excursion the wrong way (below y0 for a rising step), % of the change: the non-minimum-phase dip |
//! | `peak`, `peak_time` | `Peak`, `PeakTime` | the largest |y − y0| and when (s after `at`) |
//! | `steady_state_value` | `SteadyStateValue` | the final value |
//!
//! Times are from the step's `at`; values in the coordinate's units (rad or m).

use serde::Serialize;
use tiptoe_core::command::Segment;

use crate::scenario::Scenario;
use crate::trajectory::Trajectory;

/// python-control's `step_info` of one step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepInfo {
    /// The coordinate stepped (`y2`, `y3`, ...).
    pub coordinate: String,
    /// When the step is commanded (s).
    pub at: f64,
    /// The command before the step.
    pub from: f64,
    /// The command after it.
    pub to: f64,
    /// The end of the window measured (s).
    pub until: f64,
    /// 10 % to 90 % rise time (s); NaN if the response never gets to 90 %.
    pub rise_time: f64,
    /// 2 % settling time from `at` (s); NaN if it never settles in the window.
    pub settling_time: f64,
    /// Smallest value after the rise.
    pub settling_min: f64,
    /// Largest value after the rise.
    pub settling_max: f64,
    /// Overshoot, % of the change.
    pub overshoot: f64,
    /// Wrong-way excursion, % of the change.
    pub undershoot: f64,
    /// The largest |y − y0| (coordinate's units).
    pub peak: f64,
    /// When (s after `at`).
    pub peak_time: f64,
    /// The response's final value in the window.
    pub steady_state_value: f64,
}

/// Step information of the response `y(t)` (samples `t`, `y`, from the step on) to a step from `y0`,
/// in python-control's terms: [`tiptoe_core::step_info::StepInfo::from_step`] with the response's last
/// value as the final value, so exactly python-control's `step_info(y − y0, t − t[0])`. `None` if
/// there are fewer than two samples or the response ends where it began (no change to measure
/// against).
pub fn step_info(t: &[f64], y: &[f64], y0: f64) -> Option<StepInfoValues> {
    let n = t.len().min(y.len());
    if n < 2 {
        return None;
    }
    // the last value is the final one, so the response always reaches 90% of the change: the only
    // error left is a change of zero (or not finite)
    let s = tiptoe_core::step_info::StepInfo::from_step(&t[..n], &y[..n], y0, y[n - 1]).ok()?;
    Some(StepInfoValues {
        rise_time: s.rise_time,
        settling_time: s.settling_time,
        settling_min: s.settling_min,
        settling_max: s.settling_max,
        overshoot: s.overshoot,
        undershoot: s.undershoot,
        peak: s.peak,
        peak_time: s.peak_time,
        steady_state_value: s.steady_state_value,
    })
}

/// The values of [`StepInfo`] without the step's description.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepInfoValues {
    /// See [`StepInfo::rise_time`].
    pub rise_time: f64,
    /// See [`StepInfo::settling_time`].
    pub settling_time: f64,
    /// See [`StepInfo::settling_min`].
    pub settling_min: f64,
    /// See [`StepInfo::settling_max`].
    pub settling_max: f64,
    /// See [`StepInfo::overshoot`].
    pub overshoot: f64,
    /// See [`StepInfo::undershoot`].
    pub undershoot: f64,
    /// See [`StepInfo::peak`].
    pub peak: f64,
    /// See [`StepInfo::peak_time`].
    pub peak_time: f64,
    /// See [`StepInfo::steady_state_value`].
    pub steady_state_value: f64,
}

/// Step information for every `step` segment of every command of a run.
pub fn steps_of_run(s: &Scenario, traj: &Trajectory) -> Vec<StepInfo> {
    let t = traj.t();
    let t_end = t.last().copied().unwrap_or(f64::NAN);
    let mut out = Vec::new();
    for (k, spec) in s.command_specs.iter().enumerate() {
        let coordinate = format!("y{}", k + 2);
        let (Some(y), Some(command)) = (traj.col(&coordinate), s.commands.get(k)) else {
            continue;
        };
        for (i, seg) in spec.segments.iter().enumerate() {
            let Segment::Step { at, to } = seg else {
                continue;
            };
            let until = spec
                .segments
                .get(i + 1)
                .map_or(t_end, |next| next.at().min(t_end));
            let from = command.left_limit(*at).q;
            let idx: Vec<usize> = (0..t.len())
                .filter(|&j| t[j] >= *at && t[j] < until)
                .collect();
            let ts: Vec<f64> = idx.iter().map(|&j| t[j]).collect();
            let ys: Vec<f64> = idx.iter().map(|&j| y[j]).collect();
            let Some(v) = step_info(&ts, &ys, from) else {
                continue;
            };
            out.push(StepInfo {
                coordinate: coordinate.clone(),
                at: *at,
                from,
                to: *to,
                until,
                rise_time: v.rise_time,
                settling_time: v.settling_time,
                settling_min: v.settling_min,
                settling_max: v.settling_max,
                overshoot: v.overshoot,
                undershoot: v.undershoot,
                peak: v.peak,
                peak_time: v.peak_time,
                steady_state_value: v.steady_state_value,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A second-order step response with known numbers: 1 - e^(-t)(cos 2t + sin(2t)/2) to 1, from 0.
    #[test]
    fn an_underdamped_step_has_its_textbook_numbers() {
        let t: Vec<f64> = (0..=20000).map(|k| f64::from(k) * 1e-3).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 1.0 - (-t).exp() * ((2.0 * t).cos() + 0.5 * (2.0 * t).sin()))
            .collect();
        let s = step_info(&t, &y, 0.0).unwrap();
        // ζ = 1/√5, ωn = √5: overshoot e^(-π ζ/√(1-ζ²)) = e^(-π/2), peak at π/ωd = π/2
        let overshoot = 100.0 * (-std::f64::consts::FRAC_PI_2).exp();
        assert!((s.overshoot - overshoot).abs() < 1e-3, "{}", s.overshoot);
        assert!((s.peak_time - std::f64::consts::FRAC_PI_2).abs() < 2e-3);
        assert!((s.peak - (1.0 + overshoot / 100.0)).abs() < 1e-5);
        assert_eq!(s.undershoot, 0.0);
        // settles (2 %) where the envelope √(5/4) e^(-t) ... a time of about 4 s; check it by brute force
        let last_out = t
            .iter()
            .zip(&y)
            .filter(|(_, &v)| (v - y[y.len() - 1]).abs() > 0.02)
            .map(|(&t, _)| t)
            .fold(0.0, f64::max);
        assert!(
            (s.settling_time - last_out).abs() <= 1.5e-3,
            "{} vs {last_out}",
            s.settling_time
        );
        assert!(s.rise_time > 0.3 && s.rise_time < 0.9, "{}", s.rise_time);
    }

    #[test]
    fn a_wrong_way_start_is_undershoot() {
        // a non-minimum-phase response from 1 to 0.5 that first rises to 1.1 (20 % of the change the wrong way)
        let t: Vec<f64> = (0..=1000).map(|k| f64::from(k) * 1e-2).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                1.0 - 0.5 * (1.0 - (-t).exp())
                    + 0.6 * t * (-2.0 * t).exp() * 2.0 * std::f64::consts::E / 2.0
            })
            .collect();
        let s = step_info(&t, &y, 1.0).unwrap();
        let highest = y.iter().copied().fold(f64::MIN, f64::max);
        let expected = 100.0 * (highest - 1.0) / (1.0 - y[y.len() - 1]);
        assert!(
            (s.undershoot - expected).abs() < 1e-9,
            "{} vs {expected}",
            s.undershoot
        );
        assert!(s.undershoot > 10.0);
        assert_eq!(s.overshoot, 0.0);
        // no change at all: nothing to measure
        assert!(step_info(&t, &vec![1.0; t.len()], 1.0).is_none());
    }
}
