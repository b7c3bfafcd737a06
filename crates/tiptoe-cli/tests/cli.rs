//! The `tiptoe` command as a user runs it.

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
    let d = std::env::temp_dir().join(format!("tiptoe-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn inspect_json_has_the_documented_keys_and_the_paper_values() {
    let (code, out, err) = tiptoe(&["inspect", "models/flywheel.toml", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "H",
        "C",
        "mass",
        "com",
        "L",
        "D",
        "Y1",
        "Y2",
        "Y3",
        "Tc",
        "Gv",
        "angular_velocity_gain",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(v["H"].as_array().unwrap().len(), 3, "H includes joint 0");
    // printed with full precision: the paper's values to their stated digits
    assert!((v["Y1"].as_f64().unwrap() - 4.0).abs() < 1e-12);
    assert!((v["Y2"].as_f64().unwrap() + 0.407747).abs() < 5e-7);
    assert!((v["Tc"].as_f64().unwrap() - 0.319275).abs() < 5e-7);
    assert!((v["Gv"].as_f64().unwrap() - 0.125).abs() < 1e-12);
    assert!((v["angular_velocity_gain"].as_f64().unwrap() + 1.0 / 6.0).abs() < 1e-12);
    assert_eq!(v["Y3"].as_array().unwrap().len(), 0);
}

#[test]
fn inspect_balanced_table1_robot() {
    let (code, out, err) = tiptoe(&[
        "inspect",
        "models/double-pendulum.toml",
        "--q=0,-1.5707963267948966",
        "--balanced",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["com"][0].as_f64().unwrap().abs() < 1e-12, "c_x = 0");
    assert!(v["balanced_q1"].as_f64().is_some());
    assert!((v["Tc"].as_f64().unwrap() - 0.2130).abs() < 5e-5);
}

#[test]
fn design_json_reports_gains_and_computed_poles() {
    let (code, out, err) = tiptoe(&[
        "design",
        "models/flywheel.toml",
        "--poles=-1/Tc,-20,-20,-20",
        "--zeros=-20,-20",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "kdd", "kd", "kL", "kq", "alpha1", "alpha2", "Tc", "Y1", "Y2", "poles", "zeros",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    assert!((v["alpha1"].as_f64().unwrap() - 0.1).abs() < 1e-12);
    assert!((v["alpha2"].as_f64().unwrap() - 0.0025).abs() < 1e-12);
    let poles = v["poles"].as_array().unwrap();
    assert_eq!(poles.len(), 4);
    // eigenvalues of the Eq 29 matrix: -1/Tc and a triple pole at -20 (perturbed by ~eps^(1/3))
    let mut re: Vec<f64> = poles.iter().map(|p| p[0].as_f64().unwrap()).collect();
    re.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert!((re[3] + 1.0 / 0.319275).abs() < 1e-4);
    for r in &re[..3] {
        assert!((r + 20.0).abs() < 1e-2, "{re:?}");
    }
}

#[test]
fn bad_inputs_name_the_cause() {
    let dir = temp_dir("bad");
    let bad = dir.join("robot.toml");
    std::fs::write(
        &bad,
        "[[body]]\nname = \"a\"\nparent = \"ground\"\njoint = \"revolute\"\nmass = -1\n",
    )
    .unwrap();
    let (code, _, err) = tiptoe(&["inspect", bad.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(
        err.contains("robot.toml") && err.contains("mass") && err.contains("\"a\""),
        "{err}"
    );
    let (code, _, err) = tiptoe(&["inspect", "models/flywheel.toml", "--q=0"]);
    assert_ne!(code, 0);
    assert!(err.contains("--q") && err.contains("2 joints"), "{err}");
    let (code, _, err) = tiptoe(&["design", "models/flywheel.toml", "--poles=-1/Tc,20,-20,-20"]);
    assert_ne!(code, 0);
    assert!(err.contains("not stable"), "{err}");
    // below the support the balance model does not exist: said clearly, no NaN, exit code 1
    let (code, out, _) = tiptoe(&["inspect", "models/flywheel.toml", "--q=3,0"]);
    assert_eq!(code, 1);
    assert!(
        out.contains("Tc is not real") && !out.contains("NaN"),
        "{out}"
    );
}

#[test]
fn run_writes_the_results_whole() {
    let dir = temp_dir("run");
    let out = dir.join("fig05");
    let (code, stdout, err) = tiptoe(&[
        "run",
        "scenarios/fig05-tracking.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains(": completed;"), "{stdout}");
    for f in [
        "trajectory.csv",
        "metrics.json",
        "scenario.resolved.toml",
        "robot.toml",
        "fig05.png",
        "fig05.svg",
        "fig05-robot.png",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for c in [
        "t", "q1", "q2", "qd1", "qd2", "tau2", "y2c", "qf", "L", "Y1", "Y2", "Tc", "sat2",
    ] {
        assert!(
            header.split(',').any(|h| h == c),
            "column {c} missing from {header}"
        );
    }
    // the resolved scenario, with the model written beside it, runs again and gives the same trajectory
    let again = dir.join("again");
    let resolved = out.join("scenario.resolved.toml");
    let (code, _, err) = tiptoe(&[
        "run",
        resolved.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read_to_string(again.join("trajectory.csv")).unwrap(),
        csv
    );
    // no staging directories left behind
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn design_json_follows_the_conventions_of_control_tools() {
    let (code, out, err) = tiptoe(&[
        "design",
        "models/flywheel.toml",
        "--poles=-1/Tc,-20,-20,-20",
        "--zeros=-20,-20",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let f = |x: &serde_json::Value| x.as_f64().unwrap();
    // descending powers of s: the reduced loop is 1/(0.05 s + 1), the quartic is monic first
    assert_eq!(f(&v["tf_reduced"]["den"][0]), 0.05);
    assert_eq!(f(&v["tf"]["den"][0]), 1.0);
    assert!(
        (f(&v["tf"]["den"][4]) - f(&v["a"][0])).abs() < 1e-9,
        "constant term a0 last"
    );
    // state space as ss(A, B, C, D) takes it: 4x4, 4x1, 1x4, 1x1
    for which in ["plant", "closed_loop"] {
        let ss = &v["state_space"][which];
        assert_eq!(ss["A"].as_array().unwrap().len(), 4);
        assert_eq!(ss["B"].as_array().unwrap().len(), 4);
        assert_eq!(ss["B"][0].as_array().unwrap().len(), 1);
        assert_eq!(ss["C"][0].as_array().unwrap().len(), 4);
        assert_eq!(ss["D"][0].as_array().unwrap().len(), 1);
    }
    // Eq 29's first row is the gains; the plant's last row is [Y2, 0, Y1, 0]
    assert_eq!(f(&v["state_space"]["closed_loop"]["A"][0][0]), f(&v["kdd"]));
    assert_eq!(f(&v["state_space"]["plant"]["A"][3][2]), f(&v["Y1"]));
    // the designed loop is 1/(1 + 0.05 s): rise time 0.05 ln 9 s, within one sample
    let si = &v["step_info"];
    let h = f(&si["t_end"]) / f(&si["samples"]);
    assert!((f(&si["rise_time"]) - 0.05 * 9f64.ln()).abs() <= h, "{si}");
    assert_eq!(v["units"]["Gv"], "m/rad");
    // every key is described, with a unit and a meaning
    let cols = v["columns"].as_array().unwrap();
    for k in v.as_object().unwrap().keys() {
        assert!(
            cols.iter().any(|c| c["name"] == *k),
            "key {k} has no column entry"
        );
    }
    assert!(v["sign_convention"].as_str().unwrap().contains("-K x"));
}

#[test]
fn design_text_has_significant_digits_and_units_that_follow_the_joint() {
    let dir = temp_dir("slider");
    let m = dir.join("slider.toml");
    std::fs::write(
        &m,
        "[[body]]\nname = \"pole\"\nparent = \"ground\"\njoint = \"revolute\"\nmass = 1.0\ncom = [0.0, 0.5]\n\
         [[body]]\nname = \"slider\"\nparent = \"pole\"\njoint = \"prismatic-x\"\nat = [0.0, 1.0]\nmass = 1.0\n",
    )
    .unwrap();
    let (code, out, err) = tiptoe(&["design", m.to_str().unwrap(), "--poles=-1/Tc,-20,-20,-20"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("m/m"),
        "a prismatic balance joint's Gv is m/m: {out}"
    );
    assert!(
        !out.contains("-0.000000") && !out.contains("0.000000"),
        "{out}"
    );
    let (code, out, err) = tiptoe(&["inspect", m.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["units"]["Gv"], "m/m");
    assert_eq!(v["units"]["Y1"], "m/(N·m·s²)");
    let cols = v["columns"].as_array().unwrap();
    for k in v.as_object().unwrap().keys() {
        assert!(
            cols.iter().any(|c| c["name"] == *k),
            "key {k} has no column entry"
        );
    }
}

#[test]
fn design_lqr_gives_spongs_acrobot_gains_within_two_and_a_half_percent() {
    let (code, out, err) = tiptoe(&["design", "models/spong-acrobot.toml", "--lqr", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let k: Vec<f64> = v["K"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (ours, spong) in k.iter().zip([-242.52, -96.33, -104.59, -49.05]) {
        let rel = (ours - spong) / spong;
        assert!(rel > 0.0 && rel < 0.025, "K = {k:?}");
    }
    assert!(v["care_residual"].as_f64().unwrap() < 1e-12);
    // text form; weights of the wrong length are an error naming them
    let (code, out, _) = tiptoe(&["design", "models/spong-acrobot.toml", "--lqr"]);
    assert_eq!(code, 0);
    assert!(out.contains("K (tau2) = [-246.48"), "{out}");
    let (code, _, err) = tiptoe(&[
        "design",
        "models/spong-acrobot.toml",
        "--lqr",
        "--q-weights=1,1",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("q_weights needs 4 entries"), "{err}");
    let (code, _, err) = tiptoe(&["design", "models/spong-acrobot.toml"]);
    assert_ne!(code, 0);
    assert!(err.contains("--poles"), "{err}");
}

/// `design --lqr` prints numbers as the rest of `design` does (`%g`-like, six significant digits, no
/// `-0`): each printed q, tau_eq and gain is the JSON's value to six digits, and a real value of 1e-9
/// scale keeps its digits instead of showing as `-0.000000` (the fixed `{:.6}` of before).
#[test]
fn design_lqr_prints_six_significant_digits_and_no_minus_zero() {
    // the numbers between the brackets of the line that starts with `prefix`
    fn bracketed(text: &str, prefix: &str) -> Vec<String> {
        let line = text
            .lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no line {prefix:?} in\n{text}"));
        let inner = &line[line.find('[').unwrap() + 1..line.find(']').unwrap()];
        inner.split(", ").map(String::from).collect()
    }
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for q in ["--q=0,0", "--q=0,1e-9", "--q=0,-0.0", "--q=0,0.5"] {
        let args = ["design", "models/spong-acrobot.toml", "--lqr", q];
        let (code, text, err) = tiptoe(&args);
        assert_eq!(code, 0, "{err}");
        let (code, json, err) = tiptoe(&[&args[..], &["--json"]].concat());
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let pairs = [
            (
                bracketed(&text, "Spong's acrobot at the balanced q"),
                nums(&v["q"]),
            ),
            (
                bracketed(&text, "holding torque tau_eq"),
                nums(&v["tau_eq"]),
            ),
            (bracketed(&text, "K (tau2)"), nums(&v["K"][0])),
        ];
        for (printed, exact) in pairs {
            assert_eq!(
                printed.len(),
                exact.len(),
                "{q}: {printed:?} against {exact:?}"
            );
            for (p, x) in printed.iter().zip(exact) {
                let digits = p
                    .split('e')
                    .next()
                    .unwrap()
                    .chars()
                    .filter(char::is_ascii_digit)
                    .collect::<String>();
                let significant = digits.trim_start_matches('0').len();
                assert!(
                    significant <= 6,
                    "{q}: {p} has more than six significant digits"
                );
                let back: f64 = p
                    .parse()
                    .unwrap_or_else(|_| panic!("{q}: {p} is not a number"));
                // six significant digits: within half a unit of the sixth
                assert!(
                    (back - x).abs() <= 5e-6 * x.abs(),
                    "{q}: printed {p}, exact {x:e}"
                );
                assert!(
                    !(back == 0.0 && p.starts_with('-')),
                    "{q}: {p} is a negative zero"
                );
            }
        }
        assert!(
            !text.contains(".000000"),
            "{q}: fixed-point padding in\n{text}"
        );
    }
    // the 1e-9 tilt: q1 and the holding torque are tiny but real, and shown with their digits
    let (_, text, _) = tiptoe(&["design", "models/spong-acrobot.toml", "--lqr", "--q=0,1e-9"]);
    let tau: f64 = bracketed(&text, "holding torque tau_eq")[0]
        .parse()
        .unwrap();
    assert!(tau < 0.0 && tau.abs() < 1e-7, "tau_eq {tau}");
}

#[test]
fn import_writes_a_model_that_inspects_like_the_toml() {
    let dir = temp_dir("import");
    let out = dir.join("acrobot.toml");
    let (code, _, err) = tiptoe(&[
        "import",
        "models/urdf/acrobot.urdf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("ignored") && err.contains("damping"), "{err}");
    let (_, a, _) = tiptoe(&["inspect", out.to_str().unwrap(), "--json"]);
    let (_, b, _) = tiptoe(&["inspect", "models/acrobot.toml", "--json"]);
    let (a, b): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&a).unwrap(),
        serde_json::from_str(&b).unwrap(),
    );
    for k in ["H", "Y1", "Y2", "Tc"] {
        assert_eq!(a[k], b[k], "{k}");
    }
    let (code, _, err) = tiptoe(&["import", "models/urdf/acrobot.urdf", "--plane", "xy"]);
    assert_ne!(code, 0);
    assert!(
        err.contains("\"shoulder\"") && err.contains("not normal to the xy plane"),
        "{err}"
    );
}

#[test]
#[allow(non_snake_case)]
fn inspect_and_design_take_a_mechanism_with_kinematic_loops() {
    // the parallelogram hip upright, by hand: I about the support = Σ m r² + I_c = 9.0275 kg m²,
    // H_y[0][1] = 2.062 (the bars turn about their pivots, the torso translates), H_y[1][1] = 0.522,
    // m c_y = 6.61 kg m
    let (code, out, err) = tiptoe(&["inspect", "models/loops/parallelogram.toml", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let H: Vec<Vec<f64>> = serde_json::from_value(v["H"].clone()).unwrap();
    let by_hand = [[9.0275, 2.062], [2.062, 0.522]];
    for r in 0..2 {
        for c in 0..2 {
            assert!((H[r][c] - by_hand[r][c]).abs() < 1e-12, "H = {H:?}");
        }
    }
    let G: Vec<Vec<f64>> = serde_json::from_value(v["G"].clone()).unwrap();
    assert_eq!(
        G,
        vec![
            vec![1.0, 0.0],
            vec![0.0, 1.0],
            vec![0.0, -1.0],
            vec![0.0, 1.0]
        ]
    );
    assert_eq!(v["independent"], serde_json::json!([1, 2]));
    assert_eq!(v["dependent"], serde_json::json!([3, 4]));
    let tc = (9.0275f64 / (9.81 * 6.61)).sqrt();
    assert!(
        (v["Tc"].as_f64().unwrap() - tc).abs() < 1e-12,
        "{}",
        v["Tc"]
    );
    let names: Vec<&str> = v["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    for k in v.as_object().unwrap().keys() {
        assert!(
            names.contains(&k.as_str()),
            "key {k} is not described in columns"
        );
    }
    // the text form, and a design at a bent, balanced configuration of the four-bar
    let (code, out, err) = tiptoe(&["inspect", "models/loops/parallelogram.toml"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("moved by the loops: joints [3, 4] (torso, rear bar)"),
        "{out}"
    );
    let (code, out, err) = tiptoe(&[
        "design",
        "models/loops/four-bar.toml",
        "--q=0,0.5",
        "--balanced",
        "--poles=-1/Tc,-20,-20,-20",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let d: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (code, out, _) = tiptoe(&[
        "inspect",
        "models/loops/four-bar.toml",
        "--q=0,0.5",
        "--balanced",
        "--json",
    ]);
    assert_eq!(code, 0);
    let i: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(
        i["com"][0].as_f64().unwrap().abs() < 1e-12,
        "--balanced puts the CoM above the support"
    );
    let text = d.to_string();
    let tc = i["Tc"].as_f64().unwrap();
    assert!(
        text.contains(&format!("{tc}")),
        "the design is made at inspect's Tc {tc}: {text:.400}"
    );
}

#[test]
fn a_loop_model_with_a_wrong_state_or_in_a_tree_only_command_gets_a_clear_error() {
    let (code, _, err) = tiptoe(&["inspect", "models/loops/four-bar.toml", "--q=0,0.1,0.2,0.3"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("2 independent coordinates (leg, crank)"),
        "{err}"
    );
    let (code, _, err) = tiptoe(&["inspect", "models/loops/four-bar.toml", "--q=0,-1.2"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("out of reach") && err.contains("coupler to rocker"),
        "{err}"
    );
    // a scenario whose robot has loops: the simulator takes trees only, and says so
    let dir = temp_dir("loop-scenario");
    let text = std::fs::read_to_string(root().join("scenarios/fig05-tracking.toml"))
        .unwrap()
        .replace(
            "model = \"../models/flywheel.toml\"",
            &format!(
                "model = {:?}",
                root()
                    .join("models/loops/parallelogram.toml")
                    .display()
                    .to_string()
            ),
        );
    let scenario = dir.join("loops.toml");
    std::fs::write(&scenario, text).unwrap();
    let (code, _, err) = tiptoe(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(
        err.contains("kinematic loops") && err.contains("trees only"),
        "{err}"
    );
    assert!(!dir.join("out").join("trajectory.csv").exists());
}

/// The pixels of a PNG, as 8-bit RGBA.
fn rgba(path: &Path) -> (u32, u32, Vec<u8>) {
    let mut decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::ALPHA);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn inspect_draws_the_robot_at_its_state() {
    let dir = temp_dir("picture");
    // a folder that does not exist yet is made
    let (a, b) = (dir.join("new/a.png"), dir.join("b.png"));
    for (file, q) in [(&a, "--q=0,0"), (&b, "--q=0.1,0.6")] {
        let (code, _, err) = tiptoe(&[
            "inspect",
            "models/loops/four-bar.toml",
            q,
            "--picture",
            file.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    let (pa, pb) = (rgba(&a), rgba(&b));
    // the robot's blue ink is there, and it moved between the two states
    let blue = |p: &[u8]| p[2] > 120 && p[0] < 100;
    for (name, p) in [("a", &pa), ("b", &pb)] {
        let inked = p.2.chunks_exact(4).filter(|px| blue(px)).count();
        assert!(inked > 500, "{name}: {inked} blue pixels");
    }
    assert_ne!(pa.2, pb.2, "two states, one picture");
    // SVG by its extension, a tree too; anything else is refused before a file is made
    let svg = dir.join("tp.svg");
    let (code, _, err) = tiptoe(&[
        "inspect",
        "triple-pendulum",
        "--balanced",
        "--q=0,0.3,-0.4",
        "--picture",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") && text.contains("triple pendulum"),
        "{:.200}",
        text
    );
    let jpg = dir.join("x.jpg");
    let (code, _, err) = tiptoe(&["inspect", "flywheel", "--picture", jpg.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("must end in .png or .svg"), "{err}");
    assert!(!jpg.exists());
}
