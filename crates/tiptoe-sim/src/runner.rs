//! Run a scenario file (all its variants, in parallel) and write its results whole or not at all:
//! `trajectory.csv` (one per variant), `columns.json` (name, unit and meaning of each column),
//! `metrics.json`, the resolved scenario, and the plots as PNG and SVG.

use crate::output::{CsvWriter, OutputDir};
use crate::plot::{render_to, Figure, Formats, LineStyle, Panel, PaperSize, Series};
use crate::scenario::{PanelSpec, PaperClaim, PlotSpec, ScenarioSet, SeriesSpec, UserMetric};
use crate::sim::{run, RunResult};
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One variant's run.
#[derive(Debug, Clone)]
pub struct VariantRun {
    /// The variant's label ("" when unlabelled).
    pub label: String,
    /// Its result.
    pub result: RunResult,
    /// Wall-clock time of the simulation (s).
    pub wall_seconds: f64,
}

/// A paper claim measured on our run.
#[derive(Debug, Clone, Serialize)]
pub struct ClaimResult {
    /// The claim.
    pub quantity: String,
    /// The paper's statement.
    pub paper: String,
    /// The paper's number, if any.
    pub paper_value: Option<f64>,
    /// Our number (None if it could not be measured).
    pub ours: Option<f64>,
    /// Why it could not be measured.
    pub error: Option<String>,
    /// Unit of our number.
    pub unit: String,
    /// The variant measured (several, joined by commas, for a claim over seeds).
    pub variant: String,
    /// Explanation.
    pub note: String,
    /// The values of ours that agree with the paper's statement ([lo, hi], in `unit`).
    pub agree: Option<[f64; 2]>,
    /// Why ours may differ.
    pub reason: Option<crate::report::Reason>,
    /// The paper's number was used to infer a command size.
    pub fitted: bool,
    /// The verdict.
    pub agreement: crate::report::Agreement,
    /// Over several variants (noise seeds): the spread of the values whose mean is `ours`.
    pub spread: Option<crate::report::Spread>,
}

/// A `[[metric]]` of the scenario measured on one variant's run: a number of the user's own, beside
/// the bound the user gave, if any (no paper is quoted).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricResult {
    /// The metric's name.
    pub name: String,
    /// What it measures, in words.
    pub description: String,
    /// The variant measured ("" when the scenario has none).
    pub variant: String,
    /// The value, in `unit` (None if it could not be measured).
    pub value: Option<f64>,
    /// Why it could not be measured.
    pub error: Option<String>,
    /// Unit of the value.
    pub unit: String,
    /// The user's bound, `[low, high]` in `unit`, if given.
    pub bound: Option<[f64; 2]>,
    /// `pass` (the value is within the bound), `fail` (it is not, or it could not be measured), or
    /// None without a bound.
    pub check: Option<BoundCheck>,
}

/// A value against the user's bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundCheck {
    /// Within the bound (ends included).
    Pass,
    /// Outside it, or not measured.
    Fail,
}

impl BoundCheck {
    /// `pass` or `fail`.
    pub fn text(self) -> &'static str {
        match self {
            BoundCheck::Pass => "pass",
            BoundCheck::Fail => "fail",
        }
    }
}

/// Everything about one scenario file's runs.
#[derive(Debug, Clone)]
pub struct SetRun {
    /// The scenario set.
    pub set: ScenarioSet,
    /// One per variant.
    pub variants: Vec<VariantRun>,
    /// The paper's claims, measured.
    pub claims: Vec<ClaimResult>,
    /// The scenario's own metrics (`[[metric]]`), one per metric and variant measured.
    pub metrics: Vec<MetricResult>,
    /// What produced these results.
    pub provenance: crate::provenance::Provenance,
}

/// An error of a run: bad input found late, or output that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario could not be set up (e.g. the balance model does not exist at the initial state).
    #[error("{file}: {variant}{source}")]
    Setup {
        /// The scenario file.
        file: String,
        /// The variant, if any.
        variant: String,
        /// The cause.
        source: Box<tiptoe_core::Error>,
    },
    /// Writing results failed; nothing was left half-written.
    #[error("writing results to {dir}: {reason}")]
    Output {
        /// The output directory.
        dir: String,
        /// What went wrong.
        reason: String,
    },
}

