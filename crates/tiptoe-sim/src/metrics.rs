//! Metrics: the numbers the paper states about its simulations (§5, §6.1), measured on a
//! simulated [`Trajectory`].
//!
//! A [`Metric`] names one or two columns of the trajectory and a time window; [`evaluate`] turns it
//! into one number. Windows are exact: a window whose ends fall between samples is cut there, the
//! columns being linearly interpolated, and integrals over it (means, RMS values, the delay's
//! least-squares cost) use the trapezoidal rule on the cut samples. The time grid need not be
//! uniform, only non-decreasing.
//!
//! Durations ([`Metric::Reach`], [`Metric::Settle`]) are measured from the window's start `from`,
//! not from t = 0; all times are in seconds.
//!
//! A window may overhang the run by at most one mean sample interval (a run that stops at
//! 11.998 s still serves a window ending at 12 s); anything further is an error, so that a run that
//! stopped early (a fall) is never silently measured over a shorter window.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::trajectory::Trajectory;

/// Half-width of the delay search, s: the lag is sought in `[-DELAY_RANGE, DELAY_RANGE]`.
pub const DELAY_RANGE: f64 = 0.5;

/// Spacing of the coarse delay grid, s (then refined by golden-section search).
const DELAY_GRID_STEP: f64 = 1e-3;

/// Width at which the golden-section refinement of the delay stops, s.
const DELAY_TOLERANCE: f64 = 1e-9;

/// The default `scale` of [`Metric::Rms`] and [`Metric::PeakAbs`].
fn one() -> f64 {
    1.0
}

/// How to turn a trajectory into one number the paper states.
///
/// In a scenario file this is a table tagged by `kind`, e.g.
/// `{ kind = "delay", signal = "y2", reference = "y2c", from = 3.2, to = 3.9 }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Metric {
    /// The least-squares time lag d (s) minimising ∫(signal(t) − reference(t − d))² dt over
    /// [from, to]: the paper's "delay in following the ramps" (≈ 50 ms, §5.1, §6.1).
    ///
    /// d is sought in [−0.5, 0.5] s on a 1 ms grid, then refined by golden-section search; the
    /// reference is linearly interpolated between samples and held at its end values beyond the
    /// run. A minimum on the edge of the search range is an error.
    Delay {
        /// The response column, e.g. `y2`.
        signal: String,
        /// The command column, e.g. `y2c`.
        reference: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
    },
    /// The largest excursion of `signal` beyond `target` in the direction of travel over
    /// [from, to], in the signal's units; 0 if it never passes the target. The direction is the
    /// sign of `target − signal(from)`.
    Overshoot {
        /// The response column.
        signal: String,
        /// Window start, s (the start of the movement).
        from: f64,
        /// Window end, s.
        to: f64,
        /// The value the movement is heading for.
        target: f64,
    },
    /// The largest excursion of `signal` in the *wrong* direction over [from, to]: how far it goes
    /// from its value at `from` away from `target` (the non-minimum-phase dip before a movement), in
    /// the signal's units; 0 if it never moves away. The direction of travel is the sign of
    /// `target − signal(from)`.
    WrongWay {
        /// The response column.
        signal: String,
        /// Window start, s (the start of the movement).
        from: f64,
        /// Window end, s.
        to: f64,
        /// The value the movement is heading for.
        target: f64,
    },
    /// The time (s) after `from` at which `signal` first reaches `target` (the crossing is
    /// linearly interpolated between samples); 0 if it is there at `from`. An error if it never
    /// gets there before `to` (default: the end of the run).
    Reach {
        /// The response column.
        signal: String,
        /// Start of the search, s.
        from: f64,
        /// The value to reach.
        target: f64,
        /// End of the search, s (default: the end of the run).
        #[serde(default)]
        to: Option<f64>,
    },
    /// The settling time (s) after `from`: the time after which |signal − target| stays within
    /// `band` up to `to` (default: the end of the run). 0 if it never leaves the band; an error if
    /// it is still outside the band at `to`.
    Settle {
        /// The response column.
        signal: String,
        /// Start of the movement, s.
        from: f64,
        /// The final value.
        target: f64,
        /// Half-width of the band, in the signal's units.
        band: f64,
        /// End of the window, s (default: the end of the run).
        #[serde(default)]
        to: Option<f64>,
    },
    /// `scale` times the root-mean-square value of `signal` over [from, to]
    /// (e.g. `scale = 57.29578` for degrees).
    Rms {
        /// The column.
        signal: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
        /// Factor applied to the result (default 1).
        #[serde(default = "one")]
        scale: f64,
        /// Subtract the signal's mean over the window first (RMS about the mean).
        #[serde(default)]
        detrend: bool,
    },
    /// RMS of `signal` divided by RMS of `over`, over [from, to].
    RmsRatio {
        /// The numerator column.
        signal: String,
        /// The denominator column.
        over: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
        /// Subtract each signal's mean over the window first.
        #[serde(default)]
        detrend: bool,
    },
    /// `scale` times the largest |signal| (or |signal − reference|) over [from, to] (e.g. the peak
    /// requested torque, the largest tracking error).
    PeakAbs {
        /// The column.
        signal: String,
        /// A column to subtract first (e.g. the command `y2c`).
        #[serde(default)]
        reference: Option<String>,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
        /// Factor applied to the result (default 1).
        #[serde(default = "one")]
        scale: f64,
    },
    /// The largest value of `signal` over [from, to] (e.g. the top of the Tc or Y1 range).
    Max {
        /// The column.
        signal: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
    },
    /// The smallest value of `signal` over [from, to].
    Min {
        /// The column.
        signal: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
    },
    /// The time average of `signal` over [from, to].
    Mean {
        /// The column.
        signal: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
    },
    /// The time average of `signal − reference` over [from, to] (e.g. the steady error caused by
    /// IMU drift, §5.3).
    MeanError {
        /// The response column.
        signal: String,
        /// The command column.
        reference: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
    },
    /// The value of `signal` at the first time in [from, to] at which `when` reaches `reaches` (the
    /// crossing interpolated as in [`Metric::Reach`]): a quantity of the robot at an event of the robot,
    /// e.g. Y1 when the robot's y2 arrives at the end of a ramp (not when the command does). An error if
    /// `when` never gets there.
    ValueWhen {
        /// The column whose value is wanted.
        signal: String,
        /// The column that marks the event.
        when: String,
        /// The value `when` reaches at the event.
        reaches: f64,
        /// Start of the search, s.
        from: f64,
        /// End of the search, s (default: the end of the run).
        #[serde(default)]
        to: Option<f64>,
    },
    /// The value of `signal` at time `t` (linearly interpolated; at a time with two rows, a switching
    /// instant, the later row, i.e. the right limit).
    ValueAt {
        /// The column.
        signal: String,
        /// The time, s.
        t: f64,
    },
    /// The time of the fall (s), or NaN if the robot did not fall.
    FallTime,
}

