//! Where an animation's parts sit on its canvas, in pixels with y down: the title band, the robot's
//! panel (one scale for x and y, the view centred in it), and the trace's plot box with its value range
//! and ticks. The GIF ([`super::write_gif`]), the SVG ([`super::svg_string`]) and the HTML player (from
//! the `layout` of [`super::animation_json`]) all place their drawing by this one layout.

use serde::Serialize;

use super::{Animation, TRACE_FRACTION};

/// Height of the title band (px).
pub const TITLE_HEIGHT: f64 = 26.0;

/// A tick of the trace's axes: its value and its label.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tick {
    /// Value (s on the time axis, the signals' units on the other).
    pub v: f64,
    /// Label, with the decimals the step needs and no `-0`.
    pub text: String,
}

/// The trace's plot box (px) and what it spans.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TraceBox {
    /// Left edge (px): room for the value labels.
    pub left: f64,
    /// Right edge (px).
    pub right: f64,
    /// Top edge (px).
    pub top: f64,
    /// Bottom edge (px): room below for the time labels.
    pub bottom: f64,
    /// Time span (s): the whole run.
    pub t: (f64, f64),
    /// Value span: the signals' range, padded by 8 % each side.
    pub y: (f64, f64),
    /// Ticks on the time axis (at most about 8).
    pub t_ticks: Vec<Tick>,
    /// Ticks on the value axis (at most about 4).
    pub y_ticks: Vec<Tick>,
}

/// The canvas of an animation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Layout {
    /// Width (px).
    pub width: f64,
    /// Height (px).
    pub height: f64,
    /// Height of the title band at the top (px).
    pub title_h: f64,
    /// Top of the robot's panel (px), just under the title.
    pub robot_top: f64,
    /// Height of the robot's panel (px), down to the trace.
    pub robot_h: f64,
    /// Pixels per metre, the same along x and y.
    pub scale: f64,
    /// The world point (m) at the centre of the robot's panel.
    pub centre: [f64; 2],
    /// Radius of a joint's dot (px).
    pub joint_r: f64,
    /// The trace beneath the robot.
    pub trace: TraceBox,
}

impl Layout {
    /// The layout of `anim` at its size.
    pub fn of(anim: &Animation) -> Layout {
        let (w, h) = (f64::from(anim.size.0), f64::from(anim.size.1));
        let trace_h = (h * TRACE_FRACTION).floor();
        let robot_top = TITLE_HEIGHT;
        let robot_h = h - trace_h - TITLE_HEIGHT;
        let ((x0, x1), (y0, y1)) = anim.view;
        let scale = (w / (x1 - x0)).min(robot_h / (y1 - y0));
        let tt = &anim.trace_t;
        let t = (tt[0], tt[tt.len() - 1]);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in anim
            .trace
            .iter()
            .flat_map(|s| &s.y)
            .filter(|v| v.is_finite())
        {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
            (lo, hi) = (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0);
        }
        let pad = 0.08 * (hi - lo);
        let y = (lo - pad, hi + pad);
        Layout {
            width: w,
            height: h,
            title_h: TITLE_HEIGHT,
            robot_top,
            robot_h,
            scale,
            centre: [0.5 * (x0 + x1), 0.5 * (y0 + y1)],
            joint_r: (0.012 * scale).round().clamp(3.0, 8.0),
            trace: TraceBox {
                left: 52.0,
                right: w - 16.0,
                top: h - trace_h + 4.0,
                bottom: h - 22.0,
                t,
                y,
                t_ticks: ticks(t, 8),
                y_ticks: ticks(y, 4),
            },
        }
    }

    /// A world point (m) on the canvas (px).
    pub fn px(&self, p: [f64; 2]) -> [f64; 2] {
        [
            0.5 * self.width + (p[0] - self.centre[0]) * self.scale,
            self.robot_top + 0.5 * self.robot_h - (p[1] - self.centre[1]) * self.scale,
        ]
    }

    /// A point of the trace, time `t` (s) and value `v`, on the canvas (px).
    pub fn trace_px(&self, t: f64, v: f64) -> [f64; 2] {
        let b = &self.trace;
        [
            b.left + (t - b.t.0) / (b.t.1 - b.t.0) * (b.right - b.left),
            b.bottom - (v - b.y.0) / (b.y.1 - b.y.0) * (b.bottom - b.top),
        ]
    }
}

/// Ticks over `range`, at most about `n`, spaced as the plots space theirs.
fn ticks(range: (f64, f64), n: usize) -> Vec<Tick> {
    let step = crate::plot::tick_step(range, n);
    let first = (range.0 / step).ceil();
    (0..=4 * n)
        .map(|k| (first + k as f64) * step)
        .take_while(|&v| v <= range.1 + 1e-9 * step)
        .map(|v| Tick {
            v,
            text: crate::plot::tick_label(v, step),
        })
        .collect()
}
