//! Name, unit and meaning of each column of `trajectory.csv` (written beside it as `columns.json`).
//!
//! Units follow the joints: a revolute joint's q is in rad, its q̇ in rad/s and its τ in N·m; a
//! prismatic joint's in m, m/s and N. The balance coordinates y2, y3 take the unit of their joint,
//! and the balance model's units follow y2 (see [`tiptoe_core::units`]).

use serde::Serialize;
use tiptoe_core::units::{q_unit, BalanceUnits};
use tiptoe_core::Model;

/// One column of a trajectory table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Column {
    /// The header name, e.g. `q2`.
    pub name: String,
    /// SI unit (`""` for a flag or a plain number).
    pub unit: String,
    /// What it holds.
    pub meaning: String,
}

/// The unit of y_k: that of the actuated joints when they share one, else `"rad or m"` (a
/// balance motion mixing revolute and prismatic joints takes the unit of its first joint).
fn y_unit(model: &Model) -> &'static str {
    let n = model.dof();
    let units: Vec<&str> = (2..=n).map(|i| q_unit(model, i)).collect();
    match units.first() {
        Some(u) if units.iter().all(|v| v == u) => u,
        Some(_) => "rad or m",
        None => "rad",
    }
}

/// Describes each of `names` (as made by [`crate::sim::columns`]) for the robot `model`; a name it
/// does not know gets an empty unit and meaning, so the description never hides a column.
pub fn describe(names: &[String], model: &Model) -> Vec<Column> {
    let y = y_unit(model);
    let bu = BalanceUnits::new(y);
    let vel = |u: &str| format!("{u}/s");
    let force = |u: &str| if u == "rad" { "N·m" } else { "N" };
    names
        .iter()
        .map(|name| {
            let idx = |p: &str, s: &str| {
                name.strip_prefix(p)
                    .and_then(|r| r.strip_suffix(s))
                    .and_then(|d| d.parse::<usize>().ok())
                    .filter(|i| (1..=model.dof()).contains(i))
            };
            let (unit, meaning): (String, String) = match name.as_str() {
                "t" => ("s".into(), "time".into()),
                "qf" => (y.into(), "the acausally filtered command of y2 (Eq 39)".into()),
                "L" => ("N·m·s".into(), "angular momentum about the support point, as the controller senses it (Eq 4)".into()),
                "Ld" => ("N·m".into(), "L̇ sensed by the controller".into()),
                "Ldd" => ("N·m/s".into(), "L̈ sensed by the controller".into()),
                "Lddd" => ("N·m/s²".into(), "L⃛ commanded by the balance controller (Eq 27/48)".into()),
                "Y1" => (bu.Y1.clone(), "plant gain Y1 of the controller's model (Eq 12)".into()),
                "Y2" => (bu.Y2.clone(), "plant gain Y2 of the controller's model (Eq 12)".into()),
                "Tc" => ("s".into(), "toppling time constant of the controller's model (Eq 20)".into()),
                "Gv" => (bu.Gv.clone(), "velocity gain Gv(y2) of the controller's model (Eq 24)".into()),
                "u" => (y.into(), "the input u = qf + α1 q̇f + α2 q̈f of the balance controller (Eq 39)".into()),
                "q1_bias_estimate" => ("rad".into(), "the IMU drift compensation's estimate of the q1 error".into()),
                "lean" => ("rad".into(), "lean angle atan2(cx, cy) of the true robot's CoM".into()),
                "cx" => ("m".into(), "horizontal CoM position of the true robot relative to the support".into()),
                _ => {
                    if let Some(i) = idx("q", "") {
                        (q_unit(model, i).into(), format!("position of joint {i}"))
                    } else if let Some(i) = idx("qd", "") {
                        (vel(q_unit(model, i)), format!("velocity of joint {i}"))
                    } else if let Some(i) = idx("tau_cmd", "") {
                        (force(q_unit(model, i)).into(), format!("force commanded at joint {i}, before the actuator's limits"))
                    } else if let Some(i) = idx("tau", "") {
                        (force(q_unit(model, i)).into(), format!("force applied at joint {i}"))
                    } else if let Some(i) = idx("sat", "") {
                        ("".into(), format!("1 when joint {i}'s actuator limited the force, else 0"))
                    } else if let Some(k) = idx("y", "c") {
                        (y.into(), format!("command of y{k} (y2: balance coordinate)"))
                    } else if let Some(k) = idx("y", "") {
                        (y.into(), format!("y{k}, the balance (k = 2) or other motion coordinate of the true robot"))
                    } else if let Some(j) = idx("Gv_q", "") {
                        (format!("m/{}", q_unit(model, j)), format!("velocity gain Gv(q{j}) of the true robot (Eq 24)"))
                    } else {
                        (String::new(), String::new())
                    }
                }
            };
            Column {
                name: name.clone(),
                unit,
                meaning,
            }
        })
        .collect()
}

