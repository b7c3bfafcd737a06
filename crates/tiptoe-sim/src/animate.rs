//! Animations of a run, as the paper's videos (its Extensions 1-3): the robot drawn frame by frame as
//! its links, joints and flywheels ([`crate::pose`]), the support point on the ground, the CoM with its
//! vertical (the horizontal distance from it to the support point is c_x, the lean the controller
//! manages), a grey ghost of the commanded pose, a time stamp, and beneath them a trace of the main
//! signals against time with a cursor at the frame's time.
//!
//! Three formats: an animated GIF ([`write_gif`], plotters' GIF backend), one self-contained HTML file
//! ([`html_string`], [`write_html`]) whose frames are embedded as JSON and drawn on a canvas by a short
//! script, and one animated SVG file ([`svg_string`], [`write_svg`]) played by the browser's SVG
//! animation with no script; the HTML and the SVG play in any browser with no server and no network.
//! All three place their drawing by one [`Layout`] and draw the same [`Frame`]s.
//!
//! # Timing
//!
//! Real time by default: frame k shows simulated time t₀ + k · speed · Δ, and each frame stays on screen
//! for Δ. A GIF counts frame delays in hundredths of a second, so Δ is 1/fps rounded to a whole number
//! of centiseconds (25 fps is exactly 4 cs; 30 fps becomes 3 cs, i.e. 33.3 fps), and all three formats
//! use the same Δ ([`Animation::frame_interval`]). A run of duration T gives ⌊T / (speed · Δ)⌋ + 1
//! frames, and plays in that many times Δ (T = 10 s at 25 fps in real time: 251 frames in 10.04 s).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::{
    BitMapBackend, ChartBuilder, Circle, DashedLineSeries, DrawingArea, DrawingBackend,
    IntoDrawingArea, LineSeries, PathElement, Polygon, RGBColor, SeriesLabelPosition, ShapeStyle,
    Text,
};
use plotters::style::{Color as _, IntoFont as _, IntoTextStyle as _, WHITE};
use serde::Serialize;
use tiptoe_core::{Model, Workspace};

use crate::output;
use crate::pose::{commanded_q, MotionSchedule, Pose};
use crate::trajectory::Trajectory;

mod layout;
mod svg;
pub use layout::{Layout, Tick, TraceBox, TITLE_HEIGHT};
pub use svg::{svg_string, write_svg};

/// Most frames an animation may have (a 10-minute run at 25 fps is 15,000).
pub const MAX_FRAMES: usize = 20_000;

/// How an animation is timed and sized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimationSettings {
    /// Frames per second of playback (rounded to a whole number of centiseconds per frame; see the
    /// module docs). Default 25.
    pub fps: f64,
    /// Simulated seconds per second of playback: 1 is real time, 0.5 slow motion. Default 1.
    pub speed: f64,
    /// Width in pixels. Default 640.
    pub width: u32,
    /// Height in pixels, of which the lower [`TRACE_FRACTION`] shows the signals. Default 480.
    pub height: u32,
}

impl Default for AnimationSettings {
    fn default() -> Self {
        AnimationSettings {
            fps: 25.0,
            speed: 1.0,
            width: 640,
            height: 480,
        }
    }
}

