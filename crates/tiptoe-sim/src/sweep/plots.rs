//! Plots of a finished sweep:
//!
//! - `region`: the stays-up region over the first two numeric grids (three or more values each): one
//!   cell per pair of values, coloured by the fraction of its runs (over the other parameters, samples
//!   and seeds) that stayed up, from red (none) to green (all), with the count written in the cell.
//! - `vs-KEY`: against each numeric grid (up to two): the stayed-up fraction and each metric of the
//!   sweep file (else the scenario's first two claims), one colour per value of a small list (the
//!   variant first), with the 95% Wilson interval and the 25–75% and 5–95% quantile bands where there
//!   are one or two curves and several runs per point (see [`figures`]).

use std::path::Path;

use plotters::prelude::*;

use super::store::Meta;
use super::summary::{quantile, wilson, Z95};
use super::{MetricSource, Row, Values};
use crate::output;
use crate::plot::{register_font, Color as PColor, Figure, LineStyle, Panel, PlotError, Series};

/// A figure of a sweep.
#[derive(Debug, Clone)]
pub enum SweepFigure {
    /// Curves (drawn by [`crate::plot`]).
    Lines(Figure),
    /// A coloured grid.
    Region(RegionMap),
}

impl SweepFigure {
    /// Render to PNG and SVG, each written whole or not at all.
    pub fn render(&self, png: &Path, svg: &Path) -> Result<(), PlotError> {
        match self {
            SweepFigure::Lines(f) => crate::plot::render(f, png, svg),
            SweepFigure::Region(r) => r.render(png, svg),
        }
    }
}

/// The stays-up fraction over two parameters.
#[derive(Debug, Clone)]
pub struct RegionMap {
    /// Title.
    pub title: String,
    /// The horizontal parameter and its values' labels.
    pub x_key: String,
    /// Labels of the columns.
    pub x_labels: Vec<String>,
    /// The vertical parameter.
    pub y_key: String,
    /// Labels of the rows (bottom to top).
    pub y_labels: Vec<String>,
    /// (stayed up, runs) per cell, `cells[iy][ix]`.
    pub cells: Vec<Vec<(usize, usize)>>,
}

