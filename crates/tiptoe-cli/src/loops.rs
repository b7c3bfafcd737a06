//! `tiptoe inspect` and `tiptoe design` on a mechanism with kinematic loops
//! ([`tiptoe_core::LoopModel`]): the state is given in the independent coordinates y1..ym (joint 1
//! and the actuated joints), and the loops are closed from the assembled q = 0.
#![allow(non_snake_case)]

use crate::StateArgs;
use anyhow::{bail, Context, Result};
use serde_json::json;
use std::path::Path;
use std::process::ExitCode;
use tiptoe_core::fmt::{g, list};
use tiptoe_core::units::{loop_y2_unit, BalanceUnits};
use tiptoe_core::{Balance, BalanceMotion, LoopModel, LoopWorkspace};

/// A loop model closed at the command line's state.
pub struct Resolved {
    pub lm: LoopModel,
    pub lws: LoopWorkspace,
    pub y: Vec<f64>,
    pub yd: Vec<f64>,
    pub motion: BalanceMotion,
    pub balanced_q1: Option<f64>,
}

pub fn resolve(lm: LoopModel, s: &StateArgs) -> Result<Resolved> {
    let m = lm.dof();
    let names = lm.independent_names().join(", ");
    let y = s.q.clone().unwrap_or_else(|| vec![0.0; m]);
    let yd = s.qd.clone().unwrap_or_else(|| vec![0.0; m]);
    for (flag, v) in [("--q", &y), ("--qd", &yd)] {
        if v.len() != m {
            bail!(
                "{flag}: {} values given; {} has kinematic loops, and its state is given in its {m} \
                 independent coordinates ({names}), the joints the loops do not move",
                v.len(),
                lm.tree.source
            );
        }
    }
    let motion = match &s.y2 {
        Some(w) => lm.balance_motion(w)?,
        None => lm.default_motion()?,
    };
    let (lws, y, bq1) = lm.closed_at(&y, &yd, s.balanced)?;
    Ok(Resolved {
        lm,
        lws,
        y,
        yd,
        motion,
        balanced_q1: bq1,
    })
}

/// The balance model at the resolved state (an error, with the fields filled as far as they are
/// defined, where it does not exist).
pub fn balance(r: &Resolved) -> (Balance, tiptoe_core::Result<()>) {
    let mut b = Balance::new(r.motion.n3());
    let status = b.update_loops(&r.lm, &r.lws, &r.motion, &r.yd);
    (b, status)
}

/// A matrix's rows (nalgebra stores by column).
macro_rules! rows {
    ($m:expr) => {
        $m.row_iter()
            .map(|r| r.iter().copied().collect::<Vec<f64>>())
            .collect::<Vec<_>>()
    };
}

