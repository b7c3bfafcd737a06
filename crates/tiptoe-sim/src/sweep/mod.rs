//! Robustness sweeps: one scenario run many times over varied keys (model error, delay, noise, gains,
//! seeds), in parallel, with every finished run on disk at once, and statistics at the end.
//!
//! - [`spec`]: what is varied (`KEY=SPEC`, a `[sweep]` table) and the plan from run index to overrides.
//! - [`store`]: the sweep directory: `sweep.json` (the definition and its hash), append-only
//!   `rows-K-of-N.jsonl` journals (one line per finished run, written before the next run starts), resume
//!   and merge.
//! - [`table`]: the rows as `runs.csv` and `runs.parquet`.
//! - [`summary`]: the stayed-up fraction with a Wilson interval, metric quantiles, per point.
//! - [`plots`]: the stays-up region over two parameters, a metric against one parameter with bands.
//!
//! A run's outcome is data: `completed` (stayed up), `fell`, `controller-failed`, `diverged` (as the
//! simulator reports them), `setup-error` (this point's scenario is invalid, e.g. the design fails),
//! `panicked` (a bug, caught; the sweep goes on) or `crashed` (the process died twice during this run;
//! not retried a third time).

pub mod plots;
pub mod report;
pub mod spec;
pub mod store;
pub mod summary;
pub mod table;

use serde::{Deserialize, Serialize};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::metrics::{evaluate, Metric, RunInfo};
use crate::scenario::{ScenarioError, ScenarioSource};
use crate::sim::{Outcome, RunResult};
use crate::trajectory::Trajectory;
pub use spec::{Param, RunPoint, Shard, SweepDef, SweepOptions, SweepTable, Values};
pub use store::{merge, Meta, SweepDir};

/// An error of a sweep: bad input, or a directory that cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A bad definition (`--vary`, `--shard`, `[sweep]`).
    #[error("{0}")]
    Spec(#[from] spec::SpecError),
    /// The scenario is bad, or a parameter makes it bad.
    // (the scenario's error is in the message, not a `source`: a chain would print it twice)
    #[error("{context}{error}")]
    Scenario {
        /// Which parameter value, if one is to blame (`--vary servo.rate=-1: `).
        context: String,
        /// The scenario's error (it names the file and the key).
        error: ScenarioError,
    },
    /// A sweep directory holds another sweep, or slices that do not fit together.
    #[error("{0}")]
    Mismatch(String),
    /// Reading or writing the sweep directory failed.
    #[error("{path}: {reason}")]
    Io {
        /// The file or directory.
        path: String,
        /// What went wrong.
        reason: String,
    },
}

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// One finished run: a row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The run's index.
    pub run: usize,
    /// Its grid point.
    pub point: usize,
    /// Its random sample.
    pub sample: usize,
    /// Its noise seed's number.
    pub seed_index: usize,
    /// The parameter values, one per [`SweepDef::param_columns`].
    pub params: Vec<toml::Value>,
    /// `completed`, `fell`, `controller-failed`, `diverged`, `setup-error`, `panicked`, `crashed`.
    pub outcome: String,
    /// When the run ended early (s): the fall, failure or divergence; `None` if it completed.
    pub end_time: Option<f64>,
    /// Why it ended early, in words; empty if it completed.
    pub reason: String,
    /// One value per metric column; `None` where it could not be measured (e.g. after a fall).
    pub metrics: Vec<Option<f64>>,
}

impl Row {
    /// Whether the robot stayed up to the end.
    pub fn stayed_up(&self) -> bool {
        self.outcome == "completed"
    }

    /// Whether the robot fell (the simulator's `fell`; not a failure of the controller or the setup).
    pub fn fell(&self) -> bool {
        self.outcome == "fell"
    }
}

/// What a metric column measures.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum MetricSource {
    /// A number of the run summary every `tiptoe run` writes (`peak_abs_tau2`, `rms_error_y2`, ...).
    Summary(String),
    /// A claim of the scenario's `[[paper]]`, on its variant only.
    Claim {
        /// The claim's variant (None: the first).
        variant: Option<String>,
        /// The claim's several variants (measured on each run of one of them), if it has them.
        #[serde(default)]
        variants: Vec<String>,
        /// How it is measured.
        metric: Metric,
        /// Factor from the metric's SI value to the column's unit (the claim's `scale`; none: 1).
        #[serde(default)]
        scale: Option<f64>,
    },
    /// A `[[metric]]` of the scenario, on the runs of its variants (every run if it names none).
    Scenario {
        /// The variants it is measured on (empty: every one).
        variants: Vec<String>,
        /// How it is measured.
        metric: Metric,
        /// Factor from the metric's SI value to the column's unit (none: 1).
        scale: Option<f64>,
    },
    /// A metric of the `[sweep]` table, on every run.
    Sweep(Metric),
}

