//! Redefining y2 while the robot is about to move (beyond the paper): blending the old and the new
//! controllers over 0.25 s lowers the disturbance of Fig 14's redefinition when the final ramp follows
//! it closely.

use tiptoe_sim::scenario::ScenarioSet;
use tiptoe_sim::sim::{run, Outcome};

fn peak_error(label: &str, set: &ScenarioSet) -> f64 {
    let v = set
        .variants
        .iter()
        .find(|v| v.label == label)
        .expect("variant");
    let r = run(v, |_| {}).unwrap();
    assert_eq!(r.outcome, Outcome::Completed, "{label}");
    let t = r.trajectory.t();
    let (y, yc) = (
        r.trajectory.col("y2").unwrap(),
        r.trajectory.col("y2c").unwrap(),
    );
    (0..t.len())
        .filter(|&k| (9.75..=10.5).contains(&t[k]))
        .map(|k| (y[k] - yc[k]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn blended_redefinition_lowers_the_disturbance() {
    let set = ScenarioSet::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/fig14-triple-pendulum.toml"
    ))
    .unwrap();
    let abrupt = peak_error("final ramp at 10.0 s", &set);
    let blended = peak_error("final ramp at 10.0 s, blended", &set);
    // a claim about our remedy, not a tuned number: it must help by a clear margin (here 0.81 → 0.48 rad)
    assert!(
        blended < 0.75 * abrupt,
        "blended {blended} vs abrupt {abrupt}"
    );
}
