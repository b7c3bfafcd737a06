//! SI units of the balance model's quantities, which follow the joint that the balance coordinate
//! y2 moves: rad for a revolute joint, m for a prismatic one (so Gv is m/rad or m/m).
//!
//! y2 is defined by the direction W over q2..qn as `y2 = q_p / W_p` with p the first joint of
//! non-zero weight (see [`BalanceMotion`]), so its unit is that joint's unit.
#![allow(non_snake_case)]

use crate::{BalanceMotion, Joint, Model};

/// The unit of a joint's coordinate: `"rad"` (revolute) or `"m"` (prismatic).
pub fn joint_unit(joint: Joint) -> &'static str {
    match joint {
        Joint::Revolute => "rad",
        Joint::PrismaticX | Joint::PrismaticY => "m",
    }
}

/// The unit of joint `i`'s coordinate q_i (i = 1..=n).
pub fn q_unit(model: &Model, i: usize) -> &'static str {
    joint_unit(model.joint[i])
}

/// The unit of the balance coordinate y2 (and of u, qc, qf and q2's command).
pub fn y2_unit(model: &Model, motion: &BalanceMotion) -> &'static str {
    joint_unit(model.joint[motion.pivot + 2])
}

/// The unit of a loop model's balance coordinate y2: that of the independent joint its motion's
/// pivot is.
pub fn loop_y2_unit(lm: &crate::LoopModel, motion: &BalanceMotion) -> &'static str {
    joint_unit(lm.tree.joint[lm.independent[motion.pivot + 1]])
}

/// The units of the balance model and of the controller's gains for a balance coordinate with
/// unit `y` (`"rad"` or `"m"`): each field is the unit of the quantity of the same name.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BalanceUnits {
    /// y2, u, qc, qf.
    pub y2: String,
    /// Y1 (Eq 12): `[y2]/(N·m·s²)`.
    pub Y1: String,
    /// Y2 (Eq 12): `[y2]/(N·m)`.
    pub Y2: String,
    /// Gv (Eq 24): `m/[y2]`.
    pub Gv: String,
    /// kq (Eq 27): `N·m/(s²·[y2])`.
    pub kq: String,
}

impl BalanceUnits {
    /// The units for a balance coordinate measured in `y` (`"rad"` or `"m"`).
    pub fn new(y: &str) -> BalanceUnits {
        BalanceUnits {
            y2: y.into(),
            Y1: format!("{y}/(N·m·s²)"),
            Y2: format!("{y}/(N·m)"),
            Gv: format!("m/{y}"),
            kq: format!("N·m/(s²·{y})"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prismatic_balance_joint_has_gv_in_metres_per_metre() {
        let model = Model::from_toml_str(
            r#"
[[body]]
name = "pole"
parent = "ground"
joint = "revolute"
mass = 1.0
com = [0.0, 0.5]
[[body]]
name = "slider"
parent = "pole"
joint = "prismatic-x"
at = [0.0, 1.0]
mass = 1.0
"#,
            "slider.toml",
        )
        .unwrap();
        let motion = BalanceMotion::default_for(&model).unwrap();
        assert_eq!(y2_unit(&model, &motion), "m");
        assert_eq!(BalanceUnits::new(y2_unit(&model, &motion)).Gv, "m/m");
        let fly = Model::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/flywheel.toml"
        ))
        .unwrap();
        let motion = BalanceMotion::default_for(&fly).unwrap();
        assert_eq!(BalanceUnits::new(y2_unit(&fly, &motion)).Gv, "m/rad");
    }
}
