//! The sweep directory, which is also the sweep's memory:
//!
//! ```text
//! DIR/sweep.json              the definition, its columns and its hash (written first, whole)
//! DIR/rows-K-of-N.jsonl       one JSON line per finished run of slice K of N, appended and flushed as
//!                             each run finishes (a kill loses at most the runs in progress)
//! DIR/started-K-of-N.txt      the index of each run as it starts (a run started twice and never
//!                             finished killed its process twice: it is recorded as `crashed`)
//! DIR/runs.csv, runs.parquet  the table, sorted by run, when every run is on disk
//! DIR/summary.json, summary.md, *.png, *.svg
//! ```
//!
//! Rerunning the same command in the same directory skips every run already on disk; a directory that
//! holds a different sweep (another hash) is refused, never mixed.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::{io_err, MetricColumn, Row, Shard, Sweep, SweepDef, SweepError};
use crate::output::write_atomic;

/// `sweep.json`: everything needed to finish or merge the sweep without its scenario file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Meta {
    /// The hash of the resolved sweep.
    pub hash: String,
    /// tiptoe's version.
    pub tiptoe_version: String,
    /// The scenario's name.
    pub scenario: String,
    /// Title for the summary and plots.
    pub title: String,
    /// The definition.
    pub definition: SweepDef,
    /// The parameter columns.
    pub params: Vec<String>,
    /// The metric columns.
    pub metrics: Vec<MetricColumn>,
    /// The number of runs of the whole sweep.
    pub runs: usize,
}

impl Meta {
    /// The description of a prepared sweep (what `sweep.json` holds).
    pub fn of(sweep: &Sweep) -> Meta {
        Meta {
            hash: sweep.hash.clone(),
            tiptoe_version: env!("CARGO_PKG_VERSION").into(),
            scenario: sweep.source.base.name.clone(),
            title: sweep
                .def
                .title
                .clone()
                .unwrap_or_else(|| format!("sweep of {}", sweep.source.base.name)),
            definition: sweep.def.clone(),
            params: sweep.def.param_columns(),
            metrics: sweep.metrics.clone(),
            runs: sweep.def.runs(),
        }
    }

    /// Read `DIR/sweep.json`.
    pub fn read(dir: &Path) -> Result<Meta, SweepError> {
        let p = dir.join("sweep.json");
        let text = std::fs::read_to_string(&p).map_err(|e| {
            io_err(
                &p,
                format!("{e}: not a sweep directory (it has no sweep.json)"),
            )
        })?;
        serde_json::from_str(&text).map_err(|e| io_err(&p, format!("not a sweep.json: {e}")))
    }
}

/// An opened sweep directory.
#[derive(Debug)]
pub struct SweepDir {
    /// The directory.
    pub path: PathBuf,
    /// Its `sweep.json`.
    pub meta: Meta,
}

impl SweepDir {
    /// Open (or start) the directory of `sweep`; refused if it holds another sweep.
    pub fn open(path: &Path, sweep: &Sweep) -> Result<SweepDir, SweepError> {
        std::fs::create_dir_all(path).map_err(|e| io_err(path, e))?;
        let meta = Meta::of(sweep);
        if path.join("sweep.json").exists() {
            let old = Meta::read(path)?;
            if old.hash != meta.hash {
                return Err(SweepError::Mismatch(format!(
                    "{} holds another sweep (hash {}, of {}; this one is {}, of {}): \
                     give another --out, or remove that directory to start afresh",
                    path.display(),
                    old.hash,
                    old.scenario,
                    meta.hash,
                    meta.scenario
                )));
            }
        } else {
            let text = serde_json::to_string_pretty(&meta).map_err(|e| io_err(path, e))?;
            write_atomic(path.join("sweep.json"), text.as_bytes())
                .map_err(|e| io_err(&path.join("sweep.json"), e))?;
        }
        Ok(SweepDir {
            path: path.to_path_buf(),
            meta,
        })
    }