impl Metric {
    /// The kinds, as a scenario file names them (`kind = "..."`), in the order of the enum.
    pub const KINDS: &'static [&'static str] = &[
        "delay",
        "overshoot",
        "wrong-way",
        "reach",
        "settle",
        "rms",
        "rms-ratio",
        "peak-abs",
        "max",
        "min",
        "mean",
        "mean-error",
        "value-when",
        "value-at",
        "fall-time",
    ];

    /// The trajectory columns it reads.
    pub fn columns(&self) -> Vec<&str> {
        match self {
            Metric::Delay {
                signal, reference, ..
            }
            | Metric::MeanError {
                signal, reference, ..
            } => vec![signal, reference],
            Metric::RmsRatio { signal, over, .. } => vec![signal, over],
            Metric::ValueWhen { signal, when, .. } => vec![signal, when],
            Metric::PeakAbs {
                signal, reference, ..
            } => std::iter::once(signal.as_str())
                .chain(reference.as_deref())
                .collect(),
            Metric::Overshoot { signal, .. }
            | Metric::WrongWay { signal, .. }
            | Metric::Reach { signal, .. }
            | Metric::Settle { signal, .. }
            | Metric::Rms { signal, .. }
            | Metric::Max { signal, .. }
            | Metric::Min { signal, .. }
            | Metric::Mean { signal, .. }
            | Metric::ValueAt { signal, .. } => vec![signal],
            Metric::FallTime => vec![],
        }
    }

    /// Its time window, s: `(from, to)`, `to` `None` for "the end of the run" (`value-at`: `(t, t)`;
    /// `fall-time`: none).
    pub fn window(&self) -> Option<(f64, Option<f64>)> {
        match self {
            Metric::Delay { from, to, .. }
            | Metric::Overshoot { from, to, .. }
            | Metric::WrongWay { from, to, .. }
            | Metric::Rms { from, to, .. }
            | Metric::RmsRatio { from, to, .. }
            | Metric::PeakAbs { from, to, .. }
            | Metric::Max { from, to, .. }
            | Metric::Min { from, to, .. }
            | Metric::Mean { from, to, .. }
            | Metric::MeanError { from, to, .. } => Some((*from, Some(*to))),
            Metric::Reach { from, to, .. }
            | Metric::Settle { from, to, .. }
            | Metric::ValueWhen { from, to, .. } => Some((*from, *to)),
            Metric::ValueAt { t, .. } => Some((*t, Some(*t))),
            Metric::FallTime => None,
        }
    }

    /// A short description for error messages and tables, e.g. `delay of y2 behind y2c`.
    pub fn describe(&self) -> String {
        match self {
            Metric::Delay {
                signal, reference, ..
            } => format!("delay of {signal} behind {reference}"),
            Metric::Overshoot { signal, target, .. } => {
                format!("overshoot of {signal} beyond {target}")
            }
            Metric::WrongWay { signal, target, .. } => {
                format!("wrong-way excursion of {signal} (away from {target})")
            }
            Metric::Reach { signal, target, .. } => format!("time for {signal} to reach {target}"),
            Metric::Settle {
                signal,
                target,
                band,
                ..
            } => {
                format!("settling time of {signal} to {target} ± {band}")
            }
            Metric::Rms {
                signal, detrend, ..
            } => {
                format!(
                    "RMS of {signal}{}",
                    if *detrend { " about its mean" } else { "" }
                )
            }
            Metric::RmsRatio { signal, over, .. } => format!("RMS of {signal} / RMS of {over}"),
            Metric::PeakAbs {
                signal, reference, ..
            } => match reference {
                Some(r) => format!("peak |{signal} − {r}|"),
                None => format!("peak |{signal}|"),
            },
            Metric::Max { signal, .. } => format!("max of {signal}"),
            Metric::Min { signal, .. } => format!("min of {signal}"),
            Metric::Mean { signal, .. } => format!("mean of {signal}"),
            Metric::MeanError {
                signal, reference, ..
            } => format!("mean of {signal} − {reference}"),
            Metric::ValueWhen {
                signal,
                when,
                reaches,
                ..
            } => format!("{signal} when {when} reaches {reaches}"),
            Metric::ValueAt { signal, t } => format!("{signal} at t = {t} s"),
            Metric::FallTime => "fall time".to_string(),
        }
    }
}

/// How a run ended, as far as the metrics need to know.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunInfo {
    /// Time of the fall, s, if the robot fell.
    pub fell_at: Option<f64>,
    /// The outcome in words (e.g. `completed`, `fell at 3.42 s`).
    pub outcome: String,
}

