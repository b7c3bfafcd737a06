//! `[[metric]]`: numbers of one's own measured on a run with the metric kinds of the paper's claims,
//! each against an optional bound of one's own, in metrics.json and the reports, and checked before
//! anything runs with errors that name the table and the key.

mod own_scenario;

use own_scenario::scenario;
use tiptoe_sim::metrics::{evaluate, Metric, RunInfo};
use tiptoe_sim::runner::{metrics_json, run_set, BoundCheck, SetRun};
use tiptoe_sim::scenario::{ScenarioSet, ScenarioSource};

fn load(text: &str) -> Result<ScenarioSet, String> {
    ScenarioSource::from_text("own.toml", text)
        .and_then(|s| s.resolve(&[]))
        .map_err(|e| e.to_string())
}

fn run(text: &str) -> SetRun {
    let set = load(text).unwrap_or_else(|e| panic!("{e}"));
    run_set(&set, false).unwrap_or_else(|e| panic!("{e}"))
}

const METRICS: &str = r#"
[[metric]]
name = "peak_q2"
metric = { kind = "peak-abs", signal = "q2", from = 0.2, to = 1.5 }
unit = "rad"
bound = [0.0, 0.05]

[[metric]]
name = "peak_q2_loose"
description = "largest |q2| after the step"
metric = { kind = "peak-abs", signal = "q2", from = 0.2, to = 1.5 }
unit = "rad"
bound = [0.05, inf]
variants = ["slow"]

[[metric]]
name = "settling_ms"
metric = { kind = "settle", signal = "q2", from = 0.2, target = 0.1, band = 0.002 }
scale = 1000
unit = "ms"

[[metric]]
name = "after_the_end"
metric = { kind = "max", signal = "q2", from = 2.0, to = 3.0 }
bound = [-inf, inf]
"#;

#[test]
fn each_metric_is_measured_on_its_variants_and_checked_against_its_bound() {
    let run = run(&scenario(METRICS));
    let got: Vec<(&str, &str)> = run
        .metrics
        .iter()
        .map(|m| (m.name.as_str(), m.variant.as_str()))
        .collect();
    assert_eq!(
        got,
        [
            ("peak_q2", "fast"),
            ("peak_q2", "slow"),
            ("peak_q2_loose", "slow"),
            ("settling_ms", "fast"),
            ("settling_ms", "slow"),
            ("after_the_end", "fast"),
            ("after_the_end", "slow"),
        ]
    );
    // each value is the metric itself on that variant's trajectory, times the scale
    let set = &run.set;
    for m in &run.metrics {
        let spec = set.base.metric.iter().find(|s| s.name == m.name).unwrap();
        let v = run.variants.iter().find(|v| v.label == m.variant).unwrap();
        let info = RunInfo {
            fell_at: v.result.outcome.end_time(),
            outcome: String::new(),
        };
        match evaluate(&spec.metric, &v.result.trajectory, &info) {
            Ok(x) => assert_eq!(m.value, Some(spec.scale.unwrap_or(1.0) * x), "{m:?}"),
            Err(e) => {
                assert_eq!(m.value, None, "{m:?}");
                assert_eq!(m.error.as_deref(), Some(e.to_string().as_str()));
            }
        }
    }
    let find = |name: &str, variant: &str| {
        run.metrics
            .iter()
            .find(|m| m.name == name && m.variant == variant)
            .unwrap()
    };
    // a 0.1 rad step peaks near 0.1 rad: outside [0, 0.05], inside [0.05, inf]
    for v in ["fast", "slow"] {
        let m = find("peak_q2", v);
        assert!(m.value.unwrap() > 0.09, "{m:?}");
        assert_eq!(m.check, Some(BoundCheck::Fail), "{m:?}");
    }
    assert_eq!(find("peak_q2_loose", "slow").check, Some(BoundCheck::Pass));
    assert_eq!(
        find("peak_q2_loose", "slow").description,
        "largest |q2| after the step"
    );
    // the default description is the metric's own; no bound, no check
    let s = find("settling_ms", "fast");
    assert_eq!(s.description, "settling time of q2 to 0.1 ± 0.002");
    assert_eq!(s.check, None);
    // the slower gains settle later
    assert!(
        find("settling_ms", "slow").value > s.value,
        "{:?}",
        run.metrics
    );
    // a window after the run cannot be measured: it fails even the widest bound, and says why
    let late = find("after_the_end", "fast");
    assert_eq!(late.value, None);
    assert_eq!(late.check, Some(BoundCheck::Fail));
    assert!(
        late.error.as_deref().unwrap().contains("outside the run"),
        "{late:?}"
    );
}