    /// The journal of one slice (every slice's finished rows count as finished).
    pub fn journal(&self, shard: Shard) -> Result<Journal, SweepError> {
        let tag = format!("{}-of-{}", shard.index, shard.count);
        let rows_path = self.path.join(format!("rows-{tag}.jsonl"));
        let started_path = self.path.join(format!("started-{tag}.txt"));
        for p in [&rows_path, &started_path] {
            drop_partial_line(p)?;
        }
        let finished: BTreeMap<usize, Row> = read_rows(&self.path)?;
        let mut starts = HashMap::<usize, usize>::new();
        if started_path.exists() {
            let text =
                std::fs::read_to_string(&started_path).map_err(|e| io_err(&started_path, e))?;
            for l in text.lines() {
                if let Ok(i) = l.trim().parse::<usize>() {
                    *starts.entry(i).or_insert(0) += 1;
                }
            }
        }
        let open = |p: &Path| {
            OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .map_err(|e| io_err(p, e))
        };
        Ok(Journal {
            rows: open(&rows_path)?,
            started: open(&started_path)?,
            rows_path,
            started_path,
            falls: finished.values().filter(|r| r.fell()).count(),
            finished: finished.into_keys().collect(),
            starts,
        })
    }

    /// Every row on disk, by run.
    pub fn rows(&self) -> Result<Vec<Row>, SweepError> {
        Ok(read_rows(&self.path)?.into_values().collect())
    }
}

/// A killed process may leave half a line at the end of a journal: cut it off before appending.
fn drop_partial_line(p: &Path) -> Result<(), SweepError> {
    let Ok(bytes) = std::fs::read(p) else {
        return Ok(());
    };
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(());
    }
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    let f = OpenOptions::new()
        .write(true)
        .open(p)
        .map_err(|e| io_err(p, e))?;
    f.set_len(keep as u64).map_err(|e| io_err(p, e))
}

/// The rows of every `rows-*.jsonl` in `dir`, by run; the same run twice must be the same row.
fn read_rows(dir: &Path) -> Result<BTreeMap<usize, Row>, SweepError> {
    let mut out = BTreeMap::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| io_err(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("rows-") && n.ends_with(".jsonl"))
        })
        .collect();
    files.sort();
    for f in files {
        let text = std::fs::read_to_string(&f).map_err(|e| io_err(&f, e))?;
        let complete = if text.ends_with('\n') {
            text.as_str()
        } else {
            // a partial last line (a process killed while writing it) is not a row
            &text[..text.rfind('\n').map_or(0, |k| k + 1)]
        };
        for (n, line) in complete.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let row: Row = serde_json::from_str(line)
                .map_err(|e| io_err(&f, format!("line {}: not a row: {e}", n + 1)))?;
            match out.get(&row.run) {
                Some(old) if old != &row => {
                    return Err(SweepError::Mismatch(format!(
                        "{}: run {} is on disk twice with different results",
                        f.display(),
                        row.run
                    )))
                }
                _ => {
                    out.insert(row.run, row);
                }
            }
        }
    }
    Ok(out)
}

/// A slice's journal, open for appending.
#[derive(Debug)]
pub struct Journal {
    rows: File,
    started: File,
    rows_path: PathBuf,
    started_path: PathBuf,
    finished: BTreeSet<usize>,
    starts: HashMap<usize, usize>,
    falls: usize,
}

impl Journal {
    /// The runs on disk.
    pub fn finished(&self) -> BTreeSet<usize> {
        self.finished.clone()
    }

    /// How many of them fell.
    pub fn falls(&self) -> usize {
        self.falls
    }

    /// Runs started twice or more and never finished.
    pub fn crashed(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .starts
            .iter()
            .filter(|(i, &n)| n >= 2 && !self.finished.contains(i))
            .map(|(&i, _)| i)
            .collect();
        v.sort_unstable();
        v
    }

    /// Note that run `i` starts.
    pub fn started(&mut self, i: usize) -> Result<(), SweepError> {
        self.started
            .write_all(format!("{i}\n").as_bytes())
            .and_then(|()| self.started.flush())
            .map_err(|e| io_err(&self.started_path, e))
    }

    /// Append a finished row, in one write.
    pub fn append(&mut self, row: &Row) -> Result<(), SweepError> {
        let mut line = serde_json::to_string(row).map_err(|e| io_err(&self.rows_path, e))?;
        line.push('\n');
        self.rows
            .write_all(line.as_bytes())
            .and_then(|()| self.rows.flush())
            .map_err(|e| io_err(&self.rows_path, e))?;
        self.finished.insert(row.run);
        if row.fell() {
            self.falls += 1;
        }
        Ok(())
    }
}

