//! Speed against excursion: each controller's own speed swept on one scenario, and the trade-off the
//! paper names (§5.2, §5.6) read off as curves — settling time against the wrong-way excursion (and
//! against the peak torque), one curve per controller.
//!
//! A trade-off file (TOML) names a scenario and, per curve, one of its variants, a list of speeds and the
//! keys that a speed sets (dotted keys as in [`crate::overrides`], with `{p}` in a value standing for the
//! speed):
//!
//! ```toml
//! name = "fig12-tradeoff"
//! title = "Fig 12's step: settling time against wrong-way excursion"
//! scenario = "../fig12-step-comparison.toml"
//! settle = { kind = "settle", signal = "q2", from = 0.0, target = 0.0, band = 0.01 }
//! wrong_way = { kind = "wrong-way", signal = "q2", from = 0.0, to = 3.0, target = 0.0 }
//! peak_torque = { kind = "peak-abs", signal = "tau2", from = -0.5, to = 3.0 }
//!
//! [[curve]]
//! label = "new controller"
//! variant = "new controller"
//! speed = "p (rad/s): poles -1/Tc, -p, -p, -p; zeros -p, -p"
//! speeds = [10, 20, 30]
//! set = { "controller.poles" = "-1/Tc,-{p},-{p},-{p}", "controller.zeros" = "-{p},-{p}" }
//! ```
//!
//! Every point is one run of the variant with the keys set; a run that falls (or whose metric cannot
//! be measured, e.g. it never settles) is kept in the CSV with its outcome and left out of the curve.
//! The race is the same curves' variants as the scenario has them (no speed set), measured by all six
//! metrics (`reach`, `settle`, `overshoot`, `wrong_way`, `peak_torque`, `peak_lean`); `[[not_run]]`
//! rows name controllers that are not run, and why.
//!
//! Output: `race.csv`/`race.md` (the race table), `tradeoff.csv`/`tradeoff.md` (curve, speed, the
//! three metrics, outcome) and `NAME.png`/`.svg`.

use crate::metrics::{evaluate, Metric, RunInfo};
use crate::output::OutputDir;
use crate::overrides::Override;
use crate::plot::{render, Figure, Panel, Series};
use crate::scenario::{ScenarioError, ScenarioSource};
use crate::sim::{run, Outcome};
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A trade-off file (see the module docs).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TradeoffSpec {
    /// Name of the output folder and of the plot.
    pub name: String,
    /// Title above the plot.
    #[serde(default)]
    pub title: String,
    /// What the study shows (free text).
    #[serde(default)]
    pub description: String,
    /// The scenario file, relative to the trade-off file.
    pub scenario: PathBuf,
    /// The settling-time metric (s).
    pub settle: Metric,
    /// The wrong-way excursion metric (rad).
    pub wrong_way: Metric,
    /// The peak-torque metric (N m).
    pub peak_torque: Metric,
    /// The race (each curve's variant as the scenario has it): time to first reach the target (s).
    pub reach: Metric,
    /// The race: overshoot (rad).
    pub overshoot: Metric,
    /// The race: peak lean (rad).
    pub peak_lean: Metric,
    /// Rows of the race table for controllers that are not run, with the reason (e.g. not reconstructed).
    #[serde(default)]
    pub not_run: Vec<NotRun>,
    /// One curve per controller.
    pub curve: Vec<CurveSpec>,
}

/// A controller of the race that is not run, and why.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NotRun {
    /// The controller.
    pub label: String,
    /// Why it is not run.
    pub reason: String,
}

/// One row of the race: a curve's variant as the scenario has it.
#[derive(Debug, Clone)]
pub struct RaceRow {
    /// The curve's label.
    pub curve: String,
    /// Time to first reach the target (s).
    pub reach: Option<f64>,
    /// Settling time (s).
    pub settle: Option<f64>,
    /// Overshoot (rad).
    pub overshoot: Option<f64>,
    /// Largest wrong-way excursion (rad).
    pub wrong_way: Option<f64>,
    /// Peak torque (N m).
    pub peak_torque: Option<f64>,
    /// Peak lean (rad).
    pub peak_lean: Option<f64>,
    /// How the run ended, or why a metric was not measured.
    pub outcome: String,
}