/// Why a metric could not be measured. Each variant names the metric ([`Metric::describe`]).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum MetricError {
    /// The trajectory has no column of that name.
    #[error("{metric}: no column `{column}` in the trajectory (it has: {})", .columns.join(", "))]
    UnknownColumn {
        /// The metric.
        metric: String,
        /// The missing column.
        column: String,
        /// The columns the trajectory has.
        columns: Vec<String>,
    },
    /// The window holds no time (`to <= from`), or the trajectory has fewer than two samples.
    #[error("{metric}: empty window [{from}, {to}] s")]
    EmptyWindow {
        /// The metric.
        metric: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
    },
    /// The window reaches outside the simulated time span.
    #[error("{metric}: window [{from}, {to}] s is outside the run [{start}, {end}] s")]
    OutsideRun {
        /// The metric.
        metric: String,
        /// Window start, s.
        from: f64,
        /// Window end, s.
        to: f64,
        /// First sample time, s.
        start: f64,
        /// Last sample time, s.
        end: f64,
    },
    /// The signal never reached the target in the window.
    #[error("{metric}: never reached {target} by t = {until} s")]
    NeverReached {
        /// The metric.
        metric: String,
        /// The target value.
        target: f64,
        /// End of the search, s.
        until: f64,
    },
    /// The signal was still outside the band at the end of the window.
    #[error("{metric}: still outside {target} ± {band} at t = {until} s")]
    NeverSettled {
        /// The metric.
        metric: String,
        /// The target value.
        target: f64,
        /// Half-width of the band.
        band: f64,
        /// End of the window, s.
        until: f64,
    },
    /// The number is not defined for this data (a zero denominator, no direction of travel, a
    /// delay on the edge of the search range).
    #[error("{metric}: {reason}")]
    Undefined {
        /// The metric.
        metric: String,
        /// What went wrong.
        reason: String,
    },
}

/// Measure `metric` on `traj`. `info` supplies what the trajectory does not hold (the fall time).
pub fn evaluate(metric: &Metric, traj: &Trajectory, info: &RunInfo) -> Result<f64, MetricError> {
    let m = Ctx { metric, traj };
    match metric {
        Metric::Delay {
            signal,
            reference,
            from,
            to,
        } => {
            let s = m.window(signal, *from, *to)?;
            let r = m.col(reference)?;
            delay(&s, traj.t(), r).ok_or_else(|| {
                m.undefined(format!(
                    "the least-squares lag lies on the edge of the search range ±{DELAY_RANGE} s"
                ))
            })
        }
        Metric::Overshoot {
            signal,
            from,
            to,
            target,
        } => {
            let s = m.window(signal, *from, *to)?;
            let direction = travel_direction(&s, *target).ok_or_else(|| {
                m.undefined(format!(
                    "{signal} is already at the target {target} at t = {from} s"
                ))
            })?;
            Ok(s.iter()
                .map(|&(_, v)| direction * (v - target))
                .fold(0.0, f64::max))
        }
        Metric::WrongWay {
            signal,
            from,
            to,
            target,
        } => {
            let s = m.window(signal, *from, *to)?;
            let direction = travel_direction(&s, *target).ok_or_else(|| {
                m.undefined(format!(
                    "{signal} is already at the target {target} at t = {from} s"
                ))
            })?;
            let start = s[0].1;
            Ok(s.iter()
                .map(|&(_, v)| direction * (start - v))
                .fold(0.0, f64::max))
        }
        Metric::Reach {
            signal,
            from,
            target,
            to,
        } => {
            let s = m.window(signal, *from, m.end_or(*to))?;
            reach(&s, *target)
                .map(|t| t - from)
                .ok_or(MetricError::NeverReached {
                    metric: metric.describe(),
                    target: *target,
                    until: last_time(&s),
                })
        }
        Metric::Settle {
            signal,
            from,
            target,
            band,
            to,
        } => {
            let s = m.window(signal, *from, m.end_or(*to))?;
            settle(&s, *target, *band)
                .map(|t| t - from)
                .ok_or(MetricError::NeverSettled {
                    metric: metric.describe(),
                    target: *target,
                    band: *band,
                    until: last_time(&s),
                })
        }
        Metric::Rms {
            signal,
            from,
            to,
            scale,
            detrend,
        } => Ok(scale * rms(&m.window(signal, *from, *to)?, *detrend)),
        Metric::RmsRatio {
            signal,
            over,
            from,
            to,
            detrend,
        } => {
            let num = rms(&m.window(signal, *from, *to)?, *detrend);
            let den = rms(&m.window(over, *from, *to)?, *detrend);
            if den == 0.0 {
                return Err(m.undefined(format!("the RMS of {over} is zero")));
            }
            Ok(num / den)
        }
        Metric::PeakAbs {
            signal,
            reference,
            from,
            to,
            scale,
        } => {
            let s = match reference {
                None => m.window(signal, *from, *to)?,
                Some(r) => m.window_difference(signal, r, *from, *to)?,
            };
            Ok(scale
                * s.iter()
                    .map(|&(_, v)| v.abs())
                    .fold(f64::NEG_INFINITY, f64::max))
        }
        Metric::Max { signal, from, to } => {
            let s = m.window(signal, *from, *to)?;
            Ok(s.iter().map(|&(_, v)| v).fold(f64::NEG_INFINITY, f64::max))
        }
        Metric::Min { signal, from, to } => {
            let s = m.window(signal, *from, *to)?;
            Ok(s.iter().map(|&(_, v)| v).fold(f64::INFINITY, f64::min))
        }
        Metric::Mean { signal, from, to } => Ok(mean(&m.window(signal, *from, *to)?)),
        Metric::MeanError {
            signal,
            reference,
            from,
            to,
        } => {
            let s = m.col(signal)?;
            let r = m.col(reference)?;
            let e: Vec<f64> = s.iter().zip(r).map(|(a, b)| a - b).collect();
            let (from, to) = m.check_window(*from, *to)?;
            Ok(mean(&clip(traj.t(), &e, from, to)))
        }
        Metric::ValueWhen {
            signal,
            when,
            reaches,
            from,
            to,
        } => {
            let w = m.window(when, *from, m.end_or(*to))?;
            let t = reach(&w, *reaches).ok_or(MetricError::NeverReached {
                metric: metric.describe(),
                target: *reaches,
                until: last_time(&w),
            })?;
            Ok(interp(traj.t(), m.col(signal)?, t))
        }
        Metric::ValueAt { signal, t } => {
            let s = m.col(signal)?;
            let (t, _) = m.check_window(*t, *t)?;
            Ok(interp(traj.t(), s, t))
        }
        Metric::FallTime => Ok(info.fell_at.unwrap_or(f64::NAN)),
    }
}