/// Write the table, the summary and the plots of a complete sweep into `dir`, each file whole.
pub fn finish(dir: &Path, meta: &Meta, rows: &[Row]) -> Result<Vec<PathBuf>, SweepError> {
    let mut written = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), SweepError> {
        let p = dir.join(name);
        write_atomic(&p, bytes).map_err(|e| io_err(&p, e))?;
        written.push(p);
        Ok(())
    };
    put("runs.csv", super::table::csv(meta, rows).as_bytes())?;
    put(
        "runs.parquet",
        &super::table::parquet(meta, rows).map_err(|e| io_err(&dir.join("runs.parquet"), e))?,
    )?;
    put(
        "columns.json",
        serde_json::to_string_pretty(&super::table::columns_json(meta))
            .map_err(|e| io_err(dir, e))?
            .as_bytes(),
    )?;
    let summary = super::summary::summarize(meta, rows);
    put(
        "summary.json",
        serde_json::to_string_pretty(&summary)
            .map_err(|e| io_err(dir, e))?
            .as_bytes(),
    )?;
    put(
        "summary.md",
        super::summary::markdown(meta, &summary).as_bytes(),
    )?;
    for (name, fig) in super::plots::figures(meta, rows) {
        let (png, svg) = (
            dir.join(format!("{name}.png")),
            dir.join(format!("{name}.svg")),
        );
        fig.render(&png, &svg)
            .map_err(|e| io_err(&png, format!("plot {name}: {e}")))?;
        written.push(png);
        written.push(svg);
    }
    Ok(written)
}

/// Join slices of one sweep (directories written with `--shard K/N`) into `out`: refused if they come
/// from different sweep definitions, or if runs are missing or disagree.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Vec<PathBuf>, SweepError> {
    let Some(first) = dirs.first() else {
        return Err(SweepError::Mismatch(
            "merge needs at least one directory".into(),
        ));
    };
    let meta = Meta::read(first)?;
    let mut rows = BTreeMap::<usize, Row>::new();
    for d in dirs {
        let m = Meta::read(d)?;
        if m.hash != meta.hash {
            return Err(SweepError::Mismatch(format!(
                "{} is a slice of a different sweep than {}: its definition hash is {} ({}), not {} ({}); \
                 only slices of the same sweep (same scenario, models, parameters and tiptoe version) can be merged",
                d.display(),
                first.display(),
                m.hash,
                m.scenario,
                meta.hash,
                meta.scenario
            )));
        }
        for (i, r) in read_rows(d)? {
            match rows.get(&i) {
                Some(old) if old != &r => {
                    return Err(SweepError::Mismatch(format!(
                        "run {i} differs between slices (in {})",
                        d.display()
                    )))
                }
                _ => {
                    rows.insert(i, r);
                }
            }
        }
    }
    let missing: Vec<usize> = (0..meta.runs).filter(|i| !rows.contains_key(i)).collect();
    if !missing.is_empty() {
        let some: Vec<String> = missing.iter().take(8).map(|i| i.to_string()).collect();
        return Err(SweepError::Mismatch(format!(
            "{} of {} runs are in none of the directories (runs {}{}): run the missing slices \
             (run i belongs to slice i mod N) and merge again",
            missing.len(),
            meta.runs,
            some.join(", "),
            if missing.len() > 8 { ", ..." } else { "" }
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
    if out.join("sweep.json").exists() {
        let old = Meta::read(out)?;
        if old.hash != meta.hash {
            return Err(SweepError::Mismatch(format!(
                "{} holds another sweep (hash {}); give another --out",
                out.display(),
                old.hash
            )));
        }
    }
    let text = serde_json::to_string_pretty(&meta).map_err(|e| io_err(out, e))?;
    write_atomic(out.join("sweep.json"), text.as_bytes()).map_err(|e| io_err(out, e))?;
    let rows: Vec<Row> = rows.into_values().collect();
    let mut jsonl = String::new();
    for r in &rows {
        jsonl.push_str(&serde_json::to_string(r).map_err(|e| io_err(out, e))?);
        jsonl.push('\n');
    }
    // the merged rows as one complete journal, so that `out` is itself a finished sweep directory
    let merged = out.join("rows-merged.jsonl");
    write_atomic(&merged, jsonl.as_bytes()).map_err(|e| io_err(&merged, e))?;
    let mut written = vec![out.join("sweep.json"), merged];
    written.extend(finish(out, &meta, &rows)?);
    Ok(written)
}
