//! Film strips: the robot drawn at a few times, frames side by side, as the paper's Fig 5 and Fig 14
//! sketch it.
//!
//! Each frame is a [`Pose`] (links, joints, flywheels as a wheel with a spoke, the CoM in red) standing
//! on its own stretch of the ground, its time written under it. The frames' support points are equally
//! spaced and as close as they can be without two frames touching; the strip is a drawing to scale
//! ([`crate::plot::ScaleBar`]): one metre as long across as up, a scale bar instead of metre ticks (ticks
//! across a row of frames would read as travel), and a height that fits the robot.

use crate::plot::{Color, Figure, LineStyle, Panel, ScaleBar, Series};
use crate::pose::Pose;

/// Width of a strip (pixels) unless its frames need more.
pub const STRIP_WIDTH: u32 = 900;
/// Least width of one frame's slot (pixels): room for its time stamp.
pub const SLOT_MIN_PX: f64 = 96.0;
/// Height of the row of time stamps under the ground (pixels).
const STAMP_ROW_PX: f64 = 30.0;
/// Room to the right of the last frame for the scale bar's label (pixels).
const BAR_LABEL_PX: f64 = 60.0;
/// Height given to the figure's title, and the drawing's margins (top + bottom, left + right), as
/// [`crate::plot`] lays them out (pixels).
const TITLE_PX: f64 = 34.0;
const MARGIN_V_PX: f64 = 8.0;
const MARGIN_H_PX: f64 = 28.0;
/// Highest a strip may be (pixels): a strip of one tall robot is narrowed instead.
const MAX_HEIGHT: f64 = 520.0;

/// The robot's blue, as in the animations.
const ROBOT: Color = Color::Rgb(31, 90, 160);
/// The CoM's red.
const COM: Color = Color::Rgb(200, 30, 30);
/// The ground's brown.
const GROUND: Color = Color::Rgb(110, 85, 60);

/// The extent of one pose relative to its support point (m): left, right, bottom, top.
fn extent(p: &Pose) -> [f64; 4] {
    let mut e = [0.0f64; 4];
    for q in p.points() {
        let (x, y) = (q[0] - p.support[0], q[1] - p.support[1]);
        e = [e[0].min(x), e[1].max(x), e[2].min(y), e[3].max(y)];
    }
    e
}

/// The largest of 1, 2 and 5 times a power of ten that is at most `x` (x > 0).
pub fn nice_length(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&l| l <= x * (1.0 + 1e-9))
        .unwrap_or(p)
}

/// A length in metres as a scale bar's label: `1 m`, `0.5 m`, `20 cm` below 0.1 m.
fn length_label(l: f64) -> String {
    if l < 0.1 {
        format!("{} cm", tiptoe_core::fmt::g(l * 100.0))
    } else {
        format!("{} m", tiptoe_core::fmt::g(l))
    }
}

/// Time stamps with the decimals the set of times needs (at most 3): `t = 0.5 s`, `t = 1.05 s`.
fn stamps(times: &[f64]) -> Vec<String> {
    let d = (0..=3)
        .find(|&d| {
            times.iter().all(|t| {
                let x = t * 10f64.powi(d);
                (x - x.round()).abs() < 1e-6
            })
        })
        .unwrap_or(3) as usize;
    times.iter().map(|t| format!("t = {t:.d$} s")).collect()
}

/// The series drawing one pose moved `dx` to the right: its links, wheels and spokes as one curve,
/// its joints as dots, its CoM as a red dot.
fn pose_series(p: &Pose, dx: f64) -> [Series; 3] {
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut seg = |a: [f64; 2], b: [f64; 2]| {
        xs.extend([a[0] + dx, b[0] + dx, f64::NAN]);
        ys.extend([a[1], b[1], f64::NAN]);
    };
    for l in &p.links {
        seg(l[0], l[1]);
    }
    for w in &p.wheels {
        seg(w.centre, w.spoke);
    }
    for w in &p.wheels {
        for k in 0..=48 {
            let a = f64::from(k) * std::f64::consts::TAU / 48.0;
            xs.push(w.centre[0] + w.radius * a.cos() + dx);
            ys.push(w.centre[1] + w.radius * a.sin());
        }
        xs.push(f64::NAN);
        ys.push(f64::NAN);
    }
    let dots = |pts: &[[f64; 2]]| {
        let xs = pts.iter().flat_map(|q| [q[0] + dx, f64::NAN]).collect();
        let ys = pts.iter().flat_map(|q| [q[1], f64::NAN]).collect();
        (xs, ys)
    };
    let (jx, jy) = dots(&p.joints);
    let (cx, cy) = dots(&[p.com]);
    [
        Series::new("", xs, ys).with_color(ROBOT),
        Series::new("", jx, jy).with_color(ROBOT),
        Series::new("", cx, cy).with_color(COM),
    ]
}

/// The largest size (pixels, at [`crate::plot::BASE_DPI`]) a strip of `frames` frames may have,
/// whatever the robot: as wide as its slots need, and as tall as a strip may be.
pub fn largest_size(frames: usize) -> (u32, u32) {
    let n = frames.max(1) as f64;
    let width = f64::from(STRIP_WIDTH).max(n * SLOT_MIN_PX + MARGIN_H_PX + 160.0);
    let height = (MAX_HEIGHT + MARGIN_V_PX + TITLE_PX).ceil();
    (width.round() as u32, height as u32)
}

/// The film strip of `frames` (each a time in s and the robot's pose then), titled `title`.
pub fn film_strip(title: &str, frames: &[(f64, Pose)]) -> Figure {
    let times: Vec<f64> = frames.iter().map(|(t, _)| *t).collect();
    let labelled: Vec<(String, Pose)> = stamps(&times)
        .into_iter()
        .zip(frames.iter().map(|(_, p)| p.clone()))
        .collect();
    labelled_strip(title, &labelled)
}

