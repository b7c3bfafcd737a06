//! The animation as one animated SVG file: no script, no external reference, played by the browser's
//! own SVG animation (SMIL), so it also plays where scripts are off (an `<img>`, a README).
//!
//! What does not move is drawn once: the title, the ground, the support point, the legend and the
//! trace's axes and curves. Each frame is a group holding what does: the commanded pose, the robot, the
//! CoM with its vertical and the time stamp. Frame k of N is visible from k·Δ to (k+1)·Δ of the loop of
//! N·Δ seconds and hidden otherwise (an `<animate attributeName="visibility" calcMode="discrete">`
//! with keyTimes k/N and (k+1)/N), Δ being [`Animation::frame_interval`], so the SVG keeps the GIF's
//! timing exactly. The trace's curves are revealed up to the frame's time by a clip rectangle, and the
//! cursor moves, each by one discrete animation with a value per frame. A viewer without SVG animation
//! shows the first frame.
//!
//! Coordinates are in pixels of the [`Layout`] the GIF and the HTML player use, to 0.1 px.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::RGBColor;

use super::layout::Layout;
use super::{
    Animation, AnimationError, COM_RED, GHOST_GREY, GROUND_BROWN, ROBOT_BLUE, TRACE_COLORS,
};
use crate::output;
use crate::pose::Pose;

/// A coordinate to 0.1 px, without a needless `.0` or `-0`.
fn n(x: f64) -> String {
    let r = (x * 10.0).round() / 10.0;
    let r = if r == 0.0 { 0.0 } else { r };
    if r.fract() == 0.0 {
        format!("{r:.0}")
    } else {
        format!("{r:.1}")
    }
}

