//! Animations: frame count and size follow the run's duration, the speed and the fps; the GIF decodes
//! to those frames; the HTML page parses, embeds those frames, and loads nothing from outside; the SVG
//! is well-formed XML with one group per frame, each shown in turn for its interval, and refers to
//! nothing outside.

use std::path::PathBuf;
use tiptoe_core::Model;
use tiptoe_sim::animate::{
    html_string, svg_string, write_gif, write_svg, Animation, AnimationSettings,
};
use tiptoe_sim::pose::MotionSchedule;
use tiptoe_sim::scenario::ControllerSpec;
use tiptoe_sim::trajectory::Trajectory;

fn flywheel() -> Model {
    Model::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/flywheel.toml"
    ))
    .unwrap()
}

/// A made-up run of the flywheel from t = -0.5 to 1.5 s (2 s): the wheel turning at 1 rad/s, the stick
/// swaying, the command a ramp.
fn run() -> Trajectory {
    let mut traj = Trajectory::new(["t", "q1", "q2", "y2c", "y2"].map(String::from).to_vec());
    for k in 0..=1000 {
        let t = -0.5 + f64::from(k) * 0.002;
        traj.push(&[t, 0.05 * (3.0 * t).sin(), t + 0.5, t + 0.5, t + 0.5]);
    }
    traj
}

