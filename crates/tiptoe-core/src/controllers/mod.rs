//! Control laws: the one interface that every controller implements and that the simulator (or a robot
//! loop) drives, whatever the law inside.
//!
//! The shape follows Drake's split of a system into an *output* and a discrete *update*:
//!
//! - [`ControlLaw::output`] computes the actuated joint torques τ2..τn for a sensed state. It allocates
//!   nothing and leaves no observable state behind (it may use scratch buffers): a continuous servo calls
//!   it at every integrator stage, rejected stages included, and logging may call it again at the same
//!   instant. Calling it twice with the same input gives the same torques and signals.
//! - [`ControlLaw::update`] advances the law's own state once per control period (preview filters run
//!   online, an IMU-drift estimate, a latched Tc, scheduled redefinitions of y2).
//! - [`ControlLaw::signal_names`] and the `signals` slice of `output` say what the law wants logged.
//! - [`ControlLaw::next_event_after`] names the instants at which the law changes discontinuously, so
//!   that an integrator can stop there instead of stepping across a jump, and
//!   [`ControlLaw::cross_event`] makes the change when the simulation reaches one.
//! - [`ControlLaw::record_names`] and [`ControlLaw::record`] are what the law defines at any instant
//!   from the time and the robot's true state alone (its commands, its own coordinates of the state),
//!   logged at every output row even when the servo holds the last output between samples.
//!
//! The plan (the commands and their preview) is given to a law when it is built, as on a robot: the law
//! never sees the plant, only what the servo senses.
//!
//! # The laws
//!
//! - [`featherstone`]: the paper's controller, kind `"featherstone-2017"`.
//! - [`blend`]: not a law of its own but a combinator that mixes any two laws' torques over a window.
//!
//! [`conformance`] has the checks every law must pass (pure output, output independent of update,
//! no allocation); run them on a new law in its tests.
//!
//! # Adding a controller
//!
//! One file here implementing [`ControlLaw`] (with `pub mod` below), plus one arm in
//! `tiptoe_sim::controller::build` (file `crates/tiptoe-sim/src/controller.rs`), where a scenario's
//! `[controller] kind` is matched and the law is built from its keys. Nothing in the plant, the servo
//! or the event loop changes.
#![allow(non_snake_case)]

pub mod blend;
pub mod conformance;
pub mod featherstone;

use crate::error::Error;
use crate::{Model, Workspace};

pub mod azad2016;
pub mod common;
pub mod grizzle2005;
pub mod lqr;

/// What the servo gives a controller at one instant: the time and the sensed joint state q1..qn.
#[derive(Clone, Copy, Debug)]
pub struct Sensed<'a> {
    /// Time (s).
    pub t: f64,
    /// Sensed joint positions q1..qn (rad for revolute joints, m for prismatic ones).
    pub q: &'a [f64],
    /// Sensed joint velocities q̇1..q̇n (rad/s or m/s).
    pub qd: &'a [f64],
}

