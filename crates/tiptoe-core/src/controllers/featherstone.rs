//! The paper's balance controller (§4.1 and §6) with the motion controller for y3: the control law of
//! kind `"featherstone-2017"`. It owns its own robot model (which may differ from the simulated
//! robot, as §5.4 studies) and its plan (commands, balance-motion schedule and preview filters,
//! [`Plan`]); it never sees the plant, only the sensed state.
//!
//! [`ControlLaw::output`] runs these steps, each a method named after it:
//!
//! 1. **check inputs**: lengths, finite sensor readings;
//! 2. **reference**: the filtered balance command y2f with its derivatives, the y3 commands and the
//!    filtered ẏ3c, from the plan (converted into this law's coordinates when they differ from the
//!    plan's, as for the outgoing law of a blended redefinition of y2);
//! 3. **balance model**: rows 0 and 1 of H and all of C of the controller's model at the sensed state
//!    (the momenta of the subtrees and the RNEA, O(n); or the whole H by the CRBA, see *Two paths*),
//!    with the IMU-drift estimate subtracted from q1, and Y1, Y2, Y3, Tc (§3, §6) for the balance
//!    motion W;
//! 4. **gains**: Eq 33 from the designed poles, recomputed from the current Tc (the paper's approach:
//!    the pole -1/Tc follows the current Tc) or held fixed;
//! 5. **balance law**: Eq 39, `u = y2f + α1 ẏ2f + α2 ÿ2f`, and Eq 48 (Eq 27 when there is no y3),
//!    `L⃛ = kdd L̈ + kd L̇ + kL (L - Y3·ẏ3f / Y1) + kq (y2 - u)`;
//! 6. **motion law**: `ÿ3 = ÿ3c + kd (ẏ3c - ẏ3) + kp (y3c - y3)` (§6.1: PD with acceleration
//!    feedforward);
//! 7. **Eq 49**: rows 0 and 1 of the equation of motion in y-coordinates, with τ0 = -L⃛/g and τ1 = 0,
//!    give q̈1 and ÿ2 (their determinant is D);
//! 8. **torques**: q̈ = (0, q̈1, G (ÿ2, ÿ3)) and the actuated torques are rows 2..n of H q̈ + C. That is
//!    Eq 50's G^T τa = w solved exactly: for a kinematic tree G is square and the solution unique, so
//!    no redundancy policy is needed (kinematic loops and Eq 50's policy will plug in here).
//!
//! Steps 7 and 8 are [`crate::balance_torques::eq49`], shared with the O(n) computation there.
//!
//! ## Two paths, one law
//! Steps 3, 7 and 8 run on one of two [`TorquePath`]s, which give the same torques to rounding
//! (`tests/featherstone_paths.rs` compares the law's outputs on random trees with random balance
//! motions): [`TorquePath::Recursive`], O(n), reads rows 0 and 1 of H from the composite inertias and
//! gets the torques from one inverse-dynamics pass; [`TorquePath::FullH`] forms the whole H by the
//! CRBA and multiplies, O(n²). [`Featherstone::new`] picks [`TorquePath::for_model`] (the whole H for
//! robots too small for the second pass to pay); [`Featherstone::with_torque_path`] overrides it.
//!
//! `output` is pure: it changes only scratch buffers, so calling it twice gives the same torques and
//! signals. The law's state, named here in full, changes only in [`ControlLaw::update`] (once per
//! control period) and [`ControlLaw::cross_event`]:
//!
//! - the **latched Tc**: the last real Tc (Eqs 17, 19, 20) seen by an update, used for the -1/Tc pole
//!   where c_y ≤ 0 makes the current Tc imaginary;
//! - the **IMU-drift estimate** b̂ of the error in the q1 reading ([`DriftCompensation`]);
//! - the **preview filters** of the plan (the online ones advance one sample per update);
//! - the **redefinitions of y2** crossed so far (applied by `cross_event` at their scheduled times,
//!   which `next_event_after` announces so that an integrator stops there).
//!
//! A sampled servo calls `update` once per period after `output`; a continuous one after each accepted
//! integrator step (there the online filters and the drift estimate are not allowed, so only the
//! latched Tc moves, and only matters where c_y ≤ 0).
#![allow(non_snake_case)]

