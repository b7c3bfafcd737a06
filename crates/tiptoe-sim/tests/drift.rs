//! IMU drift compensation (beyond the paper): the controller's estimate of a constant error in the q1
//! reading converges to it, and the constant q2 error of Fig 8 goes away.

use tiptoe_sim::scenario::ScenarioSet;
use tiptoe_sim::sim::{run, Outcome};

#[test]
fn drift_estimate_converges_and_removes_the_q2_error() {
    let dir = std::env::temp_dir().join(format!("tiptoe-drift-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/flywheel.toml");
    let text = format!(
        r#"
name = "drift"
model = "{models}"
[time]
start = -2.0
end = 6.0
[controller]
poles = "-1/Tc,-20,-20,-20"
zeros = "-20,-20"
imu_drift_rate = 1.0
[initial]
balanced = true
[servo]
mode = "sampled"
rate = 1000.0
[sensors]
q1_bias = 0.009
"#
    );
    let path = dir.join("drift.toml");
    std::fs::write(&path, text).unwrap();
    let set = ScenarioSet::load(&path).unwrap();
    let r = run(&set.variants[0], |_| {}).unwrap();
    assert_eq!(r.outcome, Outcome::Completed);
    let t = r.trajectory.t();
    let b = r.trajectory.col("q1_bias_estimate").unwrap();
    let q2 = r.trajectory.col("q2").unwrap();
    let last = t.len() - 1;
    // rate 1/s for 8 s: the estimate is within e^-8 ≈ 3e-4 of the bias, up to the closed loop's own
    // dynamics; 2% is a generous bound that still fails if the estimator's sign or scale is wrong
    assert!(
        (b[last] - 0.009).abs() < 0.02 * 0.009,
        "estimate {}",
        b[last]
    );
    // without compensation the error is 0.084 rad (Fig 8); with it, what is left is the residual bias
    // (≤ 2% of it) times the same ~9.3 rad/rad sensitivity: below 0.002 rad
    assert!(q2[last].abs() < 2e-3, "q2 error {}", q2[last]);
    let _ = std::fs::remove_dir_all(&dir);
}