/// The metric being evaluated and its trajectory, for building windows and errors.
struct Ctx<'a> {
    metric: &'a Metric,
    traj: &'a Trajectory,
}

impl Ctx<'_> {
    /// A column, or an error listing the columns there are.
    fn col(&self, name: &str) -> Result<&[f64], MetricError> {
        self.traj
            .col(name)
            .ok_or_else(|| MetricError::UnknownColumn {
                metric: self.metric.describe(),
                column: name.to_string(),
                columns: self.traj.columns.clone(),
            })
    }

    /// `to`, or the last sample time.
    fn end_or(&self, to: Option<f64>) -> f64 {
        to.unwrap_or_else(|| self.traj.t().last().copied().unwrap_or(f64::NAN))
    }

    /// Check [from, to] against the run, clamping an overhang of up to one mean sample interval.
    /// `from == to` is allowed here (a single instant); callers that integrate use [`Ctx::window`].
    fn check_window(&self, from: f64, to: f64) -> Result<(f64, f64), MetricError> {
        let t = self.traj.t();
        let (start, end) = match (t.first(), t.last()) {
            (Some(&a), Some(&b)) if t.len() >= 2 && b > a => (a, b),
            _ => return Err(self.empty(from, to)),
        };
        if from.is_nan() || to.is_nan() || from > to {
            return Err(self.empty(from, to));
        }
        let slack = (end - start) / (t.len() - 1) as f64;
        if from < start - slack || to > end + slack {
            return Err(MetricError::OutsideRun {
                metric: self.metric.describe(),
                from,
                to,
                start,
                end,
            });
        }
        let (a, b) = (from.max(start), to.min(end));
        if a > b {
            return Err(self.empty(from, to));
        }
        Ok((a, b))
    }

    /// The samples of column `name` in [from, to], cut exactly at the ends.
    fn window(&self, name: &str, from: f64, to: f64) -> Result<Vec<(f64, f64)>, MetricError> {
        let f = self.col(name)?;
        let (a, b) = self.check_window(from, to)?;
        if a >= b {
            return Err(self.empty(from, to));
        }
        Ok(clip(self.traj.t(), f, a, b))
    }

    /// The samples of `name` − `reference` in [from, to], cut exactly at the ends.
    fn window_difference(
        &self,
        name: &str,
        reference: &str,
        from: f64,
        to: f64,
    ) -> Result<Vec<(f64, f64)>, MetricError> {
        let (f, r) = (self.col(name)?, self.col(reference)?);
        let e: Vec<f64> = f.iter().zip(r).map(|(a, b)| a - b).collect();
        let (a, b) = self.check_window(from, to)?;
        if a >= b {
            return Err(self.empty(from, to));
        }
        Ok(clip(self.traj.t(), &e, a, b))
    }

    fn empty(&self, from: f64, to: f64) -> MetricError {
        MetricError::EmptyWindow {
            metric: self.metric.describe(),
            from,
            to,
        }
    }

    fn undefined(&self, reason: String) -> MetricError {
        MetricError::Undefined {
            metric: self.metric.describe(),
            reason,
        }
    }
}

/// f linearly interpolated at x on the non-decreasing grid t; held at the end values outside it.
/// At a repeated time (a discontinuity) the later sample wins. `t` and `f` are non-empty.
fn interp(t: &[f64], f: &[f64], x: f64) -> f64 {
    let n = t.len().min(f.len());
    let k = t[..n].partition_point(|&ti| ti <= x);
    if k == 0 {
        return f[0];
    }
    if k == n {
        return f[n - 1];
    }
    let (t0, t1) = (t[k - 1], t[k]);
    if t1 <= t0 {
        return f[k];
    }
    let s = (x - t0) / (t1 - t0);
    f[k - 1] + s * (f[k] - f[k - 1])
}

/// The points (t, f) of the piecewise-linear signal on [from, to]: the interpolated value at
/// `from`, every sample strictly inside, and the interpolated value at `to`.
fn clip(t: &[f64], f: &[f64], from: f64, to: f64) -> Vec<(f64, f64)> {
    let mut out = vec![(from, interp(t, f, from))];
    out.extend(
        t.iter()
            .zip(f)
            .filter(|&(&ti, _)| ti > from && ti < to)
            .map(|(&ti, &fi)| (ti, fi)),
    );
    out.push((to, interp(t, f, to)));
    out
}

/// ∫ g(f) dt over the points by the trapezoidal rule.
fn trapz(p: &[(f64, f64)], g: impl Fn(f64) -> f64) -> f64 {
    p.windows(2)
        .map(|w| 0.5 * (w[1].0 - w[0].0) * (g(w[0].1) + g(w[1].1)))
        .sum()
}

