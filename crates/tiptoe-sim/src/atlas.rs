//! The balance atlas: the balance model over a grid of configurations, each balanced (q1 chosen so that
//! c_x = 0), for a designer to see where in its workspace a robot balances well.
//!
//! At each grid point the varied joints (one or two of q2..qn) take the grid's values, the others their
//! base values, q1 is [`balanced_q1`], and [`Balance::at`] (at rest, q̇ = 0) gives Tc (Eq 17), Gv
//! (Eq 24), Y1 and Y2 (Eq 12) and the angular velocity gain (§5.5) for the balance motion W. A point is
//!
//! - **impossible** where D = 0 within rounding, or |Gv| is below a threshold (by default 5 % of the
//!   largest |Gv| on the grid): the motion hardly moves the CoM sideways, so balancing by it needs huge
//!   joint motions (§3.2: Gv = 0 is the configuration where balancing is physically impossible); Y1 = H01/D
//!   grows without bound there;
//! - **ill-posed** where c_y ≤ 0: the CoM is not above the support, Tc is not real.
//!
//! §6.1's numbers show why it matters: Gv(y2) = Gv(q2) − Gv(q3) for W = (1, −1), and Y1 falls from 279 to
//! 101 along Fig 14's final ramp. [`Atlas::csv`] gives the data; [`curves`] (one joint) and
//! [`render_heat_maps`] (two joints) the pictures.
#![allow(non_snake_case)]

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::{
    BitMapBackend, ChartBuilder, DrawingArea, DrawingBackend, IntoDrawingArea, PathElement,
    RGBColor, Rectangle, SVGBackend, ShapeStyle, Text,
};
use plotters::style::{Color as _, IntoFont as _, WHITE};
use serde::Serialize;
use tiptoe_core::error::Unbalanceable;
use tiptoe_core::{balanced_q1, Balance, BalanceMotion, Model, Workspace};

use crate::output;
use crate::plot::{tick_label, tick_step, Figure, Panel, PlotError, Series};

/// One varied joint: `count` values evenly spaced from `lo` to `hi` (rad, or m for a prismatic joint).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AtlasAxis {
    /// The joint, 2..=n.
    pub joint: usize,
    /// First value.
    pub lo: f64,
    /// Last value.
    pub hi: f64,
    /// Number of values, ≥ 2.
    pub count: usize,
}

impl AtlasAxis {
    /// The k-th value.
    pub fn value(&self, k: usize) -> f64 {
        self.lo + (self.hi - self.lo) * k as f64 / (self.count - 1) as f64
    }
}

/// What to map.
#[derive(Debug, Clone)]
pub struct AtlasSettings {
    /// One or two varied joints.
    pub axes: Vec<AtlasAxis>,
    /// q1..qn for the joints not varied (q1 is replaced by the balancing angle).
    pub base_q: Vec<f64>,
    /// The balance motion W.
    pub motion: BalanceMotion,
    /// |Gv| below this (m/rad) counts as impossible; `None`: 5 % of the largest |Gv| on the grid.
    pub gv_min: Option<f64>,
}

/// Whether and how the robot balances at a grid point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellStatus {
    /// The balance model exists and |Gv| is above the threshold.
    Balanceable,
    /// D = 0 or |Gv| below the threshold: the motion cannot (or hardly can) move the CoM sideways.
    Impossible,
    /// c_y ≤ 0: the CoM is not above the support point.
    IllPosed,
}

impl CellStatus {
    /// `ok`, `impossible` or `ill-posed`, as in the CSV.
    pub fn name(self) -> &'static str {
        match self {
            CellStatus::Balanceable => "ok",
            CellStatus::Impossible => "impossible",
            CellStatus::IllPosed => "ill-posed",
        }
    }
}

/// The balance model at one grid point (NaN where undefined).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AtlasCell {
    /// The balanced configuration q1..qn.
    pub q: Vec<f64>,
    /// Tc (s), Eq 17.
    pub Tc: f64,
    /// Gv (m/rad), Eq 24.
    pub Gv: f64,
    /// Y1, Eq 12.
    pub Y1: f64,
    /// Y2, Eq 12.
    pub Y2: f64,
    /// Angular velocity gain, §5.5.
    pub angular_velocity_gain: f64,
    /// c_y (m), the CoM's height above the support.
    pub cy: f64,
    /// Balanceable, impossible or ill-posed.
    pub status: CellStatus,
}