impl MetricSource {
    /// Whether a run of the variant `label` is measured (`first`: the scenario's first variant's label).
    fn measures(&self, label: &str, first: &str) -> bool {
        match self {
            MetricSource::Summary(_) | MetricSource::Sweep(_) => true,
            MetricSource::Claim {
                variant, variants, ..
            } => {
                if variants.is_empty() {
                    variant.as_deref().unwrap_or(first) == label
                } else {
                    variants.iter().any(|v| v == label)
                }
            }
            MetricSource::Scenario { variants, .. } => {
                variants.is_empty() || variants.iter().any(|v| v == label)
            }
        }
    }
}

/// One metric column.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MetricColumn {
    /// The column's name.
    pub name: String,
    /// In words (the claim's quantity, or the metric's description).
    pub description: String,
    /// Unit, if known.
    pub unit: String,
    /// How it is measured.
    pub source: MetricSource,
}

/// A prepared sweep: the definition, its scenario read and checked, the columns and the hash.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The definition.
    pub def: SweepDef,
    /// The scenario.
    pub source: ScenarioSource,
    /// The metric columns.
    pub metrics: Vec<MetricColumn>,
    /// The hash of the resolved sweep (the definition, the scenario and the models as resolved),
    /// 16 hex digits; slices with different hashes are refused by [`merge`].
    pub hash: String,
    /// The scenario's own `sensors.seed` (the first of `--seeds`).
    pub base_seed: u64,
    /// The variants' labels ("" for a scenario without variants), the first being the default.
    pub labels: Vec<String>,
}

/// FNV-1a, 64 bits: a stable hash (std's is not stable across Rust versions) to tell sweep
/// definitions apart; not for security.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn slug(s: &str, max: usize) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    // whole words, up to `max` characters
    let mut short = String::new();
    for w in out.split('_').filter(|w| !w.is_empty()) {
        if !short.is_empty() && short.len() + 1 + w.len() > max {
            break;
        }
        if !short.is_empty() {
            short.push('_');
        }
        short.push_str(w);
    }
    short.truncate(max);
    short
}

