//! `tiptoe inspect`.
#![allow(non_snake_case)]

use crate::StateArgs;
use anyhow::Result;
use serde_json::json;
use std::path::Path;
use std::process::ExitCode;
use tiptoe_core::fmt::g;
use tiptoe_core::units::{y2_unit, BalanceUnits};
use tiptoe_core::{balanced_q1, h_and_c, summary, Balance, BalanceMotion, Model, Workspace};

/// A robot at a state, as the command line describes it.
pub struct Resolved {
    pub model: Model,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub motion: BalanceMotion,
    /// q1 chosen by `--balanced`.
    pub balanced_q1: Option<f64>,
}

pub fn resolve(path: &Path, s: &StateArgs) -> Result<Resolved> {
    let model = tiptoe_sim::bundled::load_model(path)?;
    let n = model.dof();
    let q = s.q.clone().unwrap_or_else(|| vec![0.0; n]);
    let qd = s.qd.clone().unwrap_or_else(|| vec![0.0; n]);
    model.check_vector("--q", &q)?;
    model.check_vector("--qd", &qd)?;
    let motion = match &s.y2 {
        Some(w) => BalanceMotion::new(&model, w)?,
        None => BalanceMotion::default_for(&model)?,
    };
    let mut q = q;
    let mut bq1 = None;
    if s.balanced {
        let mut ws = Workspace::new(&model);
        let q1 = balanced_q1(&model, &mut ws, &q)?;
        q[0] = q1;
        bq1 = Some(q1);
    }
    Ok(Resolved {
        model,
        q,
        qd,
        motion,
        balanced_q1: bq1,
    })
}

fn num(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

pub fn run(path: &Path, s: &StateArgs, as_json: bool, picture: Option<&Path>) -> Result<ExitCode> {
    crate::inspect_common::check_picture(picture)?;
    if let Some(lm) = tiptoe_sim::bundled::load_loop_model(path) {
        return crate::loops::inspect(path, lm?, s, as_json, picture);
    }
    let r = resolve(path, s)?;
    let (model, q, qd) = (&r.model, &r.q, &r.qd);
    let mut ws = Workspace::new(model);
    if let Some(file) = picture {
        let pose = tiptoe_sim::pose::Pose::at(model, &mut ws, q);
        let label = format!("q = {}", fmt_vec(q));
        crate::inspect_common::draw(file, &model.name, label, pose)?;
    }
    h_and_c(model, &mut ws, q, qd);
    let sum = summary(model, &ws);
    let mut b = Balance::new(r.motion.n3());
    let status = b.update(model, &ws, &r.motion, qd);
    let nb = model.dof() + 1;
    let H: Vec<Vec<f64>> = (0..nb)
        .map(|i| (0..nb).map(|j| ws.H[(i, j)]).collect())
        .collect();
    let C: Vec<f64> = ws.C.iter().copied().collect();
    let flat_H: Vec<f64> = ws.H.iter().copied().collect();
    crate::finite::check(
        &path.display().to_string(),
        &[
            ("H", &flat_H),
            ("C", &C),
            ("the mass m", &[sum.mass]),
            ("the CoM", &sum.com),
            ("the CoM velocity", &sum.com_velocity),
            ("the linear momentum", &sum.linear_momentum),
            ("the kinetic energy", &[sum.kinetic_energy]),
            ("the potential energy", &[sum.potential_energy]),
            ("L", &[b.L]),
            ("L̇", &[b.Ld]),
            ("L̈", &[b.Ldd]),
        ],
    )?;
    if status.is_ok() {
        crate::finite::check(
            &path.display().to_string(),
            &[
                ("D", &[b.D]),
                ("Y1", &[b.Y1]),
                ("Y2", &[b.Y2]),
                ("Y3", &b.Y3),
                ("Tc", &[b.Tc]),
                ("Gv", &[b.Gv]),
                ("the angular velocity gain", &[b.angular_velocity_gain]),
            ],
        )?;
    }
    let units = BalanceUnits::new(y2_unit(model, &r.motion));
    if as_json {
        let mut out = json!({
            "model": model.name,
            "q": q, "qd": qd,
            "H": H, "C": C,
            "mass": sum.mass, "com": sum.com, "com_velocity": sum.com_velocity,
            "L": b.L, "Ld": b.Ld, "Ldd": b.Ldd,
            "linear_momentum": sum.linear_momentum,
            "kinetic_energy": sum.kinetic_energy, "potential_energy": sum.potential_energy,
            "y2": r.motion.W, "y3_joints": r.motion.y3_joints,
            "D": num(b.D), "Y1": num(b.Y1), "Y2": num(b.Y2),
            "E": b.E, "Y3": b.Y3.iter().map(|&x| num(x)).collect::<Vec<_>>(),
            "Tc": num(b.Tc), "Gv": num(b.Gv),
            "angular_velocity_gain": num(b.angular_velocity_gain),
        });
        if let Some(q1) = r.balanced_q1 {
            out["balanced_q1"] = json!(q1);
        }
        out["units"] = serde_json::to_value(&units)?;
        out["columns"] = columns(&units);
        if let Err(e) = &status {
            out["error"] = json!(e.to_string());
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} ({}): {} joints + the fictitious joint 0",
            model.name,
            path.display(),
            model.dof()
        );
        if let Some(q1) = r.balanced_q1 {
            println!(
                "--balanced: q1 = {} rad puts the CoM above the support",
                g(q1)
            );
        }
        println!("q  = {}", fmt_vec(q));
        println!("q̇  = {}", fmt_vec(qd));
        crate::inspect_common::print_whole_robot(&sum, &b);
        println!("H (joint 0 first):");
        for row in &H {
            println!("  {}", fmt_vec(row));
        }
        println!("C = {}", fmt_vec(&C));
        println!(
            "balance motion W over q2..q{} = {} (y3 = joints {:?})",
            model.dof(),
            fmt_vec(&r.motion.W),
            r.motion.y3_joints
        );
        crate::inspect_common::print_balance(&b, &units, &status);
    }
    Ok(crate::inspect_common::exit_code(&status))
}

fn fmt_vec(v: &[f64]) -> String {
    tiptoe_core::fmt::list(v)
}

/// Name, unit and meaning of every key of `inspect --json`.
fn columns(u: &BalanceUnits) -> serde_json::Value {
    use crate::inspect_common::{balance_columns, column as c, robot_columns};
    let mut v = vec![
        c("model", "", "the robot's name"),
        c("q", "rad or m per joint", "joint positions q1..qn"),
        c("qd", "rad/s or m/s per joint", "joint velocities q̇1..q̇n"),
        c(
            "H",
            "kg·m², kg·m or kg by joint pair",
            "joint-space inertia matrix with the fictitious joint 0 first (Eq 8)",
        ),
        c(
            "C",
            "N·m or N per joint",
            "bias forces (gravity, Coriolis, centrifugal), joint 0 first (Eq 8)",
        ),
    ];
    v.extend(robot_columns());
    v.push(c(
        "y2",
        "per joint: [q_k]/[y2]",
        "the balance motion W over q2..qn",
    ));
    v.push(c("y3_joints", "", "joint numbers of the y3 coordinates"));
    v.extend(balance_columns(u));
    serde_json::Value::Array(v)
}
