//! `tiptoe atlas` agrees with `tiptoe inspect --balanced` at its grid points, marks where balancing is
//! impossible, and `tiptoe animate` writes the files it names.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tiptoe(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tiptoe"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run tiptoe");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tiptoe-atlas-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The rows of atlas.csv as (header, rows of cells).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

/// Relative agreement: both numbers come from the same f64 computation, printed in full by the atlas
/// (shortest round trip) and by inspect's JSON, so they agree to the last bits.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

fn check_against_inspect(model: &str, over: &[&str], y2: &str, header: &[String], row: &[String]) {
    let col = |name: &str| {
        let k = header.iter().position(|h| h == name).unwrap();
        row[k].parse::<f64>().unwrap()
    };
    // the base configuration is zero; the varied joints take the row's values
    let n = if model.contains("triple") { 3 } else { 2 };
    let mut q = vec!["0".to_string(); n];
    for j in over {
        let k: usize = j[1..].parse().unwrap();
        q[k - 1] = row[header.iter().position(|h| h == j).unwrap()].clone();
    }
    let q_arg = format!("--q={}", q.join(","));
    let y2_arg = format!("--y2={y2}");
    let (code, out, err) = tiptoe(&["inspect", model, &q_arg, &y2_arg, "--balanced", "--json"]);
    assert!(code == 0 || code == 1, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(
        close(col("q1"), v["balanced_q1"].as_f64().unwrap()),
        "q1 at {q_arg}"
    );
    for name in ["Tc", "Gv", "Y1", "Y2", "angular_velocity_gain"] {
        let ours = col(name);
        match v[name].as_f64() {
            Some(theirs) => assert!(
                close(ours, theirs),
                "{name} at {q_arg}: atlas {ours}, inspect {theirs}"
            ),
            None => assert!(
                ours.is_nan(),
                "{name} at {q_arg}: atlas {ours}, inspect undefined"
            ),
        }
    }
}

#[test]
fn the_two_joint_atlas_equals_inspect_at_its_grid_points() {
    let out = temp_dir("two");
    let out_s = out.to_str().unwrap();
    let (code, stdout, err) = tiptoe(&[
        "atlas",
        "models/triple-pendulum.toml",
        "--over",
        "q2,q3",
        "--y2=1,-1",
        "--range=-2:2:9,-2:2.5:7",
        "--out",
        out_s,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("63 grid points"), "{stdout}");
    let (header, rows) = read_csv(&out.join("atlas.csv"));
    assert_eq!(
        header,
        [
            "q2",
            "q3",
            "q1",
            "Tc",
            "Gv",
            "Y1",
            "Y2",
            "angular_velocity_gain",
            "c_y",
            "status"
        ]
    );
    assert_eq!(rows.len(), 63);
    // the first axis varies fastest
    assert_eq!(rows[1][0].parse::<f64>().unwrap(), -1.5);
    assert_eq!(rows[9][1].parse::<f64>().unwrap(), -2.0 + 4.5 / 6.0);
    for k in [0, 10, 31, 47, 62] {
        check_against_inspect(
            "models/triple-pendulum.toml",
            &["q2", "q3"],
            "1,-1",
            &header,
            &rows[k],
        );
    }
    // for W = (1, -1), Gv(y2) = Gv(q2) - Gv(q3) changes sign on this grid: some cells are impossible,
    // and every impossible cell has the small |Gv| the threshold says
    let gv = |r: &Vec<String>| r[4].parse::<f64>().unwrap();
    let impossible: Vec<&Vec<String>> = rows.iter().filter(|r| r[9] == "impossible").collect();
    assert!(!impossible.is_empty());
    let largest = rows.iter().map(|r| gv(r).abs()).fold(0.0, f64::max);
    for r in &impossible {
        assert!(gv(r).abs() < 0.05 * largest + 1e-15, "{r:?}");
    }
    assert!(rows.iter().any(|r| gv(r) > 0.0) && rows.iter().any(|r| gv(r) < 0.0));
    for f in ["atlas.png", "atlas.svg"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn the_one_joint_atlas_equals_inspect_and_bad_requests_name_the_cause() {
    let out = temp_dir("one");
    let out_s = out.to_str().unwrap();
    let (code, _, err) = tiptoe(&[
        "atlas",
        "models/double-pendulum.toml",
        "--over",
        "q2",
        "--range=-2.5:2.5:11",
        "--out",
        out_s,
    ]);
    assert_eq!(code, 0, "{err}");
    let (header, rows) = read_csv(&out.join("atlas.csv"));
    assert_eq!(header[0], "q2");
    assert_eq!(rows.len(), 11);
    for row in &rows {
        check_against_inspect("models/double-pendulum.toml", &["q2"], "1", &header, row);
    }
    std::fs::remove_dir_all(&out).unwrap();
    for (args, needle) in [
        (vec!["--over", "q1"], "q1"),
        (vec!["--over", "q2,q3"], "q3"),
        (vec!["--over", "q2", "--range=1:0"], "range of q2"),
        (vec!["--over", "q2", "--range=0:x"], "\"x\" is not a number"),
    ] {
        let mut all = vec!["atlas", "models/double-pendulum.toml"];
        all.extend(args);
        all.extend(["--out", out_s]);
        let (code, _, err) = tiptoe(&all);
        assert_eq!(code, 2, "{all:?}");
        assert!(err.contains(needle), "{all:?}: {err}");
        assert!(!out.exists(), "nothing written on error");
    }
}

#[test]
fn animate_writes_a_gif_an_html_page_an_svg_and_a_still_from_a_results_directory() {
    let dir = temp_dir("anim");
    let dir_s = dir.to_str().unwrap();
    let (code, _, err) = tiptoe(&[
        "run",
        "scenarios/fig05-tracking.toml",
        "--set",
        "time.end=0.5",
        "--out",
        dir_s,
    ]);
    assert_eq!(code, 0, "{err}");
    for (file, extra) in [
        ("a.gif", vec!["--size", "200,160", "--fps", "10"]),
        ("a.html", vec![]),
        ("a.svg", vec![]),
        ("a.png", vec!["--at", "0.2"]),
    ] {
        let out = dir.join(file);
        let out_s = out.to_str().unwrap().to_string();
        let mut args = vec!["animate", dir_s, "--out", out_s.as_str()];
        args.extend(extra);
        let (code, stdout, err) = tiptoe(&args);
        assert_eq!(code, 0, "{file}: {err}");
        // 2.5 s of run (from -2 to 0.5) at 10 or 25 fps
        let frames = if file == "a.gif" {
            "26 frames"
        } else {
            "63 frames"
        };
        assert!(stdout.contains(frames), "{file}: {stdout}");
        assert!(std::fs::metadata(&out).unwrap().len() > 500, "{file}");
    }
    let (code, _, err) = tiptoe(&["animate", dir_s, "--out", "x.mp4"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("x.mp4") && err.contains(".gif") && err.contains(".svg"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
