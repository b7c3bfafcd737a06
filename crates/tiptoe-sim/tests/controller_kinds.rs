//! `[controller] kind`: a scenario swaps its controller by changing only `kind` and that kind's keys;
//! an unknown kind, a kind's keys under another kind, and the paper's controller without its poles are
//! errors naming the file and the key.

use std::path::PathBuf;
use tiptoe_sim::runner::run_set;
use tiptoe_sim::scenario::{ScenarioSet, ScenarioSource};
use tiptoe_sim::sim::Outcome;

/// A scenario "placed" in tests/fixtures, so that the model path resolves.
fn load(text: &str) -> Result<ScenarioSet, String> {
    let path = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/kinds.toml"
    ));
    ScenarioSource::from_text(&path, text)
        .and_then(|s| s.resolve(&[]))
        .map_err(|e| e.to_string())
}

/// Fig 12's step on the Table 1 double pendulum, 3 s, with `controller` as the [controller] table.
fn scenario(controller: &str) -> String {
    format!(
        r#"name = "kinds"
model = "../../../../models/double-pendulum.toml"
[time]
start = -1.0
end = 3.0
output_dt = 0.01
[controller]
{controller}
[initial]
balanced = true
[[command]]
coordinate = "y2"
initial = -1.5707963267948966
segments = [{{ type = "step", at = 0.0, to = 0.0 }}]
"#
    )
}

#[test]
fn the_controller_is_swapped_by_its_kind_alone() {
    let mut ends = Vec::new();
    for (kind, keys, signal) in [
        (
            "lqr",
            "lqr = { q_weights = [1.0, 1.0, 0.0, 0.0], r_weights = [100.0] }",
            "q1_eq",
        ),
        (
            "azad-2016",
            "azad-2016 = { poles = \"-7,-7,-7,-7\" }",
            "L_d",
        ),
        (
            "grizzle-2005",
            "grizzle-2005 = { poles = [-7.0, -7.0, -7.0] }",
            "y_out",
        ),
    ] {
        let set = load(&scenario(&format!("kind = \"{kind}\"\n{keys}")))
            .unwrap_or_else(|e| panic!("{kind}: {e}"));
        let run = run_set(&set, false).unwrap_or_else(|e| panic!("{kind}: {e}"));
        let r = &run.variants[0].result;
        assert_eq!(r.outcome, Outcome::Completed, "{kind}");
        let tr = &r.trajectory;
        assert!(
            tr.col(signal).is_some(),
            "{kind}: no column {signal} in {:?}",
            tr.columns
        );
        let q2 = tr.col("q2").unwrap();
        // each brings the step home, within 0.05 rad by 3 s, from -π/2
        let end = *q2.last().unwrap();
        assert!(end.abs() < 0.05, "{kind}: q2 = {end} at the end");
        ends.push(q2[150]);
    }
    // and they are different laws: their q2 half a second after the step differ
    assert!(
        (ends[0] - ends[1]).abs() > 1e-3 && (ends[1] - ends[2]).abs() > 1e-3,
        "{ends:?}"
    );
}

#[test]
fn kinds_and_their_keys_are_checked() {
    // an unknown kind lists the choices
    let e = load(&scenario("kind = \"pid\"\npoles = \"-1/Tc,-20,-20,-20\"")).unwrap_err();
    for needle in [
        "kinds.toml",
        "pid",
        "featherstone-2017",
        "lqr",
        "azad-2016",
        "grizzle-2005",
    ] {
        assert!(e.contains(needle), "{e:?} lacks {needle:?}");
    }
    // a kind's keys under another kind
    let e = load(&scenario(
        "poles = \"-1/Tc,-20,-20,-20\"\nlqr = { r_weights = [1.0] }",
    ))
    .unwrap_err();
    assert!(
        e.contains("controller.lqr") && e.contains("featherstone-2017"),
        "{e}"
    );
    // an unknown key of a kind names it
    let e = load(&scenario("kind = \"lqr\"\nlqr = { r_weight = [1.0] }")).unwrap_err();
    assert!(e.contains("r_weight"), "{e}");
    // the paper's controller needs its poles; the rivals do not
    let e = load(&scenario("zeros = \"-20,-20\"")).unwrap_err();
    assert!(e.contains("controller.poles"), "{e}");
    assert!(load(&scenario("kind = \"azad-2016\"")).is_ok());
}