/// A fraction of the loop (keyTimes) to 1e-7: frame boundaries 1/20000 apart stay distinct.
fn frac(x: f64) -> String {
    let s = format!("{x:.7}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// Escapes text for XML content and attribute values.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The animation as an SVG document (see the module docs).
pub fn svg_string(anim: &Animation) -> String {
    let l = Layout::of(anim);
    let frames = anim.frames.len();
    // the loop's length in whole centiseconds, as the GIF counts it
    let cs = (anim.frame_interval * 100.0).round() as u64;
    let total = frames as u64 * cs;
    let dur = format!("{}.{:02}s", total / 100, total % 100);
    let mut s = String::with_capacity(2048 + 700 * frames);
    let (w, h) = (n(l.width), n(l.height));
    let _ = write!(
        s,
        r##"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Verdana, sans-serif">
<title>{title}</title>
<desc>Made by tiptoe animate: {frames} frames, {interval} s each ({fps:.1} fps), {speed} simulated s per s of playback, a loop of {dur}. Grey: the commanded pose (balanced); red: the centre of mass and its vertical.</desc>
<style>
.robot {{ stroke: {blue}; stroke-width: 4; stroke-linecap: round; fill: none; }}
.ghost {{ stroke: {grey}; stroke-width: 3; stroke-linecap: round; fill: none; }}
.robot-joint {{ fill: {blue}; }}
.ghost-joint {{ fill: {grey}; }}
.com-line {{ stroke: {red}; stroke-width: 1; stroke-dasharray: 5 4; }}
.com {{ fill: #fff; stroke: {red}; stroke-width: 2; }}
.com-dot {{ fill: {red}; }}
.clock {{ font-size: 16px; fill: #222; }}
.tick {{ font-size: 11px; fill: #222; }}
</style>
<rect width="{w}" height="{h}" fill="#fff"/>
<text x="{cx}" y="18" text-anchor="middle" font-size="15" fill="#222">{title}</text>
"##,
        title = xml_escape(&anim.title),
        interval = anim.frame_interval,
        fps = anim.fps(),
        speed = anim.speed,
        blue = hex(ROBOT_BLUE),
        grey = hex(GHOST_GREY),
        red = hex(COM_RED),
        cx = n(0.5 * l.width),
    );
    ground(&mut s, anim, &l);
    trace(&mut s, anim, &l, &dur);
    if anim.frames.iter().any(|f| f.ghost.is_some()) {
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" text-anchor="end" font-size="12" fill="#5a5a5a">grey: commanded pose, red: CoM</text>"##,
            n(l.width - 10.0),
            n(l.robot_top + 18.0)
        );
    }
    let ground_y = l.px(anim.frames[0].robot.support)[1];
    for (k, f) in anim.frames.iter().enumerate() {
        s.push_str(if k == 0 {
            r#"<g visibility="visible">"#
        } else {
            r#"<g visibility="hidden">"#
        });
        if frames > 1 {
            let (a, b) = (k as f64 / frames as f64, (k + 1) as f64 / frames as f64);
            let (values, times) = match k {
                0 => ("visible;hidden".to_string(), format!("0;{}", frac(b))),
                _ if k + 1 == frames => ("hidden;visible".to_string(), format!("0;{}", frac(a))),
                _ => (
                    "hidden;visible;hidden".to_string(),
                    format!("0;{};{}", frac(a), frac(b)),
                ),
            };
            let _ = write!(
                s,
                r#"<animate attributeName="visibility" values="{values}" keyTimes="{times}" dur="{dur}" calcMode="discrete" repeatCount="indefinite"/>"#
            );
        }
        s.push('\n');
        if let Some(g) = &f.ghost {
            pose(&mut s, g, &l, "ghost");
        }
        pose(&mut s, &f.robot, &l, "robot");
        let c = l.px(f.robot.com);
        let _ = writeln!(
            s,
            r#"<line class="com-line" x1="{x}" y1="{y}" x2="{x}" y2="{gy}"/><circle class="com" cx="{x}" cy="{y}" r="6"/><circle class="com-dot" cx="{x}" cy="{y}" r="2"/>"#,
            x = n(c[0]),
            y = n(c[1]),
            gy = n(ground_y),
        );
        let _ = writeln!(
            s,
            r#"<text class="clock" x="10" y="{}">t = {:.2} s</text></g>"#,
            n(l.robot_top + 20.0),
            f.t
        );
    }
    s.push_str("</svg>\n");
    s
}

/// The ground through the support point, hatched below, and the support point's triangle.
fn ground(s: &mut String, anim: &Animation, l: &Layout) {
    let sp = l.px(anim.frames[0].robot.support);
    let brown = hex(GROUND_BROWN);
    let mut hatch = String::new();
    let mut x = 0.0;
    while x < l.width {
        let _ = write!(hatch, "M{} {}l-7 7", n(x), n(sp[1]));
        x += 12.0;
    }
    let _ = writeln!(
        s,
        r#"<path d="M0 {y}H{w}" stroke="{brown}" stroke-width="2"/><path d="{hatch}" stroke="{brown}" stroke-width="1" stroke-opacity="0.6"/><path d="M{x} {y}l-6 10h12z" fill="{brown}"/>"#,
        y = n(sp[1]),
        w = n(l.width),
        x = n(sp[0]),
    );
}

/// The trace's axes, its curves revealed up to the frame's time, the legend and the moving cursor.
fn trace(s: &mut String, anim: &Animation, l: &Layout, dur: &str) {
    let b = &l.trace;
    // grid and ticks
    let mut grid = String::new();
    for t in &b.t_ticks {
        let x = l.trace_px(t.v, b.y.0)[0];
        let _ = write!(grid, "M{} {}V{}", n(x), n(b.top), n(b.bottom));
        let _ = writeln!(
            s,
            r#"<text class="tick" x="{}" y="{}" text-anchor="middle">{}</text>"#,
            n(x),
            n(b.bottom + 13.0),
            xml_escape(&t.text)
        );
    }
    for t in &b.y_ticks {
        let y = l.trace_px(b.t.0, t.v)[1];
        let _ = write!(grid, "M{} {}H{}", n(b.left), n(y), n(b.right));
        let _ = writeln!(
            s,
            r#"<text class="tick" x="{}" y="{}" text-anchor="end">{}</text>"#,
            n(b.left - 4.0),
            n(y + 4.0),
            xml_escape(&t.text)
        );
    }
    let _ = writeln!(
        s,
        r##"<path d="{grid}" stroke="#e6e6e6" stroke-width="1"/><rect x="{x}" y="{y}" width="{w}" height="{h}" fill="none" stroke="#000" stroke-width="1"/>"##,
        x = n(b.left),
        y = n(b.top),
        w = n(b.right - b.left),
        h = n(b.bottom - b.top),
    );
    // the past of each frame: a clip rectangle from the left edge to the frame's time
    let widths: Vec<String> = anim
        .frames
        .iter()
        .map(|f| n((l.trace_px(f.t, b.y.0)[0] - b.left).max(0.0)))
        .collect();
    let _ = writeln!(
        s,
        r#"<clipPath id="past"><rect x="{x}" y="0" width="{w0}" height="{h}"><animate attributeName="width" values="{values}" dur="{dur}" calcMode="discrete" repeatCount="indefinite"/></rect></clipPath>"#,
        x = n(b.left),
        w0 = widths[0],
        h = n(l.height),
        values = widths.join(";"),
    );
    s.push_str(
        r#"<g clip-path="url(#past)" fill="none" stroke-width="2" stroke-linejoin="round">"#,
    );
    s.push('\n');
    for (i, sig) in anim.trace.iter().enumerate() {
        let mut d = String::new();
        let mut pen = false;
        for (&t, &v) in anim.trace_t.iter().zip(&sig.y) {
            if !v.is_finite() {
                pen = false;
                continue;
            }
            let p = l.trace_px(t, v);
            let _ = write!(d, "{}{} {}", if pen { "L" } else { "M" }, n(p[0]), n(p[1]));
            pen = true;
        }
        let _ = writeln!(
            s,
            r#"<path d="{d}" stroke="{}"{}/>"#,
            hex(TRACE_COLORS[i % TRACE_COLORS.len()]),
            if sig.dashed {
                r#" stroke-dasharray="6 4""#
            } else {
                ""
            }
        );
    }
    s.push_str("</g>\n");
    // the legend, on a light box over the curves
    if !anim.trace.is_empty() {
        let chars = anim
            .trace
            .iter()
            .map(|t| t.label.chars().count())
            .max()
            .unwrap_or(0);
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#fff" fill-opacity="0.85" stroke="#a0a0a0"/>"##,
            n(b.left + 4.0),
            n(b.top + 4.0),
            n(34.0 + 7.0 * chars as f64),
            n(8.0 + 14.0 * anim.trace.len() as f64)
        );
    }
    for (i, sig) in anim.trace.iter().enumerate() {
        let y = b.top + 12.0 + 14.0 * i as f64;
        let _ = writeln!(
            s,
            r#"<path d="M{} {}h18" stroke="{}" stroke-width="2"{}/><text class="tick" x="{}" y="{}">{}</text>"#,
            n(b.left + 8.0),
            n(y),
            hex(TRACE_COLORS[i % TRACE_COLORS.len()]),
            if sig.dashed {
                r#" stroke-dasharray="6 4""#
            } else {
                ""
            },
            n(b.left + 30.0),
            n(y + 4.0),
            xml_escape(&sig.label)
        );
    }
    // the cursor at each frame's time: shifted from the left edge as far as the clip is wide
    let _ = writeln!(
        s,
        r##"<line x1="{x}" y1="{y0}" x2="{x}" y2="{y1}" stroke="#000" stroke-width="1"><animateTransform attributeName="transform" type="translate" values="{values}" dur="{dur}" calcMode="discrete" repeatCount="indefinite"/></line>"##,
        x = n(b.left),
        y0 = n(b.top),
        y1 = n(b.bottom),
        values = widths.join(";"),
    );
}

/// One pose: links and spokes as one path, the wheels' rims, the joints as dots.
fn pose(s: &mut String, p: &Pose, l: &Layout, class: &str) {
    let mut d = String::new();
    for seg in &p.links {
        let (a, b) = (l.px(seg[0]), l.px(seg[1]));
        let _ = write!(d, "M{} {}L{} {}", n(a[0]), n(a[1]), n(b[0]), n(b[1]));
    }
    for w in &p.wheels {
        let (a, b) = (l.px(w.centre), l.px(w.spoke));
        let _ = write!(d, "M{} {}L{} {}", n(a[0]), n(a[1]), n(b[0]), n(b[1]));
    }
    let _ = write!(s, r#"<g class="{class}"><path d="{d}"/>"#);
    for w in &p.wheels {
        let c = l.px(w.centre);
        let _ = write!(
            s,
            r#"<circle cx="{}" cy="{}" r="{}"/>"#,
            n(c[0]),
            n(c[1]),
            n(w.radius * l.scale)
        );
    }
    s.push_str("</g>");
    if !p.joints.is_empty() {
        let _ = write!(s, r#"<g class="{class}-joint">"#);
        for j in &p.joints {
            let c = l.px(*j);
            let _ = write!(
                s,
                r#"<circle cx="{}" cy="{}" r="{}"/>"#,
                n(c[0]),
                n(c[1]),
                n(l.joint_r)
            );
        }
        s.push_str("</g>");
    }
    s.push('\n');
}

/// Writes [`svg_string`] to `path`, whole or not at all.
pub fn write_svg(anim: &Animation, path: &Path) -> Result<(), AnimationError> {
    output::write_atomic(path, svg_string(anim).as_bytes()).map_err(|source| AnimationError::Io {
        path: path.to_path_buf(),
        source,
    })
}
