//! What a sweep varies, and how: `KEY=SPEC` parameters, a `[sweep]` table in a file, and the plan that
//! turns a run's index into the overrides of that run.
//!
//! # Specs
//!
//! | SPEC                 | values                                                                 |
//! |----------------------|------------------------------------------------------------------------|
//! | `a:b:n`              | a grid of `n` evenly spaced values from `a` to `b` (both included); integers if `a`, `b` and the step are whole |
//! | `a,b,c`              | a list of TOML literals (quote a string that holds a comma: `"-1/Tc,-20,-20,-20"`) |
//! | `a`                  | one value (the same as `--set`, but a column of the table)             |
//! | `uniform(a,b)`       | random, uniform on [a, b)                                              |
//! | `normal(m,s)`        | random, normal with mean `m` and standard deviation `s`                |
//! | `loguniform(a,b)`    | random, `exp` of uniform on [ln a, ln b), 0 < a < b                    |
//!
//! The grids and lists form a Cartesian product (the last `--vary` changing fastest); each point of it is
//! run `samples` times, each sample drawing every random parameter once, and each sample with `seeds`
//! sensor-noise seeds. So there are `points × samples × seeds` runs, and run `i` is
//! `((point × samples) + sample) × seeds + seed_index`.
//!
//! # Determinism
//!
//! A sample's random values come from ChaCha8 seeded with the sweep's `seed` on stream `sample`, so they
//! depend on nothing but the sample's number (and the same draws are used at every grid point: common
//! random numbers, which make the points comparable). A run's noise seed is the scenario's
//! `sensors.seed` plus `seed_index`. Nothing depends on the thread count or the order of completion.
//!
//! # The `[sweep]` table
//!
//! ```toml
//! [sweep]
//! scenario = "../scenarios/fig10-fig11-servo-noise-saturation.toml"   # relative to this file
//! variant = "q2 fast"          # optional; default the first
//! vary = ["servo.rate=100:400:7", "servo.delay=0:0.01:5"]
//! set = ["time.end=7.0"]       # fixed overrides, as --set
//! samples = 1
//! seeds = 4
//! seed = 0
//! metric = [{ name = "rms_qd1", metric = { kind = "rms", signal = "qd1", from = 4.0, to = 7.0 } }]
//! ```
//!
//! The command line's `--vary`, `--set`, `--samples`, `--seeds` and `--seed` add to (or replace) the
//! file's.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::metrics::Metric;
use crate::overrides::{literal, parse_value, Override};

/// The key that picks the scenario's variant by label (not a scenario key).
pub const VARIANT_KEY: &str = "variant";
/// The key that `--seeds` sets.
pub const SEED_KEY: &str = "sensors.seed";

/// A bad sweep definition: which part (a `--vary` key, a field of `[sweep]`) and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}: {reason}")]
pub struct SpecError {
    /// The part: `--vary servo.rate`, `[sweep].samples`, ...
    pub what: String,
    /// What is wrong.
    pub reason: String,
}

fn spec_err(what: impl Into<String>, reason: impl Into<String>) -> SpecError {
    SpecError {
        what: what.into(),
        reason: reason.into(),
    }
}

/// The values a parameter takes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Values {
    /// A grid or a list: every value, in order.
    List {
        /// The values.
        values: Vec<toml::Value>,
    },
    /// Uniform on [lo, hi).
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
    },
    /// Log-uniform on [lo, hi), 0 < lo < hi.
    LogUniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
}

impl Values {
    /// Whether the values are drawn at random.
    pub fn is_random(&self) -> bool {
        !matches!(self, Values::List { .. })
    }

    /// One draw (random kinds only; a list gives its first value).
    fn draw(&self, rng: &mut ChaCha8Rng) -> toml::Value {
        let u = |rng: &mut ChaCha8Rng| rng.random::<f64>();
        let x = match *self {
            Values::List { ref values } => return values[0].clone(),
            Values::Uniform { lo, hi } => lo + (hi - lo) * u(rng),
            Values::LogUniform { lo, hi } => (lo.ln() + (hi.ln() - lo.ln()) * u(rng)).exp(),
            Values::Normal { mean, sd } => {
                // Box-Muller: 1 - u lies in (0, 1], so the logarithm is finite
                let (u1, u2) = (1.0 - u(rng), u(rng));
                mean + sd * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            }
        };
        toml::Value::Float(x)
    }
}