/// One controller's speed sweep.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurveSpec {
    /// Legend text.
    pub label: String,
    /// The scenario's variant to run.
    pub variant: String,
    /// What the speed is, in words (with its unit).
    #[serde(default)]
    pub speed: String,
    /// The speeds.
    pub speeds: Vec<f64>,
    /// Dotted keys and their values, `{p}` standing for the speed.
    pub set: BTreeMap<String, String>,
}

/// One run of a curve.
#[derive(Debug, Clone)]
pub struct Point {
    /// The curve's label.
    pub curve: String,
    /// The speed.
    pub speed: f64,
    /// Settling time (s), if measured.
    pub settle: Option<f64>,
    /// Wrong-way excursion (rad), if measured.
    pub wrong_way: Option<f64>,
    /// Peak torque (N m), if measured.
    pub peak_torque: Option<f64>,
    /// How the run ended, or why a metric was not measured.
    pub outcome: String,
}

/// Why a trade-off could not be run.
#[derive(Debug, thiserror::Error)]
pub enum TradeoffError {
    /// The trade-off file is unreadable or malformed.
    #[error("{file}: {reason}")]
    Spec {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// The scenario (or a variant with the keys set) is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A run could not be set up.
    #[error("{curve} at speed {speed}: {reason}")]
    Run {
        /// The curve.
        curve: String,
        /// The speed.
        speed: f64,
        /// Why.
        reason: String,
    },
    /// Output could not be written.
    #[error("{dir}: {reason}")]
    Output {
        /// The folder.
        dir: String,
        /// Why.
        reason: String,
    },
}

/// A trade-off file read and checked: the spec and the scenario it sweeps.
#[derive(Debug, Clone)]
pub struct Tradeoff {
    /// The file.
    pub file: PathBuf,
    /// Its contents.
    pub spec: TradeoffSpec,
    /// The scenario.
    pub source: ScenarioSource,
}

fn format_speed(p: f64) -> String {
    format!("{p}")
}

impl Tradeoff {
    /// Read a trade-off file and its scenario; check every curve's variant and keys by resolving its
    /// first speed (nothing runs yet).
    pub fn load(path: impl AsRef<Path>) -> Result<Tradeoff, TradeoffError> {
        let path = path.as_ref();
        let spec_err = |reason: String| TradeoffError::Spec {
            file: path.display().to_string(),
            reason,
        };
        let text = crate::bundled::read_to_string(path).map_err(|e| spec_err(e.to_string()))?;
        let spec: TradeoffSpec =
            toml::from_str(&text).map_err(|e| spec_err(e.to_string().trim_end().to_string()))?;
        let scenario = path.parent().unwrap_or(Path::new(".")).join(&spec.scenario);
        let source = ScenarioSource::read(&scenario)?;
        let t = Tradeoff {
            file: path.to_path_buf(),
            spec,
            source,
        };
        for c in &t.spec.curve {
            if c.speeds.is_empty() || c.speeds.iter().any(|p| !p.is_finite()) {
                return Err(spec_err(format!(
                    "curve {:?}: `speeds` must be a non-empty list of finite numbers",
                    c.label
                )));
            }
            let o = t.overrides(c, c.speeds[0]).map_err(spec_err)?;
            t.source.variant(Some(&c.variant), &o)?;
        }
        Ok(t)
    }

    fn overrides(&self, c: &CurveSpec, p: f64) -> Result<Vec<Override>, String> {
        c.set
            .iter()
            .map(|(k, v)| {
                let text = format!("{k}={}", v.replace("{p}", &format_speed(p)));
                Override::parse(&text).map_err(|e| format!("curve {:?}: {e}", c.label))
            })
            .collect()
    }

