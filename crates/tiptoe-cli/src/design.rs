//! `tiptoe design`: the balance controller's gains by pole placement at one configuration, and the
//! linearised closed loop (poles from the gains, zeros, transfer functions, DC gain, ramp delay).
#![allow(non_snake_case)]

use crate::inspect::resolve;
use crate::StateArgs;
use anyhow::{Context, Result};
use serde_json::json;
use std::path::Path;
use tiptoe_core::design::{Design, MotionGains, PoleSet, TransferFunction, ZeroSet};
use tiptoe_core::{Balance, Workspace};

pub struct DesignArgs<'a> {
    pub poles: &'a str,
    pub zeros: &'a str,
    pub motion_poles: &'a str,
    pub no_filter: bool,
}

pub fn run(path: &Path, s: &StateArgs, d: &DesignArgs, as_json: bool) -> Result<()> {
    let r = resolve(path, s)?;
    let model = &r.model;
    let b = Balance::at(model, &mut Workspace::new(model), &r.motion, &r.q, &r.qd)
        .with_context(|| format!("{} at q = {:?}", path.display(), r.q))?;
    let poles = PoleSet::parse(d.poles).context("--poles")?;
    let zeros = if d.zeros.trim().is_empty() {
        ZeroSet::none()
    } else {
        ZeroSet::parse(d.zeros).context("--zeros")?
    };
    let motion = MotionGains::parse(d.motion_poles).context("--motion-poles")?;
    let design = if d.no_filter {
        Design::new_unfiltered(&poles, &zeros, b.Y1, b.Y2, b.Tc)?
    } else {
        Design::new(&poles, &zeros, b.Y1, b.Y2, b.Tc)?
    };
    let g = design.gains;
    if as_json {
        let mut v = serde_json::to_value(&design)?;
        v["kdd"] = json!(g.kdd);
        v["kd"] = json!(g.kd);
        v["kL"] = json!(g.kL);
        v["kq"] = json!(g.kq);
        v["motion_kp"] = json!(motion.kp);
        v["motion_kd"] = json!(motion.kd);
        v["q"] = json!(r.q);
        v["Gv"] = json!(b.Gv);
        v["transfer_function"] = json!(tf_string(if d.no_filter {
            &design.tf_without_filter
        } else {
            &design.tf_with_filter
        }));
        v["transfer_function_reduced"] = json!(tf_string(&design.tf_reduced));
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("{} at q = {:?}", model.name, r.q);
    println!(
        "plant: Y1 = {:.6}, Y2 = {:.6}, Tc = {:.6} s, Gv = {:.6} m/rad",
        b.Y1, b.Y2, b.Tc, b.Gv
    );
    println!(
        "poles requested {}: {}",
        poles,
        fmt_c(&design.poles_requested)
    );
    println!("  a = [a0, a1, a2, a3] = {:?}   (Eq 31-32)", design.a);
    println!(
        "gains (Eq 33): kdd = {:.6}, kd = {:.6}, kL = {:.6}, kq = {:.6}",
        g.kdd, g.kd, g.kL, g.kq
    );
    println!(
        "feedforward (Eq 39): alpha1 = {:.6} s, alpha2 = {:.6} s^2 (zeros {})",
        design.alpha1, design.alpha2, zeros
    );
    println!(
        "motion controller: kp = {:.3}, kd = {:.3}",
        motion.kp, motion.kd
    );
    println!(
        "closed-loop poles (eigenvalues of Eq 29): {}",
        fmt_c(&design.poles)
    );
    println!(
        "zeros of qc -> q2 ({}): {}",
        if d.no_filter {
            "Eq 38, no filter"
        } else {
            "Eq 40, with the acausal filter"
        },
        fmt_c(&design.zeros)
    );
    println!("mechanism zeros: ±1/Tc = ±{:.6} rad/s", 1.0 / b.Tc);
    println!(
        "transfer function: {}",
        tf_string(if d.no_filter {
            &design.tf_without_filter
        } else {
            &design.tf_with_filter
        })
    );
    println!("  reduced: {}", tf_string(&design.tf_reduced));
    println!(
        "DC gain {:.6}; delay to a ramp {}",
        design.dc_gain,
        design
            .ramp_delay
            .map_or("undefined".to_string(), |d| format!("{d:.6} s"))
    );
    Ok(())
}

fn fmt_c(v: &[[f64; 2]]) -> String {
    let parts: Vec<String> = v
        .iter()
        .map(|[re, im]| {
            if im.abs() < 1e-12 {
                format!("{re:.6}")
            } else {
                format!("{re:.6}{im:+.6}i")
            }
        })
        .collect();
    parts.join(", ")
}

fn poly_string(c: &[f64]) -> String {
    let terms: Vec<String> = c
        .iter()
        .enumerate()
        .filter(|(_, x)| **x != 0.0)
        .map(|(k, x)| match k {
            0 => format!("{x:.6}"),
            1 => format!("{x:.6} s"),
            _ => format!("{x:.6} s^{k}"),
        })
        .collect();
    if terms.is_empty() {
        "0".into()
    } else {
        terms.join(" + ")
    }
}

fn tf_string(tf: &TransferFunction) -> String {
    format!(
        "({}) / ({})",
        poly_string(tf.num.coeffs()),
        poly_string(tf.den.coeffs())
    )
}