/// One varied key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// The scenario key (dotted, as in [`crate::overrides`]) or `variant`.
    pub key: String,
    /// The SPEC as written.
    pub spec: String,
    /// Its values.
    pub values: Values,
}

impl Param {
    /// Parse `KEY=SPEC`; an error names the key.
    pub fn parse(text: &str) -> Result<Param, SpecError> {
        let (key, spec) = text.split_once('=').ok_or_else(|| {
            spec_err(
                format!("--vary {}", text.trim()),
                "expected KEY=SPEC, e.g. servo.rate=100:400:7",
            )
        })?;
        let key = key.trim().to_string();
        let what = format!("--vary {key}");
        if key != VARIANT_KEY {
            // the key's syntax, checked before anything runs
            Override::parse(&format!("{key}=0")).map_err(|e| spec_err(&what, e.reason))?;
        }
        let values = parse_spec(spec.trim()).map_err(|r| spec_err(&what, r))?;
        if key == VARIANT_KEY {
            match &values {
                Values::List { values } if values.iter().all(|v| v.is_str()) => {}
                _ => {
                    return Err(spec_err(
                        &what,
                        "a variant is chosen by its label: give a list of labels",
                    ))
                }
            }
        }
        Ok(Param {
            key,
            spec: spec.trim().to_string(),
            values,
        })
    }
}

fn number(s: &str) -> Result<f64, String> {
    let v = parse_value(s);
    v.as_float()
        .or(v.as_integer().map(|i| i as f64))
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("`{}` is not a number", s.trim()))
}

