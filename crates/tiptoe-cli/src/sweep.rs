//! `tiptoe sweep` and `tiptoe sweep merge`.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use tiptoe_sim::sweep::{self, RunSettings, Shard, Sweep, SweepDef, SweepOptions, SweepTable};

/// The command line of `tiptoe sweep`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub merge: Option<SweepCommand>,
    /// A scenario file, or a sweep file (with a `[sweep]` table naming its scenario).
    #[arg(required = true)]
    pub file: Option<PathBuf>,
    /// A varied key: KEY=SPEC with SPEC a grid `a:b:n`, a list `a,b,c`, or `uniform(a,b)`,
    /// `normal(m,s)`, `loguniform(a,b)`; KEY any scenario key (as `--set`) or `variant`.
    #[arg(long = "vary", value_name = "KEY=SPEC", allow_hyphen_values = true)]
    pub vary: Vec<String>,
    /// A fixed override, KEY=VALUE, as `tiptoe run --set`.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// The scenario's variant (label); default the first.
    #[arg(long)]
    pub variant: Option<String>,
    /// Random samples per grid point (for the random parameters).
    #[arg(long)]
    pub samples: Option<usize>,
    /// Sensor-noise seeds per sample: sensors.seed = the scenario's seed + 0..N-1.
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Seed of the random parameters (ChaCha8; sample i uses stream i).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The sweep directory: rows are appended to it as runs finish, and a rerun of the same sweep
    /// skips them; a directory holding another sweep is refused (default `sweeps-out/NAME`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only slice K of N (K from 0 to N-1): the runs whose index is K mod N. Join the slices'
    /// directories with `tiptoe sweep merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `tiptoe sweep merge`.
#[derive(clap::Subcommand, Debug)]
pub enum SweepCommand {
    /// Join the directories of the slices (`--shard K/N`) of one sweep: refused if they come from
    /// different sweep definitions or if runs are missing.
    Merge {
        /// The slices' directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write the merged table, summary and plots.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Build the definition from the command line (and the sweep file, if one is given).
pub fn definition(a: &SweepArgs, file: &Path) -> Result<SweepDef> {
    let options = SweepOptions {
        variant: a.variant.clone(),
        samples: a.samples,
        seeds: a.seeds,
        seed: a.seed,
        vary: a.vary.clone(),
        set: a.set.clone(),
    };
    Ok(SweepDef::with_options(
        SweepTable::for_file(file)?,
        &options,
    )?)
}

pub fn run(a: SweepArgs) -> Result<()> {
    if let Some(SweepCommand::Merge { dirs, out }) = a.merge {
        let written = sweep::merge(&dirs, &out)?;
        println!(
            "merged {} slice director{} into {} ({} files)",
            dirs.len(),
            if dirs.len() == 1 { "y" } else { "ies" },
            out.display(),
            written.len()
        );
        return Ok(());
    }
    let file = a.file.clone().context("give a scenario or sweep file")?;
    let def = definition(&a, &file)?;
    let sweep = Sweep::prepare(def)?;
    let shard = match &a.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("sweeps-out").join(&sweep.source.base.name));
    eprintln!(
        "sweep of {}: {} runs ({} points × {} samples × {} seeds){}, hash {}, into {}",
        sweep.source.base.name,
        sweep.def.runs(),
        sweep.def.points(),
        sweep.def.samples,
        sweep.def.seeds_per_sample(),
        if shard == Shard::ALL {
            String::new()
        } else {
            format!(", slice {}/{}", shard.index, shard.count)
        },
        sweep.hash,
        dir.display()
    );
    let settings = RunSettings {
        dir: dir.clone(),
        shard,
        threads: a.threads,
        progress: !a.quiet,
        finish: true,
    };
    let r = sweep::run(&sweep, &settings)?;
    let rate = if r.seconds > 0.0 {
        r.ran as f64 / r.seconds
    } else {
        0.0
    };
    println!(
        "{} of {} runs of this slice were on disk; ran {} in {:.2} s on {} thread(s) ({:.1} runs/s)",
        r.skipped, r.slice_runs, r.ran, r.seconds, r.threads, rate
    );
    if r.written.is_empty() {
        if shard != Shard::ALL {
            println!(
                "slice {}/{} is in {}; join the slices with `tiptoe sweep merge DIR... --out OUT`",
                shard.index,
                shard.count,
                dir.display()
            );
        }
    } else {
        let summary = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
        if let Some(s) = summary {
            let su = &s["stayed_up"];
            println!(
                "stayed up: {} of {} ({:.1}%, 95% interval {:.1}%-{:.1}%)",
                su["stayed_up"],
                su["runs"],
                100.0 * su["fraction"].as_f64().unwrap_or(f64::NAN),
                100.0 * su["ci95"][0].as_f64().unwrap_or(f64::NAN),
                100.0 * su["ci95"][1].as_f64().unwrap_or(f64::NAN)
            );
        }
        println!(
            "results in {} (runs.csv, runs.parquet, summary.md, plots)",
            dir.display()
        );
    }
    Ok(())
}

/// The paper's studies as sweeps, from their files, each prepared (its scenario read and every
/// parameter value checked) before anything runs.
pub fn studies(files: &[PathBuf]) -> Result<Vec<(PathBuf, Sweep)>> {
    files
        .iter()
        .map(|f| {
            let def = SweepDef::new(sweep::spec::read_sweep_file(f)?, &[], &[])
                .with_context(|| format!("sweep {}", f.display()))?;
            let sweep = Sweep::prepare(def).with_context(|| format!("sweep {}", f.display()))?;
            Ok((f.clone(), sweep))
        })
        .collect()
}

/// Run a study on all cores into `dir` (a folder of the results, named `name` in RESULTS.md) and give
/// its section of RESULTS.md.
pub fn run_study(sweep: &Sweep, dir: &Path, name: &str) -> Result<String> {
    let settings = RunSettings {
        dir: dir.to_path_buf(),
        shard: Shard::ALL,
        threads: 0,
        progress: false,
        finish: true,
    };
    let report = sweep::run(sweep, &settings)?;
    eprintln!(
        "  {} runs in {:.2} s on {} thread(s)",
        report.ran, report.seconds, report.threads
    );
    let d = sweep::SweepDir::open(dir, sweep)?;
    let rows = d.rows()?;
    let summary = sweep::summary::summarize(&d.meta, &rows);
    let plots: Vec<String> = report
        .written
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .filter_map(|p| p.file_stem().and_then(|s| s.to_str()).map(String::from))
        .collect();
    Ok(sweep::report::section(
        &d.meta, &summary, &rows, name, &plots,
    ))
}
