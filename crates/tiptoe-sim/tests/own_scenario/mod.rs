//! The scenario of the tests of a scenario's own `[[metric]]` tables (its reports and its sweep
//! columns), shared by those tests.

use std::path::PathBuf;

fn flywheel() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/flywheel.toml")
        .display()
        .to_string()
}

/// A 1.5 s step of the flywheel's q2 to 0.1 rad at t = 0.2 s, with two variants (fast and slow gains),
/// followed by `metrics`.
pub fn scenario(metrics: &str) -> String {
    format!(
        r#"name = "own-metrics"
model = "{}"
[time]
start = 0.0
end = 1.5
[controller]
poles = "-1/Tc,-20,-20,-20"
zeros = "-20,-20"
[initial]
balanced = true
[[command]]
coordinate = "y2"
segments = [{{ type = "step", at = 0.2, to = 0.1 }}]
[[variant]]
label = "fast"
[[variant]]
label = "slow"
set.controller = {{ poles = "-1/Tc,-8,-8,-8", zeros = "-8,-8" }}
{metrics}"#,
        flywheel()
    )
}
