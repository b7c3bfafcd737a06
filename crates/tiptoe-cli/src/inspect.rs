//! `tiptoe inspect`.
#![allow(non_snake_case)]

use crate::StateArgs;
use anyhow::Result;
use serde_json::json;
use std::path::Path;
use std::process::ExitCode;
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
    let model = Model::from_file(path)?;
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

pub fn run(path: &Path, s: &StateArgs, as_json: bool) -> Result<ExitCode> {
    let r = resolve(path, s)?;
    let (model, q, qd) = (&r.model, &r.q, &r.qd);
    let mut ws = Workspace::new(model);
    h_and_c(model, &mut ws, q, qd);
    let sum = summary(model, &ws);
    let mut b = Balance::new(r.motion.n3());
    let status = b.update(model, &ws, &r.motion, qd);
    let nb = model.dof() + 1;
    let H: Vec<Vec<f64>> = (0..nb)
        .map(|i| (0..nb).map(|j| ws.H[(i, j)]).collect())
        .collect();
    let C: Vec<f64> = ws.C.iter().copied().collect();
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
            println!("--balanced: q1 = {q1:.6} rad puts the CoM above the support");
        }
        println!("q  = {}", fmt_vec(q));
        println!("q̇  = {}", fmt_vec(qd));
        println!(
            "mass m = {:.6} kg, CoM (c_x, c_y) = ({:.6}, {:.6}) m from the support point",
            sum.mass, sum.com[0], sum.com[1]
        );
        println!(
            "L = {:.6} kg m²/s, L̇ = -m g c_x = {:.6} N m, L̈ = {:.6} N m/s",
            b.L, b.Ld, b.Ldd
        );
        println!(
            "kinetic energy {:.6} J, potential energy {:.6} J",
            sum.kinetic_energy, sum.potential_energy
        );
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
        println!("D  = {:.6e}   (Eq 13)", b.D);
        match &status {
            Ok(()) => {
                println!("Y1 = {:.6}   Y2 = {:.6}   (Eq 12)", b.Y1, b.Y2);
                if !b.Y3.is_empty() {
                    println!("Y3 = {}   (Eq 46)", fmt_vec(&b.Y3));
                }
                println!("Tc = {:.6} s   (Eq 17)", b.Tc);
                println!("Gv = {:.6} m/rad   (Eq 24)", b.Gv);
                println!(
                    "angular velocity gain = {:.6}   (§5.5)",
                    b.angular_velocity_gain
                );
            }
            Err(e) => println!("{e}"),
        }
    }
    Ok(if status.is_ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.6}")).collect();
    format!("[{}]", parts.join(", "))
}
