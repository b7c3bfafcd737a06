//! The report of a balance-controller design at one configuration, as `tiptoe design --json` and the
//! Python package give it: the [`Design`] with the state-space models of the plant (§4.1) and of the
//! closed loop (Eq 29), the step info of the chosen `qc → y2` loop, the units of this balance joint,
//! and a `columns` description (name, unit, meaning) of every key.
//!
//! Conventions of control tools: transfer-function coefficients in descending powers of s (as
//! python-control's and scipy.signal's `tf(num, den)` and MATLAB's `tf` take them), state-space
//! matrices as `ss(A, B, C, D)` takes them, step info in `step_info`'s terms, units per joint kind.
#![allow(non_snake_case)]

use serde_json::{json, Value};

use crate::design::{Design, LinearPlant, MotionGains, PoleSet, TransferFunction, ZeroSet};
use crate::state_space::StateSpace;
use crate::step_info::StepInfo;
use crate::units::{y2_unit, BalanceUnits};
use crate::{Balance, BalanceMotion, Model, Result, Workspace};

/// The gain sign convention, said once (also in `--json` as `sign_convention`).
pub const SIGN_CONVENTION: &str = "Eq 27: L⃛ = kdd L̈ + kd L̇ + kL L + kq (y2 - u), the gains \
multiplying the state x = [L̈, L̇, L, y2] directly, so a stabilising design has all four negative. \
In python-control's (and MATLAB's) convention v = -K x for the plant state_space.plant (input v = L⃛), \
K = -[kdd, kd, kL, kq], all positive: control.acker(A, B, poles) of that plant gives it.";

/// What to design: the poles and zeros, the motion controller's gains, and which loop to report.
#[derive(Debug, Clone)]
pub struct DesignRequest {
    /// The four balance poles (Eqs 31-32).
    pub poles: PoleSet,
    /// Up to two feedforward zeros (Eqs 28, 39).
    pub zeros: ZeroSet,
    /// The y3 motion controller's gains (§6.1).
    pub motion_gains: MotionGains,
    /// `true`: the chosen transfer function has the acausal filter (Eq 40); `false`: Eq 38.
    pub filtered: bool,
}

/// Everything a design computes at one configuration.
#[derive(Debug, Clone)]
pub struct DesignReport {
    /// The robot's name.
    pub model: String,
    /// The configuration q1..qn of the design (rad or m).
    pub q: Vec<f64>,
    /// The pole placement, gains, feedforward, zeros and transfer functions.
    pub design: Design,
    /// The y3 motion controller's gains.
    pub motion: MotionGains,
    /// The balance model at `q`.
    pub balance: Balance,
    /// The units of this balance joint.
    pub units: BalanceUnits,
    /// The linearised plant of §4.1 (input L⃛, output y2).
    pub plant: StateSpace,
    /// The closed loop of Eq 29 (input u, output y2).
    pub closed_loop: StateSpace,
    /// The chosen `qc → y2` transfer function, realised in controllable canonical form.
    pub qc_to_q2: StateSpace,
    /// The step response of the chosen `qc → y2` loop.
    pub step_info: StepInfo,
}

impl DesignReport {
    /// The design `req` for `model` at `(q, qd)` with balance motion `motion`.
    ///
    /// Errors: no balance model at this state; a design error (bad poles, Y1 = 0, ...).
    pub fn new(
        model: &Model,
        motion: &BalanceMotion,
        q: &[f64],
        qd: &[f64],
        req: &DesignRequest,
    ) -> Result<DesignReport> {
        let b = Balance::at(model, &mut Workspace::new(model), motion, q, qd)?;
        DesignReport::from_balance(&model.name, q, b, y2_unit(model, motion), req)
    }

