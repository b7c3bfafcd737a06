//! Findings of a finished sweep in words, for RESULTS.md, every number computed from the rows:
//!
//! - along one numeric grid (per value of a small list, e.g. a gain set): where every run stayed up,
//!   where every run fell, and each boundary between the two as the pair of neighbouring grid values
//!   it lies between, with the grid's step; when the first runs that fell ended;
//! - over two numeric grids: for each value of the second, up to which value of the first every run
//!   stayed up and from which one every run fell;
//! - each of the sweep file's metrics at the ends and the middle of the range where it was measured.
//!
//! The sweep file's `description` supplies the question.

use super::plots::{group_of, numeric_grids};
use super::store::Meta;
use super::summary::{quantile, Summary};
use super::{MetricSource, Row};

fn as_f64(v: &toml::Value) -> Option<f64> {
    v.as_float().or(v.as_integer().map(|i| i as f64))
}

/// A number with `sig` significant digits, in plain notation where it is readable (as `%g`).
pub fn g(x: f64, sig: usize) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if !(-4..6).contains(&e) {
        return format!("{:.*e}", sig.saturating_sub(1), x);
    }
    let decimals = (sig as i32 - 1 - e).max(0) as usize;
    let s = format!("{x:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// A parameter value with its unit (`0.513 m`, `200 Hz`), as [`super::SweepDef::show`] names it.
fn with_unit(meta: &Meta, k: usize, v: &toml::Value) -> String {
    let text = match as_f64(v) {
        Some(x) => g(x, 6),
        None => meta.definition.show(v),
    };
    match super::table::param_unit(&meta.params[k]) {
        "" => text,
        u => format!("{text} {u}"),
    }
}

/// The step of an evenly spaced grid (`None` for an uneven list).
fn step(values: &[toml::Value]) -> Option<f64> {
    let x: Vec<f64> = values.iter().filter_map(as_f64).collect();
    if x.len() < 2 || x.len() != values.len() {
        return None;
    }
    let h = (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64;
    let even = x
        .windows(2)
        .all(|w| ((w[1] - w[0]) - h).abs() <= 1e-9 * h.abs().max(1e-300));
    even.then_some(h)
}

/// How the runs at one grid value ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    AllUp,
    AllLost,
    Mixed,
    Empty,
}

fn state(rows: &[&Row]) -> State {
    let up = rows.iter().filter(|r| r.stayed_up()).count();
    match (up, rows.len()) {
        (_, 0) => State::Empty,
        (u, n) if u == n => State::AllUp,
        (0, _) => State::AllLost,
        _ => State::Mixed,
    }
}

/// Consecutive grid values in the same state: (first index, last index, state).
fn stretches(states: &[State]) -> Vec<(usize, usize, State)> {
    let mut out: Vec<(usize, usize, State)> = Vec::new();
    for (i, &s) in states.iter().enumerate() {
        match out.last_mut() {
            Some(last) if last.2 == s => last.1 = i,
            _ => out.push((i, i, s)),
        }
    }
    out
}

/// One finding along grid `kp`, for the rows of one group (all rows if `None`).
fn along(
    meta: &Meta,
    rows: &[Row],
    kp: usize,
    values: &[toml::Value],
    group: Option<(usize, &toml::Value)>,
) -> String {
    let at = |v: &toml::Value| -> Vec<&Row> {
        rows.iter()
            .filter(|r| &r.params[kp] == v)
            .filter(|r| group.is_none_or(|(kg, gv)| &r.params[kg] == gv))
            .collect()
    };
    let states: Vec<State> = values.iter().map(|v| state(&at(v))).collect();
    let show = |i: usize| with_unit(meta, kp, &values[i]);
    let key = &meta.params[kp];
    let mut parts = Vec::new();
    for (a, b, s) in stretches(&states) {
        let what = match s {
            State::AllUp => "every run stayed up",
            State::AllLost => "every run fell",
            State::Mixed => "some runs fell",
            State::Empty => continue,
        };
        let mut part = if a == b {
            format!("{what} at `{key}` = {}", show(a))
        } else {
            format!("{what} for `{key}` from {} to {}", show(a), show(b))
        };
        // when the lost runs ended, at both ends of the stretch
        if s != State::AllUp {
            let ended = |i: usize| -> Option<String> {
                let t: Vec<f64> = at(&values[i])
                    .iter()
                    .filter(|r| !r.stayed_up())
                    .filter_map(|r| r.end_time)
                    .collect();
                let lo = t.iter().copied().reduce(f64::min)?;
                let hi = t.iter().copied().reduce(f64::max)?;
                Some(if lo == hi {
                    format!("t = {} s at {}", g(lo, 3), show(i))
                } else {
                    format!("t = {} to {} s at {}", g(lo, 3), g(hi, 3), show(i))
                })
            };
            let ends: Vec<String> = if a == b { vec![a] } else { vec![a, b] }
                .into_iter()
                .filter_map(ended)
                .collect();
            if !ends.is_empty() {
                part.push_str(&format!(" (ending at {})", ends.join(", ")));
            }
        }
        parts.push(part);
    }
    let who = group
        .map(|(kg, gv)| {
            if meta.params[kg] == super::spec::VARIANT_KEY {
                format!("**{}**: ", meta.definition.show(gv))
            } else {
                format!("**`{}` = {}**: ", meta.params[kg], with_unit(meta, kg, gv))
            }
        })
        .unwrap_or_default();
    let mut s = format!("{who}{}", parts.join("; "));
    // the boundaries: neighbouring values on either side of a change between all up and not
    let edges: Vec<String> = (1..values.len())
        .filter(|&i| (states[i - 1] == State::AllUp) != (states[i] == State::AllUp))
        .map(|i| format!("between {} and {}", show(i - 1), show(i)))
        .collect();
    if !edges.is_empty() {
        let unit = super::table::param_unit(key);
        let res = step(values).map_or(String::new(), |h| {
            format!(
                " (grid step {}{}{unit})",
                g(h, 3),
                if unit.is_empty() { "" } else { " " }
            )
        });
        s.push_str(&format!(
            ". The boundary lies {}{res}",
            edges.join(", and ")
        ));
    }
    s.push('.');
    s
}

/// Over two grids: for each value of the second, up to which value of the first every run stayed up,
/// and from which one on every run fell.
fn region(
    meta: &Meta,
    rows: &[Row],
    (kx, xs): (usize, &[toml::Value]),
    (ky, ys): (usize, &[toml::Value]),
) -> Vec<String> {
    let mut out = Vec::new();
    for y in ys {
        let states: Vec<State> = xs
            .iter()
            .map(|x| {
                let sel: Vec<&Row> = rows
                    .iter()
                    .filter(|r| &r.params[kx] == x && &r.params[ky] == y)
                    .collect();
                state(&sel)
            })
            .collect();
        let up_to = states.iter().take_while(|&&s| s == State::AllUp).count();
        let lost_from = xs.len()
            - states
                .iter()
                .rev()
                .take_while(|&&s| s == State::AllLost)
                .count();
        let key = &meta.params[kx];
        let first = if up_to == 0 {
            format!(
                "some run fell already at `{key}` = {}",
                with_unit(meta, kx, &xs[0])
            )
        } else {
            format!(
                "every run stayed up for `{key}` up to {}",
                with_unit(meta, kx, &xs[up_to - 1])
            )
        };
        let last = if lost_from == xs.len() {
            "no value made every run fall".to_string()
        } else {
            format!(
                "every run fell from {} on",
                with_unit(meta, kx, &xs[lost_from])
            )
        };
        out.push(format!(
            "`{}` = {}: {first}; {last}.",
            meta.params[ky],
            with_unit(meta, ky, y)
        ));
    }
    if let Some(h) = step(xs) {
        let unit = super::table::param_unit(&meta.params[kx]);
        out.push(format!(
            "(`{}`: grid step {} {unit}; between the two edges, some of a point's runs fell and \
             others did not.)",
            meta.params[kx],
            g(h, 3)
        ));
    }
    out
}

/// Each sweep-file metric along grid `kp`, per group: its median at the first, the middle and the
/// last grid value where it was measured.
fn metric_lines(
    meta: &Meta,
    rows: &[Row],
    kp: usize,
    values: &[toml::Value],
    group: Option<(usize, &Vec<toml::Value>)>,
) -> Vec<String> {
    let groups: Vec<Option<(usize, &toml::Value)>> = match group {
        Some((kg, gv)) => gv.iter().map(|g| Some((kg, g))).collect(),
        None => vec![None],
    };
    let mut out = Vec::new();
    for (km, m) in meta.metrics.iter().enumerate() {
        if !matches!(m.source, MetricSource::Sweep(_)) {
            continue;
        }
        let mut per = Vec::new();
        for gr in &groups {
            let med: Vec<Option<f64>> = values
                .iter()
                .map(|v| {
                    let mut d: Vec<f64> = rows
                        .iter()
                        .filter(|r| &r.params[kp] == v)
                        .filter(|r| gr.is_none_or(|(kg, gv)| &r.params[kg] == gv))
                        .filter_map(|r| r.metrics[km])
                        .collect();
                    d.sort_by(f64::total_cmp);
                    quantile(&d, 0.5)
                })
                .collect();
            let measured: Vec<usize> = (0..values.len()).filter(|&i| med[i].is_some()).collect();
            let (Some(&a), Some(&b)) = (measured.first(), measured.last()) else {
                continue;
            };
            let mid = measured[measured.len() / 2];
            let at = |i: usize| {
                format!(
                    "{} at {}",
                    med[i].map_or("—".into(), |x| g(x, 3)),
                    with_unit(meta, kp, &values[i])
                )
            };
            let idx: Vec<usize> = if a == b {
                vec![a]
            } else if mid == a || mid == b {
                vec![a, b]
            } else {
                vec![a, mid, b]
            };
            let who = gr
                .map(|(kg, gv)| {
                    if meta.params[kg] == super::spec::VARIANT_KEY {
                        format!("{}: ", meta.definition.show(gv))
                    } else {
                        format!("at `{}` = {}: ", meta.params[kg], with_unit(meta, kg, gv))
                    }
                })
                .unwrap_or_default();
            per.push(format!(
                "{who}{}",
                idx.iter().map(|&i| at(i)).collect::<Vec<_>>().join(", ")
            ));
        }
        if per.is_empty() {
            continue;
        }
        let unit = if m.unit.is_empty() {
            String::new()
        } else {
            format!(", {}", m.unit)
        };
        let median = if rows.len() > values.len() * groups.len() {
            "median "
        } else {
            ""
        };
        out.push(format!(
            "`{}` ({}{unit}), {median}where measured: {}.",
            m.name,
            m.description,
            per.join("; ")
        ));
    }
    out
}

/// The findings, one bullet each.
pub fn findings(meta: &Meta, rows: &[Row]) -> Vec<String> {
    let numeric = numeric_grids(meta);
    let mut out = Vec::new();
    if numeric.len() >= 2 {
        let (x, y) = (numeric[0], numeric[1]);
        out.extend(region(meta, rows, (x.0, x.1), (y.0, y.1)));
    }
    for &(kp, values) in numeric.iter().take(2) {
        let Ok(group) = group_of(meta, kp) else {
            continue;
        };
        if numeric.len() < 2 {
            match group {
                Some((kg, gv)) => {
                    for g in gv {
                        out.push(along(meta, rows, kp, values, Some((kg, g))));
                    }
                }
                None => out.push(along(meta, rows, kp, values, None)),
            }
        }
        out.extend(metric_lines(meta, rows, kp, values, group));
    }
    out
}

/// A section of RESULTS.md for one sweep: its question, its findings, its numbers and its plots
/// (`dir` is the sweep's folder relative to RESULTS.md, `plots` the plot names without extension).
pub fn section(
    meta: &Meta,
    summary: &Summary,
    rows: &[Row],
    dir: &str,
    plots: &[String],
) -> String {
    let d = &meta.definition;
    let mut s = format!("### {}\n\n", meta.title);
    if let Some(text) = &d.description {
        s.push_str(text.trim());
        s.push_str("\n\n");
    }
    s.push_str(&format!(
        "{} runs of `{}`{}: {}{}. ",
        meta.runs,
        meta.scenario,
        d.variant
            .as_deref()
            .map(|v| format!(" (variant \"{v}\")"))
            .unwrap_or_default(),
        d.vary
            .iter()
            .map(|p| format!("`{}={}`", p.key, p.spec))
            .collect::<Vec<_>>()
            .join(", "),
        d.seeds
            .map(|n| format!(", {n} noise seeds per point"))
            .unwrap_or_default()
    ));
    let su = &summary.stayed_up;
    s.push_str(&format!(
        "{} of {} stayed up ({:.1}%, 95% Wilson interval {:.1}–{:.1}%).\n\n",
        su.stayed_up,
        su.runs,
        100.0 * su.fraction,
        100.0 * su.ci95.0,
        100.0 * su.ci95.1
    ));
    for f in findings(meta, rows) {
        s.push_str(&format!("- {f}\n"));
    }
    s.push_str(&format!(
        "\nThe runs: [`runs.csv`]({dir}/runs.csv), [`runs.parquet`]({dir}/runs.parquet) (columns in \
         [`columns.json`]({dir}/columns.json)); the statistics per point: [`summary.md`]({dir}/summary.md).\n\n"
    ));
    for p in plots {
        s.push_str(&format!("![{p}]({dir}/{p}.png)\n\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_like_percent_g() {
        assert_eq!(g(0.513, 6), "0.513");
        assert_eq!(g(0.0025, 3), "0.0025");
        assert_eq!(g(-1.28148, 3), "-1.28");
        assert_eq!(g(200.0, 6), "200");
        assert_eq!(g(1.5e-7, 3), "1.50e-7");
        assert_eq!(g(-0.00001, 1), "-1e-5");
    }

    use crate::sweep::{Param, SweepDef, SweepTable};

    fn meta(vary: &[&str], seeds: Option<usize>) -> Meta {
        let table = SweepTable {
            scenario: "x.toml".into(),
            seeds,
            ..Default::default()
        };
        let vary: Vec<Param> = vary.iter().map(|v| Param::parse(v).unwrap()).collect();
        let definition = SweepDef::new(table, &vary, &[]).unwrap();
        Meta {
            hash: "0".into(),
            tiptoe_version: "0".into(),
            scenario: "x".into(),
            title: "t".into(),
            params: definition.param_columns(),
            runs: definition.runs(),
            metrics: vec![],
            definition,
        }
    }

    /// The rows of `meta`'s sweep, each staying up if `up(its parameters, seed)`.
    fn rows(meta: &Meta, up: impl Fn(&[toml::Value], usize) -> bool) -> Vec<Row> {
        (0..meta.runs)
            .map(|i| {
                let p = meta.definition.point(i, 0);
                let stays = up(&p.values, p.seed_index);
                Row {
                    run: i,
                    point: p.point,
                    sample: p.sample,
                    seed_index: p.seed_index,
                    params: p.values.clone(),
                    outcome: if stays { "completed" } else { "fell" }.into(),
                    end_time: (!stays).then_some(1.5),
                    reason: String::new(),
                    metrics: vec![],
                }
            })
            .collect()
    }

    #[test]
    fn a_boundary_is_found_between_neighbours_with_its_step() {
        let m = meta(
            &[
                "controller_model.flywheel.radius_of_gyration=0.40:0.60:201",
                r#"variant="low","high""#,
            ],
            None,
        );
        let r = rows(&m, |v, _| {
            let x = v[0].as_float().unwrap();
            if v[1].as_str() == Some("high") {
                x <= 0.513
            } else {
                x <= 0.591
            }
        });
        let f = findings(&m, &r);
        assert_eq!(f.len(), 2, "{f:?}");
        assert!(f[0].starts_with("**low**"), "{}", f[0]);
        assert!(
            f[1].contains("stayed up for `controller_model.flywheel.radius_of_gyration` from 0.4 m to 0.513 m")
                && f[1].contains("between 0.513 m and 0.514 m (grid step 0.001 m)")
                && f[1].contains("t = 1.5 s at 0.514 m"),
            "{}",
            f[1]
        );
        assert!(f[0].contains("between 0.591 m and 0.592 m"), "{}", f[0]);
    }

    #[test]
    fn a_region_gives_both_edges_per_row() {
        let m = meta(&["servo.delay=0:0.03:13", "servo.rate=50,100,200"], Some(2));
        // at 200 Hz all stay up to 15 ms, seed 0 also at 17.5 and 20 ms, all fall from 22.5 ms
        let r = rows(&m, |v, seed| {
            let (d, rate) = (v[0].as_float().unwrap(), v[1].as_integer().unwrap());
            let edge = if rate == 50 { 0.005 } else { 0.015 };
            d <= edge + 1e-9 || (seed == 0 && d <= edge + 0.005 + 1e-9)
        });
        let f = findings(&m, &r);
        assert_eq!(
            f[2],
            "`servo.rate` = 200 Hz: every run stayed up for `servo.delay` up to 0.015 s; every run \
             fell from 0.0225 s on."
        );
        assert!(
            f[0].contains("up to 0.005 s; every run fell from 0.0125 s on"),
            "{}",
            f[0]
        );
        assert!(f[3].contains("grid step 0.0025 s"), "{}", f[3]);
        // with two rates only, the rate is a grouping, not an axis: one finding per rate along the delay
        let m = meta(&["servo.delay=0:0.03:13", "servo.rate=50,200"], Some(2));
        let f = findings(&m, &rows(&m, |v, _| v[0].as_float().unwrap() <= 0.015));
        assert!(
            f[1].starts_with("**`servo.rate` = 200 Hz**: every run stayed up for `servo.delay` from 0 s to 0.015 s")
                && f[1].contains("between 0.015 s and 0.0175 s"),
            "{}",
            f[1]
        );
    }

    #[test]
    fn stretches_and_steps() {
        use State::*;
        assert_eq!(
            stretches(&[AllUp, AllUp, Mixed, AllLost, AllLost]),
            [(0, 1, AllUp), (2, 2, Mixed), (3, 4, AllLost)]
        );
        let v: Vec<toml::Value> = [0.4, 0.401, 0.402].map(toml::Value::Float).to_vec();
        assert!((step(&v).unwrap() - 0.001).abs() < 1e-12);
        let u: Vec<toml::Value> = [25, 50, 100].map(toml::Value::Integer).to_vec();
        assert_eq!(step(&u), None);
    }
}