/// `x` to 12 significant digits (a grid's points as the user would write them).
fn round_sig(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

fn parse_spec(spec: &str) -> Result<Values, String> {
    if spec.is_empty() {
        return Err("no values given".into());
    }
    for (name, kind) in [("uniform", 0), ("normal", 1), ("loguniform", 2)] {
        if let Some(args) = spec
            .strip_prefix(name)
            .and_then(|r| r.trim_start().strip_prefix('('))
        {
            let args = args
                .strip_suffix(')')
                .ok_or_else(|| format!("`{spec}`: missing `)`"))?;
            let parts: Vec<&str> = args.split(',').collect();
            if parts.len() != 2 {
                return Err(format!("`{spec}`: {name}(a, b) takes two numbers"));
            }
            let (a, b) = (number(parts[0])?, number(parts[1])?);
            return match kind {
                0 if a < b => Ok(Values::Uniform { lo: a, hi: b }),
                1 if b >= 0.0 => Ok(Values::Normal { mean: a, sd: b }),
                2 if 0.0 < a && a < b => Ok(Values::LogUniform { lo: a, hi: b }),
                0 => Err(format!("`{spec}`: needs a < b")),
                1 => Err(format!("`{spec}`: the standard deviation must be ≥ 0")),
                _ => Err(format!("`{spec}`: needs 0 < a < b")),
            };
        }
    }
    let top = split_top(spec, ':');
    if top.len() == 3 {
        let (a, b) = (number(top[0])?, number(top[1])?);
        let n: usize = top[2].trim().parse().map_err(|_| {
            format!(
                "`{spec}`: a grid a:b:n needs a whole number of points n, got `{}`",
                top[2].trim()
            )
        })?;
        if n == 0 {
            return Err(format!("`{spec}`: a grid needs at least one point"));
        }
        if n == 1 && a != b {
            return Err(format!("`{spec}`: one point cannot span {a} to {b}"));
        }
        let whole = |s: &str| parse_value(s).is_integer();
        let step = if n > 1 { (b - a) / (n - 1) as f64 } else { 0.0 };
        let ints = whole(top[0]) && whole(top[1]) && step.fract() == 0.0;
        let values = (0..n)
            .map(|k| {
                // the last point is b exactly, not a + (n-1) step rounded; the others rounded to 12
                // significant digits, so that 0.40:0.60:41 gives 0.555, not 0.5549999999999999
                let x = if k + 1 == n {
                    b
                } else {
                    round_sig(a + step * k as f64)
                };
                if ints {
                    toml::Value::Integer(x as i64)
                } else {
                    toml::Value::Float(x)
                }
            })
            .collect();
        return Ok(Values::List { values });
    }
    if top.len() != 1 {
        return Err(format!("`{spec}`: a grid is a:b:n (three parts)"));
    }
    let values: Vec<toml::Value> = split_top(spec, ',')
        .into_iter()
        .map(|s| parse_value(s.trim()))
        .collect();
    if values.iter().any(|v| v.as_str() == Some("")) {
        return Err(format!("`{spec}`: an empty entry in the list"));
    }
    Ok(Values::List { values })
}

/// Split at `sep` outside quotes, brackets and braces.
fn split_top(s: &str, sep: char) -> Vec<&str> {
    let (mut out, mut depth, mut quote, mut start) = (Vec::new(), 0i32, None, 0);
    for (i, c) in s.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{' | '(') => depth += 1,
            (None, ']' | '}' | ')') => depth -= 1,
            (None, c) if c == sep && depth == 0 => {
                out.push(&s[start..i]);
                start = i + c.len_utf8();
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

/// A metric measured on every run, under a column name.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NamedMetric {
    /// The column name.
    pub name: String,
    /// How to measure (as in a scenario's `[[paper]]`).
    pub metric: Metric,
    /// The unit of the value, as it is measured (after the metric's `scale`, if any); default none.
    #[serde(default)]
    pub unit: String,
    /// What it measures, in words (default: the metric's own description, e.g. "max of q2").
    #[serde(default)]
    pub description: Option<String>,
}

/// The `[sweep]` table of a sweep file.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepTable {
    /// The scenario file, relative to the sweep file.
    pub scenario: PathBuf,
    /// The variant's label; default the first.
    #[serde(default)]
    pub variant: Option<String>,
    /// `KEY=SPEC` parameters.
    #[serde(default)]
    pub vary: Vec<String>,
    /// `KEY=VALUE` fixed overrides.
    #[serde(default)]
    pub set: Vec<String>,
    /// Random samples per grid point (default 1).
    #[serde(default)]
    pub samples: Option<usize>,
    /// Noise seeds per sample (default: the scenario's one seed).
    #[serde(default)]
    pub seeds: Option<usize>,
    /// Seed of the random parameters (default 0).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Metrics measured on every run, beside the scenario's own.
    #[serde(default)]
    pub metric: Vec<NamedMetric>,
    /// Title for the summary and the plots.
    #[serde(default)]
    pub title: Option<String>,
    /// What the sweep asks, in words (opens its section of RESULTS.md).
    #[serde(default)]
    pub description: Option<String>,
    /// Names to show in plots and findings for values of list parameters, by the value's text
    /// (`"high gain, r = 0.53" = "high gains (-20)"`); the tables keep the values themselves.
    #[serde(default)]
    pub labels: BTreeMap<String, String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    sweep: SweepTable,
}

/// Read a sweep file's `[sweep]` table, its scenario path made relative to the working directory.
pub fn read_sweep_file(path: &Path) -> Result<SweepTable, SpecError> {
    let what = path.display().to_string();
    let text = crate::bundled::read_to_string(path)
        .map_err(|e| spec_err(&what, format!("cannot read the sweep file: {e}")))?;
    let mut t = toml::from_str::<SweepFile>(&text)
        .map_err(|e| spec_err(&what, e.to_string().trim_end().to_string()))?
        .sweep;
    t.scenario = path.parent().unwrap_or(Path::new(".")).join(&t.scenario);
    Ok(t)
}

/// Whether a file holds a `[sweep]` table (rather than a scenario).
pub fn is_sweep_file(path: &Path) -> bool {
    crate::bundled::read_to_string(path)
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        .is_some_and(|t| t.contains_key("sweep"))
}

impl SweepTable {
    /// The `[sweep]` table of a sweep file, or, for a scenario file, a table naming it.
    pub fn for_file(file: &Path) -> Result<SweepTable, SpecError> {
        if is_sweep_file(file) {
            read_sweep_file(file)
        } else {
            Ok(SweepTable {
                scenario: file.to_path_buf(),
                ..Default::default()
            })
        }
    }
}

/// What the command line (`tiptoe sweep --vary ... --seeds ...`) or the Python package gives beside
/// the file: each given field replaces the table's, and `vary` and `set` add to its lists (a `vary`
/// key the table has already is replaced).
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// The scenario's variant (label).
    pub variant: Option<String>,
    /// Random samples per grid point.
    pub samples: Option<usize>,
    /// Sensor-noise seeds per sample.
    pub seeds: Option<usize>,
    /// Seed of the random parameters.
    pub seed: Option<u64>,
    /// `KEY=SPEC` parameters.
    pub vary: Vec<String>,
    /// `KEY=VALUE` fixed overrides.
    pub set: Vec<String>,
}

/// A whole sweep definition, before the scenario is read.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepDef {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The variant (default: the first).
    pub variant: Option<String>,
    /// Fixed overrides, applied before the parameters.
    pub set: Vec<Override>,
    /// The parameters, in order (the last changes fastest).
    pub vary: Vec<Param>,
    /// Random samples per grid point.
    pub samples: usize,
    /// Noise seeds per sample; `None`: the scenario's own seed only (no `sensors.seed` column).
    pub seeds: Option<usize>,
    /// Seed of the random parameters.
    pub seed: u64,
    /// Extra metrics.
    pub metrics: Vec<NamedMetric>,
    /// Title.
    pub title: Option<String>,
    /// What the sweep asks, in words.
    #[serde(default)]
    pub description: Option<String>,
    /// Display names of list values (see [`SweepTable::labels`]).
    #[serde(default)]
    pub labels: BTreeMap<String, String>,
}

impl SweepDef {
    /// Build from a `[sweep]` table (or a default one naming a scenario) and command-line parameters.
    pub fn new(table: SweepTable, vary: &[Param], set: &[Override]) -> Result<SweepDef, SpecError> {
        let mut params = Vec::new();
        for v in &table.vary {
            params.push(
                Param::parse(v)
                    .map_err(|e| spec_err(format!("[sweep].vary: {}", e.what), e.reason))?,
            );
        }
        // the command line's parameters replace the file's of the same key
        for p in vary {
            params.retain(|q: &Param| q.key != p.key);
            params.push(p.clone());
        }
        let mut fixed = Vec::new();
        for s in &table.set {
            fixed.push(Override::parse(s).map_err(|e| spec_err("[sweep].set", e.to_string()))?);
        }
        fixed.extend(set.iter().cloned());
        let samples = table.samples.unwrap_or(1);
        if samples == 0 {
            return Err(spec_err("samples", "must be at least 1"));
        }
        if table.seeds == Some(0) {
            return Err(spec_err("seeds", "must be at least 1"));
        }
        let mut seen = std::collections::HashSet::new();
        for p in &params {
            if !seen.insert(p.key.as_str()) {
                return Err(spec_err(format!("--vary {}", p.key), "given twice"));
            }
            if p.key == SEED_KEY && table.seeds.is_some() {
                return Err(spec_err(
                    format!("--vary {}", p.key),
                    "--seeds sets sensors.seed already: give one or the other",
                ));
            }
        }
        let random = params.iter().any(|p| p.values.is_random());
        if samples > 1 && !random {
            return Err(spec_err(
                "samples",
                format!("{samples} samples of what? No parameter is random (uniform, normal, loguniform)"),
            ));
        }
        let mut names = std::collections::HashSet::new();
        for m in &table.metric {
            if !names.insert(m.name.as_str()) {
                return Err(spec_err(format!("metric {:?}", m.name), "given twice"));
            }
        }
        Ok(SweepDef {
            scenario: table.scenario,
            variant: table.variant,
            set: fixed,
            vary: params,
            samples,
            seeds: table.seeds,
            seed: table.seed.unwrap_or(0),
            metrics: table.metric,
            title: table.title,
            description: table.description,
            labels: table.labels,
        })
    }

    /// Build from a `[sweep]` table and what the command line adds to it (see [`SweepOptions`]).
    pub fn with_options(mut table: SweepTable, o: &SweepOptions) -> Result<SweepDef, SpecError> {
        if o.variant.is_some() {
            table.variant = o.variant.clone();
        }
        if o.samples.is_some() {
            table.samples = o.samples;
        }
        if o.seeds.is_some() {
            table.seeds = o.seeds;
        }
        if o.seed.is_some() {
            table.seed = o.seed;
        }
        let vary = o
            .vary
            .iter()
            .map(|v| Param::parse(v))
            .collect::<Result<Vec<_>, _>>()?;
        let set = o
            .set
            .iter()
            .map(|s| {
                Override::parse(s).map_err(|e| spec_err(format!("--set `{}`", e.key), e.reason))
            })
            .collect::<Result<Vec<_>, _>>()?;
        SweepDef::new(table, &vary, &set)
    }

    /// How a parameter value is shown in plots and findings: its name in [`SweepDef::labels`], else
    /// a string as it is and a number as a TOML literal.
    pub fn show(&self, v: &toml::Value) -> String {
        let text = match v {
            toml::Value::String(s) => s.clone(),
            other => literal(other),
        };
        self.labels.get(&text).cloned().unwrap_or(text)
    }

    /// The number of grid points (the product of the lists' lengths).
    pub fn points(&self) -> usize {
        self.vary
            .iter()
            .map(|p| match &p.values {
                Values::List { values } => values.len(),
                _ => 1,
            })
            .product()
    }

    /// Noise seeds per sample (1 without `--seeds`).
    pub fn seeds_per_sample(&self) -> usize {
        self.seeds.unwrap_or(1)
    }

    /// The number of runs.
    pub fn runs(&self) -> usize {
        self.points() * self.samples * self.seeds_per_sample()
    }

    /// The parameter columns: the varied keys, then `sensors.seed` with `--seeds`.
    pub fn param_columns(&self) -> Vec<String> {
        let mut c: Vec<String> = self.vary.iter().map(|p| p.key.clone()).collect();
        if self.seeds.is_some() {
            c.push(SEED_KEY.into());
        }
        c
    }

    /// Run `index`'s position and parameter values (one per [`SweepDef::param_columns`]);
    /// `base_seed` is the scenario's `sensors.seed`.
    pub fn point(&self, index: usize, base_seed: u64) -> RunPoint {
        let seeds = self.seeds_per_sample();
        let seed_index = index % seeds;
        let sample = (index / seeds) % self.samples;
        let point = index / seeds / self.samples;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(sample as u64);
        // mixed radix over the lists, the last changing fastest
        let mut rest = point;
        let mut values = vec![toml::Value::Integer(0); self.vary.len()];
        for (k, p) in self.vary.iter().enumerate().rev() {
            if let Values::List { values: list } = &p.values {
                values[k] = list[rest % list.len()].clone();
                rest /= list.len();
            }
        }
        // random draws in the order of the parameters, so adding a list does not change them
        for (k, p) in self.vary.iter().enumerate() {
            if p.values.is_random() {
                values[k] = p.values.draw(&mut rng);
            }
        }
        if self.seeds.is_some() {
            values.push(toml::Value::Integer(
                base_seed.wrapping_add(seed_index as u64) as i64,
            ));
        }
        RunPoint {
            index,
            point,
            sample,
            seed_index,
            values,
        }
    }
}

/// One run's place in the sweep and its parameter values.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPoint {
    /// The run's index.
    pub index: usize,
    /// Its grid point.
    pub point: usize,
    /// Its random sample at that point.
    pub sample: usize,
    /// Its noise seed's number.
    pub seed_index: usize,
    /// The values of [`SweepDef::param_columns`].
    pub values: Vec<toml::Value>,
}