/// The label of the cell whose centre is at `x` (cells 0..n of width 1), if it is one to show.
fn centre_label(labels: &[String], x: f64, stride: usize) -> String {
    let i = x.floor() as usize;
    if (x - i as f64 - 0.5).abs() < 1e-6 && i < labels.len() && i.is_multiple_of(stride.max(1)) {
        labels[i].clone()
    } else {
        String::new()
    }
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

impl RegionMap {
    fn size(&self) -> (u32, u32) {
        let w = (120 + 70 * self.x_labels.len()).clamp(700, 1400) as u32;
        let h = (130 + 42 * self.y_labels.len()).clamp(360, 1200) as u32;
        (w, h)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(draw_err)?;
        let (nx, ny) = (self.x_labels.len(), self.y_labels.len());
        let font = |s: u32| ("sans-serif", s).into_font();
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, font(16))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
            .map_err(draw_err)?;
        let xl = self.x_labels.clone();
        let yl = self.y_labels.clone();
        chart
            .configure_mesh()
            .disable_mesh()
            // ask for a label every half cell (plotters then steps by 0.5), and write a cell's value
            // at its centre, every `stride`-th cell where there are many
            .x_labels(2 * nx + 1)
            .y_labels(2 * ny + 1)
            .x_label_formatter(&|x| centre_label(&xl, *x, nx.div_ceil(16)))
            .y_label_formatter(&|y| centre_label(&yl, *y, ny.div_ceil(24)))
            .x_desc(self.x_key.as_str())
            .y_desc(self.y_key.as_str())
            .label_style(font(13))
            .axis_desc_style(font(15))
            .draw()
            .map_err(draw_err)?;
        for (iy, row) in self.cells.iter().enumerate() {
            for (ix, &(k, n)) in row.iter().enumerate() {
                let colour = if n == 0 {
                    RGBColor(220, 220, 220)
                } else {
                    let f = k as f64 / n as f64;
                    // red (none stayed up) through yellow to green (all did)
                    let (r, g) = if f < 0.5 {
                        (230.0, 80.0 + 2.0 * f * 150.0)
                    } else {
                        (230.0 - (f - 0.5) * 2.0 * 170.0, 230.0)
                    };
                    RGBColor(r as u8, g as u8, 90)
                };
                let (x0, y0) = (ix as f64, iy as f64);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0 + 0.02, y0 + 0.02), (x0 + 0.98, y0 + 0.98)],
                        colour.filled(),
                    )))
                    .map_err(draw_err)?;
                if nx <= 16 && ny <= 16 {
                    chart
                        .draw_series(std::iter::once(Text::new(
                            format!("{k}/{n}"),
                            (x0 + 0.3, y0 + 0.62),
                            font(12),
                        )))
                        .map_err(draw_err)?;
                }
            }
        }
        root.present().map_err(draw_err)
    }

    /// Render to PNG and SVG.
    pub fn render(&self, png: &Path, svg: &Path) -> Result<(), PlotError> {
        register_font()?;
        let size = self.size();
        let mut text = String::new();
        self.draw(SVGBackend::with_string(&mut text, size).into_drawing_area())?;
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| PlotError::Io { path, source }
        };
        let tmp = output::temp_sibling(png, ".png").map_err(io(png))?;
        let drawn = self.draw(BitMapBackend::new(&tmp, size).into_drawing_area());
        match drawn {
            Ok(()) => output::persist(&tmp, png).map_err(io(png))?,
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                return Err(e);
            }
        }
        output::write_atomic(svg, text.as_bytes()).map_err(io(svg))
    }
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    v.as_float().or(v.as_integer().map(|i| i as f64))
}

/// A parameter's axis label: the key and its unit, if known (`servo.delay (s)`).
fn axis(key: &str) -> String {
    match super::table::param_unit(key) {
        "" => key.to_string(),
        u => format!("{key} ({u})"),
    }
}

/// The list parameters of two or more values: (column, values).
pub(crate) fn grids(meta: &Meta) -> Vec<(usize, &Vec<toml::Value>)> {
    meta.definition
        .vary
        .iter()
        .enumerate()
        .filter_map(|(k, p)| match &p.values {
            Values::List { values } if values.len() >= 2 => Some((k, values)),
            _ => None,
        })
        .collect()
}

/// The grids of three or more numbers, which get curves and region maps.
pub(crate) fn numeric_grids(meta: &Meta) -> Vec<(usize, &Vec<toml::Value>)> {
    grids(meta)
        .into_iter()
        .filter(|(_, v)| v.len() >= 3 && v.iter().all(|x| as_f64(x).is_some()))
        .collect()
}

/// The list that splits the curves against grid `kp` into one per value: the variant if it is
/// varied, else another list of at most six values; `None` if there is none. `Err(())` if another
/// numeric grid of more than six values is varied too: curves averaged over it would mislead, and the
/// region map shows it.
pub(crate) fn group_of(meta: &Meta, kp: usize) -> Result<Option<(usize, &Vec<toml::Value>)>, ()> {
    let others: Vec<(usize, &Vec<toml::Value>)> =
        grids(meta).into_iter().filter(|&(k, _)| k != kp).collect();
    if numeric_grids(meta)
        .iter()
        .any(|&(k, v)| k != kp && v.len() > 6)
    {
        return Err(());
    }
    let mut small: Vec<(usize, &Vec<toml::Value>)> =
        others.into_iter().filter(|(_, v)| v.len() <= 6).collect();
    small.sort_by_key(|&(k, _)| meta.params[k] != super::spec::VARIANT_KEY);
    Ok(small.first().copied())
}