/// Run every variant of a scenario set (in parallel) and measure the paper's claims.
pub fn run_set(set: &ScenarioSet, show_progress: bool) -> Result<SetRun, RunError> {
    let bar = progress_bar(set, show_progress);
    let results: Vec<Result<VariantRun, RunError>> = set
        .variants
        .par_iter()
        .map(|v| {
            let start = Instant::now();
            let t0 = v.spec.time.start;
            let result = run(v, |t| {
                if let Some(b) = &bar {
                    b.set_position(((t - t0) * 1000.0) as u64);
                }
            })
            .map_err(|e| RunError::Setup {
                file: set.file.display().to_string(),
                variant: if v.label.is_empty() {
                    String::new()
                } else {
                    format!("variant {:?}: ", v.label)
                },
                source: Box::new(e),
            })?;
            Ok(VariantRun {
                label: v.label.clone(),
                result,
                wall_seconds: start.elapsed().as_secs_f64(),
            })
        })
        .collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let variants = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    let claims = set
        .base
        .paper
        .iter()
        .map(|c| measure(c, &variants))
        .collect();
    let metrics = set
        .base
        .metric
        .iter()
        .flat_map(|m| measure_own(m, &variants))
        .collect();
    let here = set.file.parent().unwrap_or(Path::new("."));
    let dir = if here.as_os_str().is_empty() {
        Path::new(".")
    } else {
        here
    };
    Ok(SetRun {
        set: set.clone(),
        variants,
        claims,
        metrics,
        provenance: crate::provenance::Provenance::collect(dir),
    })
}

fn progress_bar(set: &ScenarioSet, show: bool) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !show || !std::io::stderr().is_terminal() {
        return None;
    }
    let span: f64 = set
        .variants
        .iter()
        .map(|v| v.spec.time.end - v.spec.time.start)
        .fold(0.0, f64::max);
    let bar = indicatif::ProgressBar::new((span * 1000.0) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ms simulated")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(set.base.name.clone());
    Some(bar)
}

/// `scale` times the metric on one variant's run, or why it could not be measured.
fn evaluate_on(metric: &crate::metrics::Metric, scale: f64, v: &VariantRun) -> Result<f64, String> {
    let info = crate::metrics::RunInfo {
        fell_at: v.result.outcome.end_time(),
        outcome: crate::report::outcome_text(&v.result.outcome),
    };
    crate::metrics::evaluate(metric, &v.result.trajectory, &info)
        .map(|x| scale * x)
        .map_err(|e| e.to_string())
}

/// A `[[metric]]` on each variant it names (default all), each against the user's bound.
fn measure_own(m: &UserMetric, variants: &[VariantRun]) -> Vec<MetricResult> {
    let scale = m.scale.unwrap_or(1.0);
    variants
        .iter()
        .filter(|v| m.variants.is_empty() || m.variants.contains(&v.label))
        .map(|v| {
            let (value, error) = match evaluate_on(&m.metric, scale, v) {
                Ok(x) => (Some(x), None),
                Err(e) => (None, Some(e)),
            };
            let check = m.bound.map(|[lo, hi]| match value {
                Some(x) if (lo..=hi).contains(&x) => BoundCheck::Pass,
                _ => BoundCheck::Fail,
            });
            MetricResult {
                name: m.name.clone(),
                description: m.description(),
                variant: v.label.clone(),
                value,
                error,
                unit: m.unit.clone(),
                bound: m.bound,
                check,
            }
        })
        .collect()
}

fn measure(c: &PaperClaim, variants: &[VariantRun]) -> ClaimResult {
    let scale = c.scale.unwrap_or(1.0);
    let one = |v: &VariantRun| evaluate_on(&c.metric, scale, v);
    let find = |l: &String| variants.iter().find(|v| &v.label == l);
    let (ours, error, spread, label) = if c.variants.is_empty() {
        let v = match &c.variant {
            Some(l) => find(l),
            None => variants.first(),
        };
        let label = v.map(|v| v.label.clone()).unwrap_or_default();
        match v.map(one) {
            None => (None, Some("no such variant".to_string()), None, label),
            Some(Ok(x)) => (Some(x), None, None, label),
            Some(Err(e)) => (None, Some(e), None, label),
        }
    } else {
        let mut values = Vec::new();
        let mut error = None;
        for l in &c.variants {
            match find(l).map(one) {
                Some(Ok(x)) => values.push(x),
                Some(Err(e)) => error = Some(format!("{l}: {e}")),
                None => error = Some(format!("{l}: no such variant")),
            }
        }
        let spread = crate::report::Spread::of(&values).filter(|_| error.is_none());
        (
            spread.map(|s| s.mean),
            error,
            spread,
            variants_label(&c.variants),
        )
    };
    ClaimResult {
        quantity: c.quantity.clone(),
        paper: c.paper.clone(),
        paper_value: c.value,
        ours,
        error,
        unit: c.unit.clone(),
        variant: label,
        note: c.note.clone(),
        agree: c.agree,
        reason: c.reason,
        fitted: c.fitted,
        agreement: crate::report::verdict(ours, c.agree, c.reason, c.fitted, spread.as_ref()),
        spread,
    }
}