use crate::balance::{Balance, BalanceMotion};
use crate::balance_torques::{self, momentum_rows, Demand, TorquePath};
use crate::controllers::{ControlFailure, ControlLaw, Sensed};
use crate::design::{
    gains_from_coefficients, BalanceGains, FeedforwardGains, LinearPlant, MotionGains,
    PolePlacement, PoleSet, ZeroSet,
};
use crate::error::{Error, Result, Unbalanceable};
use crate::model::Model;
use crate::plan::Plan;
use crate::short::copy;
use crate::signal::Derivs;
use crate::workspace::Workspace;
use serde::Serialize;

/// The kind name of this law in a scenario's `[controller] kind`.
pub const KIND: &str = "featherstone-2017";

/// When the balance gains are computed.
#[derive(Clone, Debug, PartialEq)]
pub enum GainSchedule {
    /// Recompute Y1, Y2, Tc and the gains at every output from the sensed configuration (the paper's).
    EveryTick,
    /// Hold the gains computed once at this configuration q1..qn (Y1, Y2 and the -1/Tc pole frozen there).
    Fixed {
        /// The configuration at which the gains are designed.
        q: Vec<f64>,
    },
}

/// How the controller is designed.
#[derive(Clone, Debug)]
pub struct FeatherstoneSettings {
    /// The four balance poles (e.g. `-1/Tc,-20,-20,-20`).
    pub poles: PoleSet,
    /// Up to two feedforward zeros (e.g. `-20,-20`), giving α1, α2 (Eq 39).
    pub zeros: ZeroSet,
    /// Gains of the y3 motion controller (two poles at -20 give kp = 400, kd = 40).
    pub motion: MotionGains,
    /// When the balance gains are computed.
    pub schedule: GainSchedule,
    /// Optional estimation of a slowly drifting error in the q1 reading (IMU drift, §5.3), which the
    /// paper leaves as work to do. `None`: the reading is used as it is.
    pub drift: Option<DriftCompensation>,
    /// From this time (s) on, keep the balance motion in force just before it instead of following
    /// the plan's redefinitions of y2, converting the plan's commands into this law's coordinates.
    /// That is the outgoing law of a blended redefinition ([`crate::controllers::blend`]). `None`:
    /// follow every redefinition.
    pub keep_y2_from: Option<f64>,
}

