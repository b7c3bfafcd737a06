//! Dotted-key overrides on the repository's scenarios: they land where the key says, win over a variant's
//! own `set`, are checked exactly like the file, and a bad one is refused with the key in the message.

use std::path::PathBuf;
use tiptoe_sim::overrides::Override;
use tiptoe_sim::scenario::{ScenarioSet, ScenarioSource};

fn scenario(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}.toml"))
}

fn set(list: &[&str]) -> Vec<Override> {
    list.iter().map(|s| Override::parse(s).unwrap()).collect()
}

fn load_err(name: &str, list: &[&str]) -> String {
    match ScenarioSet::load_with(scenario(name), &set(list)) {
        Ok(_) => panic!("{list:?} should have been refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn overrides_land_on_every_variant_and_are_recorded() {
    let ov = set(&[
        "servo.rate=100",
        "servo.delay=0.01",
        "sensors.seed=7",
        "controller.filter.Tc_scale=1.2",
        "actuator.2.max_torque=30",
        "time.end=3.5",
        "controller.poles=-1/Tc,-15,-15,-15",
    ]);
    let s = ScenarioSet::load_with(scenario("fig10-fig11-servo-noise-saturation"), &ov).unwrap();
    // q2 fast, q2 slow, each again with seeds 1-5, and with seeds 1-5 at the paper's noise density
    assert_eq!(s.variants.len(), 22);
    for v in &s.variants {
        let sp = &v.spec;
        assert_eq!(sp.servo.rate, Some(100.0));
        assert_eq!(sp.servo.delay, 0.01);
        assert_eq!(sp.sensors.seed, 7);
        assert_eq!(sp.controller.filter.Tc_scale, 1.2);
        assert_eq!(sp.actuator.len(), 1);
        assert_eq!(sp.actuator[0].max_torque, 30.0);
        assert_eq!(
            sp.actuator[0].damping, 2.0,
            "the other fields of the entry stay"
        );
        assert_eq!(sp.time.end, 3.5);
        // the override wins over the variant's own `set.controller.poles`
        assert_eq!(sp.controller.poles, "-1/Tc,-15,-15,-15");
        assert_eq!(v.overrides, ov);
    }
    // but the variant's other keys stay: "q2 slow" keeps its zeros
    assert_eq!(s.variants[1].spec.controller.zeros, "-3.5,-3.5");
    assert_eq!(s.base.time.end, 3.5, "the base sees the overrides too");
}

#[test]
fn body_changes_in_the_robot_and_in_the_controllers_model() {
    let src = ScenarioSource::read(scenario("fig05-tracking")).unwrap();
    let plain = src.variant(None, &[]).unwrap();
    let flywheel = |m: &tiptoe_core::Model| {
        let b = m.body_specs();
        let f = b.iter().find(|b| b.name == "flywheel").unwrap().clone();
        (f.mass, f.inertia)
    };
    assert_eq!(flywheel(&plain.robot), (1.0, 0.25));

    let s = src
        .variant(None, &set(&["robot.flywheel.mass=1.2"]))
        .unwrap();
    assert_eq!(flywheel(&s.robot), (1.2, 0.25));
    assert_eq!(
        flywheel(&s.controller_model),
        (1.0, 0.25),
        "the controller keeps the model file's robot"
    );

    let s = src
        .variant(
            None,
            &set(&["controller_model.flywheel.radius_of_gyration=0.53"]),
        )
        .unwrap();
    assert_eq!(flywheel(&s.robot), (1.0, 0.25));
    let (m, i) = flywheel(&s.controller_model);
    assert_eq!(m, 1.0);
    assert!((i - 0.53f64 * 0.53).abs() < 1e-15, "{i}");

    // fig09's variants already change the controller's model: the override edits that same entry
    let src9 = ScenarioSource::read(scenario("fig09-model-error")).unwrap();
    let s = src9
        .variant(
            Some("r = 0.47"),
            &set(&["controller_model.flywheel.radius_of_gyration=0.41"]),
        )
        .unwrap();
    let cm = s.spec.controller_model.as_ref().unwrap();
    assert_eq!(cm.change.len(), 1);
    assert_eq!(cm.change[0].radius_of_gyration, Some(0.41));
}

#[test]
fn a_bad_value_is_refused_by_the_scenario_checks_naming_the_key() {
    let e = load_err("fig10-fig11-servo-noise-saturation", &["servo.rate=-5"]);
    assert!(e.contains("servo.rate") && e.contains("positive"), "{e}");
    let e = load_err("fig05-tracking", &["controller.poles=-1/Tc,-20,+3,-20"]);
    assert!(e.contains("controller.poles"), "{e}");
    let e = load_err("fig05-tracking", &["robot.flywheel.mass=-1"]);
    assert!(e.contains("robot") && e.contains("mass"), "{e}");
    let e = load_err("fig05-tracking", &["robot.wheel.mass=2"]);
    assert!(
        e.contains("robot.change[0].body") && e.contains("\"wheel\""),
        "{e}"
    );
    // an actuator entry added by an override must still be complete
    let e = load_err("fig05-tracking", &["actuator.2.damping=1"]);
    assert!(
        e.contains("--set actuator.2.damping=1") && e.contains("max_torque"),
        "{e}"
    );
}

#[test]
fn a_key_or_type_that_does_not_fit_names_the_override() {
    let e = load_err("fig05-tracking", &["time.end=2", "servo.rat=100"]);
    assert!(
        e.contains("--set servo.rat=100") && e.contains("rat"),
        "{e}"
    );
    assert!(!e.contains("time.end"), "the first override is fine: {e}");
    let e = load_err("fig05-tracking", &["controller.poles=3"]);
    assert!(e.contains("--set controller.poles=3"), "{e}");
    let e = load_err("fig05-tracking", &["time.end.x=3"]);
    assert!(e.contains("time.end") && e.contains("not a table"), "{e}");
    let e = Override::parse("servo rate=3").unwrap_err().to_string();
    assert!(e.contains("servo rate"), "{e}");
    let e = ScenarioSource::read(scenario("fig10-fig11-servo-noise-saturation"))
        .unwrap()
        .variant(Some("q2 medium"), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("q2 medium") && e.contains("q2 fast"), "{e}");
}
