//! Scenario checks made before anything runs: names that become paths, names that collide on
//! disk, dangling references of plots and snapshots, conflicting keys, and the run-size limits.

use std::path::PathBuf;
use tiptoe_sim::limits::Limits;
use tiptoe_sim::scenario::{ScenarioSet, ScenarioSource};

/// A scenario "placed" in tests/fixtures, so that the model path resolves.
fn load(text: &str) -> Result<ScenarioSet, String> {
    let path = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/checks.toml"
    ));
    ScenarioSource::from_text(&path, text)
        .and_then(|s| s.resolve(&[]))
        .map_err(|e| e.to_string())
}

const BASE: &str = r#"name = "checks"
model = "../../../../models/flywheel.toml"
[time]
start = -0.5
end = 1.0
[controller]
poles = "-1/Tc,-20,-20,-20"
[initial]
balanced = true
"#;

fn with(extra: &str) -> String {
    format!("{BASE}{extra}")
}

fn err(text: &str) -> String {
    load(text).expect_err("should be refused")
}

fn assert_has(msg: &str, needles: &[&str]) {
    for n in needles {
        assert!(msg.contains(n), "{msg:?} lacks {n:?}");
    }
}

#[test]
fn the_base_scenario_loads() {
    let set = load(BASE).unwrap();
    assert_eq!(set.base.name, "checks");
}

#[test]
fn a_scenario_name_must_be_a_safe_single_path_component() {
    for (name, needle) in [
        ("../../x", "'/'"),
        ("/some/dir", "'/'"),
        ("", "empty"),
        (".", "start with"),
        ("..", "start with"),
        ("RESULTS.md", "tiptoe writes itself"),
    ] {
        let text = BASE.replacen("name = \"checks\"", &format!("name = {name:?}"), 1);
        let e = err(&text);
        assert_has(&e, &["checks.toml", "name: ", needle]);
    }
}

#[test]
fn names_that_collide_on_disk_are_refused_naming_both() {
    // variant labels that slug alike
    let e = err(&with(
        "[[variant]]\nlabel = \"Tc x1.0\"\n[[variant]]\nlabel = \"Tc x1-0\"\n",
    ));
    assert_has(
        &e,
        &["\"Tc x1.0\"", "\"Tc x1-0\"", "trajectory-tc-x1-0.csv"],
    );
    // the same label twice
    let e = err(&with(
        "[[variant]]\nlabel = \"a\"\n[[variant]]\nlabel = \"a\"\n",
    ));
    assert_has(&e, &["variant[1].label", "variant[0].label"]);
    // a label with no letter or digit
    let e = err(&with(
        "[[variant]]\nlabel = \"a\"\n[[variant]]\nlabel = \"!!\"\n",
    ));
    assert_has(&e, &["variant[1].label", "no letter or digit"]);
    let plot = |name: &str| {
        format!("[[plot]]\nname = \"{name}\"\n[[plot.panel]]\nseries = [{{ signal = \"q2\" }}]\n")
    };
    // two plots with one name
    let e = err(&with(&format!("{}{}", plot("p"), plot("p"))));
    assert_has(&e, &["plot[1].name", "plot[0].name", "p.png"]);
    // a film strip named like a plot
    let e = err(&with(&format!(
        "{}[[snapshots]]\nname = \"p\"\ntimes = [0.0]\n",
        plot("p")
    )));
    assert_has(&e, &["snapshots[0].name", "plot[0].name"]);
    // a plot name that is a path
    let e = err(&with(&plot("../p")));
    assert_has(&e, &["plot[0].name", "'/'"]);
    // two animations with one name, and an animation name that is a path
    let anim = |name: &str| format!("[[animation]]\nname = \"{name}\"\n");
    let e = err(&with(&format!("{}{}", anim("a"), anim("a"))));
    assert_has(&e, &["animation[1].name", "animation[0]", "a.gif"]);
    let e = err(&with(&anim("../a")));
    assert_has(&e, &["animation[0].name", "'/'"]);
    assert!(load(&with(&format!("{}{}", anim("a"), anim("b")))).is_ok());
    // an animation written as SVG may not share its name with a plot, which writes NAME.svg too;
    // as GIF and HTML only, it may
    let svg_anim = |name: &str| format!("{}formats = [\"gif\", \"svg\"]\n", anim(name));
    let e = err(&with(&format!("{}{}", plot("p"), svg_anim("p"))));
    assert_has(&e, &["animation[0].name", "plot[0].name", "p.svg"]);
    assert!(load(&with(&format!("{}{}", plot("p"), anim("p")))).is_ok());
    assert!(load(&with(&format!("{}{}", plot("p"), svg_anim("q")))).is_ok());
    // and a format tiptoe does not write is named
    let e = err(&with(&format!("{}formats = [\"mp4\"]\n", anim("a"))));
    assert_has(&e, &["animation[0].formats", "mp4", "svg"]);
}