#[test]
fn metrics_json_and_the_report_show_them_apart_from_the_paper() {
    let run = run(&scenario(METRICS));
    let json = metrics_json(&run);
    let list = json["metrics"].as_array().unwrap();
    assert_eq!(list.len(), run.metrics.len());
    let first = &list[0];
    assert_eq!(first["name"], "peak_q2");
    assert_eq!(first["variant"], "fast");
    assert_eq!(first["unit"], "rad");
    assert_eq!(first["check"], "fail");
    assert_eq!(first["bound"], serde_json::json!([0.0, 0.05]));
    // nothing of a paper's claim
    for key in ["paper", "paper_value", "agreement", "agree"] {
        assert!(first.get(key).is_none(), "{key} in {first}");
    }
    assert_eq!(json["paper"], serde_json::json!([]));
    let md = tiptoe_sim::report::reproduction_markdown(std::slice::from_ref(&run), &run.provenance);
    let own = &md[md
        .find("## The scenarios' own metrics")
        .expect("a section of their own")..];
    assert!(
        own.contains("| own-metrics | peak_q2 | fast |")
            && own.contains("| bound [0, 0.05] rad | fail |"),
        "{own}"
    );
    assert!(own.contains("| bound ≥ 0.05 rad | pass |"), "{own}");
    // the paper's table above it has no row for them
    let table = &md[..md.find("## The scenarios' own metrics").unwrap()];
    assert!(!table.contains("peak_q2"), "{table}");
    // a scenario without [[metric]] has no such section
    let plain = run_set(&load(&scenario("")).unwrap(), false).unwrap();
    assert!(plain.metrics.is_empty());
    let md =
        tiptoe_sim::report::reproduction_markdown(std::slice::from_ref(&plain), &plain.provenance);
    assert!(!md.contains("own metrics"), "{md}");
}

/// Each bad `[[metric]]` is refused before anything runs, the error naming the table and the key.
#[test]
fn bad_metrics_are_errors_that_name_the_table_and_the_key() {
    let table = |body: &str| {
        format!("\n[[metric]]\nname = \"ok\"\nmetric = {{ kind = \"max\", signal = \"q2\", from = 0.0, to = 1.0 }}\n\n[[metric]]\n{body}\n")
    };
    let cases: &[(&str, &[&str])] = &[
        (
            "name = \"peak\"\nmetric = { kind = \"pek-abs\", signal = \"q2\", from = 0.0, to = 1.0 }",
            &[
                "metric[1] (\"peak\").metric.kind",
                "unknown kind \"pek-abs\"",
                "peak-abs",
                "wrong-way",
                "fall-time",
            ],
        ),
        (
            "name = \"peak\"\nmetric = { kind = \"peak-abs\", signal = \"q2\", from = 0.0 }",
            &["metric[1] (\"peak\")", "missing field `to`"],
        ),
        (
            "name = \"peak\"\nmetric = { kind = \"max\", signal = \"q2\", from = 0.0, to = 1.0 }\npaper = \"0.1 rad\"",
            &["metric[1] (\"peak\")", "unknown field `paper`"],
        ),
        (
            "metric = { kind = \"max\", signal = \"q2\", from = 0.0, to = 1.0 }",
            &["metric[1]", "missing field `name`"],
        ),
        (
            "name = \"ok\"\nmetric = { kind = \"max\", signal = \"q2\", from = 0.0, to = 1.0 }",
            &["metric[1] (\"ok\").name", "also the name of metric[0]"],
        ),
        (
            "name = \" \"\nmetric = { kind = \"max\", signal = \"q2\", from = 0.0, to = 1.0 }",
            &["metric[1].name", "is empty"],
        ),
        (
            "name = \"peak\"\nmetric = { kind = \"max\", signal = \"q2\", from = 0.0, to = 1.0 }\nvariants = [\"medium\"]",
            &["metric[1] (\"peak\").variants", "\"medium\"", "\"fast\""],
        ),
        (
            "name = \"peak\"\nmetric = { kind = \"max\", signal = \"q7\", from = 0.0, to = 1.0 }",
            &["metric[1] (\"peak\").metric", "no signal \"q7\"", "tau2"],
        ),
        (
            "name = \"peak\"\nmetric = { kind = \"max\", signal = \"q2\", from = 1.0, to = 0.5 }",
            &["metric[1] (\"peak\").metric", "in order", "from 1 to 0.5"],
        ),
        (
            "name = \"peak\"\nmetric = { kind = \"max\", signal = \"q2\", from = 0.0, to = 1.0 }\nscale = 0",
            &["metric[1] (\"peak\").scale", "non-zero"],
        ),
        (
            "name = \"peak\"\nmetric = { kind = \"max\", signal = \"q2\", from = 0.0, to = 1.0 }\nbound = [1.0, 0.0]",
            &["metric[1] (\"peak\").bound", "not an interval"],
        ),
    ];
    for (body, wanted) in cases {
        let e = load(&scenario(&table(body))).expect_err(body);
        assert!(e.starts_with("own.toml: "), "{e}");
        for w in *wanted {
            assert!(e.contains(w), "{body}\nwanted {w:?} in: {e}");
        }
    }
    // the kinds the error lists are every kind there is
    let e = load(&scenario(&table(
        "name = \"x\"\nmetric = { kind = 3, signal = \"q2\", from = 0.0, to = 1.0 }",
    )))
    .unwrap_err();
    assert!(e.contains(&Metric::KINDS.join(", ")), "{e}");
}