    /// The design `req` for the balance model `b` of the robot `name` at configuration `q`, with
    /// `unit` the unit of y2 (`"rad"` or `"m"`): [`DesignReport::new`] once the balance model exists,
    /// for a tree or a loop model ([`crate::LoopModel`]).
    pub fn from_balance(
        name: &str,
        q: &[f64],
        b: Balance,
        unit: &'static str,
        req: &DesignRequest,
    ) -> Result<DesignReport> {
        let (poles, zeros) = (&req.poles, &req.zeros);
        let design = if req.filtered {
            Design::new(poles, zeros, &LinearPlant::with_Tc(b.Y1, b.Y2, b.Tc))?
        } else {
            Design::new_unfiltered(poles, zeros, &LinearPlant::with_Tc(b.Y1, b.Y2, b.Tc))?
        };
        let plant = StateSpace::balance_plant(b.Y1, b.Y2, unit);
        let closed_loop = StateSpace::closed_loop(&design.gains, b.Y1, b.Y2, unit);
        let chosen = if design.filtered {
            &design.tf_with_filter
        } else {
            &design.tf_without_filter
        };
        let qc_to_q2 = StateSpace::from_transfer_function(
            chosen,
            &format!("qc ({unit})"),
            &format!("y2 ({unit})"),
        )?;
        let step_info = StepInfo::of_transfer_function(chosen)?;
        Ok(DesignReport {
            model: name.to_string(),
            q: q.to_vec(),
            design,
            motion: req.motion_gains,
            balance: b,
            units: BalanceUnits::new(unit),
            plant,
            closed_loop,
            qc_to_q2,
            step_info,
        })
    }

    /// The chosen transfer function (with the filter, Eq 40, or without, Eq 38).
    pub fn tf(&self) -> &TransferFunction {
        if self.design.filtered {
            &self.design.tf_with_filter
        } else {
            &self.design.tf_without_filter
        }
    }

    /// The report as one JSON object (what `tiptoe design --json` prints); see `columns` in it.
    pub fn to_json(&self) -> Value {
        let g = self.design.gains;
        let mut v = serde_json::to_value(&self.design).unwrap_or(Value::Null);
        v["model"] = json!(self.model);
        v["kdd"] = json!(g.kdd);
        v["kd"] = json!(g.kd);
        v["kL"] = json!(g.kL);
        v["kq"] = json!(g.kq);
        v["sign_convention"] = json!(SIGN_CONVENTION);
        v["motion_kp"] = json!(self.motion.kp);
        v["motion_kd"] = json!(self.motion.kd);
        v["q"] = json!(self.q);
        v["Gv"] = json!(self.balance.Gv);
        v["units"] = serde_json::to_value(&self.units).unwrap_or(Value::Null);
        v["tf"] = tf_json(self.tf());
        v["transfer_function"] = json!(tf_string(self.tf()));
        v["transfer_function_reduced"] = json!(tf_string(&self.design.tf_reduced));
        v["state_space"] = json!({
            "plant": self.plant,
            "closed_loop": self.closed_loop,
            "qc_to_q2": self.qc_to_q2,
        });
        v["step_info"] = serde_json::to_value(self.step_info).unwrap_or(Value::Null);
        v["columns"] = Value::Array(columns(&self.units));
        v
    }
}

fn col(name: &str, unit: &str, meaning: &str) -> Value {
    json!({ "name": name, "unit": unit, "meaning": meaning })
}

