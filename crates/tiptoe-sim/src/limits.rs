//! The size of a run, estimated before it starts, and the limits past which `tiptoe run` refuses it.
//!
//! A scenario can ask for far more than it means: `output_dt = 1e-9` asks for ten billion rows of
//! trajectory (memory grows until the allocator gives up), `servo.rate = 1e9` or `end = 1e5` for
//! hours of ticks. [`estimate`] computes, from the resolved scenario alone, the number of output
//! rows, controller ticks, preview-filter samples and the memory the trajectory will take;
//! [`Limits::check`] compares them with stated limits and returns an error that gives the
//! estimate. The limits are generous (the paper's runs are 10⁴ rows and ticks, a thousandth of
//! them); `tiptoe run --allow-large` lifts them.

use crate::scenario::{FilterKind, Scenario, ServoMode};

/// Bytes one trajectory value costs while a run is written: 8 in the trajectory, 8 in the row being
/// collected, and up to 24 as CSV text (`-1.2345678901234567e-100,`).
pub const BYTES_PER_VALUE: f64 = 40.0;

/// What a run will produce, estimated before it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSize {
    /// The simulated span, end - start (s).
    pub span: f64,
    /// Rows of `trajectory.csv`: span / output_dt + 1.
    pub rows: f64,
    /// Columns of `trajectory.csv`.
    pub columns: usize,
    /// Controller ticks of sampled-data control: span × rate (0 for continuous control, whose
    /// evaluations the integrator's step limit bounds), plus the sensor noise's draws when it has
    /// its own rate.
    pub ticks: f64,
    /// Samples the online preview filter integrates over the run: ticks × horizon / dt (0 without
    /// the online filter).
    pub filter_samples: f64,
    /// Memory the trajectory takes while it is written (bytes): rows × columns × [`BYTES_PER_VALUE`].
    pub memory_bytes: f64,
}

/// The estimate for one resolved scenario (one variant).
pub fn estimate(s: &Scenario) -> RunSize {
    let spec = &s.spec;
    let span = spec.time.end - spec.time.start;
    let rows = (span / spec.time.output_dt).floor() + 1.0;
    // a law that cannot be built is reported by the run; estimate with the paper's controller's count
    let columns = crate::sim::scenario_columns(s)
        .map(|c| c.len())
        .unwrap_or(5 * s.robot.dof() + 20);
    let ticks = match (spec.servo.mode, spec.servo.rate) {
        (ServoMode::Sampled, Some(rate)) => (span * rate).ceil(),
        _ => 0.0,
    };
    // the sensor noise's draws, on their own clock, count as ticks
    let ticks = match spec.sensors.noise_rate {
        Some(r) if spec.sensors.qd1_noise_rms > 0.0 => ticks + (span * r).ceil(),
        _ => ticks,
    };
    let f = &spec.controller.filter;
    let filter_samples = if matches!(f.kind, FilterKind::Online | FilterKind::OnlineVarying) {
        // the defaults of the simulator: a look-ahead of 4 Tc (Tc below 10 s for any robot that
        // balances on a human scale; an explicit horizon is used as given) and one sample per tick
        let horizon = f.horizon.unwrap_or(4.0 * f.Tc.unwrap_or(1.0) * f.Tc_scale);
        let dt = f.dt.or(spec.servo.rate.map(|r| 1.0 / r)).unwrap_or(1e-3);
        ticks * (horizon / dt).ceil()
    } else {
        0.0
    };
    RunSize {
        span,
        rows,
        columns,
        ticks,
        filter_samples,
        memory_bytes: rows * columns as f64 * BYTES_PER_VALUE,
    }
}

/// The largest run `tiptoe run` starts without `--allow-large`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Rows of trajectory per variant. Default 2 × 10⁶ (the paper's runs: 6 × 10³).
    pub rows: f64,
    /// Controller ticks per variant. Default 10⁷ (the paper's 1 kHz runs: 1.2 × 10⁴).
    pub ticks: f64,
    /// Preview-filter samples per variant. Default 10¹⁰ (the paper's online filter: about 10⁷).
    pub filter_samples: f64,
    /// Memory of one variant's trajectory (bytes). Default 2 GiB.
    pub memory_bytes: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            rows: 2e6,
            ticks: 1e7,
            filter_samples: 1e10,
            memory_bytes: 2.0 * 1024.0 * 1024.0 * 1024.0,
        }
    }
}