impl Sweep {
    /// Read the scenario, check that every parameter value fits it (an error names the `--vary` key and
    /// value), and work out the columns and the hash. Nothing runs.
    pub fn prepare(def: SweepDef) -> Result<Sweep, SweepError> {
        let scen = |context: String| move |error| SweepError::Scenario { context, error };
        let source = ScenarioSource::read(&def.scenario).map_err(scen(String::new()))?;
        let all_labels = source.labels();
        let labels: Vec<String> = if all_labels.is_empty() {
            vec![String::new()]
        } else {
            all_labels.clone()
        };
        // the variants this sweep runs
        let varied: Option<Vec<String>> =
            def.vary
                .iter()
                .find(|p| p.key == spec::VARIANT_KEY)
                .map(|p| match &p.values {
                    Values::List { values } => values
                        .iter()
                        .filter_map(|v| v.as_str().map(String::from))
                        .collect(),
                    _ => vec![],
                });
        let used: Vec<Option<String>> = match &varied {
            Some(v) => v.iter().cloned().map(Some).collect(),
            None => vec![def.variant.clone()],
        };
        let mut resolved_text = String::new();
        for l in &used {
            let s = source
                .variant(l.as_deref(), &def.set)
                .map_err(scen(String::new()))?;
            resolved_text.push_str(&toml::to_string(&s.spec).unwrap_or_default());
            resolved_text.push_str(&s.robot.to_toml_string());
            resolved_text.push_str(&s.controller_model.to_toml_string());
        }
        // each parameter's values on their own, on the default variant: a bad key or value is found
        // now and named, not as thousands of failed runs
        let first = used[0].as_deref();
        for p in &def.vary {
            if p.key == spec::VARIANT_KEY {
                continue;
            }
            let tries: Vec<toml::Value> = match &p.values {
                Values::List { values } => values.clone(),
                other => {
                    let d = SweepDef {
                        vary: vec![p.clone()],
                        ..def.clone()
                    };
                    let _ = other;
                    vec![d.point(0, 0).values[0].clone()]
                }
            };
            for v in tries {
                let mut ov = def.set.clone();
                ov.push(crate::overrides::Override::new(p.key.clone(), v.clone()));
                source.variant(first, &ov).map_err(scen(format!(
                    "--vary {}={}: ",
                    p.key,
                    crate::overrides::literal(&v)
                )))?;
            }
        }
        let base = source
            .variant(first, &def.set)
            .map_err(scen(String::new()))?;
        let base_seed = base.spec.sensors.seed;
        let mut metrics: Vec<MetricColumn> = summary_columns(&base);
        // a claim or a [[metric]] becomes a column if it measures a variant the sweep runs
        let first = labels[0].clone();
        let runs = |m: &MetricSource| {
            used.iter()
                .any(|u| m.measures(u.as_deref().unwrap_or(&first), &first))
        };
        for c in &source.base.paper {
            let m = MetricSource::Claim {
                variant: c.variant.clone(),
                variants: c.variants.clone(),
                metric: c.metric.clone(),
                scale: c.scale,
            };
            if runs(&m) {
                metrics.push(MetricColumn {
                    name: format!("paper_{}", slug(&c.quantity, 32)),
                    description: c.quantity.clone(),
                    unit: c.unit.clone(),
                    source: m,
                });
            }
        }
        for u in &source.base.metric {
            let m = MetricSource::Scenario {
                variants: u.variants.clone(),
                metric: u.metric.clone(),
                scale: u.scale,
            };
            if runs(&m) {
                metrics.push(MetricColumn {
                    name: u.name.clone(),
                    description: u.description.clone().unwrap_or_else(|| u.metric.describe()),
                    unit: u.unit.clone(),
                    source: m,
                });
            }
        }
        for m in &def.metrics {
            metrics.push(MetricColumn {
                name: m.name.clone(),
                description: m.description.clone().unwrap_or_else(|| m.metric.describe()),
                unit: m.unit.clone(),
                source: MetricSource::Sweep(m.metric.clone()),
            });
        }
        // unique names (two claims may slug alike)
        let mut seen = std::collections::HashMap::<String, usize>::new();
        for m in &mut metrics {
            let n = seen.entry(m.name.clone()).or_insert(0);
            *n += 1;
            if *n > 1 {
                m.name = format!("{}_{}", m.name, n);
            }
        }
        let mut def_for_hash = serde_json::to_value(&def).unwrap_or_default();
        if let Some(o) = def_for_hash.as_object_mut() {
            o.remove("scenario");
            o.remove("title");
            o.remove("description");
            o.remove("labels");
        }
        let text = crate::bundled::read_to_string(&def.scenario).unwrap_or_default();
        // the columns too: a build of the same version that measures other columns (as when the
        // scenario's [[metric]] tables became columns) must not append its rows to rows on disk
        let columns = serde_json::to_string(&metrics).unwrap_or_default();
        let hashed = format!(
            "tiptoe {}\n{def_for_hash}\n{text}\n{resolved_text}\n{columns}",
            env!("CARGO_PKG_VERSION")
        );
        Ok(Sweep {
            hash: format!("{:016x}", fnv1a(hashed.as_bytes())),
            def,
            source,
            metrics,
            base_seed,
            labels,
        })
    }