#[test]
fn every_reference_of_plots_and_snapshots_is_checked() {
    let series = |s: &str| {
        with(&format!(
            "[[variant]]\nlabel = \"a\"\n[[variant]]\nlabel = \"b\"\n[[plot]]\nname = \"p\"\n[[plot.panel]]\nseries = [{s}]\n"
        ))
    };
    assert!(load(&series(
        "{ signal = \"q2\", style = \"dashed\", variant = \"b\", highlight = \"sat2\" }"
    ))
    .is_ok());
    let e = err(&series("{ signal = \"q9\" }"));
    assert_has(&e, &["series[0].signal", "\"q9\"", "q2"]);
    let e = err(&series("{ signal = \"q2\", style = \"dashdot\" }"));
    assert_has(&e, &["series[0].style", "\"dashdot\"", "dotted"]);
    let e = err(&series("{ signal = \"q2\", variant = \"c\" }"));
    assert_has(&e, &["series[0].variant", "\"c\"", "\"a\", \"b\""]);
    let e = err(&series("{ signal = \"q2\", highlight = \"sat9\" }"));
    assert_has(&e, &["series[0].highlight", "\"sat9\""]);
    let e = err(&with(
        "[[variant]]\nlabel = \"a\"\n[[snapshots]]\nname = \"s\"\ntimes = [0.0]\nvariant = \"zz\"\n",
    ));
    assert_has(&e, &["snapshots[0].variant", "\"zz\""]);
}

#[test]
fn conflicting_keys_are_refused_naming_both() {
    let e = err(&with(
        "[[actuator]]\njoint = 2\nmax_torque = 10.0\n[[actuator]]\njoint = 2\nmax_torque = 20.0\n",
    ));
    assert_has(&e, &["actuator[1].joint", "actuator[0]"]);
    let e = err(&with(
        "[controller_model]\nchange = [{ body = \"flywheel\", inertia = 0.2, radius_of_gyration = 0.5 }]\n",
    ));
    assert_has(&e, &["radius_of_gyration", "inertia", "give one"]);
}

#[test]
fn run_sizes_are_estimated_before_running_and_limited() {
    let set = load(BASE).unwrap();
    let e = tiptoe_sim::limits::estimate(&set.variants[0]);
    assert_eq!(e.rows, 751.0); // 1.5 s at 2 ms, both ends
    assert!(Limits::default().check_set(&set).is_ok());
    let fine = BASE.replacen("end = 1.0", "end = 1.0\noutput_dt = 1e-9", 1);
    let set = load(&fine).unwrap();
    let e = Limits::default().check_set(&set).unwrap_err().to_string();
    assert_has(
        &e,
        &["too large", "rows", "output_dt", "--allow-large", "TiB"],
    );
    assert!(Limits::none().check_set(&set).is_ok());
    let fast = with("[servo]\nmode = \"sampled\"\nrate = 1e9\n");
    let e = Limits::default()
        .check_set(&load(&fast).unwrap())
        .unwrap_err()
        .to_string();
    assert_has(&e, &["ticks", "servo.rate"]);
    let long = BASE.replacen("end = 1.0", "end = 1e5", 1);
    let e = Limits::default()
        .check_set(&load(&long).unwrap())
        .unwrap_err()
        .to_string();
    assert_has(&e, &["rows", "over 100000.5 s"]);
}