/// Length of the window the points span.
fn duration(p: &[(f64, f64)]) -> f64 {
    last_time(p) - p.first().map_or(0.0, |q| q.0)
}

fn last_time(p: &[(f64, f64)]) -> f64 {
    p.last().map_or(f64::NAN, |q| q.0)
}

/// Time average over the window.
fn mean(p: &[(f64, f64)]) -> f64 {
    trapz(p, |v| v) / duration(p)
}

/// Root-mean-square value over the window, optionally about the mean.
fn rms(p: &[(f64, f64)], detrend: bool) -> f64 {
    let m = if detrend { mean(p) } else { 0.0 };
    (trapz(p, |v| (v - m) * (v - m)) / duration(p)).sqrt()
}

/// +1 if the signal has to rise to reach `target`, −1 if it has to fall, None if it is there.
fn travel_direction(p: &[(f64, f64)], target: f64) -> Option<f64> {
    let start = p.first()?.1;
    if target > start {
        Some(1.0)
    } else if target < start {
        Some(-1.0)
    } else {
        None
    }
}

/// The first time the piecewise-linear signal reaches `target`.
fn reach(p: &[(f64, f64)], target: f64) -> Option<f64> {
    let Some(direction) = travel_direction(p, target) else {
        return p.first().map(|q| q.0);
    };
    let gap = |v: f64| direction * (target - v); // > 0 until reached
    p.windows(2).find(|w| gap(w[1].1) <= 0.0).map(|w| {
        let (g0, g1) = (gap(w[0].1), gap(w[1].1));
        w[0].0 + (w[1].0 - w[0].0) * g0 / (g0 - g1)
    })
}

/// The time after which the piecewise-linear signal stays within `target ± band`; None if it is
/// outside at the end.
fn settle(p: &[(f64, f64)], target: f64, band: f64) -> Option<f64> {
    let outside = |v: f64| (v - target).abs() > band;
    let Some(k) = p.iter().rposition(|q| outside(q.1)) else {
        return p.first().map(|q| q.0);
    };
    let next = p.get(k + 1)?;
    // Enter the band through its edge on the side the signal comes from.
    let (e0, e1) = (p[k].1 - target, next.1 - target);
    let edge = band.copysign(e0);
    Some(p[k].0 + (next.0 - p[k].0) * (e0 - edge) / (e0 - e1))
}