fn num(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

pub fn inspect(
    path: &Path,
    lm: LoopModel,
    s: &StateArgs,
    as_json: bool,
    picture: Option<&Path>,
) -> Result<ExitCode> {
    let mut r = resolve(lm, s)?;
    if let Some(file) = picture {
        // the tree drawn at the closed configuration; the workspace's kinematics stay those of q
        let q = r.lws.q.clone();
        let pose = tiptoe_sim::pose::Pose::at(&r.lm.tree, &mut r.lws.tree, &q);
        let label = format!("y = {}", list(&r.y));
        crate::inspect_common::draw(file, &r.lm.tree.name, label, pose)?;
    }
    let (lm, lws) = (&r.lm, &r.lws);
    let sum = lm.summary(lws);
    let (b, status) = balance(&r);
    let where_ = path.display().to_string();
    crate::finite::check(
        &where_,
        &[
            ("H", lws.H.as_slice()),
            ("C", lws.C.as_slice()),
            ("G", lws.G.as_slice()),
            ("g", lws.g.as_slice()),
            ("the CoM", &sum.com),
            ("L", &[b.L]),
        ],
    )?;
    let units = BalanceUnits::new(loop_y2_unit(lm, &r.motion));
    let dependent: Vec<&str> = lm
        .dependent
        .iter()
        .map(|&j| lm.tree.names[j].as_str())
        .collect();
    if as_json {
        let mut out = json!({
            "model": lm.tree.name,
            "loops": lm.loops.iter().map(|l| l.name.clone()).collect::<Vec<_>>(),
            "independent": lm.independent, "dependent": lm.dependent,
            "y": r.y, "yd": r.yd, "q": lws.q, "qd": lws.qd,
            "H": rows!(lws.H), "C": lws.C.as_slice(),
            "G": rows!(lws.G), "g": lws.g.as_slice(),
            "mass": sum.mass, "com": sum.com, "com_velocity": sum.com_velocity,
            "L": b.L, "Ld": b.Ld, "Ldd": b.Ldd,
            "linear_momentum": sum.linear_momentum,
            "kinetic_energy": sum.kinetic_energy, "potential_energy": sum.potential_energy,
            "y2": r.motion.W, "y3_coordinates": r.motion.y3_joints,
            "D": num(b.D), "Y1": num(b.Y1), "Y2": num(b.Y2),
            "E": b.E, "Y3": b.Y3.iter().map(|&x| num(x)).collect::<Vec<_>>(),
            "Tc": num(b.Tc), "Gv": num(b.Gv),
            "angular_velocity_gain": num(b.angular_velocity_gain),
            "units": serde_json::to_value(&units)?,
            "columns": columns(&units),
        });
        if let Some(q1) = r.balanced_q1 {
            out["balanced_q1"] = json!(q1);
        }
        if let Err(e) = &status {
            out["error"] = json!(e.to_string());
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} ({}): {} tree joints and {} loop joint(s) [{}]",
            lm.tree.name,
            path.display(),
            lm.tree.dof(),
            lm.loops.len(),
            lm.loops
                .iter()
                .map(|l| l.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!(
            "independent coordinates y1..y{} = joints {:?} ({}); moved by the loops: joints {:?} ({})",
            lm.dof(),
            lm.independent,
            lm.independent_names().join(", "),
            lm.dependent,
            dependent.join(", ")
        );
        if let Some(q1) = r.balanced_q1 {
            println!(
                "--balanced: y1 = q1 = {} rad puts the CoM above the support",
                g(q1)
            );
        }
        println!("y  = {}", list(&r.y));
        println!("ẏ  = {}", list(&r.yd));
        println!("tree joints, loops closed: q = {}", list(&lws.q));
        println!("                      q̇ = G ẏ = {}", list(&lws.qd));
        crate::inspect_common::print_whole_robot(&sum, &b);
        println!("H = Gᵀ H_tree G over y1..y{}:", lm.dof());
        for row in rows!(lws.H) {
            println!("  {}", list(&row));
        }
        println!("C = Gᵀ (C_tree + H_tree g) = {}", list(lws.C.as_slice()));
        println!("G (q̇ = G ẏ), rows q1..q{}:", lm.tree.dof());
        for row in rows!(lws.G) {
            println!("  {}", list(&row));
        }
        println!("g (q̈ = G ÿ + g) = {}", list(lws.g.as_slice()));
        println!(
            "balance motion W over y2..y{} = {} (y3 = coordinates {:?})",
            lm.dof(),
            list(&r.motion.W),
            r.motion.y3_joints
        );
        crate::inspect_common::print_balance(&b, &units, &status);
    }
    Ok(crate::inspect_common::exit_code(&status))
}

/// The balance model that `tiptoe design` designs for, with the robot's name, y and y2's unit.
pub fn design_balance(
    path: &Path,
    lm: LoopModel,
    s: &StateArgs,
) -> Result<(String, Vec<f64>, Balance, &'static str)> {
    let r = resolve(lm, s)?;
    let (b, status) = balance(&r);
    status.with_context(|| format!("{} at y = {:?}", path.display(), r.y))?;
    let unit = loop_y2_unit(&r.lm, &r.motion);
    Ok((r.lm.tree.name.clone(), r.y, b, unit))
}

/// Name, unit and meaning of every key of `inspect --json` on a loop model.
fn columns(u: &BalanceUnits) -> serde_json::Value {
    use crate::inspect_common::{balance_columns, column as c, robot_columns};
    let mut v = vec![
        c("model", "", "the robot's name"),
        c("loops", "", "the loop joints' names"),
        c(
            "independent",
            "",
            "tree joint numbers of the independent coordinates y1..ym",
        ),
        c(
            "dependent",
            "",
            "tree joint numbers of the joints the loops move",
        ),
        c(
            "y",
            "rad or m per coordinate",
            "independent coordinates y1..ym",
        ),
        c("yd", "rad/s or m/s per coordinate", "their velocities"),
        c(
            "q",
            "rad or m per joint",
            "the tree's joint positions with the loops closed",
        ),
        c(
            "qd",
            "rad/s or m/s per joint",
            "the tree's joint velocities G ẏ",
        ),
        c(
            "H",
            "kg·m², kg·m or kg",
            "loop-closed inertia matrix Gᵀ H G over y1..ym",
        ),
        c("C", "N·m or N", "loop-closed bias Gᵀ (C + H g) over y1..ym"),
        c("G", "", "q̇ = G ẏ, rows q1..qn, columns y1..ym"),
        c("g", "rad/s² or m/s² per joint", "q̈ = G ÿ + g"),
    ];
    v.extend(robot_columns());
    v.push(c(
        "y2",
        "per coordinate: [y_k]/[y2]",
        "the balance motion W over y2..ym",
    ));
    v.push(c(
        "y3_coordinates",
        "",
        "numbers of the y3 coordinates among y2..ym",
    ));
    v.extend(balance_columns(u));
    serde_json::Value::Array(v)
}
