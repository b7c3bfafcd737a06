//! `tiptoe import`: the bundled URDFs give the models of the TOML files (same H, C and balance model),
//! and every class of URDF that is not planar or not supported is refused with a message naming it.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tiptoe_core::{h_and_c, Balance, BalanceMotion, Joint, Model, Workspace};
use tiptoe_sim::urdf::{import_file, import_str, Plane, UrdfError};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// H, C and (where it exists) the balance model of `a` and `b` agree at random states. The URDFs print
/// the TOML files' decimals and the import only adds zeros and multiplies by ones, so 1e-12 relative.
fn assert_same_dynamics(a: &Model, b: &Model, what: &str) {
    assert_eq!(a.dof(), b.dof(), "{what}");
    let n = a.dof();
    let (mut wa, mut wb) = (Workspace::new(a), Workspace::new(b));
    let ma = BalanceMotion::default_for(a).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut balanced = 0;
    for _ in 0..50 {
        let q: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        h_and_c(a, &mut wa, &q, &qd);
        h_and_c(b, &mut wb, &q, &qd);
        let scale = 1.0 + wa.H.abs().max() + wa.C.abs().max();
        assert!(
            (&wa.H - &wb.H).abs().max() <= 1e-12 * scale,
            "{what}: H at {q:?}"
        );
        assert!(
            (&wa.C - &wb.C).abs().max() <= 1e-12 * scale,
            "{what}: C at {q:?}"
        );
        let (ba, bb) = (
            Balance::at(a, &mut wa, &ma, &q, &qd),
            Balance::at(b, &mut wb, &ma, &q, &qd),
        );
        match (ba, bb) {
            (Ok(x), Ok(y)) => {
                balanced += 1;
                for (u, v, name) in [
                    (x.Y1, y.Y1, "Y1"),
                    (x.Y2, y.Y2, "Y2"),
                    (x.Tc, y.Tc, "Tc"),
                    (x.Gv, y.Gv, "Gv"),
                ] {
                    assert!(
                        (u - v).abs() <= 1e-10 * (1.0 + u.abs()),
                        "{what}: {name} {u} vs {v}"
                    );
                }
            }
            (Err(x), Err(y)) => assert_eq!(x.to_string(), y.to_string()),
            (x, y) => panic!("{what}: balance model exists in one only: {x:?} / {y:?}"),
        }
    }
    assert!(
        balanced > 10,
        "{what}: too few states with a balance model ({balanced})"
    );
}

#[test]
fn the_bundled_urdfs_are_the_toml_models() {
    for name in ["flywheel", "double-pendulum", "triple-pendulum", "acrobot"] {
        let urdf = root().join(format!("models/urdf/{name}.urdf"));
        let toml = Model::from_file(root().join(format!("models/{name}.toml"))).unwrap();
        for plane in [None, Some(Plane::XZ)] {
            let imp = import_file(&urdf, plane).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(imp.plane, Plane::XZ);
            assert_same_dynamics(&imp.model, &toml, name);
            // the model file it writes reads back as the same model
            let again = Model::from_toml_str(&imp.to_toml(name), name).unwrap();
            assert_same_dynamics(&again, &toml, name);
        }
    }
    // what is kept and what is ignored is said
    let fly = import_file(root().join("models/urdf/flywheel.urdf"), None).unwrap();
    assert_eq!(fly.effort_limits, vec![(2, 40.0)]);
    let acro = import_file(root().join("models/urdf/acrobot.urdf"), None).unwrap();
    assert!(
        acro.notes
            .iter()
            .any(|n| n.contains("ignored") && n.contains("damping 0.1")),
        "{:?}",
        acro.notes
    );
}

/// A two-link URDF: ground -(support)-> a -(j2)-> b, with the pieces to vary.
fn two_link(support: &str, j2: &str, b_inertial_xyz: &str) -> String {
    format!(
        r#"<robot name="test">
  <link name="ground"/>
  <link name="a"><inertial><origin xyz="0 0 0.5"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0"/></inertial></link>
  <link name="b"><inertial><origin xyz="{b_inertial_xyz}"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.25" iyz="0" izz="0"/></inertial></link>
  <joint name="support" {support}><parent link="ground"/><child link="a"/></joint>
  <joint name="j2" {j2}><parent link="a"/><child link="b"/><origin xyz="0 0 1"/></joint>
</robot>"#
    )
}

const REV: &str = r#"type="continuous"><axis xyz="0 -1 0"/"#;

fn refused(text: &str, plane: Option<Plane>) -> UrdfError {
    import_str(text, "robot.urdf", plane).expect_err("should be refused")
}

