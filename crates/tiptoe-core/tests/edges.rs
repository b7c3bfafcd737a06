//! The library at its edges: the one rule on sizes (an error naming the function, the argument and
//! both lengths, or a documented panic with a checked twin), a singular mass matrix naming the body,
//! magnitudes outside the stated ranges, conflicting keys in model files, and one pole validation.

use std::panic::{catch_unwind, AssertUnwindSafe};
use tiptoe_core::design::{
    check_realised, pole_mismatch, Design, LinearPlant, MotionGains, PoleSet, ZeroSet, C64,
    MAX_POLE,
};
use tiptoe_core::{
    balanced_q1, crba, forward_dynamics, h_and_c, rnea, try_crba, try_h_and_c, try_rnea, Balance,
    BalanceMotion, Error, Model, Workspace,
};

fn flywheel() -> Model {
    Model::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/flywheel.toml"
    ))
    .unwrap()
}

/// The panic message of `f`, which must panic.
fn panic_message(f: impl FnOnce()) -> String {
    let e = catch_unwind(AssertUnwindSafe(f)).expect_err("should panic");
    e.downcast_ref::<String>()
        .cloned()
        .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}

fn assert_size(e: Error, function: &str, argument: &str, expected: usize, found: usize) {
    match &e {
        Error::Size {
            function: f,
            argument: a,
            expected: x,
            found: y,
            ..
        } => {
            assert_eq!(
                (*f, *a, *x, *y),
                (function, argument, expected, found),
                "{e}"
            );
        }
        other => panic!("expected a size error, got {other}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains(function) && msg.contains(argument),
        "the message names function and argument: {msg}"
    );
}

#[test]
fn functions_returning_a_result_report_wrong_lengths_shorter_and_longer() {
    let m = flywheel();
    let mut ws = Workspace::new(&m);
    let ok = [0.1, 0.2];
    for bad in [&[0.1][..], &[0.1, 0.2, 0.3][..]] {
        let n = bad.len();
        assert_size(
            forward_dynamics(&m, &mut ws, bad, &ok, &ok).unwrap_err(),
            "forward_dynamics",
            "q",
            2,
            n,
        );
        assert_size(
            forward_dynamics(&m, &mut ws, &ok, bad, &ok).unwrap_err(),
            "forward_dynamics",
            "qd",
            2,
            n,
        );
        assert_size(
            forward_dynamics(&m, &mut ws, &ok, &ok, bad).unwrap_err(),
            "forward_dynamics",
            "tau",
            2,
            n,
        );
        let motion = BalanceMotion::default_for(&m).unwrap();
        assert_size(
            Balance::at(&m, &mut ws, &motion, &ok, bad).unwrap_err(),
            "Balance::at",
            "qd",
            2,
            n,
        );
        assert_size(
            balanced_q1(&m, &mut ws, bad).unwrap_err(),
            "balanced_q1",
            "q",
            2,
            n,
        );
        assert_size(
            try_h_and_c(&m, &mut ws, bad, &ok).unwrap_err(),
            "h_and_c",
            "q",
            2,
            n,
        );
        assert_size(try_crba(&m, &mut ws, bad).unwrap_err(), "crba", "q", 2, n);
        assert_size(
            try_rnea(&m, &mut ws, &ok, &ok, bad).unwrap_err(),
            "rnea",
            "qdd",
            2,
            n,
        );
    }
    // the right lengths still work
    assert!(forward_dynamics(&m, &mut ws, &ok, &ok, &ok).is_ok());
    assert!(try_h_and_c(&m, &mut ws, &ok, &ok).is_ok());
}

#[test]
fn kernels_without_a_result_panic_with_the_same_message() {
    let m = flywheel();
    let mut ws = Workspace::new(&m);
    let msg = panic_message(|| h_and_c(&m, &mut ws, &[0.0], &[0.0, 0.0]));
    assert!(
        msg.contains("position_kinematics") && msg.contains("`q`") && msg.contains("length 1"),
        "{msg}"
    );
    let msg = panic_message(|| h_and_c(&m, &mut ws, &[0.0, 0.0], &[0.0, 0.0, 0.0]));
    assert!(
        msg.contains("h_and_c") && msg.contains("`qd`") && msg.contains("length 3"),
        "{msg}"
    );
    let msg = panic_message(|| {
        crba(&m, &mut ws, &[0.0, 0.0, 0.0]);
    });
    assert!(msg.contains("expected 2"), "{msg}");
    let msg = panic_message(|| {
        rnea(&m, &mut ws, &[0.0, 0.0], &[0.0, 0.0], &[0.0]);
    });
    assert!(msg.contains("rnea") && msg.contains("`qdd`"), "{msg}");
    let motion = BalanceMotion::default_for(&m).unwrap();
    let msg = panic_message(|| {
        let mut y = [0.0; 3];
        motion.y_from_qa(&[0.0, 0.0, 0.0], &mut y);
    });
    assert!(
        msg.contains("y_from_qa") && msg.contains("expected 1"),
        "{msg}"
    );
}

#[test]
fn a_workspace_or_motion_made_for_another_model_is_refused() {
    let fly = flywheel();
    let chain3 = Model::chain(3, 1.0, 1.0).unwrap();
    let mut ws3 = Workspace::new(&chain3);
    assert_size(
        forward_dynamics(&fly, &mut ws3, &[0.0; 2], &[0.0; 2], &[0.0; 2]).unwrap_err(),
        "forward_dynamics",
        "ws (rows of ws.H)",
        3,
        4,
    );
    // same number of bodies, another tree: its structurally zero entries of H would be stale
    let a = Model::random_tree(6, 1).unwrap();
    let b = (2..200)
        .map(|s| Model::random_tree(6, s).unwrap())
        .find(|b| b.parent != a.parent)
        .unwrap();
    let mut wsb = Workspace::new(&b);
    let e = try_h_and_c(&a, &mut wsb, &[0.0; 6], &[0.0; 6]).unwrap_err();
    assert!(e.to_string().contains("another tree"), "{e}");
    // a balance motion of the 3-link chain used with the flywheel
    let motion3 = BalanceMotion::default_for(&chain3).unwrap();
    let mut ws = Workspace::new(&fly);
    assert_size(
        Balance::at(&fly, &mut ws, &motion3, &[0.0; 2], &[0.0; 2]).unwrap_err(),
        "Balance::update",
        "motion (weights W)",
        1,
        2,
    );
    // a Balance made for another motion
    let motion = BalanceMotion::default_for(&fly).unwrap();
    let mut wrong = Balance::new(1);
    h_and_c(&fly, &mut ws, &[0.0; 2], &[0.0; 2]);
    let e = wrong.update(&fly, &ws, &motion, &[0.0; 2]).unwrap_err();
    assert!(e.to_string().contains("Balance::new(motion.n3())"), "{e}");
}

#[test]
fn a_singular_mass_matrix_names_the_body() {
    let m = Model::from_toml_str(
        r#"
[[body]]
name = "stick"
parent = "ground"
joint = "revolute"
mass = 1.0
com = [0.0, 0.5]
[[body]]
name = "ghost"
parent = "stick"
joint = "revolute"
at = [0.0, 1.0]
mass = 0.0
"#,
        "ghost.toml",
    )
    .unwrap();
    let mut ws = Workspace::new(&m);
    let e = forward_dynamics(&m, &mut ws, &[0.0; 2], &[0.0; 2], &[0.0; 2])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("singular") && e.contains("joint 2") && e.contains("\"ghost\""),
        "{e}"
    );
}