impl FeatherstoneSettings {
    /// Check what the parsers of the pole and zero sets cannot: the motion gains finite and stable
    /// (kp, kd > 0), a drift compensation with a finite positive rate and period, a finite
    /// `keep_y2_from`. The error names the setting.
    pub fn check(&self) -> Result<()> {
        let bad = |what: &str, reason: String| Error::InvalidState {
            what: format!("featherstone-2017 controller setting {what}"),
            reason,
        };
        let MotionGains { kp, kd } = self.motion;
        if !(kp.is_finite() && kd.is_finite() && kp > 0.0 && kd > 0.0) {
            return Err(bad(
                "motion",
                format!("the gains kp = {kp} 1/s², kd = {kd} 1/s must be finite and > 0 (stable)"),
            ));
        }
        if let Some(d) = self.drift {
            if !(d.rate.is_finite() && d.rate > 0.0) {
                return Err(bad(
                    "drift.rate",
                    format!("must be a finite rate > 0 (1/s), got {}", d.rate),
                ));
            }
            if !(d.dt.is_finite() && d.dt > 0.0) {
                return Err(bad(
                    "drift.dt",
                    format!("must be a finite control period > 0 (s), got {}", d.dt),
                ));
            }
        }
        if let Some(t) = self.keep_y2_from {
            if !t.is_finite() {
                return Err(bad(
                    "keep_y2_from",
                    format!("must be a finite time (s), got {t}"),
                ));
            }
        }
        if let GainSchedule::Fixed { q } = &self.schedule {
            if let Some(j) = q.iter().position(|x| !x.is_finite()) {
                return Err(bad(
                    "schedule",
                    format!(
                        "the gain-design configuration's q{} = {} is not finite",
                        j + 1,
                        q[j]
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// IMU drift compensation (beyond the paper, which suggests using "the steady-state error in the robot's
/// tracking response as a measure of the drift", §5.3).
///
/// A robot that stays up has a bounded angular momentum, so the true L̇ = -m g c_x averages to zero; the
/// L̇ the controller computes from a q1 reading that is off by b averages to m g c_y (b - b̂) instead
/// (c_x shifts by -c_y δ when the robot turns by δ). So the estimate is updated once per control period
/// as b̂ += dt · rate · L̇_sensed / (m g c_y), which converges to b with time constant 1/rate, and the
/// controller uses q1 - b̂. The price: while the robot moves, the estimate also sees the true L̇ and moves
/// by rate · ΔL / (m g c_y), so the rate must be slow compared with the motions (0.1-0.5 1/s for the
/// flywheel). Only meaningful for a controller updated at a fixed period (sampled-data control).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DriftCompensation {
    /// Convergence rate of the bias estimate (1/s).
    pub rate: f64,
    /// The control period (s) at which `update` is called.
    pub dt: f64,
}

/// The reference of one output, from the plan: the filtered balance command and the y3 commands.
#[derive(Clone, Copy, Debug)]
pub struct Reference<'a> {
    /// The filtered balance command y2f and its derivatives (Eq 39), rad.
    pub y2f: Derivs,
    /// The y3 commands y3c with their derivatives (one per y3 coordinate).
    pub y3c: &'a [Derivs],
    /// The acausally filtered ẏ3c of Eq 48 (one per y3 coordinate).
    pub y3d_f: &'a [f64],
}

/// The internal quantities of one output. Those named in [`SIGNALS`] are logged (the entries of
/// `output`'s `signals`, in that order); the gains and the planned accelerations are for inspection.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Signals {
    /// The filtered command y2f (rad).
    pub qf: f64,
    /// Angular momentum about the support L (kg m²/s).
    pub L: f64,
    /// Y1 of the controller's model at the sensed state (Eq 12).
    pub Y1: f64,
    /// Y2 of the controller's model at the sensed state (Eq 12).
    pub Y2: f64,
    /// Tc used for the -1/Tc pole (s): the current one, or the latched one if c_y ≤ 0 now.
    pub Tc: f64,
    /// The input u of Eq 39 (rad).
    pub u: f64,
    /// L̇ = -m g cx (N m).
    pub Ld: f64,
    /// L̈ (N m/s).
    pub Ldd: f64,
    /// The control law's output L⃛ (N m/s²), Eq 48.
    pub Lddd: f64,
    /// Gv(y2) of the controller's model (m/rad), Eq 24.
    pub Gv: f64,
    /// The estimate of the error of the q1 reading after this period's update (rad): what the next
    /// output subtracts; 0 without drift compensation.
    pub q1_bias: f64,
    /// The gains used (Eq 33), 1/s.
    pub kdd: f64,
    /// The gains used (Eq 33), 1/s².
    pub kd: f64,
    /// The gains used (Eq 33), 1/s³.
    pub kL: f64,
    /// The gains used (Eq 33), N m/(s² rad).
    pub kq: f64,
    /// The acceleration q̈1 the controller expects (rad/s²), Eq 49.
    pub q1dd: f64,
    /// The acceleration ÿ2 the controller commands (rad/s²), Eq 49.
    pub y2dd: f64,
}

/// The names of the logged signals (one per field of [`Signals`], in order).
pub const SIGNALS: [&str; 11] = [
    "qf",
    "L",
    "Y1",
    "Y2",
    "Tc",
    "u",
    "Ld",
    "Ldd",
    "Lddd",
    "Gv",
    "q1_bias_estimate",
];

impl Signals {
    fn write(&self, out: &mut [f64]) {
        out.copy_from_slice(&[
            self.qf,
            self.L,
            self.Y1,
            self.Y2,
            self.Tc,
            self.u,
            self.Ld,
            self.Ldd,
            self.Lddd,
            self.Gv,
            self.q1_bias,
        ]);
    }
}

/// The law's state (see the module docs); everything else is design or scratch.
#[derive(Clone, Debug, PartialEq)]
struct State {
    /// The last real Tc seen by an update (s); NaN before the first.
    latched_Tc: f64,
    /// The current estimate b̂ of the error in the q1 reading (rad).
    q1_bias: f64,
    /// How many of the plan's redefinitions of y2 have been crossed.
    crossed: usize,
}

/// The balance model at the last sensed state an output saw, so that the `update` that follows at the
/// same instant need not recompute it.
#[derive(Clone, Debug)]
struct Cache {
    valid: bool,
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    q1_bias: f64,
    crossed: usize,
}

/// The paper's balance and motion controller (see the module docs).
pub struct Featherstone {
    model: Model,
    plan: Plan,
    placement: PolePlacement,
    ff: FeedforwardGains,
    motion_gains: MotionGains,
    fixed: Option<BalanceGains>,
    drift: Option<DriftCompensation>,
    /// How many of the plan's balance motions this law follows (the rest it converts into the last).
    followed: usize,
    /// How steps 3, 7 and 8 compute (see the module docs).
    path: TorquePath,
    names: Vec<String>,
    record_names: Vec<String>,
    state: State,
    // scratch, sized once
    ws: Workspace,
    /// q̈1..q̈n that the last output planned (Eq 49), kept here because the output may have been
    /// computed in the caller's workspace ([`ControlLaw::output_on`]).
    qdd_planned: Vec<f64>,
    balance: Balance,
    /// Whether `balance` holds a usable model (D ≠ 0), and whether its Tc is real.
    balance_ok: bool,
    cache: Cache,
    q_corrected: Vec<f64>,
    /// τ2..τn before they are handed out (all finite, or none is written).
    tau_out: Vec<f64>,
    y: Vec<f64>,
    yd: Vec<f64>,
    ydd: Vec<f64>,
    qa: Vec<f64>,
    y2f: Derivs,
    y3c: Vec<Derivs>,
    y3d_f: Vec<f64>,
    /// Conversion of the plan's signals into this law's coordinates: value, rate and acceleration of
    /// the filtered and the raw commands.
    conv: [Vec<f64>; 6],
}

impl std::fmt::Debug for Featherstone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Featherstone")
            .field("model", &self.model.name)
            .field("plan", &self.plan)
            .field("path", &self.path)
            .field("state", &self.state)
            .finish_non_exhaustive()
    }
}

impl Featherstone {
    /// A controller with its own model of the robot and its plan (built with the same model). Every
    /// setting is checked here (finite gains, a positive drift rate and period, ...), so that a law
    /// that was made cannot fail later for a reason it could have named at the start.
    pub fn new(model: Model, plan: Plan, settings: &FeatherstoneSettings) -> Result<Featherstone> {
        settings.check()?;
        let n = model.dof();
        if plan.len() + 1 != n {
            return Err(Error::InvalidState {
                what: "featherstone-2017 controller".into(),
                reason: format!(
                    "the plan commands {} coordinates; the model has {} actuated joints",
                    plan.len(),
                    n - 1
                ),
            });
        }
        let motion0 = plan.schedule().motion(0).clone();
        // Zeros given as -1/Tc are resolved with Tc at the design configuration (the Fixed one, or q = 0).
        let design_q = match &settings.schedule {
            GainSchedule::Fixed { q } => q.clone(),
            GainSchedule::EveryTick => vec![0.0; n],
        };
        model.check_vector("gain-design configuration q", &design_q)?;
        let mut ws = Workspace::new(&model);
        let ff = match settings.zeros.feedforward(f64::NAN) {
            Ok(ff) => ff,
            Err(_) => {
                let b = Balance::at(&model, &mut ws, &motion0, &design_q, &vec![0.0; n])?;
                settings.zeros.feedforward(b.Tc)?
            }
        };
        let placement = settings.poles.placement();
        let fixed = match &settings.schedule {
            GainSchedule::Fixed { q } => {
                let b = Balance::at(&model, &mut ws, &motion0, q, &vec![0.0; n])?;
                Some(placement.gains(&LinearPlant::with_Tc(b.Y1, b.Y2, b.Tc))?)
            }
            GainSchedule::EveryTick => None,
        };
        let schedule = plan.schedule();
        let followed = match settings.keep_y2_from {
            None => schedule.len(),
            Some(t) => (0..schedule.len())
                .filter(|&k| schedule.start_of(k) < t)
                .count(),
        };
        let n3 = motion0.n3();
        let mut record_names: Vec<String> = (2..=n).map(|k| format!("y{k}c")).collect();
        record_names.extend((2..=n).map(|k| format!("y{k}")));
        Ok(Featherstone {
            placement,
            ff,
            motion_gains: settings.motion,
            fixed,
            drift: settings.drift,
            followed,
            path: TorquePath::for_model(&model),
            names: SIGNALS.iter().map(|s| s.to_string()).collect(),
            record_names,
            state: State {
                latched_Tc: f64::NAN,
                q1_bias: 0.0,
                crossed: 0,
            },
            ws,
            qdd_planned: vec![0.0; n],
            balance: Balance::new(n3),
            balance_ok: false,
            cache: Cache {
                valid: false,
                t: f64::NAN,
                q: vec![0.0; n],
                qd: vec![0.0; n],
                q1_bias: 0.0,
                crossed: 0,
            },
            q_corrected: vec![0.0; n],
            tau_out: vec![0.0; n - 1],
            y: vec![0.0; n - 1],
            yd: vec![0.0; n - 1],
            ydd: vec![0.0; n - 1],
            qa: vec![0.0; n - 1],
            y2f: Derivs::default(),
            y3c: vec![Derivs::default(); n3],
            y3d_f: vec![0.0; n3],
            conv: std::array::from_fn(|_| vec![0.0; n - 1]),
            plan,
            model,
        })
    }

    /// The same law computing on `path` (see the module docs: both give the same torques to
    /// rounding; the default is [`TorquePath::for_model`]).
    pub fn with_torque_path(mut self, path: TorquePath) -> Featherstone {
        self.path = path;
        self.cache.valid = false;
        self
    }

    /// The path steps 3, 7 and 8 compute on.
    pub fn torque_path(&self) -> TorquePath {
        self.path
    }

    /// The controller's own model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The plan (commands, balance motions, filters).
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The balance motion this law controls with now.
    pub fn balance_motion(&self) -> &BalanceMotion {
        self.plan.schedule().motion(self.control_index())
    }

    /// The feedforward gains α1, α2.
    pub fn feedforward(&self) -> FeedforwardGains {
        self.ff
    }

    /// The balance model of the last output (scratch: valid after an output).
    pub fn balance(&self) -> &Balance {
        &self.balance
    }

    /// The joint accelerations q̈1..q̈n (rad/s² or m/s²) that the last output planned (Eq 49:
    /// q̈ = (q̈1, G (ÿ2, ÿ3))) and whose inverse dynamics are its torques (scratch: valid after an
    /// output that succeeded).
    pub fn planned_qdd(&self) -> &[f64] {
        &self.qdd_planned
    }

    /// The current estimate of the error in the q1 reading (rad).
    pub fn q1_bias(&self) -> f64 {
        self.state.q1_bias
    }

    /// The index of the plan's balance motion the commands are expressed in now.
    fn plan_index(&self) -> usize {
        self.state.crossed
    }

    /// The index of the balance motion this law controls with now.
    fn control_index(&self) -> usize {
        self.state.crossed.min(self.followed.saturating_sub(1))
    }

    /// The law with an explicit reference instead of its plan's: the steps 3-8 of the module docs for
    /// the sensed state `s`, writing τ2..τn and returning the signals. Pure like `output`.
    pub fn output_for(
        &mut self,
        s: &Sensed,
        r: &Reference,
        tau: &mut [f64],
    ) -> Result<Signals, ControlFailure> {
        self.check_inputs(s, tau)?;
        let n3 = self.balance.Y3.len();
        if r.y3c.len() != n3 || r.y3d_f.len() != n3 {
            return Err(ControlFailure::WrongLength {
                what: "y3 references",
                expected: n3,
                got: r.y3c.len().min(r.y3d_f.len()),
            });
        }
        self.y2f = r.y2f;
        self.y3c.copy_from_slice(r.y3c);
        self.y3d_f.copy_from_slice(r.y3d_f);
        self.control(s, None, tau)
    }

    /// Step 1: lengths and finite sensor readings.
    fn check_inputs(&self, s: &Sensed, tau: &[f64]) -> Result<(), ControlFailure> {
        let n = self.model.dof();
        if tau.len() != n - 1 {
            return Err(ControlFailure::WrongLength {
                what: "τ",
                expected: n - 1,
                got: tau.len(),
            });
        }
        self.check_sensed(s)
    }

    /// `output` (and `output_on`, on the caller's dynamics at `s` when `given`): steps 1-8.
    fn output_given(
        &mut self,
        s: &Sensed,
        given: Option<&mut Workspace>,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        self.check_output(s, tau, signals)?;
        self.reference(s.t)?;
        let sig = self.control(s, given, tau)?;
        sig.write(signals);
        Ok(())
    }

    /// Step 1 for `output`: [`Featherstone::check_inputs`] and the length of `signals`.
    fn check_output(&self, s: &Sensed, tau: &[f64], signals: &[f64]) -> Result<(), ControlFailure> {
        self.check_inputs(s, tau)?;
        if signals.len() != SIGNALS.len() {
            return Err(ControlFailure::WrongLength {
                what: "signals",
                expected: SIGNALS.len(),
                got: signals.len(),
            });
        }
        Ok(())
    }

    /// Lengths and finite values of a sensed state.
    fn check_sensed(&self, s: &Sensed) -> Result<(), ControlFailure> {
        let n = self.model.dof();
        for (what, got, expected) in [("q", s.q.len(), n), ("q̇", s.qd.len(), n)] {
            if got != expected {
                return Err(ControlFailure::WrongLength {
                    what,
                    expected,
                    got,
                });
            }
        }
        for (what, v) in [("q", s.q), ("q̇", s.qd)] {
            if let Some(j) = v.iter().position(|x| !x.is_finite()) {
                return Err(ControlFailure::NonFiniteInput {
                    what,
                    joint: j + 1,
                    value: v[j],
                });
            }
        }
        Ok(())
    }

    /// Step 2: the reference at t from the plan, in this law's coordinates.
    fn reference(&mut self, t: f64) -> Result<(), ControlFailure> {
        let n3 = self.y3c.len();
        let (pk, ck) = (self.plan_index(), self.control_index());
        if pk == ck {
            self.y2f = self.plan.filtered(0, t);
            // `commands_at` would evaluate fewer than BATCH_FROM one by one too (the same bits),
            // but through its call the paper's robots' periods measured 3-4 % longer: so below, the
            // loop the law had before the batch
            if n3 >= crate::trig::BATCH_FROM {
                self.y3c.copy_from_slice(self.plan.commands_at(t, 1));
            } else {
                for k in 0..n3 {
                    self.y3c[k] = self.plan.command(k + 1, t);
                }
            }
            for k in 0..n3 {
                self.y3d_f[k] = self.plan.filtered(k + 1, t).qd;
            }
        } else {
            // the command in joint space (q_a = G_plan y), then in this law's coordinates
            // (y = G_law⁻¹ q_a), for the filtered and the raw signals, each derivative separately
            // (G is constant)
            let [a, b, cc, d, e, g] = &mut self.conv;
            for (k, c) in self.plan.commands_at(t, 0).iter().enumerate() {
                (d[k], e[k], g[k]) = (c.q, c.qd, c.qdd);
            }
            for k in 0..=n3 {
                let f = self.plan.filtered(k, t);
                (a[k], b[k], cc[k]) = (f.q, f.qd, f.qdd);
            }
            let schedule = self.plan.schedule();
            let (from, to) = (schedule.motion(pk), schedule.motion(ck));
            for v in self.conv.iter_mut() {
                from.qa_from_y(v, &mut self.qa);
                to.y_from_qa(&self.qa, v);
            }
            let c = &self.conv;
            self.y2f = Derivs {
                q: c[0][0],
                qd: c[1][0],
                qdd: c[2][0],
                qddd: 0.0,
            };
            for k in 0..n3 {
                self.y3c[k] = Derivs {
                    q: c[3][k + 1],
                    qd: c[4][k + 1],
                    qdd: c[5][k + 1],
                    qddd: 0.0,
                };
                self.y3d_f[k] = c[1][k + 1];
            }
        }
        let y2 = self.y2f;
        if ![y2.q, y2.qd, y2.qdd].iter().all(|x| x.is_finite()) {
            return Err(ControlFailure::NonFiniteReference { t });
        }
        Ok(())
    }

    /// Step 3: rows 0 and 1 of H (or all of H, on [`TorquePath::FullH`]), C and the balance model of
    /// the controller's model at the sensed state, q1 corrected by the drift estimate. Returns the Tc for the -1/Tc pole (the latched one where c_y ≤ 0).
    /// Errors where D = 0: no control law exists there. `given`: a workspace holding the dynamics at
    /// `s` already ([`ControlLaw::output_on`]), used instead of the law's own.
    fn balance_model(
        &mut self,
        s: &Sensed,
        given: Option<&mut Workspace>,
    ) -> Result<f64, ControlFailure> {
        copy(&mut self.q_corrected, s.q);
        self.q_corrected[0] -= self.state.q1_bias;
        let k = self.control_index();
        let ws = match given {
            Some(ws) => ws,
            None => {
                momentum_rows(
                    &self.model,
                    &mut self.ws,
                    &self.q_corrected,
                    s.qd,
                    self.path,
                );
                &mut self.ws
            }
        };
        let motion = self.plan.schedule().motion(k);
        let status = self.balance.update(&self.model, ws, motion, s.qd);
        let c = &mut self.cache;
        c.valid = true;
        c.t = s.t;
        copy(&mut c.q, s.q);
        copy(&mut c.qd, s.qd);
        c.q1_bias = self.state.q1_bias;
        c.crossed = self.state.crossed;
        let b = &self.balance;
        match status {
            Ok(()) => {
                self.balance_ok = true;
                Ok(b.Tc)
            }
            // c_y ≤ 0 (Tc imaginary): the latched real Tc for the -1/Tc pole
            Err(Error::Unbalanceable {
                cause: Unbalanceable::CoMNotAbove { .. },
            }) => {
                self.balance_ok = false;
                Ok(if self.state.latched_Tc.is_finite() {
                    self.state.latched_Tc
                } else {
                    b.Tc
                })
            }
            // D = 0, or anything else: no control law exists here
            Err(e) => {
                self.balance_ok = false;
                Err(e.into())
            }
        }
    }

    /// Step 4: the gains (Eq 33) at Tc, or the fixed ones.
    fn gains(&self, Tc: f64) -> Result<BalanceGains, ControlFailure> {
        Ok(match self.fixed {
            Some(k) => k,
            None => {
                let a = self.placement.coefficients(Tc)?;
                gains_from_coefficients(&a, self.balance.Y1, self.balance.Y2)
            }
        })
    }

    /// Step 5: Eq 39 (the input u) and Eq 48 (L⃛); returns (L⃛, u). Needs `y` = G⁻¹ q_a.
    fn balance_law(&self, k: &BalanceGains) -> (f64, f64) {
        let (b, r) = (&self.balance, self.y2f);
        // Eq 39
        let u = r.q + self.ff.alpha1 * r.qd + self.ff.alpha2 * r.qdd;
        let mut disturbance = 0.0;
        for (Y3, y3d_f) in b.Y3.iter().zip(&self.y3d_f) {
            disturbance += Y3 * y3d_f;
        }
        // Eq 48
        let Lddd = k.kdd * b.Ldd
            + k.kd * b.Ld
            + k.kL * (b.L - disturbance / b.Y1)
            + k.kq * (self.y[0] - u);
        (Lddd, u)
    }

    /// Step 6: the motion law for y3, into `ydd[1..]`.
    fn motion_law(&mut self) {
        let (kp, kd) = (self.motion_gains.kp, self.motion_gains.kd);
        for (k, c) in self.y3c.iter().enumerate() {
            self.ydd[k + 1] = c.qdd + kd * (c.qd - self.yd[k + 1]) + kp * (c.q - self.y[k + 1]);
        }
    }

    /// Steps 7 and 8: Eq 49 rows 0 and 1,
    /// `[H01 H02; H11 H12] [q̈1; ÿ2] = [-L⃛/g - C0 - H03 ÿ3; -C1 - H13 ÿ3]`, then τ2..τn into `tau`
    /// ([`balance_torques::eq49`]); returns (q̈1, ÿ2). Needs ÿ3 in `ydd[1..]`.
    fn eq49(
        &mut self,
        Lddd: f64,
        given: Option<&mut Workspace>,
        tau: &mut [f64],
    ) -> Result<(f64, f64), ControlFailure> {
        let motion = self.plan.schedule().motion(self.control_index());
        let demand = Demand {
            Lddd,
            y3dd: &self.ydd[1..],
        };
        let ws = given.unwrap_or(&mut self.ws);
        let s = balance_torques::eq49(
            &self.model,
            ws,
            motion,
            &self.balance,
            &demand,
            self.path,
            &mut self.tau_out,
        );
        copy(&mut self.qdd_planned, ws.qdd.as_slice());
        if let Some(k) = self.tau_out.iter().position(|t| !t.is_finite()) {
            return Err(ControlFailure::NonFiniteOutput {
                joint: k + 2,
                value: self.tau_out[k],
            });
        }
        // all finite: only now is the caller's buffer written
        copy(tau, &self.tau_out);
        Ok((s.q1dd, s.y2dd))
    }

    /// Steps 3-8 on the reference in scratch; on the caller's dynamics at `s` if `given`.
    fn control(
        &mut self,
        s: &Sensed,
        mut given: Option<&mut Workspace>,
        tau: &mut [f64],
    ) -> Result<Signals, ControlFailure> {
        let Tc = self.balance_model(s, given.as_deref_mut())?;
        let gains = self.gains(Tc)?;
        let k = self.control_index();
        let motion = self.plan.schedule().motion(k);
        motion.y_from_qa(&self.q_corrected[1..], &mut self.y);
        motion.y_from_qa(&s.qd[1..], &mut self.yd);
        let (Lddd, u) = self.balance_law(&gains);
        self.motion_law();
        let (q1dd, y2dd) = self.eq49(Lddd, given, tau)?;
        let b = &self.balance;
        Ok(Signals {
            qf: self.y2f.q,
            L: b.L,
            Y1: b.Y1,
            Y2: b.Y2,
            Tc: if self.balance_ok { b.Tc } else { Tc },
            u,
            Ld: b.Ld,
            Ldd: b.Ldd,
            Lddd,
            Gv: b.Gv,
            q1_bias: self.state.q1_bias + self.drift_step(),
            kdd: gains.kdd,
            kd: gains.kd,
            kL: gains.kL,
            kq: gains.kq,
            q1dd,
            y2dd,
        })
    }

    /// The change of the drift estimate that an update at the balance model in scratch makes:
    /// dt · rate · L̇ / (m g c_y) (see [`DriftCompensation`]); 0 without compensation or where c_y ≤ 0.
    fn drift_step(&self) -> f64 {
        let b = &self.balance;
        match self.drift {
            Some(dc) if b.cy > 0.0 => dc.dt * dc.rate * b.Ld / (b.m * b.g * b.cy),
            _ => 0.0,
        }
    }

    /// Whether the balance model in scratch was computed from this sensed state and the current state.
    fn cache_hit(&self, s: &Sensed) -> bool {
        let c = &self.cache;
        c.valid
            && c.t == s.t
            && c.q1_bias == self.state.q1_bias
            && c.crossed == self.state.crossed
            && c.q == s.q
            && c.qd == s.qd
    }
}

impl ControlLaw for Featherstone {
    fn kind(&self) -> &'static str {
        KIND
    }

    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn signal_names(&self) -> &[String] {
        &self.names
    }

    fn output(
        &mut self,
        s: &Sensed,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        self.output_given(s, None, tau, signals)
    }

    fn dynamics_model(&self) -> Option<&Model> {
        Some(&self.model)
    }

    fn output_on(
        &mut self,
        s: &Sensed,
        ws: &mut Workspace,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        // with a drift estimate the law's q1 is not the sensed one: its own dynamics, at its own q
        if self.state.q1_bias != 0.0
            || crate::sizes::workspace("output_on", &self.model, ws).is_err()
        {
            return self.output(s, tau, signals);
        }
        // h_and_c leaves everything momentum_rows does, on either torque path (the composite forces
        // too): the caller's workspace stands in for the law's own
        self.output_given(s, Some(ws), tau, signals)
    }

    fn update(&mut self, s: &Sensed, dt: f64) -> Result<(), ControlFailure> {
        let _ = dt;
        if !self.cache_hit(s) {
            self.check_sensed(s)?;
            self.balance_model(s, None)?;
        }
        if self.balance_ok {
            self.state.latched_Tc = self.balance.Tc;
        }
        self.state.q1_bias += self.drift_step();
        self.cache.valid = false;
        self.plan.tick();
        Ok(())
    }

    /// The next redefinition of y2 or breakpoint of a command: at a breakpoint the command (a step)
    /// or its filtered derivatives (q̇_f steps where q_c does) jump, and so do the torques, so an
    /// integrator that stops there keeps its accuracy instead of rejecting steps across the jump (on
    /// Fig 5 at rel_tol 1e-6 the largest error in q falls from 3.3e-6 to 3.7e-7 rad for 9 % more
    /// evaluations; Simulink's Step block stops its solver the same way).
    fn next_event_after(&self, t: f64) -> Option<f64> {
        let schedule = self.plan.schedule();
        let redefinition = (1..schedule.len())
            .map(|k| schedule.start_of(k))
            .find(|&a| a > t);
        let breakpoint = super::common::next_breakpoint_after(self.plan.commands(), t);
        redefinition
            .into_iter()
            .chain(breakpoint)
            .min_by(f64::total_cmp)
    }

    fn cross_event(&mut self, t: f64) -> Result<(), ControlFailure> {
        let schedule = self.plan.schedule();
        while self.state.crossed + 1 < schedule.len()
            && schedule.start_of(self.state.crossed + 1) <= t
        {
            self.state.crossed += 1;
        }
        self.cache.valid = false;
        Ok(())
    }

    fn record_names(&self) -> &[String] {
        &self.record_names
    }

    fn record(&self, t: f64, q: &[f64], _qd: &[f64], out: &mut [f64]) {
        let m = self.plan.len();
        for (k, o) in out[..m].iter_mut().enumerate() {
            *o = self.plan.command_value(k, t);
        }
        self.balance_motion().y_from_qa(&q[1..], &mut out[m..2 * m]);
    }
}
