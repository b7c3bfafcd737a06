//! `tiptoe run` and `tiptoe reproduce`.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use tiptoe_sim::checks::check_distinct_names;
use tiptoe_sim::limits::Limits;
use tiptoe_sim::output::{check_destination, OutputDir};
use tiptoe_sim::overrides::Override;
use tiptoe_sim::report::{metric_text, outcome_text, reproduction_markdown, ResultRow};
use tiptoe_sim::runner::{run_set, write_results, SetRun};
use tiptoe_sim::scenario::ScenarioSet;
use tiptoe_sim::tradeoff::Tradeoff;

/// The `*.toml` files directly in a folder on disk, sorted.
fn toml_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

/// Where `reproduce` finds the paper's files: a folder on disk, or those built into tiptoe.
enum Scenarios {
    /// `--scenarios DIR`, or `./scenarios`: the scenarios in it, the trade-off studies in
    /// `DIR/tradeoff/` and the sweeps in `DIR/../sweeps/` (each none if the folder is absent).
    Disk(PathBuf),
    /// The bundled `scenarios/`, `scenarios/tradeoff/` and `sweeps/` (see [`tiptoe_sim::bundled`]).
    Bundled,
}

impl Scenarios {
    /// `--scenarios DIR` when given, else `./scenarios` when it is a folder, else the bundled files.
    fn choose(given: Option<PathBuf>) -> Scenarios {
        match given {
            Some(dir) => Scenarios::Disk(dir),
            None if Path::new("scenarios").is_dir() => Scenarios::Disk(PathBuf::from("scenarios")),
            None => Scenarios::Bundled,
        }
    }

    fn describe(&self) -> String {
        match self {
            Scenarios::Disk(dir) => dir.display().to_string(),
            Scenarios::Bundled => "the scenarios built into tiptoe".to_string(),
        }
    }

    fn scenarios(&self) -> Result<Vec<PathBuf>> {
        match self {
            Scenarios::Disk(dir) => toml_files(dir)
                .with_context(|| format!("reading the scenarios directory {}", dir.display())),
            Scenarios::Bundled => Ok(tiptoe_sim::bundled::files_in("scenarios")),
        }
    }

    fn tradeoffs(&self) -> Result<Vec<PathBuf>> {
        match self {
            Scenarios::Disk(dir) if dir.join("tradeoff").is_dir() => {
                toml_files(&dir.join("tradeoff"))
            }
            Scenarios::Disk(_) => Ok(Vec::new()),
            Scenarios::Bundled => Ok(tiptoe_sim::bundled::files_in("scenarios/tradeoff")),
        }
    }

    fn sweeps(&self) -> Result<Vec<PathBuf>> {
        match self {
            Scenarios::Disk(dir) => {
                let sweeps = dir.parent().unwrap_or(Path::new(".")).join("sweeps");
                if sweeps.is_dir() {
                    toml_files(&sweeps)
                } else {
                    Ok(Vec::new())
                }
            }
            Scenarios::Bundled => Ok(tiptoe_sim::bundled::files_in("sweeps")),
        }
    }

    /// The folder whose git checkout the provenance names.
    fn checkout(&self) -> PathBuf {
        match self {
            Scenarios::Disk(dir) => dir.clone(),
            Scenarios::Bundled => PathBuf::from("."),
        }
    }
}

fn describe(run: &SetRun) -> String {
    let mut s = String::new();
    for v in &run.variants {
        let r = &v.result;
        let label = if v.label.is_empty() {
            String::new()
        } else {
            format!(" [{}]", v.label)
        };
        s.push_str(&format!(
            "{}{}: {}; {} steps ({} rejected), {} function evaluations, {:.1} ms\n",
            run.set.base.name,
            label,
            outcome_text(&r.outcome),
            r.stats.steps,
            r.stats.rejected,
            r.stats.evaluations,
            v.wall_seconds * 1e3
        ));
    }
    for (v, sc) in run.variants.iter().zip(&run.set.variants) {
        for st in tiptoe_sim::step_info::steps_of_run(sc, &v.result.trajectory) {
            s.push_str(&format!(
                "  step of {} at {} s ({} to {}){}: rise {:.3} s, settling (2%) {:.3} s, overshoot {:.1}%, undershoot {:.1}%, peak {:.4} at {:.3} s\n",
                st.coordinate,
                st.at,
                st.from,
                st.to,
                if v.label.is_empty() { String::new() } else { format!(" [{}]", v.label) },
                st.rise_time,
                st.settling_time,
                st.overshoot,
                st.undershoot,
                st.peak,
                st.peak_time
            ));
        }
    }
    for m in &run.metrics {
        let variant = if m.variant.is_empty() || run.variants.len() == 1 {
            String::new()
        } else {
            format!(" [{}]", m.variant)
        };
        s.push_str(&format!(
            "  metric {}{variant}: {} ({})\n",
            m.name,
            metric_text(m),
            m.description
        ));
    }
    for c in &run.claims {
        let row = ResultRow::from_claim("", c);
        let variant = if c.variant.is_empty() {
            String::new()
        } else {
            format!(" [{}]", c.variant)
        };
        s.push_str(&format!(
            "  {}{variant}: paper {}, ours {} ({})\n",
            c.quantity, c.paper, row.ours_text, row.agreement
        ));
    }
    s
}