/// The atlas: cells in row-major order, the first axis varying fastest.
#[derive(Debug, Clone, Serialize)]
pub struct Atlas {
    /// The varied joints.
    pub axes: Vec<AtlasAxis>,
    /// The balance motion W over q2..qn.
    pub W: Vec<f64>,
    /// The |Gv| threshold used (m/rad).
    pub gv_min: f64,
    /// One cell per grid point.
    pub cells: Vec<AtlasCell>,
}

/// A bad atlas request.
#[derive(Debug, thiserror::Error)]
#[error("atlas: {0}")]
pub struct AtlasError(pub String);

/// The quantities mapped, in order: column name, axis label, unit.
pub const QUANTITIES: [(&str, &str, &str); 5] = [
    ("Tc", "Tc (s)", "s"),
    ("Gv", "Gv (m/rad)", "m/rad"),
    ("Y1", "Y1", ""),
    ("Y2", "Y2", ""),
    ("angular_velocity_gain", "angular velocity gain", ""),
];

impl AtlasCell {
    /// A quantity by its column name (see [`QUANTITIES`]).
    pub fn get(&self, name: &str) -> f64 {
        match name {
            "Tc" => self.Tc,
            "Gv" => self.Gv,
            "Y1" => self.Y1,
            "Y2" => self.Y2,
            "angular_velocity_gain" => self.angular_velocity_gain,
            _ => f64::NAN,
        }
    }
}

/// Most grid points of an atlas.
pub const MAX_CELLS: usize = 1_000_000;

impl Atlas {
    /// Computes the atlas of `model`.
    pub fn compute(model: &Model, s: &AtlasSettings) -> Result<Atlas, AtlasError> {
        let n = model.dof();
        if s.axes.is_empty() || s.axes.len() > 2 {
            return Err(AtlasError(format!(
                "map over one or two joints, not {}",
                s.axes.len()
            )));
        }
        for a in &s.axes {
            if a.joint < 2 || a.joint > n {
                return Err(AtlasError(format!(
                    "q{} is not an actuated joint of {:?} (q2..q{n})",
                    a.joint, model.name
                )));
            }
            if !(a.lo.is_finite() && a.hi.is_finite() && a.hi > a.lo) {
                return Err(AtlasError(format!(
                    "the range of q{} must run from a finite value up to a larger one, got {}..{}",
                    a.joint, a.lo, a.hi
                )));
            }
            if a.count < 2 {
                return Err(AtlasError(format!(
                    "the range of q{} needs at least 2 points, got {}",
                    a.joint, a.count
                )));
            }
        }
        if s.axes.len() == 2 && s.axes[0].joint == s.axes[1].joint {
            return Err(AtlasError(format!("q{} is given twice", s.axes[0].joint)));
        }
        let total: usize = s.axes.iter().map(|a| a.count).product();
        if total > MAX_CELLS {
            return Err(AtlasError(format!(
                "{total} grid points is more than {MAX_CELLS}"
            )));
        }
        model
            .check_vector("--q", &s.base_q)
            .map_err(|e| AtlasError(e.to_string()))?;
        if s.motion.W.len() != n - 1 {
            return Err(AtlasError(format!(
                "the balance motion has {} weights for {} actuated joints",
                s.motion.W.len(),
                n - 1
            )));
        }
        let mut ws = Workspace::new(model);
        let zero = vec![0.0; n];
        let mut cells = Vec::with_capacity(total);
        for idx in 0..total {
            let mut q = s.base_q.clone();
            let mut rest = idx;
            for a in &s.axes {
                q[a.joint - 1] = a.value(rest % a.count);
                rest /= a.count;
            }
            cells.push(cell(model, &mut ws, &s.motion, q, &zero));
        }
        let gv_max = cells
            .iter()
            .filter(|c| c.status == CellStatus::Balanceable)
            .map(|c| c.Gv.abs())
            .fold(0.0, f64::max);
        let gv_min = s.gv_min.unwrap_or(0.05 * gv_max);
        for c in &mut cells {
            if c.status == CellStatus::Balanceable && c.Gv.abs() < gv_min {
                c.status = CellStatus::Impossible;
            }
        }
        Ok(Atlas {
            axes: s.axes.clone(),
            W: s.motion.W.clone(),
            gv_min,
            cells,
        })
    }