/// Why a control law could not produce a torque at an instant. A law that returns one is left able to
/// go on: the next call with good input succeeds, and the `tau` it was given is left as it was (no
/// partial or non-finite torque is ever written).
///
/// # What a robot loop should do on a failure
/// Keep the last good torques and apply them again for this tick (the law left `tau` unchanged, so a
/// loop that reuses one buffer does this by doing nothing), log the failure, and go on calling the law:
/// a bad sensor sample (a NaN from the IMU) is usually alone. Count consecutive failures; past a few
/// control periods, and well within the robot's time constant of toppling Tc (a few tenths of a second
/// for the paper's robots), stop balancing and hand over to the robot's safe stop. Zero torque is not a
/// safe default for a balancing robot (it falls as a passive pendulum, in about Tc), so zero only when
/// something else holds it up (a harness, a stand). The simulator instead ends the run with
/// `Outcome::ControllerFailed`, so that no result hides a failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlFailure {
    /// A sensed value is NaN or infinite.
    #[error("sensor reading {what}{joint} = {value} is not finite")]
    NonFiniteInput {
        /// `"q"` or `"q̇"`.
        what: &'static str,
        /// Joint number (1..=n).
        joint: usize,
        /// The value read.
        value: f64,
    },
    /// The law computed a torque that is not finite (an overflow, or a singular configuration).
    #[error("the control law computed a non-finite torque τ{joint} = {value}")]
    NonFiniteOutput {
        /// Joint number (2..=n).
        joint: usize,
        /// The value computed.
        value: f64,
    },
    /// The slices given have the wrong lengths.
    #[error("{what}: expected length {expected}, got {got}")]
    WrongLength {
        /// Which argument.
        what: &'static str,
        /// The length the law needs.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The law's reference (its filtered command) is not finite at this instant.
    #[error("the reference at t = {t} s is not finite")]
    NonFiniteReference {
        /// Time (s).
        t: f64,
    },
    /// The law's model says no control exists here (D = 0, c_y ≤ 0, ...), or another model-level error.
    #[error(transparent)]
    Model(#[from] Error),
}

/// A control law for a robot balancing on a point (see the module docs).
///
/// `n` is the robot's number of joints q1..qn (joint 1 passive); the law outputs τ2..τn (`n - 1` values).
pub trait ControlLaw: Send {
    /// The kind of law, as named in a scenario's `[controller] kind` (e.g. `"featherstone-2017"`).
    fn kind(&self) -> &'static str;

    /// The number n of joints q1..qn of the robot it controls.
    fn dof(&self) -> usize;

    /// The names of the signals `output` writes (one per entry of its `signals` slice), with the unit in
    /// the name's documentation of each law.
    fn signal_names(&self) -> &[String];

    /// The torques τ2..τn (`tau.len() == n - 1`, N m or N) for the sensed state, and the logged signals
    /// (`signals.len() == signal_names().len()`). Pure with respect to the law's observable state and
    /// allocation-free.
    fn output(
        &mut self,
        s: &Sensed,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure>;

    /// Advance the law's own state by one control period `dt` (s) from the sensed state at `s.t`. Called
    /// once per period by a sampled servo, after `output` at the same instant. The default does nothing.
    fn update(&mut self, s: &Sensed, dt: f64) -> Result<(), ControlFailure> {
        let _ = (s, dt);
        Ok(())
    }

    /// The first instant strictly after `t` at which the law changes discontinuously, if any.
    fn next_event_after(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }

    /// Make every discontinuous change scheduled at or before `t` (s). A simulator calls it when its
    /// integration reaches an instant returned by [`ControlLaw::next_event_after`], before any output
    /// at that instant; outputs before it (including integrator stages at exactly `t`) see the law as
    /// it was. Calling it again for the same `t` changes nothing. The default does nothing.
    fn cross_event(&mut self, t: f64) -> Result<(), ControlFailure> {
        let _ = t;
        Ok(())
    }

    /// The names of the quantities [`ControlLaw::record`] writes. The default: none.
    fn record_names(&self) -> &[String] {
        &[]
    }

    /// The model whose dynamics the law computes at each output, if it can take them from its caller
    /// instead ([`ControlLaw::output_on`]). The default: `None`, the law computes its own.
    fn dynamics_model(&self) -> Option<&Model> {
        None
    }

    /// [`ControlLaw::output`] with the dynamics of the law's model at the sensed state already in `ws`:
    /// [`crate::h_and_c`]`(model, ws, s.q, s.qd)` for a `model` with
    /// [`Model::same_dynamics`] as [`ControlLaw::dynamics_model`]. A simulator whose robot is the
    /// law's model, sensed exactly, computes them once for the plant and the law. The law reads the
    /// kinematics, H, C and the composite inertias, and may write only `ws.qdd`, `ws.a` and `ws.f`, so the
    /// caller's H and C stay valid. The same torques and signals as `output`, bit for bit, wherever the
    /// law would compute its dynamics at `s.q` itself; where it would not (its own estimate of q1's
    /// drift moves the state it evaluates), it ignores `ws` and does. The default: `output`.
    fn output_on(
        &mut self,
        s: &Sensed,
        ws: &mut Workspace,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        let _ = ws;
        self.output(s, tau, signals)
    }

    /// What the law defines at time `t` (s) from the robot's true state (q, q̇ over q1..qn) alone,
    /// without sensing it: its commands, its own coordinates of the state. Logged at every output row,
    /// also between the samples of a sampled servo. `out.len() == record_names().len()`.
    fn record(&self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        let _ = (t, q, qd, out);
    }
}

/// A boxed law is a law (so that combinators such as [`blend::Blend`] nest over laws chosen at run
/// time).
impl<L: ControlLaw + ?Sized> ControlLaw for Box<L> {
    fn kind(&self) -> &'static str {
        (**self).kind()
    }
    fn dof(&self) -> usize {
        (**self).dof()
    }
    fn signal_names(&self) -> &[String] {
        (**self).signal_names()
    }
    fn output(
        &mut self,
        s: &Sensed,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        (**self).output(s, tau, signals)
    }
    fn update(&mut self, s: &Sensed, dt: f64) -> Result<(), ControlFailure> {
        (**self).update(s, dt)
    }
    fn next_event_after(&self, t: f64) -> Option<f64> {
        (**self).next_event_after(t)
    }
    fn cross_event(&mut self, t: f64) -> Result<(), ControlFailure> {
        (**self).cross_event(t)
    }
    fn record_names(&self) -> &[String] {
        (**self).record_names()
    }
    fn record(&self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        (**self).record(t, q, qd, out)
    }
    fn dynamics_model(&self) -> Option<&Model> {
        (**self).dynamics_model()
    }
    fn output_on(
        &mut self,
        s: &Sensed,
        ws: &mut Workspace,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        (**self).output_on(s, ws, tau, signals)
    }
}