    /// One run of a curve's variant with `overrides`, measured by `metrics`; the outcome (or why a
    /// metric was not measured) in words.
    fn measure(
        &self,
        c: &CurveSpec,
        p: f64,
        overrides: &[Override],
        metrics: &[&Metric],
    ) -> Result<(Vec<Option<f64>>, String), TradeoffError> {
        let rerr = |reason: String| TradeoffError::Run {
            curve: c.label.clone(),
            speed: p,
            reason,
        };
        let s = self.source.variant(Some(&c.variant), overrides)?;
        let r = run(&s, |_| {}).map_err(|e| rerr(e.to_string()))?;
        let info = RunInfo {
            fell_at: r.outcome.end_time(),
            outcome: format!("{:?}", r.outcome),
        };
        let mut notes = Vec::new();
        let completed = r.outcome == Outcome::Completed;
        if !completed {
            notes.push(match &r.outcome {
                Outcome::Fell { t, reason } => format!("fell at {t:.3} s: {reason}"),
                other => format!("{other:?}"),
            });
        }
        let values = metrics
            .iter()
            .map(|metric| {
                if !completed {
                    return None;
                }
                match evaluate(metric, &r.trajectory, &info) {
                    Ok(v) => Some(v),
                    Err(e) => {
                        notes.push(e.to_string());
                        None
                    }
                }
            })
            .collect();
        // what was measured is kept: the next run of this thread reuses the columns
        r.trajectory.recycle();
        let outcome = match (completed, notes.is_empty()) {
            (true, true) => "completed".into(),
            // completed, but a metric has no value (e.g. q2 never reached its target)
            (true, false) => format!("completed; {}", notes.join("; ")),
            (false, _) => notes.join("; "),
        };
        Ok((values, outcome))
    }

    /// Run every point (in parallel) and measure it.
    pub fn run(&self) -> Result<Vec<Point>, TradeoffError> {
        let jobs: Vec<(&CurveSpec, f64)> = self
            .spec
            .curve
            .iter()
            .flat_map(|c| c.speeds.iter().map(move |&p| (c, p)))
            .collect();
        let sp = &self.spec;
        jobs.par_iter()
            .map(|&(c, p)| {
                let o = self.overrides(c, p).map_err(|reason| TradeoffError::Run {
                    curve: c.label.clone(),
                    speed: p,
                    reason,
                })?;
                let (v, outcome) =
                    self.measure(c, p, &o, &[&sp.settle, &sp.wrong_way, &sp.peak_torque])?;
                Ok(Point {
                    curve: c.label.clone(),
                    speed: p,
                    settle: v[0],
                    wrong_way: v[1],
                    peak_torque: v[2],
                    outcome,
                })
            })
            .collect()
    }

    /// The race: every curve's variant as the scenario has it, with all six metrics.
    pub fn race(&self) -> Result<Vec<RaceRow>, TradeoffError> {
        let sp = &self.spec;
        self.spec
            .curve
            .par_iter()
            .map(|c| {
                let (v, outcome) = self.measure(
                    c,
                    f64::NAN,
                    &[],
                    &[
                        &sp.reach,
                        &sp.settle,
                        &sp.overshoot,
                        &sp.wrong_way,
                        &sp.peak_torque,
                        &sp.peak_lean,
                    ],
                )?;
                Ok(RaceRow {
                    curve: c.label.clone(),
                    reach: v[0],
                    settle: v[1],
                    overshoot: v[2],
                    wrong_way: v[3],
                    peak_torque: v[4],
                    peak_lean: v[5],
                    outcome,
                })
            })
            .collect()
    }