    /// The data as CSV (pandas reads it as it is): the varied joints, the balanced q1, Tc, Gv, Y1, Y2,
    /// the angular velocity gain, c_y and the status (`ok`, `impossible`, `ill-posed`); NaN where
    /// undefined. Numbers in Rust's shortest round-trip form.
    pub fn csv(&self) -> String {
        let mut out = String::new();
        for a in &self.axes {
            out.push_str(&format!("q{},", a.joint));
        }
        out.push_str("q1,Tc,Gv,Y1,Y2,angular_velocity_gain,c_y,status\n");
        for c in &self.cells {
            for a in &self.axes {
                out.push_str(&format!("{:?},", c.q[a.joint - 1]));
            }
            out.push_str(&format!(
                "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{}\n",
                c.q[0],
                c.Tc,
                c.Gv,
                c.Y1,
                c.Y2,
                c.angular_velocity_gain,
                c.cy,
                c.status.name()
            ));
        }
        out
    }
}

fn cell(
    model: &Model,
    ws: &mut Workspace,
    motion: &BalanceMotion,
    mut q: Vec<f64>,
    qd: &[f64],
) -> AtlasCell {
    let undefined = |q: Vec<f64>, status| AtlasCell {
        q,
        Tc: f64::NAN,
        Gv: f64::NAN,
        Y1: f64::NAN,
        Y2: f64::NAN,
        angular_velocity_gain: f64::NAN,
        cy: f64::NAN,
        status,
    };
    match balanced_q1(model, ws, &q) {
        Ok(q1) => q[0] = q1,
        // the CoM on the support point: no angle puts it above
        Err(_) => return undefined(q, CellStatus::IllPosed),
    }
    tiptoe_core::h_and_c(model, ws, &q, qd);
    let mut b = Balance::new(motion.n3());
    let status = match b.update(model, ws, motion, qd) {
        Ok(()) => CellStatus::Balanceable,
        Err(tiptoe_core::Error::Unbalanceable {
            cause: Unbalanceable::NoHorizontalGain { .. },
        }) => CellStatus::Impossible,
        Err(_) => CellStatus::IllPosed,
    };
    AtlasCell {
        q,
        Tc: b.Tc,
        Gv: b.Gv,
        Y1: b.Y1,
        Y2: b.Y2,
        angular_velocity_gain: b.angular_velocity_gain,
        cy: b.cy,
        status,
    }
}

/// A path to draw on the maps: the varied joints' values along a run (rad).
#[derive(Debug, Clone, Default)]
pub struct AtlasPath {
    /// Legend text, e.g. "Fig 14's path".
    pub label: String,
    /// Values of the first axis' joint.
    pub x: Vec<f64>,
    /// Values of the second axis' joint (empty for a one-joint atlas).
    pub y: Vec<f64>,
}

fn joint_label(a: &AtlasAxis) -> String {
    format!("q{} (rad)", a.joint)
}

/// The one-joint atlas as stacked curves, the impossible stretches highlighted in pink and the
/// ill-posed ones left out.
pub fn curves(atlas: &Atlas, title: &str) -> Figure {
    let a = atlas.axes[0];
    let x: Vec<f64> = atlas.cells.iter().map(|c| c.q[a.joint - 1]).collect();
    let impossible: Vec<bool> = atlas
        .cells
        .iter()
        .map(|c| c.status == CellStatus::Impossible)
        .collect();
    let panels = QUANTITIES
        .iter()
        .map(|(name, label, _)| {
            let y: Vec<f64> = atlas
                .cells
                .iter()
                .map(|c| {
                    if c.status == CellStatus::IllPosed {
                        f64::NAN
                    } else {
                        c.get(name)
                    }
                })
                .collect();
            let finite: Vec<f64> = y
                .iter()
                .zip(&impossible)
                .filter(|(v, imp)| v.is_finite() && !**imp)
                .map(|(v, _)| *v)
                .collect();
            let mut panel = Panel::new(joint_label(&a), *label)
                .with_series(Series::new("", x.clone(), y).with_highlight(impossible.clone()));
            // Y1 and Y2 grow without bound where Gv → 0: fit the range to the balanceable points
            if let Some((lo, hi)) = robust_range(&finite) {
                let pad = 0.06 * (hi - lo);
                panel = panel.with_y_range(lo - pad, hi + pad);
            }
            panel
        })
        .collect();
    let mut fig = Figure::new(
        format!(
            "{title} (pink: |Gv| < {} m/rad, impossible)",
            significant(atlas.gv_min, 2)
        ),
        panels,
    );
    fig.height = 34 + 5 * 190;
    fig
}

