//! Film strips: a drawing to scale (a scale bar, no metre ticks), the flywheel as a wheel with a spoke,
//! frames that do not touch and fill the width, a height that fits the robot.

use tiptoe_core::{Model, Workspace};
use tiptoe_sim::filmstrip::film_strip;
use tiptoe_sim::plot::{render_svg_string, Color};
use tiptoe_sim::pose::Pose;

fn flywheel() -> Model {
    let text = include_str!("../../../models/flywheel.toml");
    Model::from_toml_str(text, "flywheel.toml").unwrap()
}

/// Frames of the flywheel on its stick, leaning and with the wheel turned.
fn frames(model: &Model) -> Vec<(f64, Pose)> {
    let mut ws = Workspace::new(model);
    [
        (0.0, 0.0),
        (0.5, 0.15),
        (1.0, -0.2),
        (1.05, 0.3),
        (1.5, 0.25),
    ]
    .iter()
    .enumerate()
    .map(|(k, &(t, q1))| {
        let q2 = 0.7 * k as f64;
        (t, Pose::at(model, &mut ws, &[q1, q2]))
    })
    .collect()
}

/// Every finite point of the panel's series of colour `c`.
fn points_of(fig: &tiptoe_sim::plot::Figure, c: Color) -> Vec<(f64, f64)> {
    fig.panels[0]
        .series
        .iter()
        .filter(|s| s.color == Some(c))
        .flat_map(|s| s.x.iter().zip(&s.y).map(|(&x, &y)| (x, y)))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

#[test]
fn a_film_strip_is_a_drawing_to_scale_that_fits_its_robot() {
    let model = flywheel();
    let frames = frames(&model);
    let fig = film_strip("the flywheel", &frames);
    let panel = &fig.panels[0];
    let (x, y) = (panel.x_range.unwrap(), panel.y_range.unwrap());

    // a scale bar of a 1-2-5 length instead of ticks; each frame's time under it
    let bar = panel.drawing.as_ref().expect("a drawing with a scale bar");
    assert_eq!(bar.label, "0.5 m");
    assert_eq!(bar.length, 0.5);
    let stamps: Vec<&str> = panel.notes.iter().map(|n| n.text.as_str()).collect();
    assert_eq!(
        stamps,
        [
            "t = 0.00 s",
            "t = 0.50 s",
            "t = 1.00 s",
            "t = 1.05 s",
            "t = 1.50 s"
        ]
    );

    // the robot's points, frame by frame (each frame's nearest time stamp is its own)
    let robot = points_of(&fig, Color::Rgb(31, 90, 160));
    let frame_of = |px: f64| {
        (0..panel.notes.len())
            .min_by(|&a, &b| {
                (panel.notes[a].x - px)
                    .abs()
                    .total_cmp(&(panel.notes[b].x - px).abs())
            })
            .unwrap()
    };
    let mut spans = vec![(f64::INFINITY, f64::NEG_INFINITY); frames.len()];
    for &(px, _) in &robot {
        let k = frame_of(px);
        spans[k] = (spans[k].0.min(px), spans[k].1.max(px));
    }
    // neighbouring frames do not touch
    for w in spans.windows(2) {
        assert!(w[0].1 < w[1].0, "frames overlap: {w:?}");
    }

    // the flywheel as a wheel: a rim of radius 0.5 m about each frame's wheel centre, and a spoke
    for (k, (_, pose)) in frames.iter().enumerate() {
        let dx = panel.notes[k].x - pose.support[0];
        let c = pose.wheels[0].centre;
        let on_rim = robot
            .iter()
            .filter(|&&(px, py)| ((px - dx - c[0]).hypot(py - c[1]) - 0.5).abs() < 1e-9)
            .count();
        assert!(on_rim >= 40, "frame {k}: {on_rim} points on the rim");
        let spoke = pose.wheels[0].spoke;
        assert!(robot
            .iter()
            .any(|&(px, py)| (px - dx - spoke[0]).abs() < 1e-12 && (py - spoke[1]).abs() < 1e-12));
    }

    // the y range holds the robot and the row of time stamps, with little to spare: the robot (ground
    // to its highest point) takes most of the height
    let all = points_of(&fig, Color::Rgb(31, 90, 160));
    let top = all.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let bottom = all.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert!(bottom >= y.0 && top <= y.1);
    let fill = (top - 0.0) / (y.1 - y.0);
    assert!(fill > 0.75, "the robot fills {fill:.2} of the height");

    // no empty third: the frames (first one's left edge to the bar's label) span most of the width
    let used = (bar.x + bar.length - spans[0].0) / (x.1 - x.0);
    assert!(used > 0.85, "the frames use {used:.2} of the width");

    // to scale: a metre across as long as a metre up, within a pixel, in the plot area the figure
    // gives the drawing (the figure's width and height less the title and margins)
    let (w, h) = (
        f64::from(fig.width) - 28.0,
        f64::from(fig.height) - 34.0 - 8.0,
    );
    let (sx, sy) = (w / (x.1 - x.0), h / (y.1 - y.0));
    assert!(
        ((sx - sy) * (y.1 - y.0)).abs() < 1.5,
        "{sx:.1} px/m across, {sy:.1} up"
    );

    // drawn: its only texts are the title, the time stamps and the bar's label (no tick labels)
    let svg = render_svg_string(&fig).unwrap();
    let texts: Vec<String> = svg
        .split("<text")
        .skip(1)
        .map(|t| {
            let body = &t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()];
            body.trim().to_string()
        })
        .collect();
    let mut expected = vec!["the flywheel".to_string()];
    expected.extend(stamps.iter().map(|s| s.to_string()));
    expected.push("0.5 m".into());
    assert_eq!(texts, expected);
}
