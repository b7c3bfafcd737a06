//! `tiptoe design`: the balance controller's gains by pole placement at one configuration, and the
//! linearised closed loop (poles from the gains, zeros, transfer functions, state space, step info,
//! DC gain, ramp delay). The report itself is [`tiptoe_core::design_report`], shared with Python.
#![allow(non_snake_case)]

use crate::inspect::resolve;
use crate::StateArgs;
use anyhow::{Context, Result};
use serde_json::json;
use std::path::Path;
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::design_report::{tf_string, DesignReport, DesignRequest, SIGN_CONVENTION};
use tiptoe_core::fmt::{complex, g, list};
use tiptoe_core::Workspace;

pub struct DesignArgs<'a> {
    pub poles: &'a str,
    pub zeros: &'a str,
    pub motion_poles: &'a str,
    pub no_filter: bool,
}

pub fn run(path: &Path, s: &StateArgs, d: &DesignArgs, as_json: bool) -> Result<()> {
    let poles = PoleSet::parse(d.poles).context("--poles")?;
    let zeros = if d.zeros.trim().is_empty() {
        ZeroSet::none()
    } else {
        ZeroSet::parse(d.zeros).context("--zeros")?
    };
    let req = DesignRequest {
        poles,
        zeros,
        motion_gains: MotionGains::parse(d.motion_poles).context("--motion-poles")?,
        filtered: !d.no_filter,
    };
    let loops = tiptoe_sim::bundled::load_loop_model(path);
    // a loop model's configuration is given in its independent coordinates
    let coordinates = if loops.is_some() { "y" } else { "q" };
    let rep = match loops {
        Some(lm) => {
            let (name, y, b, unit) = crate::loops::design_balance(path, lm?, s)?;
            DesignReport::from_balance(&name, &y, b, unit, &req)
                .with_context(|| format!("{} at y = {y:?}", path.display()))?
        }
        None => {
            let r = resolve(path, s)?;
            DesignReport::new(&r.model, &r.motion, &r.q, &r.qd, &req)
                .with_context(|| format!("{} at q = {:?}", path.display(), r.q))?
        }
    };
    {
        let (design, gn) = (&rep.design, rep.design.gains);
        let flat = |v: &[[f64; 2]]| v.iter().flatten().copied().collect::<Vec<f64>>();
        let tf = rep.tf();
        crate::finite::check(
            &format!("{} design", path.display()),
            &[
                ("the gains kdd, kd, kL, kq", &[gn.kdd, gn.kd, gn.kL, gn.kq]),
                ("alpha1, alpha2", &[design.alpha1, design.alpha2]),
                ("a = [a0, a1, a2, a3]", &design.a),
                ("the closed-loop poles", &flat(&design.poles)),
                ("the zeros", &flat(&design.zeros)),
                ("the transfer function's numerator", tf.num.coeffs()),
                ("the transfer function's denominator", tf.den.coeffs()),
                (
                    "the reduced transfer function's numerator",
                    design.tf_reduced.num.coeffs(),
                ),
                (
                    "the reduced transfer function's denominator",
                    design.tf_reduced.den.coeffs(),
                ),
                ("the DC gain", &[design.dc_gain]),
                ("the motion gains kp, kd", &[rep.motion.kp, rep.motion.kd]),
            ],
        )?;
    }
    if as_json {
        println!("{}", serde_json::to_string_pretty(&rep.to_json())?);
        return Ok(());
    }
    let q = &rep.q;
    let (design, b, u) = (&rep.design, &rep.balance, &rep.units);
    let gn = design.gains;

    let y = &u.y2;
    println!("{} at {coordinates} = {}", rep.model, list(q));
    println!(
        "plant: Y1 = {} {}, Y2 = {} {}, Tc = {} s, Gv = {} {}",
        g(b.Y1),
        u.Y1,
        g(b.Y2),
        u.Y2,
        g(b.Tc),
        g(b.Gv),
        u.Gv
    );
    println!(
        "poles requested {}: {}",
        design.pole_spec,
        fmt_c(&design.poles_requested)
    );
    println!("  a = [a0, a1, a2, a3] = {}   (Eq 31-32)", list(&design.a));
    println!(
        "gains (Eq 33): kdd = {} 1/s, kd = {} 1/s², kL = {} 1/s³, kq = {} {}",
        g(gn.kdd),
        g(gn.kd),
        g(gn.kL),
        g(gn.kq),
        u.kq
    );
    println!("  sign convention: {SIGN_CONVENTION}");
    println!(
        "feedforward (Eq 39): alpha1 = {} s, alpha2 = {} s² (zeros {})",
        g(design.alpha1),
        g(design.alpha2),
        design.zero_spec
    );
    println!(
        "motion controller: kp = {} 1/s², kd = {} 1/s",
        g(rep.motion.kp),
        g(rep.motion.kd)
    );
    println!(
        "closed-loop poles (eigenvalues of Eq 29): {}",
        fmt_c(&design.poles)
    );
    println!(
        "zeros of qc -> y2 ({}): {}",
        if design.filtered {
            "Eq 40, with the acausal filter"
        } else {
            "Eq 38, no filter"
        },
        fmt_c(&design.zeros)
    );
    println!("mechanism zeros: ±1/Tc = ±{} rad/s", g(1.0 / b.Tc));
    println!(
        "transfer function qc -> y2 ({y}/{y}, descending powers of s): {}",
        tf_string(rep.tf())
    );
    println!("  reduced: {}", tf_string(&design.tf_reduced));
    println!(
        "DC gain {}; delay to a ramp {}",
        g(design.dc_gain),
        design
            .ramp_delay
            .map_or("undefined".to_string(), |d| format!("{} s", g(d)))
    );
    let si = &rep.step_info;
    println!(
        "step response (step_info terms): rise {} s (10-90%), settling {} s (2%), overshoot {} %, \
         undershoot {} %, peak {} at {} s",
        g(si.rise_time),
        g(si.settling_time),
        g(si.overshoot),
        g(si.undershoot),
        g(si.peak),
        g(si.peak_time)
    );
    println!("(--json adds the state-space matrices of the plant and of the closed loop)");
    Ok(())
}