/// `x` to `digits` significant digits, without an exponent for the sizes met here.
fn significant(x: f64, digits: i32) -> String {
    if !(x.is_finite() && x != 0.0) {
        return format!("{x}");
    }
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// The 2nd and 98th percentiles of the values (None when there are none or they coincide).
fn robust_range(values: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let at = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    let (lo, hi) = (at(0.02), at(0.98));
    (hi > lo).then_some((lo, hi))
}

/// Viridis, from dark blue (0) to yellow (1), by linear interpolation of five of its colours.
fn viridis(u: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = u * 4.0;
    let k = (x.floor() as usize).min(3);
    let f = x - k as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

const IMPOSSIBLE_GREY: RGBColor = RGBColor(200, 200, 200);
const ILL_POSED_GREY: RGBColor = RGBColor(90, 90, 90);

const BALANCEABLE_GREEN: RGBColor = RGBColor(180, 220, 170);

fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// A map of the grid: each cell filled by `color_of`, the path on top (white under red, so that it
/// shows on any colour).
fn cell_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    atlas: &Atlas,
    caption: &str,
    color_of: impl Fn(&AtlasCell) -> RGBColor,
    path: Option<&AtlasPath>,
) -> Result<(), PlotError> {
    let (ax, ay) = (atlas.axes[0], atlas.axes[1]);
    let (dx, dy) = (
        (ax.hi - ax.lo) / (ax.count - 1) as f64,
        (ay.hi - ay.lo) / (ay.count - 1) as f64,
    );
    let (x0, x1) = (ax.lo - dx / 2.0, ax.hi + dx / 2.0);
    let (y0, y1) = (ay.lo - dy / 2.0, ay.hi + dy / 2.0);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(6)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    let (xs, ys) = (tick_step((x0, x1), 6), tick_step((y0, y1), 6));
    chart
        .configure_mesh()
        .disable_mesh()
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| tick_label(*v, xs))
        .y_label_formatter(&|v| tick_label(*v, ys))
        .x_desc(joint_label(&ax))
        .y_desc(joint_label(&ay))
        .draw()
        .map_err(draw_err)?;
    chart
        .draw_series(atlas.cells.iter().map(|c| {
            let (x, y) = (c.q[ax.joint - 1], c.q[ay.joint - 1]);
            Rectangle::new(
                [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                color_of(c).filled(),
            )
        }))
        .map_err(draw_err)?;
    if let Some(p) = path {
        let pts: Vec<(f64, f64)> =
            p.x.iter()
                .zip(&p.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(x, y)| (x.clamp(x0, x1), y.clamp(y0, y1)))
                .collect();
        for (color, width) in [(WHITE, 4), (RGBColor(220, 20, 60), 2)] {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts.clone(),
                    ShapeStyle::from(color).stroke_width(width),
                )))
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

/// Width of the colour bar or legend beside a map (pixels).
const BAR_WIDTH: u32 = 74;

/// One quantity's heat map with its colour bar.
fn heat_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    atlas: &Atlas,
    quantity: (&str, &str, &str),
    path: Option<&AtlasPath>,
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let (map_area, bar_area) = area.split_horizontally(w.saturating_sub(BAR_WIDTH));
    let ok: Vec<f64> = atlas
        .cells
        .iter()
        .filter(|c| c.status == CellStatus::Balanceable)
        .map(|c| c.get(quantity.0))
        .collect();
    let (lo, hi) = robust_range(&ok).unwrap_or((0.0, 1.0));
    cell_map(
        &map_area,
        atlas,
        quantity.1,
        |c| match c.status {
            CellStatus::Balanceable => viridis((c.get(quantity.0) - lo) / (hi - lo)),
            CellStatus::Impossible => IMPOSSIBLE_GREY,
            CellStatus::IllPosed => ILL_POSED_GREY,
        },
        path,
    )?;
    // the colour bar: 64 bands from lo (bottom) to hi (top), labelled at its ends and middle
    let (_, bh) = bar_area.dim_in_pixel();
    let (top, bottom) = (30i32, bh as i32 - 42);
    let bands = 64;
    for k in 0..bands {
        let ya = bottom - (bottom - top) * k / bands;
        let yb = bottom - (bottom - top) * (k + 1) / bands;
        bar_area
            .draw(&Rectangle::new(
                [(6, yb), (22, ya)],
                viridis((f64::from(k) + 0.5) / f64::from(bands)).filled(),
            ))
            .map_err(draw_err)?;
    }
    // three significant steps of the bar's range
    let step = tick_step((lo, hi), 4) / 10.0;
    let beyond_hi = ok.iter().any(|&x| x > hi);
    let beyond_lo = ok.iter().any(|&x| x < lo);
    for (v, y, prefix) in [
        (hi, top, if beyond_hi { "≥ " } else { "" }),
        (0.5 * (lo + hi), (top + bottom) / 2, ""),
        (lo, bottom, if beyond_lo { "≤ " } else { "" }),
    ] {
        bar_area
            .draw(&Text::new(
                format!("{prefix}{}", tick_label(v, step)),
                (25, y - 6),
                ("sans-serif", 12).into_font(),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// The status map: balanceable, impossible, ill-posed, with its legend.
fn status_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    atlas: &Atlas,
    path: Option<&AtlasPath>,
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let (map_area, legend) = area.split_horizontally(w.saturating_sub(BAR_WIDTH));
    let caption = match path {
        Some(p) if !p.label.is_empty() => format!("where it balances; red: {}", p.label),
        _ => "where it balances".to_string(),
    };
    cell_map(
        &map_area,
        atlas,
        &caption,
        |c| match c.status {
            CellStatus::Balanceable => BALANCEABLE_GREEN,
            CellStatus::Impossible => IMPOSSIBLE_GREY,
            CellStatus::IllPosed => ILL_POSED_GREY,
        },
        path,
    )?;
    let gv = format!("|Gv| < {}", significant(atlas.gv_min, 2));
    let entries = [
        (BALANCEABLE_GREEN, "balances"),
        (IMPOSSIBLE_GREY, gv.as_str()),
        (ILL_POSED_GREY, "c_y ≤ 0"),
    ];
    for (k, (color, text)) in entries.iter().enumerate() {
        let y = 40 + 34 * k as i32;
        legend
            .draw(&Rectangle::new([(4, y), (18, y + 14)], color.filled()))
            .map_err(draw_err)?;
        legend
            .draw(&Text::new(
                *text,
                (2, y + 17),
                ("sans-serif", 10).into_font(),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
}

fn draw_atlas<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    atlas: &Atlas,
    title: &str,
    path: Option<&AtlasPath>,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let (top, body) = root.split_vertically(34);
    top.titled(title, ("sans-serif", 20)).map_err(draw_err)?;
    let areas = body.split_evenly((2, 3));
    for (q, area) in QUANTITIES.iter().zip(&areas) {
        heat_map(area, atlas, *q, path)?;
    }
    status_map(&areas[5], atlas, path)
}

/// Size of the two-joint atlas picture (pixels).
pub const HEAT_MAP_SIZE: (u32, u32) = (1350, 834);

/// The two-joint atlas as six maps (Tc, Gv, Y1, Y2, the angular velocity gain, and where it balances),
/// each colour scale running over the 2nd to 98th percentile of the balanceable cells; impossible cells
/// light grey, ill-posed ones dark grey; `path` drawn in red. PNG and SVG, each whole or not at all.
pub fn render_heat_maps(
    atlas: &Atlas,
    title: &str,
    path: Option<&AtlasPath>,
    png: &Path,
    svg: &Path,
) -> Result<(), PlotError> {
    if atlas.axes.len() != 2 {
        return Err(PlotError::Draw("a heat map needs two joints".into()));
    }
    crate::plot::register_font()?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, HEAT_MAP_SIZE).into_drawing_area();
        draw_atlas(&root, atlas, title, path)?;
        root.present().map_err(draw_err)?;
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| PlotError::Io { path, source }
    };
    let tmp = output::temp_sibling(png, ".png").map_err(io(png))?;
    let drawn = (|| {
        let root = BitMapBackend::new(&tmp, HEAT_MAP_SIZE).into_drawing_area();
        draw_atlas(&root, atlas, title, path)?;
        root.present().map_err(draw_err)
    })();
    match drawn {
        Ok(()) => output::persist(&tmp, png).map_err(io(png))?,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
    }
    output::write_atomic(svg, text.as_bytes()).map_err(io(svg))
}