impl RunPoint {
    /// The variant label this run picks (a `variant` parameter), if any.
    pub fn variant<'a>(&'a self, def: &'a SweepDef) -> Option<&'a str> {
        def.param_columns()
            .iter()
            .position(|c| c == VARIANT_KEY)
            .and_then(|k| self.values[k].as_str())
            .or(def.variant.as_deref())
    }

    /// The overrides of this run: the sweep's fixed ones, then the parameters.
    pub fn overrides(&self, def: &SweepDef) -> Vec<Override> {
        let mut out = def.set.clone();
        for (key, v) in def.param_columns().iter().zip(&self.values) {
            if key != VARIANT_KEY {
                out.push(Override::new(key.clone(), v.clone()));
            }
        }
        out
    }

    /// The parameters as `key=value`, for messages.
    pub fn describe(&self, def: &SweepDef) -> String {
        def.param_columns()
            .iter()
            .zip(&self.values)
            .map(|(k, v)| format!("{k}={}", literal(v)))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// `--shard K/N`: the runs whose index is K modulo N (K counted from 0, as Slurm array task ids from
/// `--array=0-(N-1)` and Kubernetes' `JOB_COMPLETION_INDEX`). Round-robin rather than blocks, so that
/// slow regions of a grid are shared out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This slice, 0..count.
    pub index: usize,
    /// The number of slices.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parse `K/N`.
    pub fn parse(s: &str) -> Result<Shard, SpecError> {
        let bad = |r: String| spec_err(format!("--shard {s}"), r);
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, e.g. 0/4 (K from 0 to N-1)".into()))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| bad(format!("K = `{k}` is not a whole number")))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad(format!("N = `{n}` is not a whole number")))?;
        if n == 0 || k >= n {
            return Err(bad(format!(
                "needs 0 ≤ K < N (K counts from 0), got K = {k}, N = {n}"
            )));
        }
        Ok(Shard { index: k, count: n })
    }

    /// Whether run `i` is in this slice.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count == self.index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floats(v: &Values) -> Vec<f64> {
        match v {
            Values::List { values } => values
                .iter()
                .map(|v| {
                    v.as_float()
                        .unwrap_or_else(|| v.as_integer().unwrap() as f64)
                })
                .collect(),
            _ => panic!("not a list"),
        }
    }

