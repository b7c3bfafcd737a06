//! The rows as a table: `runs.csv` (pandas reads it as it is: one header line, `,` separated, empty
//! fields for missing numbers, text quoted only when it must be) and `runs.parquet` (one row group,
//! plain encoding, uncompressed; pandas, polars and pyarrow read it directly), written from the typed
//! columns of [`typed_columns`], which the Python package returns as they are.
//!
//! Columns: `run`, `point`, `sample`, `seed_index` (integers), one per parameter (integers if all its
//! values are, else numbers, else text), `outcome` (text), `stayed_up` (bool), `end_time` (s, missing if
//! the run completed), `reason` (text), then one number per metric (missing where it could not be
//! measured). Rows are sorted by `run`, so the same sweep gives the same bytes whatever the thread count
//! or the slicing.

use std::fmt::Write as _;
use std::sync::Arc;

use super::store::Meta;
use super::Row;

/// How a parameter column is typed.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Int,
    Float,
    Text,
}

fn kind_of(rows: &[Row], k: usize) -> Kind {
    let vals = rows.iter().map(|r| &r.params[k]);
    if vals.clone().all(|v| v.is_integer()) {
        Kind::Int
    } else if vals.clone().all(|v| v.is_integer() || v.is_float()) {
        Kind::Float
    } else {
        Kind::Text
    }
}

fn as_f64(v: &toml::Value) -> f64 {
    v.as_float()
        .or(v.as_integer().map(|i| i as f64))
        .unwrap_or(f64::NAN)
}

fn as_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The column names.
pub fn columns(meta: &Meta) -> Vec<String> {
    let mut c: Vec<String> = ["run", "point", "sample", "seed_index"]
        .map(String::from)
        .to_vec();
    c.extend(meta.params.iter().cloned());
    c.extend(["outcome", "stayed_up", "end_time", "reason"].map(String::from));
    c.extend(meta.metrics.iter().map(|m| m.name.clone()));
    c
}

/// The unit of a varied key, where the key says it ("" for a factor, a seed, a text, or a key not
/// listed here; `docs/scenarios.md` gives every key's unit).
pub fn param_unit(key: &str) -> &'static str {
    let last = key.rsplit('.').next().unwrap_or(key);
    match last {
        "rate" => "Hz",
        "delay" | "start" | "end" | "output_dt" | "Tc" | "imu_drift_rate" => "s",
        "qd1_noise_rms" => "°/s",
        "q1_bias" => "rad",
        "mass" => "kg",
        "radius_of_gyration" => "m",
        "inertia" => "kg·m²",
        _ => "",
    }
}

/// `columns.json`: the name, unit and meaning of every column of `runs.csv` and `runs.parquet`.
pub fn columns_json(meta: &Meta) -> serde_json::Value {
    let col = |name: &str, unit: &str, meaning: String| serde_json::json!({ "name": name, "unit": unit, "meaning": meaning });
    let mut out = vec![
        col(
            "run",
            "",
            "the run's index, from 0; it alone fixes the run's parameters and seeds".into(),
        ),
        col(
            "point",
            "",
            "the grid point (the lists' values), from 0".into(),
        ),
        col(
            "sample",
            "",
            "the random sample at that point, from 0".into(),
        ),
        col(
            "seed_index",
            "",
            "the noise seed's number, from 0 (sensors.seed = the scenario's seed + seed_index)"
                .into(),
        ),
    ];
    for p in &meta.params {
        out.push(col(p, param_unit(p), format!("the varied key `{p}`")));
    }
    out.push(col(
        "outcome",
        "",
        "completed, fell, controller-failed, diverged, setup-error, panicked or crashed".into(),
    ));
    out.push(col(
        "stayed_up",
        "",
        "true if the run completed (the robot did not fall)".into(),
    ));
    out.push(col(
        "end_time",
        "s",
        "when the run ended early (the fall, failure or divergence); empty if it completed".into(),
    ));
    out.push(col("reason", "", "why it ended early, in words".into()));
    for m in &meta.metrics {
        out.push(col(&m.name, &m.unit, m.description.clone()));
    }
    serde_json::json!({ "columns": out })
}

fn push_text(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) || s.starts_with(' ') || s.ends_with(' ') {
        out.push('"');
        out.push_str(&s.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(s);
    }
}

fn push_num(out: &mut String, x: Option<f64>) {
    if let Some(x) = x.filter(|x| x.is_finite()) {
        // shortest form that reads back to the same f64
        let _ = write!(out, "{x:?}");
    }
}

/// The CSV text of the rows (sorted by run).
pub fn csv(meta: &Meta, rows: &[Row]) -> String {
    let kinds: Vec<Kind> = (0..meta.params.len()).map(|k| kind_of(rows, k)).collect();
    let mut out = String::new();
    for (i, c) in columns(meta).iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        push_text(&mut out, c);
    }
    out.push('\n');
    for r in rows {
        let _ = write!(out, "{},{},{},{}", r.run, r.point, r.sample, r.seed_index);
        for (v, kind) in r.params.iter().zip(&kinds) {
            out.push(',');
            match kind {
                Kind::Int => {
                    let _ = write!(out, "{}", v.as_integer().unwrap_or(0));
                }
                Kind::Float => push_num(&mut out, Some(as_f64(v))),
                Kind::Text => push_text(&mut out, &as_text(v)),
            }
        }
        out.push(',');
        push_text(&mut out, &r.outcome);
        out.push_str(if r.stayed_up() { ",True," } else { ",False," });
        push_num(&mut out, r.end_time);
        out.push(',');
        push_text(&mut out, &r.reason);
        for m in &r.metrics {
            out.push(',');
            push_num(&mut out, *m);
        }
        out.push('\n');
    }
    out
}