/// The strip of `frames`, each a pose with the label written under it (a time, a configuration),
/// titled `title`: [`film_strip`] with labels of the caller's.
pub fn labelled_strip(title: &str, frames: &[(String, Pose)]) -> Figure {
    let n = frames.len().max(1);
    let ext: Vec<[f64; 4]> = frames.iter().map(|(_, p)| extent(p)).collect();
    let width = |e: &[f64; 4]| e[1] - e[0];
    let reach = ext
        .iter()
        .map(|e| width(e).max(e[3] - e[2]))
        .fold(0.1, f64::max);
    let gap = 0.12 * reach;
    // supports equally spaced, neighbours not touching
    let spacing = ext
        .windows(2)
        .map(|w| w[0][1] - w[1][0])
        .chain(ext.iter().map(width))
        .fold(0.0, f64::max)
        + gap;
    let (bottom, top) = ext
        .iter()
        .fold((0.0f64, 0.0f64), |(b, t), e| (b.min(e[2]), t.max(e[3])));
    let bar = nice_length(0.4 * reach);
    // pixels across: a slot per frame of at least SLOT_MIN_PX
    let fig_w = f64::from(STRIP_WIDTH).max(n as f64 * SLOT_MIN_PX + MARGIN_H_PX + 160.0);
    let plot_w = fig_w - MARGIN_H_PX;
    // The x range in metres depends on the scale (the time stamps and the bar's label are in
    // pixels): two rounds of fixed-point settle it to well under a pixel.
    let last = (n - 1) as f64 * spacing;
    let mut scale = plot_w / (last + spacing + bar);
    let mut x = (0.0, 0.0);
    for _ in 0..3 {
        let half_slot = 0.5 * SLOT_MIN_PX / scale;
        let left = ext.first().map_or(0.0, |e| e[0]).min(-half_slot) - 0.5 * gap;
        let right = last + ext.last().map_or(0.0, |e| e[1]).max(half_slot) + 0.5 * gap;
        x = (left, right + 0.5 * gap + bar + BAR_LABEL_PX / scale);
        scale = plot_w / (x.1 - x.0);
    }
    let y_of_support = frames.first().map_or(0.0, |(_, p)| p.support[1]);
    let stamp_row = STAMP_ROW_PX / scale;
    let y = (
        y_of_support + bottom.min(0.0) - stamp_row,
        y_of_support + top + 0.04 * reach + 6.0 / scale,
    );
    let mut plot_h = (y.1 - y.0) * scale;
    let mut fig_w = fig_w;
    if plot_h > MAX_HEIGHT {
        // a tall strip (one frame of a tall robot): narrower rather than taller
        fig_w = (plot_w * MAX_HEIGHT / plot_h + MARGIN_H_PX).max(300.0);
        plot_h = MAX_HEIGHT;
    }

    let mut panel = Panel::new("", "")
        .with_x_range(x.0, x.1)
        .with_y_range(y.0, y.1);
    // the ground, hatched below
    let ground_y = y_of_support;
    panel =
        panel.with_series(Series::new("", vec![x.0, x.1], vec![ground_y; 2]).with_color(GROUND));
    let hatch = 10.0 / scale;
    let (mut hx, mut hy) = (Vec::new(), Vec::new());
    let mut h = x.0 + hatch;
    while h < x.1 {
        hx.extend([h, h - 0.6 * hatch, f64::NAN]);
        hy.extend([ground_y, ground_y - 0.6 * hatch, f64::NAN]);
        h += hatch;
    }
    panel = panel.with_series(
        Series::new("", hx, hy)
            .with_color(Color::Rgb(170, 155, 140))
            .with_style(LineStyle::Solid),
    );
    for (k, (label, pose)) in frames.iter().enumerate() {
        let dx = k as f64 * spacing - pose.support[0];
        for s in pose_series(pose, dx) {
            panel = panel.with_series(s);
        }
        panel = panel.with_note(k as f64 * spacing, ground_y - 9.0 / scale, label.clone());
    }
    let bar_x = last
        + ext
            .last()
            .map_or(0.0, |e| e[1])
            .max(0.5 * SLOT_MIN_PX / scale)
        + gap;
    panel = panel.as_drawing(ScaleBar {
        x: bar_x,
        y: ground_y - 17.0 / scale,
        length: bar,
        label: length_label(bar),
    });
    let mut fig = Figure::new(title, vec![panel]);
    fig.width = fig_w.round() as u32;
    fig.height =
        (plot_h + MARGIN_V_PX + if title.is_empty() { 0.0 } else { TITLE_PX }).ceil() as u32;
    fig.height = fig.height.max(90 + TITLE_PX as u32);
    fig
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_bar_lengths_are_one_two_or_five() {
        assert_eq!(nice_length(0.6), 0.5);
        assert_eq!(nice_length(1.0), 1.0);
        assert_eq!(nice_length(0.32), 0.2);
        assert!((nice_length(0.09) - 0.05).abs() < 1e-15);
        assert_eq!(length_label(0.5), "0.5 m");
        assert_eq!(length_label(0.05), "5 cm");
    }

    #[test]
    fn stamps_use_the_decimals_the_times_need() {
        assert_eq!(
            stamps(&[0.0, 0.5, 1.05]),
            ["t = 0.00 s", "t = 0.50 s", "t = 1.05 s"]
        );
        assert_eq!(stamps(&[0.0, 1.0]), ["t = 0 s", "t = 1 s"]);
        assert_eq!(stamps(&[-1.0, -0.2]), ["t = -1.0 s", "t = -0.2 s"]);
    }
}