/// Several variants' labels in a few words: `q2 fast, seeds 1-5` for `q2 fast, seed 1` ... `seed 5`
/// (consecutive seeds), else the labels joined by `; `.
fn variants_label(labels: &[String]) -> String {
    let split = |l: &String| {
        let (head, n) = l.rsplit_once(" seed ")?;
        Some((head.to_string(), n.parse::<u64>().ok()?))
    };
    let parts: Option<Vec<(String, u64)>> = labels.iter().map(split).collect();
    if let Some(p) = parts.filter(|p| p.len() > 1) {
        let same = p.iter().all(|(h, _)| *h == p[0].0);
        let consecutive = p.windows(2).all(|w| w[1].1 == w[0].1 + 1);
        if same && consecutive {
            return format!("{} seeds {}-{}", p[0].0, p[0].1, p[p.len() - 1].1);
        }
    }
    labels.join("; ")
}

pub use crate::checks::slug;

/// The trajectory file name of a variant.
pub fn trajectory_name(set: &ScenarioSet, label: &str) -> String {
    if set.variants.len() == 1 {
        "trajectory.csv".into()
    } else {
        format!("trajectory-{}.csv", slug(label))
    }
}

/// The CSV text of a trajectory.
pub fn trajectory_csv(r: &RunResult) -> String {
    let mut w = CsvWriter::new(&r.trajectory.columns);
    for i in 0..r.trajectory.len() {
        let row: Vec<f64> = r.trajectory.data.iter().map(|c| c[i]).collect();
        // rows have one value per column by construction
        let _ = w.row(&row);
    }
    w.into_string()
}

/// The plots of a scenario without `[[plot]]`, each curve named by its signal
/// ([`crate::columns::display_name`]): `NAME` with the commands and responses (y2c, y2f, y2 and
/// each y3c, y3), the joint space (q1..qn) and the torques (τ2..τn, saturated stretches in pink), and
/// `NAME-balance` with the balance quantities (L, Tc, Y1, Gv), each curve drawn for every variant.
pub fn default_plot_specs(run: &SetRun) -> Vec<PlotSpec> {
    let n = run.set.variants.first().map_or(2, |v| v.robot.dof());
    // each curve named by its signal (crate::columns::display_name)
    let series = |signal: String, style: Option<&str>, highlight: Option<String>| SeriesSpec {
        signal,
        label: None,
        variant: None,
        style: style.map(String::from),
        highlight,
    };
    let panel = |title: &str, y_label: &str, series: Vec<SeriesSpec>| PanelSpec {
        title: Some(title.to_string()),
        y_label: y_label.to_string(),
        x_range: None,
        y_range: None,
        series,
    };
    let mut commands = vec![
        series("y2c".into(), Some("dashed"), None),
        series("qf".into(), Some("dotted"), None),
        series("y2".into(), None, None),
    ];
    for k in 3..=n {
        commands.push(series(format!("y{k}c"), Some("dashed"), None));
        commands.push(series(format!("y{k}"), None, None));
    }
    let joints = (1..=n)
        .map(|i| series(format!("q{i}"), None, None))
        .collect();
    let torques = (2..=n)
        .map(|i| series(format!("tau{i}"), None, Some(format!("sat{i}"))))
        .collect();
    let name = run.set.base.name.clone();
    let title = run.set.base.title.clone().unwrap_or_else(|| name.clone());
    vec![
        PlotSpec {
            name: name.clone(),
            title: title.clone(),
            panel: vec![
                panel("(a) commands and responses", "y (rad)", commands),
                panel("(b) joint space", "q (rad)", joints),
                panel("(c) torques", "τ (N m)", torques),
            ],
            width_in: None,
            height_in: None,
            dpi: None,
            formats: None,
        },
        PlotSpec {
            name: format!("{name}-balance"),
            title: format!("{title}: the balance quantities"),
            panel: vec![
                panel(
                    "(a) angular momentum about the support",
                    "L (kg m²/s)",
                    vec![series("L".into(), None, None)],
                ),
                panel(
                    "(b) toppling time constant",
                    "Tc (s)",
                    vec![series("Tc".into(), None, None)],
                ),
                panel("(c) Y1", "Y1", vec![series("Y1".into(), None, None)]),
                panel(
                    "(d) velocity gain",
                    "Gv (m/rad)",
                    vec![series("Gv".into(), None, None)],
                ),
            ],
            width_in: None,
            height_in: None,
            dpi: None,
            formats: None,
        },
    ]
}