/// The run-size limits of `--allow-large`.
fn limits(allow_large: bool) -> Limits {
    if allow_large {
        Limits::none()
    } else {
        Limits::default()
    }
}

pub fn run(scenario: &Path, out: Option<PathBuf>, set: &[String], allow_large: bool) -> Result<()> {
    let overrides = set
        .iter()
        .map(|s| Override::parse(s).map_err(|e| anyhow::anyhow!("--set {e}")))
        .collect::<Result<Vec<_>>>()?;
    let set = ScenarioSet::load_with(scenario, &overrides)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&set.base.name));
    // everything that can be known before running is checked before running
    limits(allow_large).check_set(&set)?;
    check_destination(&dir).with_context(|| format!("--out {}", dir.display()))?;
    let run = run_set(&set, true)?;
    let written = write_results(&run, &dir)?;
    print!("{}", describe(&run));
    println!("results in {}", written.display());
    Ok(())
}

pub fn reproduce(out: PathBuf, scenarios: Option<PathBuf>, allow_large: bool) -> Result<()> {
    let source = Scenarios::choose(scenarios);
    let files = source.scenarios()?;
    if files.is_empty() {
        bail!("no scenario files (*.toml) in {}", source.describe());
    }
    // validate every scenario before running any
    let sets = files
        .iter()
        .map(ScenarioSet::load)
        .collect::<Result<Vec<_>, _>>()?;
    check_distinct_names(&sets)?;
    let limits = limits(allow_large);
    for set in &sets {
        limits.check_set(set)?;
    }
    let studies = source
        .tradeoffs()?
        .iter()
        .map(Tradeoff::load)
        .collect::<Result<Vec<_>, _>>()?;
    // the paper's studies as sweeps
    let sweeps = crate::sweep::studies(&source.sweeps()?)?;
    if let Scenarios::Bundled = source {
        eprintln!("no ./scenarios folder: reproducing with the scenarios, sweeps and models built into tiptoe");
    }
    let staging = OutputDir::create(&out).with_context(|| format!("--out {}", out.display()))?;
    let mut runs = Vec::new();
    for set in &sets {
        eprintln!(
            "running {} ({} variant(s))",
            set.base.name,
            set.variants.len()
        );
        let run = run_set(set, true)?;
        write_results(&run, &staging.path().join(&set.base.name))?;
        eprint!("{}", describe(&run));
        runs.push(run);
    }
    // the trade-off studies (scenarios/tradeoff/*.toml): each controller's speed swept on a scenario
    let mut tradeoffs = String::new();
    for t in &studies {
        eprintln!("running the trade-off study {}", t.spec.name);
        let (race, points) = t
            .run_and_write(&staging.path().join(&t.spec.name))
            .with_context(|| format!("trade-off study {}", t.file.display()))?;
        tradeoffs.push_str(&format!(
            "### {}\n\n{}\n\nThe race, each controller as its scenario variant has it \
             (`{}/race.csv`):\n\n{}\nEach controller at its fastest, from the sweep below:\n\n{}\n\
             The sweep (`{}/tradeoff.csv`):\n\n{}\n![{}]({}/{}.png)\n\n",
            t.spec.title,
            t.spec.description.trim(),
            t.spec.name,
            t.race_markdown(&race),
            t.summary_markdown(&points, 1.5),
            t.spec.name,
            t.markdown(&points),
            t.spec.name,
            t.spec.name,
            t.spec.name
        ));
    }
    let provenance = runs.first().map_or_else(
        || tiptoe_sim::provenance::Provenance::collect(&source.checkout()),
        |r| r.provenance.clone(),
    );
    let mut md = reproduction_markdown(&runs, &provenance);
    if !tradeoffs.is_empty() {
        md.push_str("\n## Trade-offs\n\n");
        md.push_str(&tradeoffs);
    }
    let mut studies = String::new();
    for (file, sweep) in &sweeps {
        let name = file
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("sweep")
            .to_string();
        eprintln!("running the sweep {}", file.display());
        let section = crate::sweep::run_study(sweep, &staging.path().join(&name), &name)
            .with_context(|| format!("sweep {}", file.display()))?;
        studies.push_str(&section);
    }
    if !studies.is_empty() {
        md.push_str("\n## Robustness sweeps\n\n");
        md.push_str(
            "The paper's one-at-a-time studies run over a grid (`sweeps/*.toml`, run by `tiptoe \
             sweep FILE`; see the README's Sweeps section). A run stays up if it completes without a \
             fall; intervals are 95% Wilson score intervals.\n\n",
        );
        md.push_str(&studies);
    }
    staging.write("RESULTS.md", md.as_bytes())?;
    let written = staging.commit()?;
    println!(
        "results in {} (RESULTS.md and one folder per figure)",
        written.display()
    );
    Ok(())
}