/// The metrics worth a curve: the sweep file's own, else the scenario's first two claims; only those
/// measured on some run.
fn picked_metrics(meta: &Meta, rows: &[Row]) -> Vec<usize> {
    let of = |want: fn(&MetricSource) -> bool| -> Vec<usize> {
        meta.metrics
            .iter()
            .enumerate()
            .filter(|(_, m)| want(&m.source))
            .map(|(k, _)| k)
            .collect()
    };
    let mut picked = of(|s| matches!(s, MetricSource::Sweep(_)));
    if picked.is_empty() {
        picked = of(|s| matches!(s, MetricSource::Claim { .. }));
        picked.truncate(2);
    }
    picked.retain(|&k| rows.iter().any(|r| r.metrics[k].is_some()));
    picked
}

/// The stays-up region over the first two numeric grids.
fn region(meta: &Meta, rows: &[Row]) -> Option<RegionMap> {
    let numeric = numeric_grids(meta);
    let (&(kx, xs), &(ky, ys)) = (numeric.first()?, numeric.get(1)?);
    let mut cells = vec![vec![(0usize, 0usize); xs.len()]; ys.len()];
    for r in rows {
        let ix = xs.iter().position(|v| *v == r.params[kx]);
        let iy = ys.iter().position(|v| *v == r.params[ky]);
        if let (Some(ix), Some(iy)) = (ix, iy) {
            cells[iy][ix].0 += usize::from(r.stayed_up());
            cells[iy][ix].1 += 1;
        }
    }
    let show = |v: &toml::Value| meta.definition.show(v);
    Some(RegionMap {
        title: format!("{}: runs that stayed up", meta.title),
        x_key: axis(&meta.params[kx]),
        x_labels: xs.iter().map(show).collect(),
        y_key: axis(&meta.params[ky]),
        y_labels: ys.iter().map(show).collect(),
        cells,
    })
}