fn schedule(model: &Model) -> MotionSchedule {
    let c: ControllerSpec = toml::from_str(r#"poles = "-1/Tc,-20,-20,-20""#).unwrap();
    MotionSchedule::of(model, &c).unwrap()
}

fn animation(fps: f64, speed: f64) -> Animation {
    let model = flywheel();
    let settings = AnimationSettings {
        fps,
        speed,
        width: 240,
        height: 180,
    };
    Animation::new(&model, &run(), &schedule(&model), "test", &settings).unwrap()
}

#[test]
fn frame_count_follows_duration_speed_and_fps() {
    // 2 s at 25 fps in real time: a frame every 40 ms, both ends included
    let a = animation(25.0, 1.0);
    assert_eq!(a.frames.len(), 51);
    assert!((a.frame_interval - 0.04).abs() < 1e-12);
    assert!((a.frames[50].t - 1.5).abs() < 1e-9);
    // twice as fast: half the frames; slow motion: four times as many
    assert_eq!(animation(25.0, 2.0).frames.len(), 26);
    assert_eq!(animation(25.0, 0.25).frames.len(), 201);
    // 30 fps is 3.33 cs per frame: a GIF can only show 3 cs, so 33.3 fps, and real time still holds
    let a = animation(30.0, 1.0);
    assert!((a.frame_interval - 0.03).abs() < 1e-12);
    assert_eq!(a.frames.len(), 67);
    for (k, f) in a.frames.iter().enumerate() {
        assert!((f.t - (-0.5 + k as f64 * 0.03)).abs() < 1e-9);
    }
    // the frames show the trajectory: q2 = t + 0.5 turns the spoke, the ghost is the balanced command
    let a = animation(25.0, 1.0);
    let f = &a.frames[25]; // t = 0.5 s
    let w = f.robot.wheels[0];
    let angle = (w.spoke[1] - w.centre[1]).atan2(w.spoke[0] - w.centre[0]);
    let q1 = 0.05 * 1.5f64.sin();
    // the spoke points along the wheel's y axis: at q1 + q2 from vertical
    let expected = std::f64::consts::FRAC_PI_2 + q1 + 1.0;
    assert!((angle - expected).abs() < 1e-6, "{angle} vs {expected}");
    let ghost = f.ghost.as_ref().unwrap();
    assert!(
        ghost.com[0].abs() < 1e-9,
        "the ghost is balanced: c_x = {}",
        ghost.com[0]
    );
}

#[test]
fn bad_settings_name_the_setting() {
    let model = flywheel();
    for (s, key) in [
        (
            AnimationSettings {
                fps: 0.0,
                ..Default::default()
            },
            "fps",
        ),
        (
            AnimationSettings {
                fps: 500.0,
                ..Default::default()
            },
            "fps",
        ),
        (
            AnimationSettings {
                speed: -1.0,
                ..Default::default()
            },
            "speed",
        ),
        (
            AnimationSettings {
                width: 10,
                ..Default::default()
            },
            "width",
        ),
    ] {
        let e = Animation::new(&model, &run(), &schedule(&model), "x", &s).unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
    }
    let mut short = Trajectory::new(["t", "q1"].map(String::from).to_vec());
    short.push(&[0.0, 0.0]);
    short.push(&[1.0, 0.0]);
    let e =
        Animation::new(&model, &short, &schedule(&model), "x", &Default::default()).unwrap_err();
    assert!(e.to_string().contains("q2"), "{e}");
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tiptoe-animate-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_gif_decodes_to_the_frames_at_their_rate() {
    let a = animation(25.0, 2.0);
    let dir = scratch("gif");
    let path = dir.join("run.gif");
    write_gif(&a, &path).unwrap();
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(&path).unwrap())
        .unwrap();
    assert_eq!((decoder.width(), decoder.height()), (240, 180));
    let (mut frames, mut centiseconds) = (0usize, 0u32);
    let mut first: Option<Vec<u8>> = None;
    let mut changed = false;
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((frame.width, frame.height), (240, 180));
        assert_eq!(
            frame.delay, 4,
            "25 fps is 4 hundredths of a second per frame"
        );
        frames += 1;
        centiseconds += u32::from(frame.delay);
        match &first {
            None => first = Some(frame.buffer.to_vec()),
            Some(f) => changed |= f != &frame.buffer.to_vec(),
        }
    }
    assert_eq!(frames, a.frames.len());
    assert_eq!(frames, 26);
    // 2 s of run at twice real time play in about 1 s (one frame's worth at the end)
    let playing = f64::from(centiseconds) / 100.0;
    assert!((playing - 2.0 / 2.0).abs() <= 0.04 + 1e-9, "{playing}");
    assert!(changed, "the robot moves between frames");
    // only the file itself: the temporary name is gone
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["run.gif"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_html_page_parses_embeds_every_frame_and_loads_nothing() {
    let a = animation(25.0, 1.0);
    let html = html_string(&a);
    assert!(html.starts_with("<!DOCTYPE html>"));
    // every element we open is closed, in order
    let mut stack: Vec<String> = Vec::new();
    let mut rest = html.as_str();
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let end = rest.find('>').expect("a tag is closed");
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with('!') {
            continue;
        }
        let name: String = tag
            .trim_start_matches('/')
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect();
        if ["meta", "input", "br"].contains(&name.as_str()) {
            continue;
        }
        if tag.starts_with('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.as_str()),
                "closing </{name}>"
            );
        } else {
            if name == "script" {
                // a script's text is not markup: skip to its end
                let close = rest.find("</script>").expect("the script ends");
                rest = &rest[close..];
            }
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
    // the frames, as JSON in their script element
    let open = r#"<script type="application/json" id="tiptoe-animation">"#;
    let start = html.find(open).unwrap() + open.len();
    let len = html[start..].find("</script>").unwrap();
    let data: serde_json::Value = serde_json::from_str(&html[start..start + len]).unwrap();
    let frames = data["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 51);
    assert_eq!(data["interval"], 0.04);
    assert_eq!(frames[10]["t"], -0.1);
    assert_eq!(frames[0]["robot"]["wheels"].as_array().unwrap().len(), 1);
    assert!(frames[0]["ghost"].is_object());
    assert_eq!(data["trace"]["signals"].as_array().unwrap().len(), 3);
    // self-contained: nothing fetched
    for needle in ["src=", "href=", "http:", "https:", "@import", "url("] {
        assert!(!html.contains(needle), "the page refers to {needle}");
    }
}

/// An element of a parsed XML document: its name, attributes and children (text is dropped).
#[derive(Debug)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Element>,
}

impl Element {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// A small checking XML parser, enough for what tiptoe writes: a declaration, elements with quoted
/// attributes, text with the five predefined entities. Panics, saying where, on anything not
/// well-formed: an unclosed or misnested tag, an unquoted or repeated attribute, a bare `<` or `&`.
fn parse_xml(doc: &str) -> Element {
    let mut rest = doc.trim_start();
    if let Some(r) = rest.strip_prefix("<?xml") {
        rest = &r[r.find("?>").expect("the declaration ends") + 2..];
    }
    let mut stack: Vec<Element> = vec![Element {
        name: String::new(),
        attrs: vec![],
        children: vec![],
    }];
    let text_ok = |t: &str| {
        let mut s = t;
        while let Some(i) = s.find('&') {
            s = &s[i..];
            let end = s.find(';').expect("an entity ends with ;");
            assert!(
                ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"].contains(&&s[..=end]),
                "unknown entity {}",
                &s[..=end]
            );
            s = &s[end + 1..];
        }
    };
    loop {
        let i = rest.find('<').unwrap_or(rest.len());
        text_ok(&rest[..i]);
        rest = &rest[i..];
        if rest.is_empty() {
            break;
        }
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->").expect("a comment ends") + 3..];
            continue;
        }
        if let Some(r) = rest.strip_prefix("</") {
            let end = r.find('>').expect("a closing tag ends");
            let name = r[..end].trim();
            let done = stack.pop().expect("an element is open");
            assert_eq!(done.name, name, "</{name}> closes <{}>", done.name);
            stack
                .last_mut()
                .expect("the document has a root")
                .children
                .push(done);
            rest = &r[end + 1..];
            continue;
        }
        let r = &rest[1..];
        let name_len = r
            .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
            .expect("a tag ends");
        let name = &r[..name_len];
        assert!(
            !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-'),
            "bad element name {name:?}"
        );
        let mut a = &r[name_len..];
        let mut attrs: Vec<(String, String)> = Vec::new();
        let self_closing;
        loop {
            a = a.trim_start();
            if let Some(x) = a.strip_prefix("/>") {
                (self_closing, a) = (true, x);
                break;
            }
            if let Some(x) = a.strip_prefix('>') {
                (self_closing, a) = (false, x);
                break;
            }
            let eq = a.find('=').expect("an attribute has a value");
            let key = a[..eq].trim().to_string();
            assert!(
                key.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == ':'),
                "<{name}>: bad attribute name {key:?}"
            );
            let v = a[eq + 1..].trim_start();
            let v = v.strip_prefix('"').expect("attribute values are quoted");
            let close = v.find('"').expect("an attribute value ends");
            let value = &v[..close];
            assert!(!value.contains('<'), "<{name} {key}>: a bare < in a value");
            text_ok(value);
            assert!(
                attrs.iter().all(|(k, _)| *k != key),
                "<{name}>: {key} twice"
            );
            attrs.push((key, value.to_string()));
            a = &v[close + 1..];
        }
        rest = a;
        let el = Element {
            name: name.to_string(),
            attrs,
            children: vec![],
        };
        if self_closing {
            stack.last_mut().unwrap().children.push(el);
        } else {
            stack.push(el);
        }
    }
    assert_eq!(stack.len(), 1, "unclosed: <{}>", stack.last().unwrap().name);
    let mut doc = stack.pop().unwrap();
    assert_eq!(doc.children.len(), 1, "one root element");
    doc.children.pop().unwrap()
}

#[test]
fn the_xml_checker_finds_what_is_not_well_formed() {
    let ok = parse_xml(r#"<?xml version="1.0"?><a x="1"><b/>t &amp; u<c y="2"></c></a>"#);
    assert_eq!(ok.children.len(), 2);
    for bad in [
        "<a><b></a></b>",
        "<a>",
        r#"<a x=1></a>"#,
        r#"<a x="1" x="2"></a>"#,
        "<a>&nbsp;</a>",
        "<a></a><b></b>",
    ] {
        let caught = std::panic::catch_unwind(|| parse_xml(bad));
        assert!(caught.is_err(), "{bad} passed");
    }
}

/// All elements of a tree, depth first.
fn walk<'a>(e: &'a Element, out: &mut Vec<&'a Element>) {
    out.push(e);
    for c in &e.children {
        walk(c, out);
    }
}

#[test]
fn the_svg_parses_has_a_group_per_frame_shown_in_turn_and_refers_to_nothing() {
    // 2 s at 25 fps and speed 2 in real time: 26 frames of 40 ms, a loop of 1.04 s
    let a = animation(25.0, 2.0);
    let text = svg_string(&a);
    let svg = parse_xml(&text);
    assert_eq!(svg.name, "svg");
    assert_eq!(svg.attr("xmlns"), Some("http://www.w3.org/2000/svg"));
    assert_eq!(
        (svg.attr("width"), svg.attr("height")),
        (Some("240"), Some("180"))
    );
    assert_eq!(svg.attr("viewBox"), Some("0 0 240 180"));
    // the frames: a group each, whose first child animates its visibility over its 40 ms of the loop
    let frames: Vec<&Element> = svg
        .children
        .iter()
        .filter(|e| e.name == "g" && e.attr("visibility").is_some())
        .collect();
    let n = 26;
    assert_eq!(frames.len(), n);
    assert_eq!(a.frames.len(), n);
    let mut shown_from = Vec::new();
    for (k, g) in frames.iter().enumerate() {
        // only the first is visible without animation (a still viewer shows it)
        assert_eq!(
            g.attr("visibility"),
            Some(if k == 0 { "visible" } else { "hidden" })
        );
        let anim = &g.children[0];
        assert_eq!(anim.name, "animate");
        assert_eq!(anim.attr("attributeName"), Some("visibility"));
        assert_eq!(anim.attr("calcMode"), Some("discrete"));
        assert_eq!(anim.attr("repeatCount"), Some("indefinite"));
        assert_eq!(anim.attr("dur"), Some("1.04s"));
        let values: Vec<&str> = anim.attr("values").unwrap().split(';').collect();
        let times: Vec<f64> = anim
            .attr("keyTimes")
            .unwrap()
            .split(';')
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(values.len(), times.len());
        assert_eq!(times[0], 0.0);
        // the interval in which this frame is visible, as fractions of the loop
        let on = values.iter().position(|v| *v == "visible").unwrap();
        let start = times[on];
        let end = times.get(on + 1).copied().unwrap_or(1.0);
        assert!(
            (start - k as f64 / n as f64).abs() < 1e-6,
            "frame {k}: {start}"
        );
        assert!(
            (end - (k + 1) as f64 / n as f64).abs() < 1e-6,
            "frame {k}: {end}"
        );
        shown_from.push(start);
        // and its time stamp
        let mut all = Vec::new();
        walk(g, &mut all);
        assert!(
            all.iter().any(|e| e.name == "text"),
            "frame {k} has its clock"
        );
        assert!(
            all.iter().any(|e| e.name == "circle"),
            "frame {k} has its wheel"
        );
    }
    // one frame at a time, each after the last, covering the loop
    assert!(shown_from.windows(2).all(|w| w[1] > w[0]));
    assert!(text.contains(&format!(">t = {:.2} s<", a.frames[13].t)));
    // the cursor and the trace's clip: one value per frame, moving right
    let mut all = Vec::new();
    walk(&svg, &mut all);
    let moving: Vec<&&Element> = all
        .iter()
        .filter(|e| e.name == "animate" || e.name == "animateTransform")
        .filter(|e| e.attr("attributeName") != Some("visibility"))
        .collect();
    assert_eq!(moving.len(), 2, "the clip and the cursor");
    for m in moving {
        let v: Vec<f64> = m
            .attr("values")
            .unwrap()
            .split(';')
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(v.len(), n);
        assert!(v.windows(2).all(|w| w[1] >= w[0]) && v[n - 1] > v[0]);
        assert_eq!(m.attr("dur"), Some("1.04s"));
    }
    // self-contained: no script, no reference but to its own clip path
    assert!(all.iter().all(|e| e.name != "script" && e.name != "image"));
    for e in &all {
        for (k, v) in &e.attrs {
            assert!(!k.ends_with("href"), "<{}> {k}={v}", e.name);
            if v.contains("url(") {
                assert_eq!(v, "url(#past)", "<{}> {k}", e.name);
            }
        }
    }
    for needle in ["http:", "https:", "@import", "file:"] {
        assert!(
            !text
                .replace("http://www.w3.org/2000/svg", "")
                .contains(needle),
            "the SVG refers to {needle}"
        );
    }
}

#[test]
fn the_svg_frames_follow_speed_and_fps_and_it_is_written_whole() {
    for (fps, speed, frames, dur) in [
        (25.0, 1.0, 51, "2.04s"),
        (10.0, 1.0, 21, "2.10s"),
        (25.0, 0.25, 201, "8.04s"),
    ] {
        let a = animation(fps, speed);
        let svg = parse_xml(&svg_string(&a));
        let groups: Vec<&Element> = svg
            .children
            .iter()
            .filter(|e| e.name == "g" && e.attr("visibility").is_some())
            .collect();
        // ⌊T / (speed · Δ)⌋ + 1 frames for T = 2 s, each Δ = 1/fps long
        assert_eq!(groups.len(), frames, "{fps} fps, speed {speed}");
        assert_eq!(groups[1].children[0].attr("dur"), Some(dur));
    }
    let a = animation(10.0, 1.0);
    let dir = scratch("svg");
    let path = dir.join("run.svg");
    write_svg(&a, &path).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), svg_string(&a));
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["run.svg"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