/// A typed column of the table (as `runs.parquet` stores it; `None`: missing).
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Integers: `run`, `point`, `sample`, `seed_index`, and a parameter whose values are all whole.
    Int(Vec<i64>),
    /// Numbers: a numeric parameter, `end_time` (s), the metrics.
    Float(Vec<Option<f64>>),
    /// Text: a parameter with text values, `outcome`, `reason`.
    Text(Vec<Option<String>>),
    /// `stayed_up`.
    Bool(Vec<bool>),
}

/// The table's columns with their names (see [`columns`]), typed as in the module docs: what
/// `runs.parquet` holds, and what the Python package returns. Rows in the order given.
pub fn typed_columns(meta: &Meta, rows: &[Row]) -> Vec<(String, Column)> {
    let mut cols: Vec<(String, Column)> = Vec::new();
    let ints = |f: fn(&Row) -> usize| Column::Int(rows.iter().map(|r| f(r) as i64).collect());
    cols.push(("run".into(), ints(|r| r.run)));
    cols.push(("point".into(), ints(|r| r.point)));
    cols.push(("sample".into(), ints(|r| r.sample)));
    cols.push(("seed_index".into(), ints(|r| r.seed_index)));
    for (k, name) in meta.params.iter().enumerate() {
        let col = match kind_of(rows, k) {
            Kind::Int => Column::Int(
                rows.iter()
                    .map(|r| r.params[k].as_integer().unwrap_or(0))
                    .collect(),
            ),
            Kind::Float => Column::Float(rows.iter().map(|r| Some(as_f64(&r.params[k]))).collect()),
            Kind::Text => Column::Text(rows.iter().map(|r| Some(as_text(&r.params[k]))).collect()),
        };
        cols.push((name.clone(), col));
    }
    cols.push((
        "outcome".into(),
        Column::Text(rows.iter().map(|r| Some(r.outcome.clone())).collect()),
    ));
    cols.push((
        "stayed_up".into(),
        Column::Bool(rows.iter().map(|r| r.stayed_up()).collect()),
    ));
    cols.push((
        "end_time".into(),
        Column::Float(rows.iter().map(|r| r.end_time).collect()),
    ));
    cols.push((
        "reason".into(),
        Column::Text(
            rows.iter()
                .map(|r| Some(r.reason.clone()).filter(|s| !s.is_empty()))
                .collect(),
        ),
    ));
    for (k, m) in meta.metrics.iter().enumerate() {
        cols.push((
            m.name.clone(),
            Column::Float(
                rows.iter()
                    .map(|r| r.metrics[k].filter(|x| x.is_finite()))
                    .collect(),
            ),
        ));
    }
    cols
}

/// The Parquet bytes of the rows (sorted by run).
pub fn parquet(meta: &Meta, rows: &[Row]) -> Result<Vec<u8>, parquet::errors::ParquetError> {
    use parquet::basic::{ConvertedType, Repetition, Type as Physical};
    use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
    use parquet::file::properties::WriterProperties;
    use parquet::file::writer::SerializedFileWriter;
    use parquet::schema::types::Type;
    use Column as Col;

    let cols = typed_columns(meta, rows);
    let fields = cols
        .iter()
        .map(|(name, c)| {
            let (phys, rep) = match c {
                Col::Int(_) => (Physical::INT64, Repetition::REQUIRED),
                Col::Bool(_) => (Physical::BOOLEAN, Repetition::REQUIRED),
                Col::Float(_) => (Physical::DOUBLE, Repetition::OPTIONAL),
                Col::Text(_) => (Physical::BYTE_ARRAY, Repetition::OPTIONAL),
            };
            let mut b = Type::primitive_type_builder(name, phys).with_repetition(rep);
            if matches!(c, Col::Text(_)) {
                b = b.with_converted_type(ConvertedType::UTF8);
            }
            b.build().map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let schema = Arc::new(
        Type::group_type_builder("runs")
            .with_fields(fields)
            .build()?,
    );
    let props = Arc::new(
        WriterProperties::builder()
            .set_created_by(format!("tiptoe {}", env!("CARGO_PKG_VERSION")))
            .build(),
    );
    let mut buf = Vec::new();
    let mut w = SerializedFileWriter::new(&mut buf, schema, props)?;
    let mut group = w.next_row_group()?;
    let mut it = cols.iter();
    while let Some(mut writer) = group.next_column()? {
        let Some((_, col)) = it.next() else { break };
        // definition level 1: present, 0: missing
        fn levels<T>(v: &[Option<T>]) -> Vec<i16> {
            v.iter().map(|x| i16::from(x.is_some())).collect()
        }
        match col {
            Col::Int(v) => {
                writer.typed::<Int64Type>().write_batch(v, None, None)?;
            }
            Col::Bool(v) => {
                writer.typed::<BoolType>().write_batch(v, None, None)?;
            }
            Col::Float(v) => {
                let present: Vec<f64> = v.iter().flatten().copied().collect();
                writer
                    .typed::<DoubleType>()
                    .write_batch(&present, Some(&levels(v)), None)?;
            }
            Col::Text(v) => {
                let present: Vec<ByteArray> = v
                    .iter()
                    .flatten()
                    .map(|s| ByteArray::from(s.as_str()))
                    .collect();
                writer
                    .typed::<ByteArrayType>()
                    .write_batch(&present, Some(&levels(v)), None)?;
            }
        }
        writer.close()?;
    }
    group.close()?;
    w.close()?;
    Ok(buf)
}