    /// Run `index` (no panic escapes: a panic is the row's outcome).
    pub fn run_one(&self, index: usize) -> Row {
        let p = self.def.point(index, self.base_seed);
        let attempt = catch_unwind(AssertUnwindSafe(|| self.simulate(&p)));
        match attempt {
            Ok(row) => row,
            Err(payload) => {
                let msg = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "a panic without a message".into());
                self.failed_row(&p, "panicked", msg)
            }
        }
    }

    /// A row for a run that produced no result.
    pub fn failed_row(&self, p: &RunPoint, outcome: &str, reason: String) -> Row {
        Row {
            run: p.index,
            point: p.point,
            sample: p.sample,
            seed_index: p.seed_index,
            params: p.values.clone(),
            outcome: outcome.into(),
            end_time: None,
            reason,
            metrics: vec![None; self.metrics.len()],
        }
    }

    fn simulate(&self, p: &RunPoint) -> Row {
        let label = p.variant(&self.def);
        let scenario = match self.source.variant(label, &p.overrides(&self.def)) {
            Ok(s) => s,
            Err(e) => return self.failed_row(p, "setup-error", e.to_string()),
        };
        let result = match crate::sim::run(&scenario, |_| {}) {
            Ok(r) => r,
            Err(e) => return self.failed_row(p, "setup-error", e.to_string()),
        };
        let label = scenario.label.as_str();
        let row = Row {
            metrics: self.measure(&result, label),
            ..self.row_of(p, &result.outcome)
        };
        // the row holds what was measured: the next run of this thread reuses the columns
        result.trajectory.recycle();
        row
    }

    fn row_of(&self, p: &RunPoint, outcome: &Outcome) -> Row {
        // the simulator's own names for its outcomes (its serde tag), so that new ones carry over
        let json = serde_json::to_value(outcome).unwrap_or_default();
        let name = json["outcome"].as_str().unwrap_or("unknown").to_string();
        let reason = json["reason"].as_str().unwrap_or("").to_string();
        Row {
            end_time: outcome.end_time(),
            reason,
            outcome: name,
            ..self.failed_row(p, "", String::new())
        }
    }

    fn measure(&self, r: &RunResult, label: &str) -> Vec<Option<f64>> {
        let info = RunInfo {
            fell_at: r.outcome.end_time(),
            outcome: format!("{:?}", r.outcome),
        };
        let summary = crate::runner::summary(&r.trajectory);
        let finite = |x: f64| Some(x).filter(|x| x.is_finite());
        self.metrics
            .iter()
            .map(|m| match &m.source {
                MetricSource::Summary(k) => summary[k].as_f64().and_then(finite),
                MetricSource::Claim { metric, scale, .. }
                | MetricSource::Scenario { metric, scale, .. } => {
                    if !m.source.measures(label, &self.labels[0]) {
                        return None;
                    }
                    let v = evaluate(metric, &r.trajectory, &info).ok()?;
                    finite(v * scale.unwrap_or(1.0))
                }
                MetricSource::Sweep(metric) => {
                    evaluate(metric, &r.trajectory, &info).ok().and_then(finite)
                }
            })
            .collect()
    }

    /// The column names of the table: run, point, sample, seed_index, the parameters, the outcome, the
    /// time it ended, the reason, the metrics.
    pub fn columns(&self) -> Vec<String> {
        let mut c: Vec<String> = ["run", "point", "sample", "seed_index"]
            .map(String::from)
            .to_vec();
        c.extend(self.def.param_columns());
        c.extend(["outcome", "stayed_up", "end_time", "reason"].map(String::from));
        c.extend(self.metrics.iter().map(|m| m.name.clone()));
        c
    }
}

/// The run-summary columns of the scenario's trajectory (see [`crate::runner::summary`]), each with
/// the unit of the trajectory column it summarises (`peak_abs_tau2`: tau2's N·m).
fn summary_columns(base: &crate::scenario::Scenario) -> Vec<MetricColumn> {
    let names = crate::sim::scenario_columns(base).unwrap_or_default();
    let cols = crate::columns::describe(&names, &base.robot);
    let unit_of = |c: &str| {
        cols.iter()
            .find(|k| k.name == c)
            .map_or(String::new(), |k| k.unit.clone())
    };
    let keys = match crate::runner::summary(&Trajectory::new(names.clone())) {
        serde_json::Value::Object(m) => m.keys().cloned().collect(),
        _ => vec![],
    };
    keys.into_iter()
        .map(|k: String| {
            let (unit, description) = if let Some(c) = k.strip_prefix("peak_abs_error_") {
                (unit_of(c), format!("largest |{c} - {c}c| over the run"))
            } else if let Some(c) = k.strip_prefix("rms_error_") {
                (unit_of(c), format!("RMS of {c} - {c}c over the run"))
            } else if let Some(c) = k.strip_prefix("peak_abs_") {
                (unit_of(c), format!("largest |{c}| over the run"))
            } else if let Some(c) = k.strip_prefix("fraction_") {
                (
                    String::new(),
                    format!("fraction of the output samples with {c} = 1"),
                )
            } else {
                (String::new(), format!("run summary: {k}"))
            };
            MetricColumn {
                source: MetricSource::Summary(k.clone()),
                name: k,
                description,
                unit,
            }
        })
        .collect()
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct RunSettings {
    /// The sweep directory.
    pub dir: PathBuf,
    /// This process's slice.
    pub shard: Shard,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Show a progress bar on stderr (if it is a terminal).
    pub progress: bool,
    /// Write the table, summary and plots when the whole sweep is on disk.
    pub finish: bool,
}

/// What a call of [`run`] did.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Runs in this slice.
    pub slice_runs: usize,
    /// Of them, found finished on disk.
    pub skipped: usize,
    /// Of them, run now.
    pub ran: usize,
    /// Wall-clock time of the runs made now (s).
    pub seconds: f64,
    /// Threads used.
    pub threads: usize,
    /// The output files, if the whole sweep was on disk and `finish` was set.
    pub written: Vec<PathBuf>,
}

/// Run the slice's unfinished runs in parallel, each row on disk before its thread starts the next.
/// A second call with the same definition and directory runs nothing that is already on disk.
pub fn run(sweep: &Sweep, settings: &RunSettings) -> Result<RunReport, SweepError> {
    run_with(sweep, settings, |i| sweep.run_one(i))
}