/// A figure of a run as it is written: `NAME.png` and/or `NAME.svg`, at its size on paper.
#[derive(Debug, Clone)]
pub struct PlotFile {
    /// The file name, without extension.
    pub name: String,
    /// The figure, sized on paper as its `[[plot]]` or `[[snapshots]]` table asks.
    pub figure: Figure,
    /// The files written.
    pub formats: Formats,
}

impl PlotFile {
    /// The figure `name` sized on `paper`, written as `formats` (`None`: PNG and SVG); an error
    /// names the figure and the key.
    fn new(
        run: &SetRun,
        name: &str,
        figure: Figure,
        paper: &PaperSize,
        formats: Option<&[String]>,
    ) -> Result<Self, RunError> {
        let bad = |e: crate::plot::PlotError| RunError::Output {
            dir: run.set.base.name.clone(),
            reason: format!("plot {name}: {e}"),
        };
        Ok(Self {
            name: name.to_string(),
            figure: figure.on_paper(paper).map_err(bad)?,
            formats: Formats::parse(formats).map_err(bad)?,
        })
    }
}

/// Build the figures a scenario asks for (or, without `[[plot]]`, [`default_plot_specs`]), each at
/// the size on paper its `[[plot]]` asks for.
pub fn figures(run: &SetRun) -> Result<Vec<PlotFile>, RunError> {
    let mut out = Vec::new();
    let defaults;
    let specs = if run.set.base.plot.is_empty() {
        defaults = default_plot_specs(run);
        &defaults
    } else {
        &run.set.base.plot
    };
    for p in specs {
        let mut panels = Vec::new();
        for ps in &p.panel {
            let mut panel = Panel::new("time (s)", ps.y_label.clone());
            if let Some(t) = &ps.title {
                panel = panel.with_title(t.clone());
            }
            if let Some([a, b]) = ps.x_range {
                panel = panel.with_x_range(a, b);
            }
            if let Some([a, b]) = ps.y_range {
                panel = panel.with_y_range(a, b);
            }
            for ss in &ps.series {
                let which: Vec<&VariantRun> = match ss.variant.as_deref() {
                    None | Some("all") => run.variants.iter().collect(),
                    Some("first") => run.variants.iter().take(1).collect(),
                    Some(l) => run.variants.iter().filter(|v| v.label == l).collect(),
                };
                // name the variant in the legend whenever the figure can hold more than one
                let many = which.len() > 1
                    || (run.variants.len() > 1 && !matches!(ss.variant.as_deref(), Some("first")));
                for v in which {
                    let traj = &v.result.trajectory;
                    let Some(y) = traj.col(&ss.signal) else {
                        continue;
                    };
                    let base = ss
                        .label
                        .clone()
                        .unwrap_or_else(|| crate::columns::display_name(&ss.signal));
                    let label = if many && !v.label.is_empty() {
                        format!("{base} ({})", v.label)
                    } else {
                        base
                    };
                    let mut s = Series::new(label, traj.t().to_vec(), y.to_vec());
                    s = s.with_style(match ss.style.as_deref() {
                        Some("dashed") => LineStyle::Dashed,
                        Some("dotted") => LineStyle::Dotted,
                        _ => LineStyle::Solid,
                    });
                    if let Some(h) = &ss.highlight {
                        if let Some(hc) = traj.col(h) {
                            s = s.with_highlight(hc.iter().map(|&x| x > 0.5).collect());
                        }
                    }
                    panel = panel.with_series(s);
                }
            }
            panels.push(panel);
        }
        let title = if p.title.is_empty() {
            run.set.base.title.clone().unwrap_or_default()
        } else {
            p.title.clone()
        };
        let figure = Figure::new(title, panels);
        out.push(PlotFile::new(
            run,
            &p.name,
            figure,
            &p.paper(),
            p.formats.as_deref(),
        )?);
    }
    Ok(out)
}