#[test]
fn a_flipped_axis_and_a_fixed_link_are_handled_and_said() {
    // the same flywheel, the wheel's joint turning about +y, and the wheel a separate link fixed to a hub
    let text = r#"<robot name="fw">
  <link name="ground"/>
  <link name="stick"><inertial><origin xyz="0 0 0.5"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="hub"><inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.125" iyz="0" izz="0"/></inertial></link>
  <link name="rim"><inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.125" iyz="0" izz="0"/></inertial></link>
  <joint name="support" type="continuous"><parent link="ground"/><child link="stick"/><axis xyz="0 -1 0"/></joint>
  <joint name="wheel" type="continuous"><parent link="stick"/><child link="hub"/><origin xyz="0 0 1"/><axis xyz="0 1 0"/></joint>
  <joint name="weld" type="fixed"><parent link="hub"/><child link="rim"/></joint>
</robot>"#;
    let imp = import_str(text, "fw.urdf", None).unwrap();
    assert!(
        imp.notes
            .iter()
            .any(|n| n.contains("\"wheel\"") && n.contains("minus")),
        "{:?}",
        imp.notes
    );
    let fly = Model::from_file(root().join("models/flywheel.toml")).unwrap();
    // the flipped joint only changes the sign of q2: the balance model at q2 = 0 is the same
    assert_eq!(imp.model.dof(), 2);
    assert!((imp.model.mass[2] - 1.0).abs() < 1e-15 && (imp.model.inertia[2] - 0.25).abs() < 1e-15);
    assert_same_dynamics(&imp.model, &fly, "merged flywheel");
}

#[test]
fn a_prismatic_joint_becomes_a_slider() {
    let text = two_link(
        REV,
        r#"type="prismatic"><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="30" velocity="2"/"#,
        "0 0 0",
    );
    let imp = import_str(&text, "slider.urdf", None).unwrap();
    assert_eq!(imp.model.joint[2], Joint::PrismaticX);
    assert_eq!(imp.effort_limits, vec![(2, 30.0)]);
}

#[test]
fn every_refusal_names_its_joint_or_link() {
    let cases: Vec<(String, Option<Plane>, &[&str])> = vec![
        // not planar: an axis not normal to the given plane
        (
            two_link(REV, r#"type="continuous"><axis xyz="1 0 0"/"#, "0 0 0"),
            Some(Plane::XZ),
            &["\"j2\"", "not planar", "not normal to the xz plane"],
        ),
        // not planar: two joints in different planes (found from the axes)
        (
            two_link(REV, r#"type="continuous"><axis xyz="0 0 1"/"#, "0 0 0"),
            None,
            &["\"j2\"", "xy plane", "\"support\""],
        ),
        // not planar: an oblique axis
        (
            two_link(REV, r#"type="continuous"><axis xyz="0 0.6 0.8"/"#, "0 0 0"),
            None,
            &["\"j2\"", "along none of x, y, z"],
        ),
        // not planar: floating and ball joints
        (
            two_link(REV, r#"type="floating""#, "0 0 0"),
            None,
            &["\"j2\"", "floating joint"],
        ),
        (
            two_link(REV, r#"type="spherical""#, "0 0 0"),
            None,
            &["\"j2\"", "ball"],
        ),
        // not planar: a mass off the plane
        (
            two_link(REV, r#"type="continuous"><axis xyz="0 -1 0"/"#, "0 0.1 0"),
            None,
            &["link \"b\"", "centre of mass is 0.1000 m off"],
        ),
        // not planar: a frame tilted out of the plane
        (
            two_link(
                r#"type="continuous"><axis xyz="0 -1 0"/><origin xyz="0 0 0" rpy="0.3 0 0"/"#,
                REV,
                "0 0 0",
            ),
            Some(Plane::XZ),
            &["link \"a\"", "tilted"],
        ),
        // not supported: a URDF planar joint, a mimic joint, a prismatic support, an oblique slider
        (
            two_link(REV, r#"type="planar"><axis xyz="0 -1 0"/"#, "0 0 0"),
            None,
            &["\"j2\"", "not supported", "two translational"],
        ),
        (
            two_link(
                REV,
                r#"type="continuous"><axis xyz="0 -1 0"/><mimic joint="support"/"#,
                "0 0 0",
            ),
            None,
            &["\"j2\"", "mimic"],
        ),
        (
            two_link(
                r#"type="prismatic"><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/"#,
                REV,
                "0 0 0",
            ),
            Some(Plane::XZ),
            &["\"support\"", "must be revolute"],
        ),
        (
            two_link(
                REV,
                r#"type="prismatic"><axis xyz="0.6 0 0.8"/><limit lower="-1" upper="1" effort="1" velocity="1"/"#,
                "0 0 0",
            ),
            None,
            &["\"j2\"", "along neither"],
        ),
    ];
    for (text, plane, want) in cases {
        let e = refused(&text, plane).to_string();
        assert!(e.starts_with("robot.urdf: "), "{e}");
        for w in want {
            assert!(e.contains(w), "{w:?} missing from: {e}");
        }
    }
    // two moving joints on the ground
    let two = r#"<robot name="two">
  <link name="ground"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0"/></inertial></link>
  <link name="b"><inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0"/></inertial></link>
  <joint name="left" type="continuous"><parent link="ground"/><child link="a"/><axis xyz="0 -1 0"/></joint>
  <joint name="right" type="continuous"><parent link="ground"/><child link="b"/><axis xyz="0 -1 0"/></joint>
</robot>"#;
    let e = refused(two, None).to_string();
    assert!(
        e.contains("one point") && e.contains("\"left\"") && e.contains("\"right\""),
        "{e}"
    );
    // not URDF at all, and a missing file
    let e = refused("<robot name=\"x\"><link></robot>", None).to_string();
    assert!(e.contains("not valid URDF"), "{e}");
    let e = import_file("no-such.urdf", None).unwrap_err().to_string();
    assert!(
        e.contains("no-such.urdf") && e.contains("cannot read"),
        "{e}"
    );
}