/// A run larger than the limits: what was estimated and which limit it passes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{file}: {variant}this run is too large: {what} (estimated before running: {rows:.3e} rows × {columns} \
     columns of trajectory, {ticks:.3e} controller ticks, {filter_samples:.3e} preview-filter samples, \
     {memory}); check time.end, time.output_dt, servo.rate and controller.filter, or pass --allow-large"
)]
pub struct TooLarge {
    /// The scenario file.
    pub file: String,
    /// `variant "label": ` or empty.
    pub variant: String,
    /// The limit passed, e.g. `2.0e9 rows > the limit 2.0e6 (time.output_dt = 1e-9 s)`.
    pub what: String,
    /// Estimated rows.
    pub rows: f64,
    /// Columns.
    pub columns: usize,
    /// Estimated ticks.
    pub ticks: f64,
    /// Estimated preview-filter samples.
    pub filter_samples: f64,
    /// Estimated memory, in words (`3.2 GiB`).
    pub memory: String,
}

/// Bytes in words: `512 B`, `3.2 MiB`, `1.5 GiB`.
pub fn human_bytes(b: f64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut x = b;
    let mut u = 0;
    while x >= 1024.0 && u + 1 < UNITS.len() {
        x /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{x:.0} {}", UNITS[0])
    } else {
        format!("{x:.1} {}", UNITS[u])
    }
}

impl Limits {
    /// No limit at all (`--allow-large`).
    pub fn none() -> Limits {
        Limits {
            rows: f64::INFINITY,
            ticks: f64::INFINITY,
            filter_samples: f64::INFINITY,
            memory_bytes: f64::INFINITY,
        }
    }

    /// Checks one variant; the error names the first limit passed and gives the whole estimate.
    pub fn check(&self, s: &Scenario) -> Result<RunSize, Box<TooLarge>> {
        let e = estimate(s);
        let spec = &s.spec;
        let what = if e.rows > self.rows {
            Some(format!(
                "{:.3e} rows > the limit {:.1e} (time.output_dt = {} s over {} s)",
                e.rows, self.rows, spec.time.output_dt, e.span
            ))
        } else if e.memory_bytes > self.memory_bytes {
            Some(format!(
                "{} of trajectory > the limit {}",
                human_bytes(e.memory_bytes),
                human_bytes(self.memory_bytes)
            ))
        } else if e.ticks > self.ticks {
            Some(format!(
                "{:.3e} ticks > the limit {:.1e} (servo.rate = {} Hz over {} s)",
                e.ticks,
                self.ticks,
                spec.servo.rate.unwrap_or(0.0),
                e.span
            ))
        } else if e.filter_samples > self.filter_samples {
            Some(format!(
                "{:.3e} preview-filter samples > the limit {:.1e} (controller.filter.horizon / dt per tick)",
                e.filter_samples, self.filter_samples
            ))
        } else {
            None
        };
        match what {
            None => Ok(e),
            Some(what) => Err(Box::new(TooLarge {
                file: s.file.display().to_string(),
                variant: if s.label.is_empty() {
                    String::new()
                } else {
                    format!("variant {:?}: ", s.label)
                },
                what,
                rows: e.rows,
                columns: e.columns,
                ticks: e.ticks,
                filter_samples: e.filter_samples,
                memory: human_bytes(e.memory_bytes),
            })),
        }
    }

    /// Checks every variant of a set.
    pub fn check_set(&self, set: &crate::scenario::ScenarioSet) -> Result<(), Box<TooLarge>> {
        for v in &set.variants {
            self.check(v)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn human_bytes_reads() {
        assert_eq!(human_bytes(512.0), "512 B");
        assert_eq!(human_bytes(3.5 * 1024.0 * 1024.0), "3.5 MiB");
        assert_eq!(human_bytes(2.0 * 1024f64.powi(3)), "2.0 GiB");
    }
}