impl AnimationSettings {
    /// Checks every setting's range; the error names the setting.
    pub fn check(&self) -> Result<(), AnimationError> {
        let s = self;
        if !(s.fps.is_finite() && s.fps > 0.0 && s.fps <= 100.0) {
            return Err(AnimationError::Setting {
                key: "fps",
                reason: format!(
                    "must lie in (0, 100] frames per second (a GIF counts in 1/100 s), got {}",
                    s.fps
                ),
            });
        }
        if !(s.speed.is_finite() && s.speed > 0.0) {
            return Err(AnimationError::Setting {
                key: "speed",
                reason: format!("must be a positive factor on real time, got {}", s.speed),
            });
        }
        for (key, v) in [("width", s.width), ("height", s.height)] {
            if !(160..=4096).contains(&v) {
                return Err(AnimationError::Setting {
                    key,
                    reason: format!("must be 160..=4096 pixels, got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// Fraction of the height given to the trace of the signals.
pub const TRACE_FRACTION: f64 = 0.3;

/// One frame: the robot, and the commanded pose, at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Simulated time (s).
    pub t: f64,
    /// The robot.
    pub robot: Pose,
    /// The commanded configuration, balanced (`None` where no q1 balances it).
    pub ghost: Option<Pose>,
}

/// A signal of the trace beneath the robot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TraceSignal {
    /// Legend text (the trajectory column's name).
    pub label: String,
    /// Values at [`Animation::trace_t`] (NaN where undefined).
    pub y: Vec<f64>,
    /// Drawn dashed (commands).
    pub dashed: bool,
}

/// An animation ready to be written.
#[derive(Debug, Clone)]
pub struct Animation {
    /// Title above the robot.
    pub title: String,
    /// Wall-clock time each frame is shown (s): a whole number of centiseconds.
    pub frame_interval: f64,
    /// Simulated seconds per second of playback.
    pub speed: f64,
    /// The frames, in time order.
    pub frames: Vec<Frame>,
    /// The robot's view: x and y ranges (m) that hold every frame.
    pub view: ((f64, f64), (f64, f64)),
    /// Times of the trace (s), the whole run, at most [`TRACE_POINTS`] samples.
    pub trace_t: Vec<f64>,
    /// The traced signals.
    pub trace: Vec<TraceSignal>,
    /// Size in pixels.
    pub size: (u32, u32),
}

/// Most samples of a traced signal (the trace is a small panel; more would not show).
pub const TRACE_POINTS: usize = 800;

/// Why an animation could not be made or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AnimationError {
    /// A setting out of range.
    #[error("animation setting `{key}`: {reason}")]
    Setting {
        /// `fps`, `speed`, `width` or `height`.
        key: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The trajectory cannot be animated.
    #[error("trajectory: {0}")]
    Trajectory(String),
    /// The output file's extension names no format we write.
    #[error("{path}: unknown animation format (use .gif, .html or .svg, or .png for one frame)")]
    Format {
        /// The requested file.
        path: PathBuf,
    },
    /// Drawing failed inside plotters.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// Writing the file failed (nothing was left half-written).
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

fn draw_err<E: std::fmt::Display>(e: E) -> AnimationError {
    AnimationError::Draw(e.to_string())
}

/// A trajectory column at time t, linearly interpolated (the grid is non-decreasing; held at its ends).
pub fn interpolate(t_grid: &[f64], col: &[f64], t: f64) -> f64 {
    let j = t_grid.partition_point(|&x| x <= t);
    if j == 0 {
        return col[0];
    }
    if j >= t_grid.len() {
        return col[t_grid.len() - 1];
    }
    let (t0, t1) = (t_grid[j - 1], t_grid[j]);
    if t1 <= t0 {
        return col[j];
    }
    let s = (t - t0) / (t1 - t0);
    col[j - 1] + s * (col[j] - col[j - 1])
}

impl Animation {
    /// The frames of a run of `model`, whose commands are in the coordinates `schedule` gives at each time.
    /// The trajectory needs `t` and `q1..qn`; the ghost needs `y2c..ync`, the trace uses whichever of
    /// `y2c`, `y2` and `q1` it has.
    pub fn new(
        model: &Model,
        traj: &Trajectory,
        schedule: &MotionSchedule,
        title: impl Into<String>,
        settings: &AnimationSettings,
    ) -> Result<Animation, AnimationError> {
        let s = settings;
        s.check()?;
        let n = model.dof();
        let t = traj.t();
        if t.len() < 2 {
            return Err(AnimationError::Trajectory(format!(
                "has {} rows; an animation needs at least two",
                t.len()
            )));
        }
        let col = |name: &str| {
            traj.col(name).ok_or_else(|| {
                AnimationError::Trajectory(format!(
                    "has no column `{name}` (the robot has {n} joints)"
                ))
            })
        };
        let q_cols = (1..=n)
            .map(|i| col(&format!("q{i}")))
            .collect::<Result<Vec<_>, _>>()?;
        let yc_cols: Option<Vec<&[f64]>> = (2..=n).map(|k| traj.col(&format!("y{k}c"))).collect();
        let (t0, t1) = (t[0], t[t.len() - 1]);
        if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
            return Err(AnimationError::Trajectory(format!(
                "its time runs from {t0} to {t1}: nothing to animate"
            )));
        }
        let centiseconds = (100.0 / s.fps).round().max(1.0);
        let frame_interval = centiseconds / 100.0;
        let step = s.speed * frame_interval;
        let count = ((t1 - t0) / step + 1e-9).floor() as usize + 1;
        if count > MAX_FRAMES {
            return Err(AnimationError::Trajectory(format!(
                "{count} frames (run of {:.1} s at speed {} and {:.1} fps) is more than {MAX_FRAMES}: raise --speed or lower --fps",
                t1 - t0,
                s.speed,
                1.0 / frame_interval
            )));
        }
        let mut ws = Workspace::new(model);
        let mut frames = Vec::with_capacity(count);
        let mut q = vec![0.0; n];
        let mut yc = vec![0.0; n - 1];
        for k in 0..count {
            let tk = t0 + k as f64 * step;
            for (qi, c) in q.iter_mut().zip(&q_cols) {
                *qi = interpolate(t, c, tk);
            }
            if q.iter().any(|x| !x.is_finite()) {
                return Err(AnimationError::Trajectory(format!(
                    "the configuration at t = {tk} s is not finite"
                )));
            }
            let robot = Pose::at(model, &mut ws, &q);
            let ghost = yc_cols.as_ref().and_then(|cols| {
                for (y, c) in yc.iter_mut().zip(cols) {
                    *y = interpolate(t, c, tk);
                }
                let qc = commanded_q(model, &mut ws, schedule.at(tk), &yc)?;
                Some(Pose::at(model, &mut ws, &qc))
            });
            frames.push(Frame {
                t: tk,
                robot,
                ghost,
            });
        }
        let view = view_of(&frames);
        // the trace: every `stride`-th sample
        let stride = t.len().div_ceil(TRACE_POINTS).max(1);
        let trace_t: Vec<f64> = t.iter().step_by(stride).copied().collect();
        let trace = [("y2c", true), ("y2", false), ("q1", false)]
            .iter()
            .filter_map(|&(name, dashed)| {
                traj.col(name).map(|c| TraceSignal {
                    label: crate::columns::display_name(name),
                    y: c.iter().step_by(stride).copied().collect(),
                    dashed,
                })
            })
            .collect();
        Ok(Animation {
            title: title.into(),
            frame_interval,
            speed: s.speed,
            frames,
            view,
            trace_t,
            trace,
            size: (s.width, s.height),
        })
    }

    /// The index of the frame nearest to simulated time `t` (s).
    pub fn frame_near(&self, t: f64) -> usize {
        let mut best = 0;
        for (k, f) in self.frames.iter().enumerate() {
            if (f.t - t).abs() < (self.frames[best].t - t).abs() {
                best = k;
            }
        }
        best
    }

    /// Frames per second of playback, after rounding to whole centiseconds.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_interval
    }

    /// Playing time (s): frames × interval.
    pub fn playing_time(&self) -> f64 {
        self.frames.len() as f64 * self.frame_interval
    }
}

/// Ranges (m) holding every pose of every frame, padded, with the ground in view.
fn view_of(frames: &[Frame]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
    for f in frames {
        let ghost = f.ghost.iter().flat_map(|g| g.points());
        for p in f.robot.points().chain(ghost) {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
    }
    let size = (x1 - x0).max(y1 - y0).max(0.1);
    let pad = 0.08 * size;
    ((x0 - pad, x1 + pad), (y0 - pad, y1 + pad))
}

const ROBOT_BLUE: RGBColor = RGBColor(31, 90, 160);
const GHOST_GREY: RGBColor = RGBColor(185, 185, 185);
const COM_RED: RGBColor = RGBColor(200, 30, 30);
const GROUND_BROWN: RGBColor = RGBColor(110, 85, 60);
const TRACE_COLORS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];

fn ensure_font() -> Result<(), AnimationError> {
    crate::plot::register_font().map_err(|e| AnimationError::Draw(e.to_string()))
}

fn draw_pose<DB: DrawingBackend>(
    chart: &mut plotters::chart::ChartContext<
        DB,
        plotters::coord::cartesian::Cartesian2d<
            plotters::coord::types::RangedCoordf64,
            plotters::coord::types::RangedCoordf64,
        >,
    >,
    pose: &Pose,
    color: RGBColor,
    width: u32,
    joint_r: f64,
) -> Result<(), AnimationError> {
    let line = ShapeStyle::from(color).stroke_width(width);
    for l in &pose.links {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(l[0][0], l[0][1]), (l[1][0], l[1][1])],
                line,
            )))
            .map_err(draw_err)?;
    }
    for w in &pose.wheels {
        let rim: Vec<(f64, f64)> = (0..=48)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 48.0;
                (
                    w.centre[0] + w.radius * a.cos(),
                    w.centre[1] + w.radius * a.sin(),
                )
            })
            .collect();
        chart
            .draw_series(std::iter::once(PathElement::new(rim, line)))
            .map_err(draw_err)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(w.centre[0], w.centre[1]), (w.spoke[0], w.spoke[1])],
                line,
            )))
            .map_err(draw_err)?;
    }
    let r = joint_r as i32;
    for j in &pose.joints {
        chart
            .draw_series(std::iter::once(Circle::new(
                (j[0], j[1]),
                r,
                color.filled(),
            )))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Draws frame `k` on `root`.
fn draw_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    anim: &Animation,
    k: usize,
) -> Result<(), AnimationError> {
    let frame = &anim.frames[k];
    let layout = Layout::of(anim);
    root.fill(&WHITE).map_err(draw_err)?;
    let (top, bottom) = root.split_vertically((layout.robot_top + layout.robot_h) as u32);
    let (title_area, robot_area) = top.split_vertically(layout.robot_top as u32);
    title_area
        .titled(&anim.title, ("sans-serif", 15))
        .map_err(draw_err)?;
    let (rw, rh) = robot_area.dim_in_pixel();
    let ((x0, x1), (y0, y1)) = crate::plot::equal_aspect(anim.view.0, anim.view.1, (rw, rh));
    let px_per_m = layout.scale;
    let mut chart = ChartBuilder::on(&robot_area)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    let sp = frame.robot.support;
    // the ground, hatched below
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(x0, sp[1]), (x1, sp[1])],
            ShapeStyle::from(GROUND_BROWN).stroke_width(2),
        )))
        .map_err(draw_err)?;
    let hatch = 12.0 / px_per_m;
    let mut x = x0 - (x0 / hatch).fract() * hatch;
    while x < x1 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x, sp[1]), (x - 0.6 * hatch, sp[1] - 0.6 * hatch)],
                ShapeStyle::from(GROUND_BROWN.mix(0.6)).stroke_width(1),
            )))
            .map_err(draw_err)?;
        x += hatch;
    }
    if let Some(g) = &frame.ghost {
        draw_pose(&mut chart, g, GHOST_GREY, 3, layout.joint_r)?;
    }
    draw_pose(&mut chart, &frame.robot, ROBOT_BLUE, 4, layout.joint_r)?;
    // the support point: a small triangle under the first link
    let s = 10.0 / px_per_m;
    chart
        .draw_series(std::iter::once(Polygon::new(
            vec![
                (sp[0], sp[1]),
                (sp[0] - 0.6 * s, sp[1] - s),
                (sp[0] + 0.6 * s, sp[1] - s),
            ],
            GROUND_BROWN.filled(),
        )))
        .map_err(draw_err)?;
    // the CoM and its vertical down to the ground
    let c = frame.robot.com;
    chart
        .draw_series(DashedLineSeries::new(
            vec![(c[0], c[1]), (c[0], sp[1])],
            5,
            4,
            ShapeStyle::from(COM_RED).stroke_width(1),
        ))
        .map_err(draw_err)?;
    chart
        .draw_series([
            Circle::new((c[0], c[1]), 6, WHITE.filled()),
            Circle::new((c[0], c[1]), 6, ShapeStyle::from(COM_RED).stroke_width(2)),
            Circle::new((c[0], c[1]), 2, COM_RED.filled()),
        ])
        .map_err(draw_err)?;
    robot_area
        .draw(&Text::new(
            format!("t = {:.2} s", frame.t),
            (10, 6),
            ("sans-serif", 16),
        ))
        .map_err(draw_err)?;
    let legend = if frame.ghost.is_some() {
        "grey: commanded pose, red: CoM"
    } else {
        "red: CoM"
    };
    let note_w = robot_area
        .estimate_text_size(
            legend,
            &("sans-serif", 12).into_font().into_text_style(&robot_area),
        )
        .map_or(200, |(w, _)| w as i32);
    robot_area
        .draw(&Text::new(
            legend,
            (rw as i32 - note_w - 10, 8),
            ("sans-serif", 12).into_font().color(&RGBColor(90, 90, 90)),
        ))
        .map_err(draw_err)?;
    draw_trace(&bottom, anim, &layout, frame.t)
}