/// Name, unit and meaning of every key of `design --json`.
fn columns(u: &BalanceUnits) -> Vec<Value> {
    let y = &u.y2;
    vec![
        col("model", "", "the robot's name"),
        col("q", "rad or m per joint", "the configuration q1..qn of the design"),
        col("Y1", &u.Y1, "plant gain Y1 (Eq 12)"),
        col("Y2", &u.Y2, "plant gain Y2 (Eq 12)"),
        col("Tc", "s", "toppling time constant, Tc² = -Y2/Y1 (Eq 20)"),
        col("Gv", &u.Gv, "linear velocity gain Δċx/Δẏ2 (Eq 24)"),
        col("units", "", "the unit of each quantity of the balance model at this balance joint"),
        col("pole_spec", "", "the poles as given (--poles)"),
        col("zero_spec", "", "the zeros as given (--zeros)"),
        col("poles_requested", "rad/s", "[re, im] of the requested poles resolved with Tc (Eq 32)"),
        col("poles", "rad/s", "[re, im] of the closed-loop poles: eigenvalues of the Eq 29 matrix"),
        col("zeros", "rad/s", "[re, im] of the zeros of the chosen transfer function qc -> y2"),
        col("a", "s^(k-4)", "[a0, a1, a2, a3] of s⁴ + a3 s³ + a2 s² + a1 s + a0 (Eq 31), ascending index"),
        col("gains", "", "{kdd, kd, kL, kq} (Eq 33), as below"),
        col("kdd", "1/s", "gain on L̈ (Eq 27)"),
        col("kd", "1/s²", "gain on L̇ (Eq 27)"),
        col("kL", "1/s³", "gain on L (Eq 27)"),
        col("kq", &u.kq, "gain on y2 - u (Eq 27)"),
        col("sign_convention", "", "how the gains' signs relate to python-control's v = -K x"),
        col("alpha1", "s", "velocity feedforward gain (Eqs 28, 39)"),
        col("alpha2", "s²", "acceleration feedforward gain (Eqs 28, 39)"),
        col("motion_kp", "1/s²", "proportional gain of the y3 motion controller (§6.1)"),
        col("motion_kd", "1/s", "derivative gain of the y3 motion controller (§6.1)"),
        col("filtered", "", "true: the chosen transfer function has the acausal filter (Eq 40); false: Eq 38"),
        col("tf", &format!("{y}/{y}"), "the chosen qc -> y2 transfer function {num, den}, coefficients in DESCENDING powers of s (python-control/MATLAB tf(num, den))"),
        col("tf_with_filter", &format!("{y}/{y}"), "qc -> y2 with the acausal filter (Eq 40), {num, den} descending powers of s"),
        col("tf_without_filter", &format!("{y}/{y}"), "qc -> y2 without the filter (Eq 38), {num, den} descending powers of s"),
        col("tf_reduced", &format!("{y}/{y}"), "the chosen transfer function with coinciding poles and zeros cancelled, descending powers of s"),
        col("transfer_function", "", "the chosen transfer function as text, descending powers of s"),
        col("transfer_function_reduced", "", "tf_reduced as text"),
        col("state_space", "", "{plant, closed_loop, qc_to_q2}: {A, B, C, D, states, input, output} as ss(A, B, C, D) takes them"),
        col("state_space.plant", "", "the linearised plant of §4.1 (Fig 2): state [L̈, L̇, L, y2], input L⃛, output y2"),
        col("state_space.closed_loop", "", "the closed loop of Eq 29: input u (Eqs 28, 39), output y2"),
        col("state_space.qc_to_q2", "", "the chosen transfer function in controllable canonical form (the feedforward and the filter have no state)"),
        col("step_info", "s, %, and y2 per unit qc", "step response of the chosen qc -> y2 in python-control step_info's terms (10-90% rise, 2% settling), on the grid k t_end/samples"),
        col("dc_gain", &format!("{y}/{y}"), "DC gain of the chosen transfer function"),
        col("ramp_delay", "s", "steady lag of the response to a ramp (null if undefined)"),
        col("columns", "", "this description: name, unit and meaning of every key"),
    ]
}

fn tf_json(tf: &TransferFunction) -> Value {
    json!({ "num": tf.num.descending(), "den": tf.den.descending() })
}

/// A polynomial in descending powers of s, from ascending coefficients, `%g` numbers:
/// `s^4 + 63.1321 s^3 + ... + 25056.7`.
pub fn poly_string(c: &[f64]) -> String {
    let terms: Vec<String> = c
        .iter()
        .enumerate()
        .rev()
        .filter(|(_, x)| **x != 0.0)
        .map(|(k, x)| {
            let coef = if *x == 1.0 && k > 0 {
                String::new()
            } else {
                format!("{} ", crate::fmt::g(*x))
            };
            match k {
                0 => crate::fmt::g(*x),
                1 => format!("{coef}s"),
                _ => format!("{coef}s^{k}"),
            }
        })
        .collect();
    if terms.is_empty() {
        "0".into()
    } else {
        terms.join(" + ").replace("+ -", "- ")
    }
}

/// `(num) / (den)` in descending powers of s.
pub fn tf_string(tf: &TransferFunction) -> String {
    format!(
        "({}) / ({})",
        poly_string(tf.num.coeffs()),
        poly_string(tf.den.coeffs())
    )
}