const STICK: &str = r#"
gravity = 9.81
[[body]]
name = "stick"
parent = "ground"
joint = "revolute"
mass = 1.0
com = [0.0, 0.5]
inertia = 0.1
[[body]]
name = "wheel"
parent = "stick"
joint = "revolute"
at = [0.0, 1.0]
mass = 1.0
"#;

#[test]
fn magnitudes_outside_the_stated_ranges_are_named() {
    for (from, to, needles) in [
        (
            "gravity = 9.81",
            "gravity = 1e308",
            &["gravity", "1e308", "range"][..],
        ),
        (
            "gravity = 9.81",
            "gravity = 1e-9",
            &["gravity", "range"][..],
        ),
        (
            "mass = 1.0\ncom",
            "mass = 1e308\ncom",
            &["stick", "mass", "1e308", "range"][..],
        ),
        (
            "mass = 1.0\ncom",
            "mass = 1e-320\ncom",
            &["stick", "mass", "range"][..],
        ),
        (
            "com = [0.0, 0.5]",
            "com = [0.0, 1e300]",
            &["stick", "com", "1e300"][..],
        ),
        (
            "at = [0.0, 1.0]",
            "at = [1e5, 1.0]",
            &["wheel", "at", "1e5"][..],
        ),
        (
            "inertia = 0.1",
            "inertia = 1e300",
            &["stick", "inertia", "1e300"][..],
        ),
    ] {
        assert!(STICK.contains(from), "{from}");
        let e = Model::from_toml_str(&STICK.replacen(from, to, 1), "stick.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("stick.toml"), "{e}");
        for n in needles {
            assert!(e.contains(n), "{to}: {e:?} lacks {n:?}");
        }
    }
    // a balance motion whose scale underflows D
    let m = Model::from_toml_str(STICK, "stick.toml").unwrap();
    let e = BalanceMotion::new(&m, &[1e-320]).unwrap_err().to_string();
    assert!(e.contains("largest weight"), "{e}");
    // a one-body model's error names the file
    let one = Model::from_toml_str(
        "[[body]]\nname = \"s\"\nparent = \"ground\"\njoint = \"revolute\"\nmass = 1.0\ncom = [0, 1]\n",
        "one-body.toml",
    )
    .unwrap();
    let e = BalanceMotion::default_for(&one).unwrap_err().to_string();
    assert!(
        e.contains("one-body.toml") && e.contains("no actuated joint"),
        "{e}"
    );
}

#[test]
fn conflicting_keys_in_json_and_the_internal_marker_are_refused() {
    let body =
        r#"{"name": "s", "parent": "ground", "joint": "revolute", "mass": 1.0, "com": [0, 1]}"#;
    let w = r#"{"name": "w", "parent": "s", "joint": "revolute", "mass": 1.0, "at": [0, 1]}"#;
    let good = format!(r#"{{"body": [{body}, {w}]}}"#);
    assert!(Model::from_json_str(&good, "m.json").is_ok());
    let top = format!(r#"{{"gravity": 9.81, "gravity": 1.0, "body": [{body}, {w}]}}"#);
    let e = Model::from_json_str(&top, "m.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("m.json") && e.contains("`gravity` is given twice"),
        "{e}"
    );
    let inner = good.replace(r#""mass": 1.0, "at""#, r#""mass": 1.0, "mass": 2.0, "at""#);
    let e = Model::from_json_str(&inner, "m.json")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`mass` is given twice") && e.contains("1.0") && e.contains("2.0"),
        "{e}"
    );
    // the marker that carries TOML's nan/inf is not reachable from JSON or TOML strings
    let marker = good.replace(
        r#""mass": 1.0, "at""#,
        r#""mass": "\u0000non-finite:1.0", "at""#,
    );
    let e = Model::from_json_str(&marker, "m.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("NUL"), "{e}");
    let toml_marker = STICK.replacen(
        "mass = 1.0\ncom",
        "mass = \"\\u0000non-finite:1.0\"\ncom",
        1,
    );
    let e = Model::from_toml_str(&toml_marker, "m.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("NUL"), "{e}");
    // TOML's own nan is still reported as non-finite
    let e = Model::from_toml_str(
        &STICK.replacen("inertia = 0.1", "inertia = nan", 1),
        "m.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("finite"), "{e}");
}

#[test]
fn one_pole_validation_and_computed_back_poles_checked() {
    // the same limit for every list: balance poles, zeros, motion poles
    let big = format!("-{}", 2.0 * MAX_POLE);
    let e = PoleSet::parse(&format!("{big},-1,-1,-1"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("beyond") && e.contains("rad/s"), "{e}");
    assert!(PoleSet::parse("-1e300,-1,-1,-1").is_err());
    assert!(PoleSet::parse("-1e9,-1e9,-1e9,-1e9").is_err());
    assert!(ZeroSet::parse(&big).is_err());
    assert!(MotionGains::parse(&format!("{big},-1")).is_err());
    // -1/Tc for a Tc so small that the pole passes the limit
    let p = PoleSet::parse("-1/Tc,-20,-20,-20").unwrap();
    assert!(p.resolve(1e-7).is_err());
    // the paper's design passes the check; a pole set at the limit does too
    let (y1, y2): (f64, f64) = (4.0, -0.407_747);
    let tc = (-y2 / y1).sqrt();
    let plant = LinearPlant::new(y1, y2);
    assert_eq!(plant.Tc, tc);
    let d = Design::new(&p, &ZeroSet::parse("-20,-20").unwrap(), &plant).unwrap();
    let lambda = p.resolve(tc).unwrap();
    let back = d.poles.map(|[re, im]| C64::new(re, im));
    assert!(pole_mismatch(&lambda, &back) < 1e-4);
    assert!(Design::new(
        &PoleSet::parse("-1e5,-1e5,-1e5,-1e5").unwrap(),
        &ZeroSet::none(),
        &plant
    )
    .is_ok());
    // computed-back poles far from the requested ones, or unstable: an error that lists both
    let req = [C64::new(-10.0, 0.0); 4];
    let mut got = req;
    got[3] = C64::new(2.0, 0.0);
    let e = check_realised(&req, &got).unwrap_err().to_string();
    assert!(
        e.contains("do not realise") && e.contains("unstable"),
        "{e}"
    );
    got[3] = C64::new(
        -10.0 * (1.0 + 2.0 * tiptoe_core::design::POLE_TOLERANCE),
        0.0,
    );
    assert!(check_realised(&req, &got).is_err());
    got[3] = C64::new(
        -10.0 * (1.0 + 0.5 * tiptoe_core::design::POLE_TOLERANCE),
        0.0,
    );
    assert!(check_realised(&req, &got).is_ok());
}