/// [`run`] with another function for one run (tests inject failures with it). Whatever it does, a
/// panic in it is recorded as the run's outcome.
pub fn run_with(
    sweep: &Sweep,
    settings: &RunSettings,
    one: impl Fn(usize) -> Row + Sync,
) -> Result<RunReport, SweepError> {
    use rayon::prelude::*;
    let dir = SweepDir::open(&settings.dir, sweep)?;
    let mut journal = dir.journal(settings.shard)?;
    let slice: Vec<usize> = (0..sweep.def.runs())
        .filter(|&i| settings.shard.contains(i))
        .collect();
    let finished = journal.finished();
    // runs the process died in twice are not tried a third time
    for i in journal.crashed() {
        let p = sweep.def.point(i, sweep.base_seed);
        let row = sweep.failed_row(
            &p,
            "crashed",
            "the process ended twice during this run (a crash or a kill); not retried".into(),
        );
        journal.append(&row)?;
    }
    let finished_now = journal.finished();
    let todo: Vec<usize> = slice
        .iter()
        .copied()
        .filter(|i| !finished_now.contains(i))
        .collect();
    let skipped = slice.iter().filter(|i| finished.contains(i)).count();
    let threads = if settings.threads == 0 {
        rayon::current_num_threads()
    } else {
        settings.threads
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| {
            io_err(
                &settings.dir,
                format!("cannot start {threads} threads: {e}"),
            )
        })?;
    let bar = progress_bar(settings.progress, todo.len(), skipped);
    let falls = AtomicUsize::new(journal.falls());
    let journal = std::sync::Mutex::new(journal);
    let failure = std::sync::Mutex::new(None::<SweepError>);
    let start = std::time::Instant::now();
    pool.install(|| {
        todo.par_iter().for_each(|&i| {
            if failure.lock().map(|f| f.is_some()).unwrap_or(true) {
                return;
            }
            if let Ok(mut j) = journal.lock() {
                if let Err(e) = j.started(i) {
                    if let Ok(mut f) = failure.lock() {
                        f.get_or_insert(e);
                    }
                    return;
                }
            }
            let row = catch_unwind(AssertUnwindSafe(|| one(i))).unwrap_or_else(|payload| {
                let msg = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "a panic without a message".into());
                sweep.failed_row(&sweep.def.point(i, sweep.base_seed), "panicked", msg)
            });
            if row.fell() {
                falls.fetch_add(1, Ordering::Relaxed);
            }
            let written = journal
                .lock()
                .map_err(|_| io_err(&settings.dir, "a thread panicked while writing"))
                .and_then(|mut j| j.append(&row));
            if let Err(e) = written {
                if let Ok(mut f) = failure.lock() {
                    f.get_or_insert(e);
                }
            }
            if let Some(b) = &bar {
                b.inc(1);
                b.set_message(format!("{} fell", falls.load(Ordering::Relaxed)));
            }
        })
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let seconds = start.elapsed().as_secs_f64();
    let mut written = Vec::new();
    if settings.finish && settings.shard == Shard::ALL {
        let rows = dir.rows()?;
        if rows.len() == sweep.def.runs() {
            written = store::finish(&settings.dir, &dir.meta, &rows)?;
        }
    }
    Ok(RunReport {
        slice_runs: slice.len(),
        skipped,
        ran: todo.len(),
        seconds,
        threads,
        written,
    })
}

/// Every run of the sweep in memory, with no directory (no journal, no resume): in parallel on
/// `threads` threads (0: all cores), the rows sorted by run. The rows are those [`run`] writes, the
/// same whatever the thread count; a panic in a run is its row's outcome.
pub fn run_in_memory(sweep: &Sweep, threads: usize) -> Result<Vec<Row>, SweepError> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| {
            SweepError::Spec(spec::SpecError {
                what: "threads".into(),
                reason: format!("cannot start {threads} threads: {e}"),
            })
        })?;
    let mut rows: Vec<Row> = pool.install(|| {
        (0..sweep.def.runs())
            .into_par_iter()
            .map(|i| sweep.run_one(i))
            .collect()
    });
    rows.sort_by_key(|r| r.run);
    Ok(rows)
}

fn progress_bar(show: bool, len: usize, done_before: usize) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !show || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "[{bar:30}] {pos}/{len} runs ({prefix}), {msg}, {per_sec}, {eta} left",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("{done_before} done before"));
    bar.set_message("0 fell");
    Some(bar)
}