/// The trace in the plot box of `layout` (the area is the canvas below the robot's panel).
fn draw_trace<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    anim: &Animation,
    layout: &Layout,
    t: f64,
) -> Result<(), AnimationError> {
    let tt = &anim.trace_t;
    let b = &layout.trace;
    let (t0, t1) = b.t;
    let (lo, hi) = b.y;
    let x_step = crate::plot::tick_step((t0, t1), 8);
    let y_step = crate::plot::tick_step((lo, hi), 4);
    let area_top = layout.robot_top + layout.robot_h;
    let y_labels = 44.0;
    let mut chart = ChartBuilder::on(area)
        .margin_top((b.top - area_top) as u32)
        .margin_left((b.left - y_labels) as u32)
        .margin_right((layout.width - b.right) as u32)
        .margin_bottom(0)
        .x_label_area_size((layout.height - b.bottom) as u32)
        .y_label_area_size(y_labels as u32)
        .build_cartesian_2d(t0..t1, lo..hi)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .label_style(("sans-serif", 11))
        .bold_line_style(RGBColor(230, 230, 230))
        .light_line_style(WHITE)
        .x_labels(8)
        .y_labels(4)
        .x_label_formatter(&|v| crate::plot::tick_label(*v, x_step))
        .y_label_formatter(&|v| crate::plot::tick_label(*v, y_step))
        .draw()
        .map_err(draw_err)?;
    for (i, s) in anim.trace.iter().enumerate() {
        let color = TRACE_COLORS[i % TRACE_COLORS.len()];
        let style = ShapeStyle::from(color).stroke_width(2);
        let pts: Vec<(f64, f64)> = tt
            .iter()
            .zip(&s.y)
            .filter(|(x, y)| **x <= t && y.is_finite())
            .map(|(x, y)| (*x, *y))
            .collect();
        let series = if s.dashed {
            chart.draw_series(DashedLineSeries::new(pts, 6, 4, style))
        } else {
            chart.draw_series(LineSeries::new(pts, style))
        }
        .map_err(draw_err)?;
        series
            .label(s.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
    }
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(t, lo), (t, hi)],
            ShapeStyle::from(RGBColor(0, 0, 0)).stroke_width(1),
        )))
        .map_err(draw_err)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 11))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

