//! `tiptoe sweep` as separate processes: three slices run as three processes and merged give the same
//! table as the whole sweep in one; a sweep killed mid-way and run again gives the same table as one
//! never interrupted; a bad `--vary` and a mismatched merge fail with messages that say why.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tiptoe() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tiptoe"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    c
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tiptoe-cli-sweep-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const SCENARIO: &str = "scenarios/fig10-fig11-servo-noise-saturation.toml";

/// Fig 10 cut to 1.5 s: 3.5 s simulated per run.
fn sweep_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "sweep",
        SCENARIO,
        "--vary",
        "servo.rate=100,200,400",
        "--vary",
        "servo.delay=0:0.01:3",
        "--seeds",
        "2",
        "--set",
        "time.end=1.5",
        "--quiet",
        "--out",
    ]
    .map(String::from)
    .to_vec();
    a.push(out.display().to_string());
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn ok(out: Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "failed: {}\n{text}",
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

fn csv(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("runs.csv"))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
}

#[test]
fn three_shards_as_processes_merge_to_the_whole_sweep() {
    let t = tmp("shards");
    let whole = t.join("whole");
    ok(tiptoe()
        .args(sweep_args(&whole, &["--threads", "2"]))
        .output()
        .unwrap());
    let dirs: Vec<PathBuf> = (0..3).map(|k| t.join(format!("slice{k}"))).collect();
    let children: Vec<_> = dirs
        .iter()
        .enumerate()
        .map(|(k, d)| {
            tiptoe()
                .args(sweep_args(
                    d,
                    &["--threads", "1", "--shard", &format!("{k}/3")],
                ))
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let text = ok(c.wait_with_output().unwrap());
        assert!(text.contains("ran 6"), "{text}");
    }
    let merged = t.join("merged");
    let mut merge = tiptoe();
    merge
        .args(["sweep", "merge"])
        .args(&dirs)
        .arg("--out")
        .arg(&merged);
    ok(merge.output().unwrap());
    let a = csv(&whole);
    assert_eq!(a.lines().count(), 19);
    assert_eq!(a, csv(&merged));
    // a merge of two slices with a third from another sweep is refused
    let other = t.join("other");
    let mut args = sweep_args(&other, &["--shard", "2/3"]);
    let k = args
        .iter()
        .position(|s| s == "servo.delay=0:0.01:3")
        .unwrap();
    args[k] = "servo.delay=0:0.02:3".into();
    ok(tiptoe().args(args).output().unwrap());
    let out = tiptoe()
        .args(["sweep", "merge"])
        .args(&dirs[..2])
        .arg(&other)
        .arg("--out")
        .arg(t.join("bad"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("is a slice of a different sweep"), "{e}");
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn a_killed_sweep_resumes_to_the_same_table() {
    let t = tmp("kill");
    let (killed, calm) = (t.join("killed"), t.join("calm"));
    // one thread, so that the kill lands mid-way
    let mut child = tiptoe()
        .args(sweep_args(&killed, &["--threads", "1"]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let journal = killed.join("rows-0-of-1.jsonl");
    let start = Instant::now();
    let mut rows_at_kill = 0;
    while start.elapsed() < Duration::from_secs(120) {
        rows_at_kill = std::fs::read_to_string(&journal).map_or(0, |s| s.lines().count());
        if rows_at_kill >= 3 {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(rows_at_kill >= 3, "the sweep wrote no rows in time");
    assert!(!status.success(), "the sweep was killed, not finished");
    assert!(
        !killed.join("runs.csv").exists(),
        "killed before the end: no table yet"
    );
    let on_disk = std::fs::read_to_string(&journal).unwrap().lines().count();
    assert!(
        on_disk < 18,
        "the kill came too late to test anything ({on_disk} rows)"
    );
    let text = ok(tiptoe()
        .args(sweep_args(&killed, &["--threads", "2"]))
        .output()
        .unwrap());
    assert!(
        text.contains(&format!("{on_disk} of 18 runs of this slice were on disk")),
        "{text}"
    );
    ok(tiptoe().args(sweep_args(&calm, &[])).output().unwrap());
    assert_eq!(csv(&killed), csv(&calm));
    let _ = std::fs::remove_dir_all(&t);
}

#[test]
fn a_bad_vary_names_the_key() {
    let out = tiptoe()
        .args(["sweep", SCENARIO, "--vary", "servo.delay=0:0.01:x", "--out"])
        .arg(tmp("bad"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("--vary servo.delay") && e.contains("whole number"),
        "{e}"
    );
    let out = tiptoe()
        .args([
            "sweep",
            SCENARIO,
            "--vary",
            "sensors.qd1_noise_rms=0.1,-1",
            "--out",
        ])
        .arg(tmp("bad2"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("--vary sensors.qd1_noise_rms=-1") && e.contains("must be ≥ 0"),
        "{e}"
    );
    assert_eq!(e.matches("must be ≥ 0").count(), 1, "said once: {e}");
    assert!(!tmp("bad2").exists(), "nothing written for a bad sweep");
}

/// `reproduce` runs the sweeps of the `sweeps/` folder beside its scenarios folder: each into a folder
/// of the results, with a section of RESULTS.md that states the boundary it found.
#[test]
fn reproduce_runs_the_sweeps_beside_the_scenarios() {
    let t = tmp("reproduce");
    let (scenarios, sweeps) = (t.join("scenarios"), t.join("sweeps"));
    std::fs::create_dir_all(&scenarios).unwrap();
    std::fs::create_dir_all(&sweeps).unwrap();
    let model = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/flywheel.toml"
    ));
    // a small step of the flywheel under the high-gain controller, whose model's radius of gyration
    // is wrong
    std::fs::write(
        scenarios.join("rest.toml"),
        format!(
            r#"name = "rest"
model = {model:?}
[time]
start = -2.0
end = 0.0
output_dt = 0.01
[controller]
poles = "-1/Tc,-20,-20,-20"
zeros = "-20,-20"
[initial]
balanced = true
[[command]]
coordinate = "y2"
segments = [{{ type = "step", at = -1.5, to = 0.1 }}]
"#
        ),
    )
    .unwrap();
    std::fs::write(
        sweeps.join("rest-r.toml"),
        r#"[sweep]
scenario = "../scenarios/rest.toml"
title = "the controller's radius of gyration"
description = "A small step."
vary = ["controller_model.flywheel.radius_of_gyration=0.50:0.60:6"]
"#,
    )
    .unwrap();
    let out = t.join("results");
    let o = tiptoe()
        .args(["reproduce", "--scenarios"])
        .arg(&scenarios)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    ok(o);
    let md = std::fs::read_to_string(out.join("RESULTS.md")).unwrap();
    let section = &md[md.find("## Robustness sweeps").expect("a sweeps section")..];
    assert!(
        section.contains("### the controller's radius of gyration"),
        "{section}"
    );
    // the high-gain controller stays up with the true r = 0.5 and falls with r = 0.6 (Fig 9's sweep
    // finds its edge at 0.513 m on another command)
    assert!(
        section.contains(
            "every run stayed up at `controller_model.flywheel.radius_of_gyration` = 0.5 m;"
        ),
        "{section}"
    );
    assert!(
        section.contains("The boundary lies between 0.5 m and 0.52 m"),
        "{section}"
    );
    assert!(section.contains("every run fell for"), "{section}");
    assert!(section.contains("(grid step 0.02 m)"), "{section}");
    assert!(
        section.contains("![vs-controller_model-flywheel-radius_of_gyration](rest-r/"),
        "{section}"
    );
    let table = csv(&out.join("rest-r"));
    assert_eq!(table.lines().count(), 7, "{table}");
    assert!(out.join("rest-r/columns.json").exists());
    let _ = std::fs::remove_dir_all(&t);
}