/// The film strips a scenario asks for ([`crate::filmstrip`]): the robot (the true one, from the
/// trajectory's q, interpolated at each time; a time past the end of a run that fell shows its last
/// sample), each at the resolution its `[[snapshots]]` asks for.
pub fn snapshot_figures(run: &SetRun) -> Result<Vec<PlotFile>, RunError> {
    let mut out = Vec::new();
    for sp in &run.set.base.snapshots {
        let idx = match &sp.variant {
            Some(l) => run.variants.iter().position(|v| &v.label == l),
            None => Some(0),
        };
        let Some(idx) = idx else { continue };
        let (v, sc) = (&run.variants[idx], &run.set.variants[idx]);
        let model = &sc.robot;
        let n = model.dof();
        let traj = &v.result.trajectory;
        let cols: Vec<&[f64]> = (1..=n).filter_map(|i| traj.col(&format!("q{i}"))).collect();
        if cols.len() != n || traj.is_empty() {
            continue;
        }
        let t = traj.t();
        let (t0, t1) = (t[0], t[t.len() - 1]);
        let mut ws = tiptoe_core::Workspace::new(model);
        let frames: Vec<(f64, crate::pose::Pose)> = sp
            .times
            .iter()
            .map(|&tk| {
                let tk = tk.clamp(t0, t1);
                let q: Vec<f64> = cols
                    .iter()
                    .map(|c| crate::animate::interpolate(t, c, tk))
                    .collect();
                (tk, crate::pose::Pose::at(model, &mut ws, &q))
            })
            .collect();
        let title = if sp.title.is_empty() {
            format!("{}: the robot", run.set.base.name)
        } else {
            sp.title.clone()
        };
        let figure = crate::filmstrip::film_strip(&title, &frames);
        out.push(PlotFile::new(
            run,
            &sp.name,
            figure,
            &sp.paper(),
            sp.formats.as_deref(),
        )?);
    }
    Ok(out)
}

/// A title for an animation of one variant: the scenario's title (a long one cut to its first two
/// parts, "Fig 14: the triple pendulum"), with the variant's label.
pub fn animation_title(set: &ScenarioSet, label: &str) -> String {
    let base = set
        .base
        .title
        .clone()
        .unwrap_or_else(|| set.base.name.clone());
    let short = if base.chars().count() <= 64 {
        base.clone()
    } else {
        base.split(':')
            .take(2)
            .collect::<Vec<_>>()
            .join(":")
            .trim()
            .to_string()
    };
    if label.is_empty() {
        short
    } else {
        format!("{short} [{label}]")
    }
}

/// The formats an `[[animation]]` can ask for, each the extension of its file.
pub const ANIMATION_FORMATS: [&str; 3] = ["gif", "html", "svg"];

/// The formats an `[[animation]]` without `formats` writes.
pub const DEFAULT_ANIMATION_FORMATS: [&str; 2] = ["gif", "html"];

/// The formats an `[[animation]]` writes: those it names, in the order of [`ANIMATION_FORMATS`], or
/// [`DEFAULT_ANIMATION_FORMATS`].
pub fn animation_formats(a: &crate::scenario::AnimationSpec) -> Vec<&'static str> {
    match &a.formats {
        None => DEFAULT_ANIMATION_FORMATS.to_vec(),
        Some(f) => ANIMATION_FORMATS
            .into_iter()
            .filter(|x| f.iter().any(|y| y == x))
            .collect(),
    }
}