/// Writes the animation as a looping GIF, whole or not at all.
pub fn write_gif(anim: &Animation, path: &Path) -> Result<(), AnimationError> {
    ensure_font()?;
    let io_err = |source| AnimationError::Io {
        path: path.to_path_buf(),
        source,
    };
    let tmp = output::temp_sibling(path, ".gif").map_err(io_err)?;
    let delay_ms = (anim.frame_interval * 1000.0).round() as u32;
    let drawn = (|| {
        let root = BitMapBackend::gif(&tmp, anim.size, delay_ms)
            .map_err(draw_err)?
            .into_drawing_area();
        for k in 0..anim.frames.len() {
            draw_frame(&root, anim, k)?;
            root.present().map_err(draw_err)?;
        }
        Ok(())
    })();
    match drawn {
        Ok(()) => output::persist(&tmp, path).map_err(io_err),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Writes frame `k` alone as a PNG, whole or not at all (for a still of the animation).
pub fn write_frame_png(anim: &Animation, k: usize, path: &Path) -> Result<(), AnimationError> {
    ensure_font()?;
    let io_err = |source| AnimationError::Io {
        path: path.to_path_buf(),
        source,
    };
    let k = k.min(anim.frames.len().saturating_sub(1));
    let tmp = output::temp_sibling(path, ".png").map_err(io_err)?;
    let drawn = (|| {
        let root = BitMapBackend::new(&tmp, anim.size).into_drawing_area();
        draw_frame(&root, anim, k)?;
        root.present().map_err(draw_err)
    })();
    match drawn {
        Ok(()) => output::persist(&tmp, path).map_err(io_err),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// A number rounded to 0.1 mm (or 1e-4 of whatever unit) for the HTML's JSON.
fn r4(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!((x * 1e4).round() / 1e4)
    } else {
        serde_json::Value::Null
    }
}

fn pose_json(p: &Pose) -> serde_json::Value {
    let pt = |q: [f64; 2]| serde_json::json!([r4(q[0]), r4(q[1])]);
    serde_json::json!({
        "links": p.links.iter().map(|l| serde_json::json!([r4(l[0][0]), r4(l[0][1]), r4(l[1][0]), r4(l[1][1])])).collect::<Vec<_>>(),
        "joints": p.joints.iter().map(|&j| pt(j)).collect::<Vec<_>>(),
        "wheels": p.wheels.iter().map(|w| serde_json::json!([r4(w.centre[0]), r4(w.centre[1]), r4(w.radius), r4(w.spoke[0]), r4(w.spoke[1])])).collect::<Vec<_>>(),
        "com": pt(p.com),
    })
}

/// The animation's data as the HTML page embeds it: `frames` (each `t`, `robot`, `ghost`), `interval`
/// (s per frame), `speed`, `view`, `support`, `trace`, and the `layout` ([`Layout`]) the player draws by.
pub fn animation_json(anim: &Animation) -> serde_json::Value {
    let frames: Vec<serde_json::Value> = anim
        .frames
        .iter()
        .map(|f| {
            serde_json::json!({
                "t": r4(f.t),
                "robot": pose_json(&f.robot),
                "ghost": f.ghost.as_ref().map(pose_json),
            })
        })
        .collect();
    let ((x0, x1), (y0, y1)) = anim.view;
    let support = anim.frames.first().map_or([0.0; 2], |f| f.robot.support);
    serde_json::json!({
        "title": anim.title,
        "interval": anim.frame_interval,
        "speed": anim.speed,
        "view": [r4(x0), r4(x1), r4(y0), r4(y1)],
        "support": [r4(support[0]), r4(support[1])],
        "trace": {
            "t": anim.trace_t.iter().map(|&t| r4(t)).collect::<Vec<_>>(),
            "signals": anim.trace.iter().map(|s| serde_json::json!({
                "label": s.label, "dashed": s.dashed,
                "y": s.y.iter().map(|&v| r4(v)).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        },
        "layout": serde_json::to_value(Layout::of(anim)).unwrap_or_default(),
        "frames": frames,
    })
}

/// Escapes text for HTML element content.
fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The player: draws frame k of the embedded data on the canvas, as [`write_gif`] draws it.
const PLAYER_JS: &str = include_str!("animate_player.js");

/// The animation as one self-contained HTML page: the data as JSON in a
/// `<script type="application/json" id="tiptoe-animation">` element, and a script that plays it in
/// real time on a canvas (play/pause, a time slider, and the keys space, ← and →). No external file,
/// font or network is used.
pub fn html_string(anim: &Animation) -> String {
    // `</` cannot appear in the JSON's strings unescaped inside a script element
    let data = animation_json(anim).to_string().replace("</", "<\\/");
    let (w, h) = anim.size;
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 12px; color: #222; }}
#controls {{ display: flex; align-items: center; gap: 10px; width: {w}px; margin-top: 6px; }}
#slider {{ flex: 1; }}
canvas {{ border: 1px solid #ccc; }}
</style>
</head>
<body>
<canvas id="view" width="{w}" height="{h}"></canvas>
<div id="controls"><button id="play">pause</button><input id="slider" type="range" min="0" max="{last}" value="0"><span id="clock"></span></div>
<p style="font-size: 12px; color: #666; width: {w}px">Made by tiptoe animate. Space plays or pauses, the arrow keys step one frame. Grey: the commanded pose (balanced); red: the centre of mass and its vertical.</p>
<script type="application/json" id="tiptoe-animation">{data}</script>
<script>
{js}
</script>
</body>
</html>
"#,
        title = html_escape(&anim.title),
        last = anim.frames.len().saturating_sub(1),
        js = PLAYER_JS,
    )
}

/// Writes [`html_string`] to `path`, whole or not at all.
pub fn write_html(anim: &Animation, path: &Path) -> Result<(), AnimationError> {
    output::write_atomic(path, html_string(anim).as_bytes()).map_err(|source| AnimationError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The formats [`write()`] picks from a file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `.gif`
    Gif,
    /// `.html` or `.htm`
    Html,
    /// `.svg`: animated by SMIL, no script
    Svg,
    /// `.png`: one still frame
    Png,
}

impl Format {
    /// The format of a file name, from its extension.
    pub fn of(path: &Path) -> Result<Format, AnimationError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("gif") => Ok(Format::Gif),
            Some("html") | Some("htm") => Ok(Format::Html),
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            _ => Err(AnimationError::Format {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// Writes the animation in the format of `path`'s extension; a `.png` is the frame nearest to `still`
/// (s of simulated time; default the first frame).
pub fn write(anim: &Animation, path: &Path, still: Option<f64>) -> Result<(), AnimationError> {
    match Format::of(path)? {
        Format::Gif => write_gif(anim, path),
        Format::Html => write_html(anim, path),
        Format::Svg => write_svg(anim, path),
        Format::Png => write_frame_png(
            anim,
            anim.frame_near(still.unwrap_or(f64::NEG_INFINITY)),
            path,
        ),
    }
}