/// Least-squares lag of the signal points `s` behind the reference column `r` (on grid `t`):
/// a 1 ms grid over ±[`DELAY_RANGE`], then golden-section search between the neighbours of the
/// best grid point. None if the best grid point is on the edge of the range.
fn delay(s: &[(f64, f64)], t: &[f64], r: &[f64]) -> Option<f64> {
    let cost = |d: f64| -> f64 {
        s.windows(2)
            .map(|w| {
                let e0 = w[0].1 - interp(t, r, w[0].0 - d);
                let e1 = w[1].1 - interp(t, r, w[1].0 - d);
                0.5 * (w[1].0 - w[0].0) * (e0 * e0 + e1 * e1)
            })
            .sum()
    };
    let n = (2.0 * DELAY_RANGE / DELAY_GRID_STEP).round() as usize;
    let grid = |k: usize| -DELAY_RANGE + k as f64 * DELAY_GRID_STEP;
    let (best, _) = (0..=n)
        .map(|k| (k, cost(grid(k))))
        .filter(|(_, c)| c.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    if best == 0 || best == n {
        return None;
    }
    Some(golden_section(cost, grid(best - 1), grid(best + 1)))
}

/// The minimiser of a unimodal `f` on [a, b], to within [`DELAY_TOLERANCE`].
fn golden_section(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let mut x1 = b - ratio * (b - a);
    let mut x2 = a + ratio * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    while b - a > DELAY_TOLERANCE {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - ratio * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + ratio * (b - a);
            f2 = f(x2);
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kinds_are_those_a_scenario_may_name() {
        #[derive(Debug, Deserialize)]
        struct One {
            #[allow(dead_code)]
            metric: Metric,
        }
        let e = toml::from_str::<One>("metric = { kind = \"no-such-kind\" }").unwrap_err();
        let text = e.to_string();
        let listed: Vec<&str> = text
            .split("expected one of ")
            .nth(1)
            .unwrap_or_else(|| panic!("{text}"))
            .split(',')
            .map(|k| k.trim().trim_matches('`'))
            .map(|k| k.split('`').next().unwrap_or(k))
            .collect();
        assert_eq!(listed, Metric::KINDS, "{text}");
    }

    /// A trajectory sampled every `dt` on [t0, t1] with the given columns as functions of t.
    fn synth(t0: f64, t1: f64, dt: f64, cols: &[(&str, &dyn Fn(f64) -> f64)]) -> Trajectory {
        let n = ((t1 - t0) / dt).round() as usize;
        let mut names = vec!["t".to_string()];
        names.extend(cols.iter().map(|(c, _)| c.to_string()));
        let mut traj = Trajectory::new(names);
        for k in 0..=n {
            let t = t0 + k as f64 * dt;
            let mut row = vec![t];
            row.extend(cols.iter().map(|(_, f)| f(t)));
            traj.push(&row);
        }
        traj
    }

    fn eval(m: &Metric, traj: &Trajectory) -> Result<f64, MetricError> {
        evaluate(m, traj, &RunInfo::default())
    }

    /// A command: 0 until 1 s, a ramp of slope 2 rad/s to 2 s, then held at 2.
    fn ramp(t: f64) -> f64 {
        2.0 * (t - 1.0).clamp(0.0, 1.0)
    }

    #[test]
    fn delay_of_a_delayed_ramp() {
        let traj = synth(
            0.0,
            4.0,
            0.002,
            &[("y2c", &ramp), ("y2", &|t| ramp(t - 0.05))],
        );
        let m = Metric::Delay {
            signal: "y2".into(),
            reference: "y2c".into(),
            from: 1.2,
            to: 1.9,
        };
        // Near d = 0.05 both signals are straight lines on the window (reference evaluated on
        // [1.149, 1.851]), so linear interpolation is exact and the cost is exactly k²T(d − 0.05)²:
        // only the golden-section tolerance (1e-9 s) and rounding remain. 1e-7 leaves margin.
        let d = eval(&m, &traj).unwrap();
        assert!((d - 0.05).abs() < 1e-7, "delay {d}");
    }

    #[test]
    fn delay_of_a_first_order_lag_is_its_time_constant() {
        // The paper's closed loop 1/(1 + 0.05 s) driven by a ramp of slope k from t = 1:
        // y(t) = k (t − 1 − τ) + k τ e^{−(t−1)/τ}. From t = 1.5 the transient is k τ e^{−10}
        // ≈ 4.5e-5 k τ, which shifts the fitted lag by about τ e^{−10} ≈ 2.3e-6 s; the window ends
        // before the ramp does, so 1e-5 is a safe bound.
        let tau = 0.05;
        let k = 2.0;
        let y = move |t: f64| {
            let s = (t - 1.0).max(0.0);
            k * (s - tau) + k * tau * (-s / tau).exp()
        };
        let r = move |t: f64| k * (t - 1.0).max(0.0);
        let traj = synth(0.0, 3.0, 0.002, &[("y2c", &r), ("y2", &y)]);
        let m = Metric::Delay {
            signal: "y2".into(),
            reference: "y2c".into(),
            from: 1.5,
            to: 2.5,
        };
        let d = eval(&m, &traj).unwrap();
        assert!((d - tau).abs() < 1e-5, "delay {d}");
    }

    #[test]
    fn delay_of_a_sine_and_negative_delay() {
        let w = 2.0 * std::f64::consts::PI;
        let traj = synth(
            0.0,
            5.0,
            0.002,
            &[
                ("c", &move |t: f64| (w * t).sin()),
                ("late", &move |t: f64| (w * (t - 0.05)).sin()),
                ("early", &move |t: f64| (w * (t + 0.03)).sin()),
            ],
        );
        // Interpolating the reference (2 ms steps) errs by at most h²ω²/8 ≈ 2e-5 of the amplitude,
        // periodic with the samples; the lag it induces is of order 2e-5/ω ≈ 3e-6 s. Bound 1e-4.
        for (signal, lag) in [("late", 0.05), ("early", -0.03)] {
            let m = Metric::Delay {
                signal: signal.into(),
                reference: "c".into(),
                from: 1.0,
                to: 4.0,
            };
            let d = eval(&m, &traj).unwrap();
            assert!((d - lag).abs() < 1e-4, "{signal}: delay {d}");
        }
    }

    #[test]
    fn delay_beyond_the_search_range_is_an_error() {
        let traj = synth(
            0.0,
            4.0,
            0.002,
            &[("y2c", &ramp), ("y2", &|t| ramp(t - 0.8))],
        );
        let m = Metric::Delay {
            signal: "y2".into(),
            reference: "y2c".into(),
            from: 1.9,
            to: 2.5,
        };
        assert!(matches!(
            eval(&m, &traj),
            Err(MetricError::Undefined { .. })
        ));
    }

    /// A damped step response to 1 from t = 1: 1 − e^{−ζωs}(cos ω_d s + ζω/ω_d sin ω_d s).
    fn damped(t: f64) -> f64 {
        let (zeta, wn) = (0.3_f64, 10.0_f64);
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let s = (t - 1.0).max(0.0);
        1.0 - (-zeta * wn * s).exp() * ((wd * s).cos() + zeta * wn / wd * (wd * s).sin())
    }

    #[test]
    fn wrong_way_of_a_non_minimum_phase_step() {
        // (1 - 3 s) e^{-s}-like dip: y = 1 - (1 + 2s) e^{-2s} - 0.5 s e^{-4s}... simpler: a dip of
        // exactly 0.25 below the start at s = 0.5, then the rise to 1.
        let dip = |t: f64| {
            let s = (t - 1.0).max(0.0);
            if s < 1.0 {
                -(std::f64::consts::PI * s).sin() * 0.25
            } else {
                (s - 1.0).min(1.0)
            }
        };
        let traj = synth(0.0, 4.0, 0.001, &[("y", &dip), ("down", &|t| -dip(t))]);
        for (signal, target) in [("y", 1.0), ("down", -1.0)] {
            let m = Metric::WrongWay {
                signal: signal.into(),
                from: 1.0,
                to: 4.0,
                target,
            };
            let w = eval(&m, &traj).unwrap();
            assert!((w - 0.25).abs() < 1e-9, "{signal}: wrong-way {w}");
        }
        // a monotone rise never goes the wrong way
        let m = Metric::WrongWay {
            signal: "y".into(),
            from: 2.0,
            to: 4.0,
            target: 1.0,
        };
        assert_eq!(eval(&m, &traj).unwrap(), 0.0);
    }

    #[test]
    fn overshoot_of_a_damped_step() {
        let traj = synth(
            0.0,
            4.0,
            0.001,
            &[("y", &damped), ("down", &|t| -damped(t))],
        );
        // Peak overshoot of a second-order system: exp(−πζ/√(1−ζ²)) ≈ 0.3723 at s = π/ω_d.
        // The peak is flat, so 1 ms sampling misses it by at most ½ y''(peak)·(0.5 ms)² ≈ 1.2e-5.
        let zeta = 0.3_f64;
        let expected = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        for (signal, target) in [("y", 1.0), ("down", -1.0)] {
            let m = Metric::Overshoot {
                signal: signal.into(),
                from: 1.0,
                to: 4.0,
                target,
            };
            let o = eval(&m, &traj).unwrap();
            assert!(
                (o - expected).abs() < 2e-5,
                "{signal}: overshoot {o} vs {expected}"
            );
        }
        // A target it never passes: no overshoot.
        let m = Metric::Overshoot {
            signal: "y".into(),
            from: 1.0,
            to: 4.0,
            target: 2.0,
        };
        assert_eq!(eval(&m, &traj).unwrap(), 0.0);
    }

    #[test]
    fn reach_interpolates_the_crossing() {
        let traj = synth(0.0, 4.0, 0.002, &[("y", &ramp)]);
        // The ramp is linear between samples, so the interpolated crossing is exact: 2(t − 1) = 1.5
        // at t = 1.75, i.e. 0.75 s after `from` = 1; only rounding remains.
        let m = Metric::Reach {
            signal: "y".into(),
            from: 1.0,
            target: 1.5,
            to: None,
        };
        assert!((eval(&m, &traj).unwrap() - 0.75).abs() < 1e-12);
        let m = Metric::Reach {
            signal: "y".into(),
            from: 0.5,
            target: 1.5,
            to: Some(1.6),
        };
        assert!(matches!(
            eval(&m, &traj),
            Err(MetricError::NeverReached { .. })
        ));
    }

    #[test]
    fn settle_of_a_damped_step() {
        let traj = synth(0.0, 4.0, 0.0005, &[("y", &damped)]);
        let m = Metric::Settle {
            signal: "y".into(),
            from: 1.0,
            target: 1.0,
            band: 0.02,
            to: None,
        };
        let ts = eval(&m, &traj).unwrap();
        // The exact settling time: the last s at which |y − 1| = 0.02, found by bisection on the
        // continuous response near the envelope estimate −ln(0.02 √(1−ζ²))/(ζω) ≈ 1.29 s.
        let e = |s: f64| (damped(1.0 + s) - 1.0).abs() - 0.02;
        let mut last = 0.0;
        let mut s = 0.0;
        while s < 3.0 {
            if e(s) > 0.0 && e(s + 1e-4) <= 0.0 {
                let (mut a, mut b) = (s, s + 1e-4);
                for _ in 0..60 {
                    let mid = 0.5 * (a + b);
                    if e(mid) > 0.0 {
                        a = mid
                    } else {
                        b = mid
                    }
                }
                last = a;
            }
            s += 1e-4;
        }
        assert!(last > 1.0 && last < 1.6, "reference settling time {last}");
        // Linear interpolation over a 0.5 ms step errs by about ½ y''·h² / |y'| at the crossing:
        // with |y''| ≲ ω²·0.04 = 4 and |y'| ≈ 0.1 there, about 5e-6 s. Bound 1e-4 s.
        assert!((ts - last).abs() < 1e-4, "settle {ts} vs {last}");
        let m = Metric::Settle {
            signal: "y".into(),
            from: 1.0,
            target: 1.0,
            band: 0.02,
            to: Some(1.5),
        };
        assert!(matches!(
            eval(&m, &traj),
            Err(MetricError::NeverSettled { .. })
        ));
        let m = Metric::Settle {
            signal: "y".into(),
            from: 1.0,
            target: 0.5,
            band: 1.0,
            to: None,
        };
        assert_eq!(eval(&m, &traj).unwrap(), 0.0);
    }

    #[test]
    fn rms_of_a_sine() {
        let a = 0.7;
        let w = 2.0 * std::f64::consts::PI * 3.0;
        let traj = synth(
            0.0,
            2.0,
            0.002,
            &[
                ("s", &move |t: f64| a * (w * t).sin()),
                ("o", &move |t: f64| 5.0 + a * (w * t).sin()),
                ("d", &move |t: f64| 2.0 * a * (w * t).sin()),
            ],
        );
        // The trapezoidal rule is exact (to rounding) for a trigonometric polynomial over whole
        // periods when the period holds many samples, so A/√2 is hit to ~1e-15.
        let rms = |signal: &str, detrend| Metric::Rms {
            signal: signal.into(),
            from: 0.0,
            to: 1.0,
            scale: 1.0,
            detrend,
        };
        let expected = a / 2f64.sqrt();
        assert!((eval(&rms("s", false), &traj).unwrap() - expected).abs() < 1e-12);
        assert!((eval(&rms("o", true), &traj).unwrap() - expected).abs() < 1e-12);
        let plain = (25.0 + a * a / 2.0_f64).sqrt();
        assert!((eval(&rms("o", false), &traj).unwrap() - plain).abs() < 1e-12);
        let m = Metric::RmsRatio {
            signal: "d".into(),
            over: "s".into(),
            from: 0.0,
            to: 1.0,
            detrend: false,
        };
        assert!((eval(&m, &traj).unwrap() - 2.0).abs() < 1e-12);
        let m = Metric::Mean {
            signal: "o".into(),
            from: 0.0,
            to: 1.0,
        };
        assert!((eval(&m, &traj).unwrap() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn windows_cut_between_samples() {
        // f = t is linear, so cut points and the trapezoidal rule are exact: the mean of t over
        // [0.1003, 0.4007] is their midpoint, and the extremes are the window ends.
        let traj = synth(0.0, 1.0, 0.002, &[("f", &|t| t), ("g", &|t| 3.0 * t - 1.0)]);
        let (from, to) = (0.1003, 0.4007);
        let v = |m| eval(&m, &traj).unwrap();
        assert!(
            (v(Metric::Mean {
                signal: "f".into(),
                from,
                to
            }) - 0.2505)
                .abs()
                < 1e-12
        );
        assert!(
            (v(Metric::Max {
                signal: "f".into(),
                from,
                to
            }) - to)
                .abs()
                < 1e-12
        );
        assert!(
            (v(Metric::Min {
                signal: "f".into(),
                from,
                to
            }) - from)
                .abs()
                < 1e-12
        );
        assert!(
            (v(Metric::PeakAbs {
                signal: "g".into(),
                reference: None,
                from: 0.0,
                to: 0.2,
                scale: 2.0
            }) - 2.0)
                .abs()
                < 1e-12
        );
        assert!(
            (v(Metric::ValueAt {
                signal: "g".into(),
                t: 0.5001
            }) - 0.5003)
                .abs()
                < 1e-12
        );
        // mean of (3t − 1) − t = 2t − 1 over [0, 1] is 0.
        let m = Metric::MeanError {
            signal: "g".into(),
            reference: "f".into(),
            from: 0.0,
            to: 1.0,
        };
        assert!(v(m).abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_metric_and_the_problem() {
        let traj = synth(0.0, 1.0, 0.002, &[("f", &|t| t)]);
        let err = eval(
            &Metric::Mean {
                signal: "nope".into(),
                from: 0.0,
                to: 1.0,
            },
            &traj,
        )
        .unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("mean of nope") && text.contains("`nope`") && text.contains("t, f"),
            "{text}"
        );
        let err = eval(
            &Metric::Mean {
                signal: "f".into(),
                from: 0.5,
                to: 0.5,
            },
            &traj,
        )
        .unwrap_err();
        assert!(matches!(err, MetricError::EmptyWindow { .. }), "{err}");
        let err = eval(
            &Metric::Mean {
                signal: "f".into(),
                from: 0.5,
                to: 2.0,
            },
            &traj,
        )
        .unwrap_err();
        assert!(matches!(err, MetricError::OutsideRun { .. }), "{err}");
        // An overhang within one sample interval is clamped.
        assert!(eval(
            &Metric::Mean {
                signal: "f".into(),
                from: 0.5,
                to: 1.001
            },
            &traj
        )
        .is_ok());
        let empty = Trajectory::new(vec!["t".into(), "f".into()]);
        let err = eval(
            &Metric::ValueAt {
                signal: "f".into(),
                t: 0.0,
            },
            &empty,
        )
        .unwrap_err();
        assert!(matches!(err, MetricError::EmptyWindow { .. }), "{err}");
    }

    #[test]
    fn value_when_the_response_arrives_and_error_peaks() {
        // y lags the ramp command by 0.1 s; Y follows y (Y = 10 y). Y when the *response* reaches 2 is
        // 20, at t = 2.1 s; at the end of the command (t = 2) it is still 18.
        let traj = synth(
            0.0,
            4.0,
            1e-3,
            &[
                ("yc", &ramp),
                ("y", &|t| ramp(t - 0.1)),
                ("Y", &|t| 10.0 * ramp(t - 0.1)),
            ],
        );
        let when = |to| Metric::ValueWhen {
            signal: "Y".into(),
            when: "y".into(),
            reaches: 2.0,
            from: 1.5,
            to,
        };
        let v = eval(&when(None), &traj).unwrap();
        assert!((v - 20.0).abs() < 1e-9, "{v}");
        let at_command_end = eval(
            &Metric::ValueAt {
                signal: "Y".into(),
                t: 2.0,
            },
            &traj,
        )
        .unwrap();
        assert!((at_command_end - 18.0).abs() < 1e-9, "{at_command_end}");
        assert!(matches!(
            eval(&when(Some(2.05)), &traj),
            Err(MetricError::NeverReached { .. })
        ));
        // the largest |y - yc| is slope × lag = 0.2, during the ramp
        let e = eval(
            &Metric::PeakAbs {
                signal: "y".into(),
                reference: Some("yc".into()),
                from: 0.0,
                to: 4.0,
                scale: 1.0,
            },
            &traj,
        )
        .unwrap();
        assert!((e - 0.2).abs() < 1e-9, "{e}");
    }

    #[test]
    fn fall_time() {
        let traj = synth(0.0, 1.0, 0.01, &[]);
        assert!(eval(&Metric::FallTime, &traj).unwrap().is_nan());
        let info = RunInfo {
            fell_at: Some(0.42),
            outcome: "fell at 0.42 s".into(),
        };
        assert_eq!(evaluate(&Metric::FallTime, &traj, &info).unwrap(), 0.42);
    }

    #[test]
    fn metrics_read_from_toml() {
        #[derive(Deserialize)]
        struct Claim {
            metric: Metric,
        }
        let c: Claim = toml::from_str(
            r#"metric = { kind = "rms-ratio", signal = "a", over = "b", from = 1, to = 2.5 }"#,
        )
        .unwrap();
        assert_eq!(
            c.metric,
            Metric::RmsRatio {
                signal: "a".into(),
                over: "b".into(),
                from: 1.0,
                to: 2.5,
                detrend: false
            }
        );
        let c: Claim = toml::from_str(
            r#"metric = { kind = "peak-abs", signal = "tau_cmd2", from = 1, to = 2 }"#,
        )
        .unwrap();
        assert_eq!(
            c.metric,
            Metric::PeakAbs {
                signal: "tau_cmd2".into(),
                reference: None,
                from: 1.0,
                to: 2.0,
                scale: 1.0
            }
        );
        let c: Claim = toml::from_str(r#"metric = { kind = "fall-time" }"#).unwrap();
        assert_eq!(c.metric, Metric::FallTime);
        assert!(toml::from_str::<Claim>(
            r#"metric = { kind = "max", signal = "Tc", from = 0, to = 1, typo = 3 }"#
        )
        .is_err());
    }
}
