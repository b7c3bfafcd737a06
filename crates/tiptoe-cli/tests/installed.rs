//! An installed `tiptoe` without the source tree: the binary copied out of `target/` and run from an
//! empty folder finds the paper's scenarios, sweeps and models built into it (tiptoe_sim::bundled),
//! and files on disk still come first.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;

/// Held while a test writes its copy of the binary and while one starts a process. The tests run in
/// parallel threads: a process forked while another thread still has its copy open for writing
/// inherits that descriptor until it execs, and executing the copy meanwhile fails with "Text file
/// busy" (ETXTBSY). No fork while a copy is being written, no copy while a fork is under way.
static SPAWN: Mutex<()> = Mutex::new(());

/// A fresh folder with a copy of the binary in `bin/` and an empty working folder `work/`.
fn installed(name: &str) -> (PathBuf, PathBuf) {
    let d = std::env::temp_dir().join(format!("tiptoe-installed-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let (bin, work) = (d.join("bin"), d.join("work"));
    std::fs::create_dir_all(&bin).unwrap();
    std::fs::create_dir_all(&work).unwrap();
    let exe = bin.join("tiptoe");
    let _guard = SPAWN.lock().unwrap_or_else(|e| e.into_inner());
    std::fs::copy(env!("CARGO_BIN_EXE_tiptoe"), &exe).unwrap();
    (exe, work)
}

fn tiptoe(exe: &Path, work: &Path, args: &[&str]) -> Output {
    let child = {
        let _guard = SPAWN.lock().unwrap_or_else(|e| e.into_inner());
        Command::new(exe)
            .args(args)
            .current_dir(work)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run the copied tiptoe")
    };
    child
        .wait_with_output()
        .expect("wait for the copied tiptoe")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn inspect_finds_a_bundled_model_by_its_path_or_its_name() {
    let (exe, work) = installed("inspect");
    for arg in ["models/flywheel.toml", "flywheel"] {
        let out = ok(&tiptoe(&exe, &work, &["inspect", arg]));
        // the paper's §5 values, as the README's tour quotes them
        assert!(out.contains("Tc = 0.319275 s"), "{arg}: {out}");
        assert!(out.contains("Y1 = 4 rad/(N·m·s²)"), "{arg}: {out}");
    }
    // an unknown name lists the bundled models
    let o = tiptoe(&exe, &work, &["inspect", "no-such-robot"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no-such-robot") && err.contains("models/triple-pendulum.toml"),
        "{err}"
    );
    // the bundled URDF robots import
    let out = ok(&tiptoe(
        &exe,
        &work,
        &["import", "models/urdf/acrobot.urdf"],
    ));
    assert!(out.contains("[[body]]"), "{out}");
}

#[test]
fn run_finds_a_bundled_scenario_and_the_model_it_names() {
    let (exe, work) = installed("run");
    let o = tiptoe(
        &exe,
        &work,
        &[
            "run",
            "scenarios/fig05-tracking.toml",
            "--set",
            "time.end=0.5",
            "--out",
            "fig05",
        ],
    );
    ok(&o);
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(work.join("fig05/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(
        metrics["variants"][0]["outcome_text"], "completed",
        "{metrics}"
    );
    // the model the bundled scenario names, written beside the results, is the flywheel's
    let robot = std::fs::read_to_string(work.join("fig05/robot.toml")).unwrap();
    assert!(robot.contains("flywheel"), "{robot}");
    // by its bare name too
    ok(&tiptoe(
        &exe,
        &work,
        &[
            "run",
            "fig07-no-filter",
            "--set",
            "time.end=0.2",
            "--out",
            "fig07",
        ],
    ));
    assert!(work.join("fig07/metrics.json").is_file());
}

/// `reproduce` with no `./scenarios` reads the bundled scenarios, trade-off studies and sweeps: every
/// one of them loads and is checked (the sweeps' scenarios and every model included) before the output
/// place is; a file in the way of `--out` then stops it before anything runs.
#[test]
fn reproduce_loads_every_bundled_file_from_an_empty_folder() {
    let (exe, work) = installed("reproduce");
    std::fs::write(work.join("a-file"), "x").unwrap();
    let o = tiptoe(&exe, &work, &["reproduce", "--out", "a-file"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("built into tiptoe"), "{err}");
    assert!(err.contains("is not a folder"), "{err}");
    assert!(!err.contains("running"), "{err}");
}

/// Files on disk come before the bundled ones: a `models/flywheel.toml` of one's own, and a
/// `./scenarios` folder for `reproduce`.
#[test]
fn files_on_disk_come_first() {
    let (exe, work) = installed("disk-first");
    std::fs::create_dir_all(work.join("models")).unwrap();
    let bundled = ok(&tiptoe(&exe, &work, &["inspect", "flywheel", "--json"]));
    let bundled: serde_json::Value = serde_json::from_str(&bundled).unwrap();
    std::fs::write(
        work.join("models/flywheel.toml"),
        r#"name = "my heavier flywheel"
[[body]]
name = "stick"
parent = "ground"
joint = "revolute"
mass = 2.0
com = [0.0, 0.5]
tip = [0.0, 1.0]
[[body]]
name = "flywheel"
parent = "stick"
joint = "revolute"
at = [0.0, 1.0]
mass = 1.0
inertia = 0.25
"#,
    )
    .unwrap();
    for arg in ["models/flywheel.toml", "flywheel"] {
        let mine = ok(&tiptoe(&exe, &work, &["inspect", arg, "--json"]));
        let mine: serde_json::Value = serde_json::from_str(&mine).unwrap();
        assert_eq!(mine["mass"], 3.0, "{arg}: {mine}");
        assert_ne!(mine["mass"], bundled["mass"]);
    }
    // a scenarios folder of one's own is what reproduce reads (here an empty one)
    std::fs::create_dir_all(work.join("scenarios")).unwrap();
    let o = tiptoe(&exe, &work, &["reproduce", "--out", "results"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no scenario files (*.toml) in scenarios"),
        "{err}"
    );
}