    /// The race as a Markdown table (one row per controller, then the controllers not run).
    pub fn race_markdown(&self, rows: &[RaceRow]) -> String {
        let f = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |x| format!("{x:.d$}"));
        let mut s = String::from(
            "| Controller | Reach q2 = 0 (s) | Settle to 0.01 rad (s) | Overshoot (rad) | Wrong-way excursion (rad) | Peak torque (N m) | Peak lean (rad) | Outcome |\n|---|---|---|---|---|---|---|---|\n",
        );
        for r in rows {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.curve,
                f(r.reach, 3),
                f(r.settle, 3),
                f(r.overshoot, 3),
                f(r.wrong_way, 3),
                f(r.peak_torque, 2),
                f(r.peak_lean, 3),
                r.outcome
            ));
        }
        for n in &self.spec.not_run {
            s.push_str(&format!(
                "| {} | — | — | — | — | — | — | not run: {} |\n",
                n.label, n.reason
            ));
        }
        s
    }

    /// The race as CSV: curve, reach_s, settle_s, overshoot_rad, wrong_way_rad, peak_torque_Nm,
    /// peak_lean_rad, outcome.
    pub fn race_csv(rows: &[RaceRow]) -> String {
        let mut s = String::from(
            "curve,reach_s,settle_s,overshoot_rad,wrong_way_rad,peak_torque_Nm,peak_lean_rad,outcome\n",
        );
        let cell = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.6}"));
        let quote = |t: &str| format!("\"{}\"", t.replace('"', "\"\""));
        for r in rows {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{}\n",
                quote(&r.curve),
                cell(r.reach),
                cell(r.settle),
                cell(r.overshoot),
                cell(r.wrong_way),
                cell(r.peak_torque),
                cell(r.peak_lean),
                quote(&r.outcome)
            ));
        }
        s
    }

    /// The CSV of the points: curve, speed, settle_s, wrong_way_rad, peak_torque_Nm, outcome (empty
    /// cells where a metric was not measured).
    pub fn csv(points: &[Point]) -> String {
        let mut s = String::from("curve,speed,settle_s,wrong_way_rad,peak_torque_Nm,outcome\n");
        let cell = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.6}"));
        let quote = |t: &str| format!("\"{}\"", t.replace('"', "\"\""));
        for p in points {
            s.push_str(&format!(
                "{},{},{},{},{},{}\n",
                quote(&p.curve),
                p.speed,
                cell(p.settle),
                cell(p.wrong_way),
                cell(p.peak_torque),
                quote(&p.outcome)
            ));
        }
        s
    }

    /// The plot: settling time against wrong-way excursion, and against peak torque; one curve per
    /// controller through its measured points, in the order of its speeds.
    pub fn figure(&self, points: &[Point]) -> Figure {
        let mut top = Panel::new(
            "largest wrong-way excursion of q2 (rad)",
            "settling time (s)",
        )
        .with_title("(a) settling time to 0.01 rad against the wrong-way excursion");
        let mut bottom = Panel::new("peak torque |τ2| (N m)", "settling time (s)")
            .with_title("(b) settling time against the peak torque");
        for c in &self.spec.curve {
            let pts: Vec<&Point> = points
                .iter()
                .filter(|p| p.curve == c.label && p.settle.is_some())
                .collect();
            let y: Vec<f64> = pts.iter().map(|p| p.settle.unwrap_or(f64::NAN)).collect();
            let xw: Vec<f64> = pts
                .iter()
                .map(|p| p.wrong_way.unwrap_or(f64::NAN))
                .collect();
            let xt: Vec<f64> = pts
                .iter()
                .map(|p| p.peak_torque.unwrap_or(f64::NAN))
                .collect();
            top = top.with_series(Series::new(c.label.clone(), xw, y.clone()).with_markers());
            bottom = bottom.with_series(Series::new(c.label.clone(), xt, y).with_markers());
        }
        // each panel has its own x axis: fix the ranges to the data
        let range = |p: &Panel| {
            let xs = p.series.iter().flat_map(|s| s.x.iter().copied());
            let (lo, hi) = xs
                .filter(|x| x.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                });
            if lo.is_finite() && hi > lo {
                (lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo))
            } else {
                (0.0, 1.0)
            }
        };
        let (a, b) = range(&top);
        top = top.with_x_range(a, b);
        let (a, b) = range(&bottom);
        bottom = bottom.with_x_range(a, b);
        let mut f = Figure::new(self.spec.title.clone(), vec![top, bottom]);
        f.height += 80;
        f
    }

    /// Run the race and the sweep, then write `race.csv`, `race.md`, `tradeoff.csv`, `tradeoff.md` and
    /// the plot into `dir` (replaced whole).
    pub fn run_and_write(&self, dir: &Path) -> Result<(Vec<RaceRow>, Vec<Point>), TradeoffError> {
        let rows = self.race()?;
        let points = self.run()?;
        let oerr = |reason: String| TradeoffError::Output {
            dir: dir.display().to_string(),
            reason,
        };
        let staging = OutputDir::create(dir).map_err(|e| oerr(e.to_string()))?;
        staging
            .write("race.csv", Self::race_csv(&rows).as_bytes())
            .map_err(|e| oerr(e.to_string()))?;
        staging
            .write("race.md", self.race_markdown(&rows).as_bytes())
            .map_err(|e| oerr(e.to_string()))?;
        staging
            .write("tradeoff.csv", Self::csv(&points).as_bytes())
            .map_err(|e| oerr(e.to_string()))?;
        staging
            .write("tradeoff.md", self.markdown(&points).as_bytes())
            .map_err(|e| oerr(e.to_string()))?;
        let png = staging
            .file(format!("{}.png", self.spec.name))
            .map_err(|e| oerr(e.to_string()))?;
        let svg = staging
            .file(format!("{}.svg", self.spec.name))
            .map_err(|e| oerr(e.to_string()))?;
        render(&self.figure(&points), &png, &svg).map_err(|e| oerr(e.to_string()))?;
        staging.commit().map_err(|e| oerr(e.to_string()))?;
        Ok((rows, points))
    }

    /// The sweep read as the paper's question ("faster at equal excursion?"): for each curve, its
    /// fastest-settling point (speed, settling time, wrong-way excursion, peak torque), and the least
    /// wrong-way excursion of any of its points that settles within `within` seconds. A Markdown table.
    pub fn summary_markdown(&self, points: &[Point], within: f64) -> String {
        let f = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |x| format!("{x:.d$}"));
        let mut s = format!(
            "| Controller | Fastest settling (s) | at speed | its wrong-way excursion (rad) | its peak torque (N m) | Least excursion settling within {within} s (rad) |\n|---|---|---|---|---|---|\n"
        );
        for c in &self.spec.curve {
            let pts: Vec<&Point> = points
                .iter()
                .filter(|p| p.curve == c.label && p.settle.is_some())
                .collect();
            let fastest = pts.iter().min_by(|a, b| {
                a.settle
                    .unwrap_or(f64::NAN)
                    .total_cmp(&b.settle.unwrap_or(f64::NAN))
            });
            let least = pts
                .iter()
                .filter(|p| p.settle.is_some_and(|t| t <= within))
                .filter_map(|p| p.wrong_way)
                .min_by(f64::total_cmp);
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} |\n",
                c.label,
                f(fastest.and_then(|p| p.settle), 3),
                fastest.map_or("—".into(), |p| p.speed.to_string()),
                f(fastest.and_then(|p| p.wrong_way), 3),
                f(fastest.and_then(|p| p.peak_torque), 2),
                least.map_or("none".into(), |x| format!("{x:.3}")),
            ));
        }
        s
    }

    /// The points as a Markdown table.
    pub fn markdown(&self, points: &[Point]) -> String {
        let f = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |x| format!("{x:.d$}"));
        let mut s = String::from(
            "| Controller | Speed | Settling time (s) | Wrong-way excursion (rad) | Peak torque (N m) | Outcome |\n|---|---|---|---|---|---|\n",
        );
        for c in &self.spec.curve {
            for p in points.iter().filter(|p| p.curve == c.label) {
                s.push_str(&format!(
                    "| {} | {} | {} | {} | {} | {} |\n",
                    p.curve,
                    p.speed,
                    f(p.settle, 3),
                    f(p.wrong_way, 3),
                    f(p.peak_torque, 2),
                    p.outcome
                ));
            }
        }
        s
    }
}