/// The figures of a sweep: (file name without extension, figure).
///
/// - `region`: over the first two numeric grids, if there are two.
/// - `vs-KEY`: against each numeric grid (up to two), the stayed-up fraction and each picked metric,
///   one colour per value of the grouping list (`group_of`). With one or two groups each curve has its
///   bands (the 95% Wilson interval of the fraction; the 25–75% and 5–95% quantiles of a metric over the
///   runs where it was measured); with more, the fraction and the median only, so that the curves stay
///   legible.
pub fn figures(meta: &Meta, rows: &[Row]) -> Vec<(String, SweepFigure)> {
    let mut out = Vec::new();
    if let Some(r) = region(meta, rows) {
        out.push(("region".to_string(), SweepFigure::Region(r)));
    }
    let picked = picked_metrics(meta, rows);
    let d = &meta.definition;
    for &(kp, values) in numeric_grids(meta).iter().take(2) {
        let Ok(group) = group_of(meta, kp) else {
            continue;
        };
        let key = &meta.params[kp];
        let groups: Vec<(String, Option<(usize, &toml::Value)>)> = match group {
            Some((kg, gv)) => gv
                .iter()
                .map(|g| {
                    let key = &meta.params[kg];
                    let name = match super::table::param_unit(key) {
                        _ if key == super::spec::VARIANT_KEY => d.show(g),
                        "" => format!("{key} = {}", d.show(g)),
                        u => format!("{key} = {} {u}", d.show(g)),
                    };
                    (name, Some((kg, g)))
                })
                .collect(),
            None => vec![(String::new(), None)],
        };
        let bands = groups.len() <= 2;
        // a Wilson interval of one run per point ([0.21, 1] or [0, 0.79]) says nothing
        let repeated = values
            .iter()
            .all(|v| rows.iter().filter(|r| &r.params[kp] == v).count() >= 2 * groups.len());
        let xs: Vec<f64> = values.iter().filter_map(as_f64).collect();
        let select = |x: &toml::Value, g: Option<(usize, &toml::Value)>| -> Vec<&Row> {
            rows.iter()
                .filter(|r| &r.params[kp] == x)
                .filter(|r| g.is_none_or(|(kg, gv)| &r.params[kg] == gv))
                .collect()
        };
        let named = |what: &str, g: &str| {
            if g.is_empty() && !(bands && repeated) {
                String::new()
            } else if g.is_empty() {
                what.to_string()
            } else if bands {
                format!("{what}, {g}")
            } else {
                g.to_string()
            }
        };
        let mut up = Panel::new(axis(key), "stayed up (fraction)")
            .with_title("fraction of the runs that stayed up")
            .with_y_range(-0.03, 1.03);
        for (gi, (gname, g)) in groups.iter().enumerate() {
            let (mut frac, mut lo, mut hi) = (vec![], vec![], vec![]);
            for v in values {
                let sel = select(v, *g);
                let k = sel.iter().filter(|r| r.stayed_up()).count();
                let (a, b) = wilson(k, sel.len(), Z95);
                frac.push(if sel.is_empty() {
                    f64::NAN
                } else {
                    k as f64 / sel.len() as f64
                });
                lo.push(a);
                hi.push(b);
            }
            let c = PColor::Index(gi);
            up = up.with_series(
                Series::new(named("stayed up", gname), xs.clone(), frac).with_color(c),
            );
            if bands && repeated {
                up = up
                    .with_series(
                        Series::new(named("95% interval", gname), xs.clone(), lo)
                            .with_style(LineStyle::Dotted)
                            .with_color(c),
                    )
                    .with_series(
                        Series::new("", xs.clone(), hi)
                            .with_style(LineStyle::Dotted)
                            .with_color(c),
                    );
            }
        }
        let mut panels = vec![up];
        for &km in &picked {
            let m = &meta.metrics[km];
            let y_label = if m.unit.is_empty() {
                m.name.clone()
            } else {
                format!("{} ({})", m.name, m.unit)
            };
            let mut panel = Panel::new(axis(key), y_label).with_title(m.description.clone());
            for (gi, (gname, g)) in groups.iter().enumerate() {
                let mut q: Vec<Vec<f64>> = vec![vec![]; 5];
                for v in values {
                    let mut data: Vec<f64> =
                        select(v, *g).iter().filter_map(|r| r.metrics[km]).collect();
                    data.sort_by(f64::total_cmp);
                    for (j, p) in [0.05, 0.25, 0.5, 0.75, 0.95].iter().enumerate() {
                        q[j].push(quantile(&data, *p).unwrap_or(f64::NAN));
                    }
                }
                let c = PColor::Index(gi);
                // bands (and the word median) only where runs differ at a point
                let spread = (0..xs.len()).any(|i| q[0][i] < q[4][i]);
                let label = if spread {
                    named("median", gname)
                } else {
                    gname.clone()
                };
                panel =
                    panel.with_series(Series::new(label, xs.clone(), q[2].clone()).with_color(c));
                if bands && spread {
                    for (j, (style, name)) in [
                        (1, (LineStyle::Dashed, "25-75%")),
                        (3, (LineStyle::Dashed, "")),
                        (0, (LineStyle::Dotted, "5-95%")),
                        (4, (LineStyle::Dotted, "")),
                    ] {
                        let label = if name.is_empty() {
                            String::new()
                        } else {
                            named(name, gname)
                        };
                        panel = panel.with_series(
                            Series::new(label, xs.clone(), q[j].clone())
                                .with_style(style)
                                .with_color(c),
                        );
                    }
                }
            }
            panels.push(panel);
        }
        let name = format!("vs-{}", key.replace(['.', '[', ']', '='], "-"));
        out.push((
            name,
            SweepFigure::Lines(Figure::new(meta.title.clone(), panels)),
        ));
    }
    out
}