/// The name figures give a trajectory column, one naming across all figures: the paper's symbols
/// with their indices and the suffixes `c` (command) and `f` (filtered) written plainly after them,
/// never with an underscore (`q2`, `y2c`, `y2f` for the column `qf`, `Y1`, `Tc`); Greek where the
/// paper writes Greek (`tau2` is `τ2`, `tau_cmd2` is `τ2c`, the force commanded); time derivatives
/// as dots over the symbol (`qd2` is `q̇2`, `Ld` `L̇`, `Ldd` `L̈`, `Lddd` `L⃛`; the PNGs draw the dots,
/// [`crate::marks`]); a gain with its coordinate (`Gv` is `Gv(y2)`, `Gv_q2` is `Gv(q2)`). Any other
/// column keeps its name.
pub fn display_name(column: &str) -> String {
    let index = |prefix: &str| {
        column
            .strip_prefix(prefix)
            .filter(|r| !r.is_empty() && r.bytes().all(|b| b.is_ascii_digit()))
    };
    let fixed = match column {
        "qf" => Some("y2f"),
        "Ld" => Some("L\u{307}"),
        "Ldd" => Some("L\u{308}"),
        "Lddd" => Some("L\u{20db}"),
        "Gv" => Some("Gv(y2)"),
        "q1_bias_estimate" => Some("q1 bias estimate"),
        _ => None,
    };
    if let Some(f) = fixed {
        return f.to_string();
    }
    if let Some(i) = index("tau_cmd") {
        format!("τ{i}c")
    } else if let Some(i) = index("tau") {
        format!("τ{i}")
    } else if let Some(i) = index("qd") {
        format!("q\u{307}{i}")
    } else if let Some(j) = index("Gv_q") {
        format!("Gv(q{j})")
    } else {
        column.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_column_of_a_run_is_described() {
        use tiptoe_core::command::CommandSpec;
        use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
        use tiptoe_core::{
            Featherstone, FeatherstoneSettings, FilterKind, FilterSettings, GainSchedule, Plan,
            PlanSpec,
        };
        let m = Model::chain(3, 1.0, 1.0).unwrap();
        let plan = Plan::new(
            &m,
            &PlanSpec {
                commands: vec![
                    CommandSpec {
                        initial: 0.0,
                        segments: vec![]
                    };
                    2
                ],
                W: vec![1.0, 0.0],
                redefinitions: vec![],
                start: 0.0,
                end: 1.0,
                filter: FilterSettings {
                    kind: FilterKind::None,
                    Tc: Some(0.3),
                    Tc_scale: 1.0,
                    horizon: None,
                    dt: 1e-3,
                },
            },
        )
        .unwrap();
        let law = Featherstone::new(
            m.clone(),
            plan,
            &FeatherstoneSettings {
                poles: PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
                zeros: ZeroSet::none(),
                motion: MotionGains::parse("-20,-20").unwrap(),
                schedule: GainSchedule::EveryTick,
                drift: None,
                keep_y2_from: None,
            },
        )
        .unwrap();
        let plant = crate::plant::TreePlant::new(
            m.clone(),
            crate::plant::FallWatch {
                max_lean: 1.0,
                ground: false,
            },
        )
        .unwrap();
        let names = crate::sim::columns(&plant, &law);
        let d = describe(&names, &m);
        assert_eq!(d.len(), names.len());
        for c in &d {
            assert!(!c.meaning.is_empty(), "column {} undescribed", c.name);
        }
        let get = |n: &str| d.iter().find(|c| c.name == n).unwrap().unit.clone();
        assert_eq!(get("q2"), "rad");
        assert_eq!(get("qd3"), "rad/s");
        assert_eq!(get("tau2"), "N·m");
        assert_eq!(get("Gv"), "m/rad");
        assert_eq!(get("sat2"), "");
    }
}