/// An animation a scenario asks for: its file name (without extension), the frames, and the formats
/// to write (`"gif"`, `"html"`, `"svg"`).
pub type NamedAnimation = (String, crate::animate::Animation, Vec<&'static str>);

/// The animations a scenario asks for (`[[animation]]`).
pub fn animations(run: &SetRun) -> Result<Vec<NamedAnimation>, RunError> {
    use crate::animate::{Animation, AnimationSettings};
    let mut out = Vec::new();
    for a in &run.set.base.animation {
        let idx = match &a.variant {
            Some(l) => run.variants.iter().position(|v| &v.label == l),
            None => Some(0),
        };
        let Some(idx) = idx else { continue };
        let (v, sc) = (&run.variants[idx], &run.set.variants[idx]);
        let d = AnimationSettings::default();
        let [width, height] = a.size.unwrap_or([d.width, d.height]);
        let settings = AnimationSettings {
            fps: a.fps.unwrap_or(d.fps),
            speed: a.speed.unwrap_or(d.speed),
            width,
            height,
        };
        let setup = |e: tiptoe_core::Error| RunError::Setup {
            file: run.set.file.display().to_string(),
            variant: format!("animation {:?}: ", a.name),
            source: Box::new(e),
        };
        let schedule =
            crate::pose::MotionSchedule::of(&sc.robot, &sc.spec.controller).map_err(setup)?;
        let title = animation_title(&run.set, if a.variant.is_some() { &v.label } else { "" });
        let anim = Animation::new(&sc.robot, &v.result.trajectory, &schedule, title, &settings)
            .map_err(|e| RunError::Output {
                dir: run.set.base.name.clone(),
                reason: format!("animation {}: {e}", a.name),
            })?;
        out.push((a.name.clone(), anim, animation_formats(a)));
    }
    Ok(out)
}

/// The metrics.json of a set.
pub fn metrics_json(run: &SetRun) -> serde_json::Value {
    let variants: Vec<serde_json::Value> = run
        .variants
        .iter()
        .zip(&run.set.variants)
        .map(|(v, sc)| {
            let r = &v.result;
            serde_json::json!({
                "label": v.label,
                "outcome": r.outcome,
                "outcome_text": crate::report::outcome_text(&r.outcome),
                "steps": r.stats.steps,
                "rejected_steps": r.stats.rejected,
                "function_evaluations": r.stats.evaluations,
                "controller_ticks": r.controller_ticks,
                "filter_Tc": r.Tc_filter,
                "wall_seconds": v.wall_seconds,
                "summary": summary(&r.trajectory),
                "step_info": crate::step_info::steps_of_run(sc, &r.trajectory),
            })
        })
        .collect();
    serde_json::json!({
        "tiptoe": run.provenance,
        "scenario": run.set.base.name,
        "variants": variants,
        "paper": run.claims,
        "metrics": run.metrics,
    })
}

/// Write a set's results into `dir` whole or not at all.
pub fn write_results(run: &SetRun, dir: &Path) -> Result<PathBuf, RunError> {
    let oerr = |reason: String| RunError::Output {
        dir: dir.display().to_string(),
        reason,
    };
    let staging = OutputDir::create(dir).map_err(|e| oerr(e.to_string()))?;
    for (v, sc) in run.variants.iter().zip(&run.set.variants) {
        staging
            .write(
                trajectory_name(&run.set, &v.label),
                trajectory_csv(&v.result).as_bytes(),
            )
            .map_err(|e| oerr(e.to_string()))?;
        // self-contained: the models as files beside it, the controller's changes applied
        let tag = if run.set.variants.len() == 1 {
            String::new()
        } else {
            format!("-{}", slug(&v.label))
        };
        let (robot_file, ctrl_file) = (
            format!("robot{tag}.toml"),
            format!("controller-model{tag}.toml"),
        );
        staging
            .write(&robot_file, sc.robot.to_toml_string().as_bytes())
            .map_err(|e| oerr(e.to_string()))?;
        let mut spec = sc.spec.clone();
        spec.model = PathBuf::from(&robot_file);
        // robot.toml already has the robot's changes
        spec.robot = Default::default();
        // the controller's model differs from robot.toml if either was changed
        if spec.controller_model.is_some() || !sc.spec.robot.is_empty() {
            staging
                .write(&ctrl_file, sc.controller_model.to_toml_string().as_bytes())
                .map_err(|e| oerr(e.to_string()))?;
            spec.controller_model = Some(crate::scenario::ControllerModelSpec {
                file: Some(PathBuf::from(&ctrl_file)),
                change: vec![],
            });
        }
        spec.variant.clear();
        let resolved = toml::to_string_pretty(&spec).map_err(|e| oerr(e.to_string()))?;
        let name = if run.set.variants.len() == 1 {
            "scenario.resolved.toml".to_string()
        } else {
            format!("scenario-{}.resolved.toml", slug(&v.label))
        };
        let mut header = format!(
            "# {} resolved from {}{}\n",
            run.set.base.name,
            run.set.file.display(),
            if v.label.is_empty() {
                String::new()
            } else {
                format!(", variant {:?}", v.label)
            }
        );
        // the overrides are already in the values below; listed for the record
        for o in &sc.overrides {
            header.push_str(&format!("# --set {o}\n"));
        }
        staging
            .write(name, format!("{header}{resolved}").as_bytes())
            .map_err(|e| oerr(e.to_string()))?;
    }
    let metrics =
        serde_json::to_string_pretty(&metrics_json(run)).map_err(|e| oerr(e.to_string()))?;
    staging
        .write("metrics.json", metrics.as_bytes())
        .map_err(|e| oerr(e.to_string()))?;
    // name, unit and meaning of every column of the trajectory*.csv files
    if let (Some(v), Some(sc)) = (run.variants.first(), run.set.variants.first()) {
        let cols = crate::columns::describe(&v.result.trajectory.columns, &sc.robot);
        let text = serde_json::to_string_pretty(&serde_json::json!({ "columns": cols }))
            .map_err(|e| oerr(e.to_string()))?;
        staging
            .write("columns.json", text.as_bytes())
            .map_err(|e| oerr(e.to_string()))?;
    }
    for plot in figures(run)?.into_iter().chain(snapshot_figures(run)?) {
        let name = &plot.name;
        let file = |ext: &str, wanted: bool| {
            wanted
                .then(|| staging.file(format!("{name}.{ext}")))
                .transpose()
                .map_err(|e| oerr(e.to_string()))
        };
        let png = file("png", plot.formats.png)?;
        let svg = file("svg", plot.formats.svg)?;
        render_to(&plot.figure, png.as_deref(), svg.as_deref())
            .map_err(|e| oerr(format!("plot {name}: {e}")))?;
    }
    for (name, anim, formats) in animations(run)? {
        for ext in formats {
            let file = staging
                .file(format!("{name}.{ext}"))
                .map_err(|e| oerr(e.to_string()))?;
            crate::animate::write(&anim, &file, None)
                .map_err(|e| oerr(format!("animation {name}: {e}")))?;
        }
    }
    staging.commit().map_err(|e| oerr(e.to_string()))
}

/// Generic numbers of any run: peak torques (requested and applied), largest lean and |q1|, RMS and
/// largest tracking error of y2, fraction of time saturated.
pub fn summary(t: &crate::trajectory::Trajectory) -> serde_json::Value {
    let peak = |name: &str| {
        t.col(name)
            .map(|c| c.iter().fold(0.0f64, |m, x| m.max(x.abs())))
    };
    let mut out = serde_json::Map::new();
    for name in t
        .columns
        .iter()
        .filter(|c| c.starts_with("tau") || c.as_str() == "q1" || c.as_str() == "lean")
    {
        if let Some(p) = peak(name) {
            out.insert(format!("peak_abs_{name}"), serde_json::json!(p));
        }
    }
    for name in t.columns.iter().filter(|c| c.starts_with("sat")) {
        if let Some(c) = t.col(name) {
            let frac = c.iter().filter(|&&x| x > 0.5).count() as f64 / c.len().max(1) as f64;
            out.insert(format!("fraction_{name}"), serde_json::json!(frac));
        }
    }
    if let (Some(y), Some(yc)) = (t.col("y2"), t.col("y2c")) {
        let e: Vec<f64> = y.iter().zip(yc).map(|(a, b)| a - b).collect();
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt();
        out.insert("rms_error_y2".into(), serde_json::json!(rms));
        out.insert(
            "peak_abs_error_y2".into(),
            serde_json::json!(e.iter().fold(0.0f64, |m, x| m.max(x.abs()))),
        );
    }
    serde_json::Value::Object(out)
}

#[cfg(test)]
mod tests {
    use super::variants_label;

    #[test]
    fn labels_of_seed_variants() {
        let l = |v: &[&str]| variants_label(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        assert_eq!(
            l(&["q2 fast, seed 1", "q2 fast, seed 2", "q2 fast, seed 3"]),
            "q2 fast, seeds 1-3"
        );
        assert_eq!(l(&["a seed 1", "a seed 3"]), "a seed 1; a seed 3");
        assert_eq!(l(&["x", "y"]), "x; y");
    }
}