fn fmt_c(v: &[[f64; 2]]) -> String {
    let parts: Vec<String> = v.iter().map(|[re, im]| complex(*re, *im)).collect();
    parts.join(", ")
}

/// `design --lqr`: the weights given on the command line.
pub struct LqrArgs {
    pub q_weights: Option<Vec<f64>>,
    pub r_weight: Option<f64>,
}

/// `design --lqr`: the LQR gains at the balanced configuration of the given q2..qn (kind "lqr").
pub fn run_lqr(path: &Path, s: &StateArgs, w: &LqrArgs, as_json: bool) -> Result<()> {
    use tiptoe_core::controllers::lqr::{design_at, linearise, LqrSettings};
    let r = resolve(path, s)?;
    let model = &r.model;
    let n = model.dof();
    let mut settings = LqrSettings::spong(n);
    if let Some(q) = &w.q_weights {
        settings.q_weights = q.clone();
    }
    if let Some(r) = w.r_weight {
        settings.r_weights = vec![r; n.saturating_sub(1)];
    }
    let qa = r.q.get(1..).unwrap_or(&[]);
    let (q, sol) = design_at(model, qa, &settings)
        .with_context(|| format!("{}: LQR at q2..q{n} = {qa:?}", path.display()))?;
    let mut ws = Workspace::new(model);
    let mut tau_eq = vec![0.0; n - 1];
    let (mut qe, mut qde) = (q.clone(), vec![0.0; n]);
    tiptoe_core::controllers::common::equilibrium(
        model,
        &mut ws,
        &mut qe,
        &mut qde,
        &vec![0.0; n],
        &mut tau_eq,
    )?;
    let (A, B) = linearise(model, &mut ws, &q, &vec![0.0; n], &tau_eq)?;
    let mut poles: Vec<[f64; 2]> = (&A - &B * &sol.K)
        .complex_eigenvalues()
        .iter()
        .map(|z| [z.re, z.im])
        .collect();
    poles.sort_by(|a, b| b[0].total_cmp(&a[0]));
    let K: Vec<Vec<f64>> = (0..n - 1)
        .map(|i| (0..2 * n).map(|j| sol.K[(i, j)]).collect())
        .collect();
    let state: Vec<String> = (1..=n)
        .map(|j| format!("q{j}"))
        .chain((1..=n).map(|j| format!("q{j}d")))
        .collect();
    if as_json {
        let v = json!({
            "kind": "lqr",
            "q": q,
            "tau_eq": tau_eq,
            "state": state,
            "q_weights": settings.q_weights,
            "r_weights": settings.r_weights,
            "K": K,
            "closed_loop_poles": poles,
            "care_residual": sol.residual,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    // six significant digits, `%g` style, as the rest of `design` (--json has every digit)
    println!("{} at the balanced q = {} (c_x = 0)", model.name, list(&q));
    println!(
        "LQR: Q = diag({}), R = diag({}); u = tau - tau_eq = -K (x - x_eq), x = ({})",
        list(&settings.q_weights),
        list(&settings.r_weights),
        state.join(", ")
    );
    println!("holding torque tau_eq = {} N m", list(&tau_eq));
    for (i, row) in K.iter().enumerate() {
        println!("K (tau{}) = {}", i + 2, list(row));
    }
    println!(
        "closed-loop poles (eigenvalues of A - B K): {}",
        fmt_c(&poles)
    );
    println!(
        "CARE relative residual {:.1e} (sign function {} iterations, {} Newton-Kleinman steps)",
        sol.residual, sol.sign_iterations, sol.newton_steps
    );
    Ok(())
}
