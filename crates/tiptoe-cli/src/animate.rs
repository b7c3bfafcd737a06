//! `tiptoe animate`: an animated GIF, a self-contained HTML page or an animated SVG of a run, from a results directory
//! (`tiptoe run --out DIR`) or by running a scenario file.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use tiptoe_sim::animate::{write, Animation, AnimationSettings, Format};
use tiptoe_sim::pose::MotionSchedule;
use tiptoe_sim::runner::slug;
use tiptoe_sim::scenario::{Scenario, ScenarioSet};
use tiptoe_sim::trajectory::Trajectory;

/// What `tiptoe animate` was asked.
pub struct AnimateArgs<'a> {
    /// A results directory or a scenario file.
    pub input: &'a Path,
    /// The output file (`.gif`, `.html` or `.svg`, or `.png` for one frame).
    pub out: Option<PathBuf>,
    /// The variant to animate (its label); default the first.
    pub variant: Option<&'a str>,
    /// Timing and size.
    pub settings: AnimationSettings,
    /// For a `.png`: the simulated time of the still (s).
    pub at: Option<f64>,
}

/// The scenario of one variant and its trajectory.
pub struct Source {
    /// The resolved variant.
    pub scenario: Scenario,
    /// A title for pictures of it.
    pub title: String,
    /// Its run.
    pub trajectory: Trajectory,
    /// The scenario's name.
    pub name: String,
}

/// A run from a results directory, or by running a scenario file.
pub fn load_run(input: &Path, variant: Option<&str>) -> Result<Source> {
    if input.is_dir() {
        from_dir(input, variant)
    } else {
        from_scenario(input, variant)
    }
}

fn pick<'s>(set: &'s ScenarioSet, variant: Option<&str>) -> Result<&'s Scenario> {
    match variant {
        None => set.variants.first().context("the scenario has no variants"),
        Some(l) => set.variants.iter().find(|v| v.label == l).with_context(|| {
            let labels: Vec<&str> = set.variants.iter().map(|v| v.label.as_str()).collect();
            format!("--variant: no variant is labelled {l:?}; the labels are {labels:?}")
        }),
    }
}

fn from_scenario(path: &Path, variant: Option<&str>) -> Result<Source> {
    let set = ScenarioSet::load(path)?;
    let scenario = pick(&set, variant)?.clone();
    eprintln!(
        "running {}{}",
        set.base.name,
        if scenario.label.is_empty() {
            String::new()
        } else {
            format!(" [{}]", scenario.label)
        }
    );
    let result = tiptoe_sim::sim::run(&scenario, |_| {})
        .with_context(|| format!("{}: setting up the run", path.display()))?;
    Ok(Source {
        title: title_of(&set, &scenario),
        name: set.base.name.clone(),
        scenario,
        trajectory: result.trajectory,
    })
}

fn title_of(set: &ScenarioSet, s: &Scenario) -> String {
    tiptoe_sim::runner::animation_title(set, &s.label)
}

/// A results directory: `scenario.resolved.toml` and `trajectory.csv`, or per variant
/// `scenario-TAG.resolved.toml` and `trajectory-TAG.csv`.
fn from_dir(dir: &Path, variant: Option<&str>) -> Result<Source> {
    let single = dir.join("scenario.resolved.toml");
    let (scenario_file, csv) = if single.is_file() && variant.is_none() {
        (single, dir.join("trajectory.csv"))
    } else {
        let tag = match variant {
            Some(l) => slug(l),
            None => first_variant_tag(dir)?,
        };
        (
            dir.join(format!("scenario-{tag}.resolved.toml")),
            dir.join(format!("trajectory-{tag}.csv")),
        )
    };
    if !scenario_file.is_file() {
        bail!(
            "{}: not a results directory of `tiptoe run` (no {})",
            dir.display(),
            scenario_file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        );
    }
    let set = ScenarioSet::load(&scenario_file)?;
    let scenario = set
        .variants
        .first()
        .context("the resolved scenario has no variant")?
        .clone();
    let text =
        std::fs::read_to_string(&csv).with_context(|| format!("reading {}", csv.display()))?;
    let trajectory =
        Trajectory::from_csv(&text).map_err(|e| anyhow::anyhow!("{}: {e}", csv.display()))?;
    let mut title = title_of(&set, &scenario);
    if let Some(l) = variant {
        title = format!("{title} [{l}]");
    }
    Ok(Source {
        title,
        name: set.base.name.clone(),
        scenario,
        trajectory,
    })
}

/// The first variant's tag, from `metrics.json` (which lists the variants in order).
fn first_variant_tag(dir: &Path) -> Result<String> {
    let path = dir.join("metrics.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: no scenario.resolved.toml, and no metrics.json to name the variants",
            dir.display()
        )
    })?;
    let json: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}", path.display()))?;
    let label = json["variants"][0]["label"]
        .as_str()
        .with_context(|| format!("{}: no variants listed", path.display()))?;
    Ok(slug(label))
}

pub fn run(a: &AnimateArgs) -> Result<()> {
    if let Some(out) = &a.out {
        Format::of(out)?;
    }
    let src = load_run(a.input, a.variant)?;
    let model = &src.scenario.robot;
    let schedule = MotionSchedule::of(model, &src.scenario.spec.controller)?;
    let anim = Animation::new(model, &src.trajectory, &schedule, &src.title, &a.settings)?;
    let out = a.out.clone().unwrap_or_else(|| {
        if a.input.is_dir() {
            a.input.join("animation.gif")
        } else {
            PathBuf::from(format!("{}.gif", src.name))
        }
    });
    write(&anim, &out, a.at)?;
    println!(
        "{}: {} frames at {:.1} fps ({:.2} s of playback, {} simulated s per s), {}x{} px",
        out.display(),
        anim.frames.len(),
        anim.fps(),
        anim.playing_time(),
        anim.speed,
        anim.size.0,
        anim.size.1
    );
    Ok(())
}