    #[test]
    fn grids_lists_and_distributions() {
        assert_eq!(
            floats(&parse_spec("0.5:1.5:5").unwrap()),
            [0.5, 0.75, 1.0, 1.25, 1.5]
        );
        assert_eq!(
            parse_spec("100:400:4").unwrap(),
            Values::List {
                values: [100, 200, 300, 400].map(toml::Value::Integer).to_vec()
            }
        );
        assert_eq!(
            floats(&parse_spec("0.1, 0.2,0.3").unwrap()),
            [0.1, 0.2, 0.3]
        );
        let Values::List { values } =
            parse_spec(r#""-1/Tc,-20,-20,-20","-1/Tc,-3.5,-3.5,-3.5""#).unwrap()
        else {
            panic!()
        };
        assert_eq!(values.len(), 2);
        assert_eq!(values[0].as_str(), Some("-1/Tc,-20,-20,-20"));
        assert_eq!(
            parse_spec("uniform(0.4, 0.6)").unwrap(),
            Values::Uniform { lo: 0.4, hi: 0.6 }
        );
        assert_eq!(
            parse_spec("normal(1,0.1)").unwrap(),
            Values::Normal { mean: 1.0, sd: 0.1 }
        );
        assert!(parse_spec("loguniform(0,1)").is_err());
        assert!(parse_spec("1:2").is_err());
        assert!(parse_spec("1:2:x").is_err());
    }

    #[test]
    fn a_bad_vary_names_the_key() {
        let e = Param::parse("servo.rate=100:x:3").unwrap_err();
        assert_eq!(e.what, "--vary servo.rate");
        assert!(e.to_string().contains("`x` is not a number"), "{e}");
        let e = Param::parse("servo..rate=1,2").unwrap_err();
        assert!(e.to_string().contains("servo..rate"), "{e}");
    }

    #[test]
    fn run_points_depend_on_the_index_only() {
        let t = SweepTable {
            scenario: "x.toml".into(),
            seeds: Some(3),
            samples: Some(4),
            ..Default::default()
        };
        let vary = [
            Param::parse("servo.rate=100,200").unwrap(),
            Param::parse("servo.delay=uniform(0,0.01)").unwrap(),
        ];
        let d = SweepDef::new(t, &vary, &[]).unwrap();
        assert_eq!(d.runs(), 2 * 4 * 3);
        let p = d.point(17, 2017);
        // 17 = ((point 1 × 4) + sample 1) × 3 + seed 2
        assert_eq!((p.point, p.sample, p.seed_index), (1, 1, 2));
        assert_eq!(p.values[0], toml::Value::Integer(200));
        assert_eq!(p.values[2], toml::Value::Integer(2019));
        // the same sample draws the same random value at every point and seed
        assert_eq!(d.point(4, 0).values[1], p.values[1]);
        assert_ne!(d.point(0, 0).values[1], p.values[1]);
        let x = p.values[1].as_float().unwrap();
        assert!((0.0..0.01).contains(&x));
    }

    #[test]
    fn shards_are_disjoint_and_cover() {
        let s: Vec<Shard> = (0..3)
            .map(|k| Shard::parse(&format!("{k}/3")).unwrap())
            .collect();
        for i in 0..30 {
            assert_eq!(s.iter().filter(|s| s.contains(i)).count(), 1);
        }
        assert!(Shard::parse("3/3").is_err());
        assert!(Shard::parse("1").is_err());
    }
}
