//! Azad and Featherstone (2016), "Angular momentum based balance controller for an under-actuated
//! planar robot" (kind `"azad-2016"`): a four-term full-state feedback on (q2, L, L̇, L̈) with a
//! desired-momentum input and no acausal filter, for a double pendulum on its support point.
//!
//! ## What is reconstructed, and from what
//! The law is not given in the paper reproduced by tiptoe, and the 2016 article was not available to us.
//! What the paper (Featherstone 2017) states about it, and what this file therefore implements:
//! - it is a four-term law implementing full state feedback on the same state variables as Eq 27
//!   (§2: "they also happen to use the same state variables"), here
//!   `L⃛ = kdd L̈ + kd L̇ + kL (L - L_d) + kq (q2 - q_c)`;
//! - its input is a desired angular momentum L_d, whose effect the α-terms of Eq 28 replicate when α1 is
//!   chosen for zero-lag ramp tracking (§5.2). We take `L_d = q̇_c / Y1`: the momentum that, in steady
//!   motion (L̈ = 0), moves q2 at the commanded rate by Eq 11 (q̇2 = Y1 L + Y2 L̈). Then
//!   `kL (L - L_d) + kq (q2 - q_c) = kL L + kq (q2 - q_c - α1 q̇_c)` with `α1 = kL/(kq Y1) = a1/a0`,
//!   which is exactly the ramp-tracking α1 of §5.2 ([`crate::design::ramp_tracking_alpha1`]; a test
//!   checks the equality);
//! - there is no acausal filter, and the command acts at once (Eq 28, not Eq 39);
//! - its gains suit a 1 m robot with poles near -7 rad/s (§5.2); the Table 1 robot is 1 m tall. The
//!   gains come from pole placement on the linearised plant (Eq 33) at the sensed configuration, every
//!   tick (ours: the paper says only "set as explained in Azad and Featherstone (2016)");
//! - it works from the closed-form equations of a double pendulum: this law is restricted to robots of
//!   two revolute joints. L⃛ becomes a torque through Eq 34 exactly, as in the new controller.
//!
//! What is *not* reproduced: any detail of Azad's implementation that the 2017 paper does not mention
//! (its gain-setting rule beyond "poles near -7", how it turns its output into a torque, any
//! saturation or filtering). Its response here is therefore "a four-term L-based law with Azad's input
//! and speed", not a replica of Fig 13 of the 2016 article.
//!
//! ## Signals
//! `L_d` (N m s): the desired angular momentum; `Lddd` (N m/s²): the law's output L⃛.
#![allow(non_snake_case)]

use super::common::{
    check_input, check_output, eq34_two_link, next_breakpoint_after, require_two_revolute,
};
use super::{ControlFailure, ControlLaw, Sensed};
use crate::balance::{Balance, BalanceMotion};
use crate::command::Command;
use crate::design::{gains_from_coefficients, PolePlacement, PoleSet};
use crate::model::Model;
use crate::rnea::h_and_c;
use crate::workspace::Workspace;
use crate::Result;

/// The kind name of this law in scenarios.
pub const KIND: &str = "azad-2016";

/// How the law is designed.
#[derive(Clone, Debug, PartialEq)]
pub struct Azad2016Settings {
    /// The four closed-loop poles of the linearised loop (rad/s); default four at -7.
    pub poles: PoleSet,
}

impl Default for Azad2016Settings {
    fn default() -> Self {
        Azad2016Settings {
            poles: PoleSet::parse("-7,-7,-7,-7").expect("valid poles"),
        }
    }
}

/// The Azad–Featherstone (2016) law as reconstructed (see the module docs).
#[derive(Clone, Debug)]
pub struct Azad2016 {
    model: Model,
    ws: Workspace,
    motion: BalanceMotion,
    balance: Balance,
    placement: PolePlacement,
    /// The command for q2 (rad).
    command: Command,
    names: Vec<String>,
}

impl Azad2016 {
    /// The law for `model` (its own copy; two revolute joints), following `command` for q2.
    pub fn new(model: Model, command: Command, settings: &Azad2016Settings) -> Result<Azad2016> {
        require_two_revolute(&model, KIND)?;
        let motion = BalanceMotion::default_for(&model)?;
        Ok(Azad2016 {
            ws: Workspace::new(&model),
            balance: Balance::new(motion.n3()),
            motion,
            placement: settings.poles.placement(),
            command,
            names: vec!["L_d".into(), "Lddd".into()],
            model,
        })
    }
}

impl ControlLaw for Azad2016 {
    fn kind(&self) -> &'static str {
        KIND
    }

    fn dof(&self) -> usize {
        2
    }

    fn signal_names(&self) -> &[String] {
        &self.names
    }

    fn next_event_after(&self, t: f64) -> Option<f64> {
        next_breakpoint_after(std::iter::once(&self.command), t)
    }

    fn output(
        &mut self,
        s: &Sensed,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        check_input(s, 2, tau, signals, self.names.len())?;
        h_and_c(&self.model, &mut self.ws, s.q, s.qd);
        let b = &mut self.balance;
        b.update(&self.model, &self.ws, &self.motion, s.qd)?;
        let a = self.placement.coefficients(b.Tc)?;
        let k = gains_from_coefficients(&a, b.Y1, b.Y2);
        let c = self.command.eval(s.t);
        let L_d = c.qd / b.Y1;
        let Lddd = k.kdd * b.Ldd + k.kd * b.Ld + k.kL * (b.L - L_d) + k.kq * (s.q[1] - c.q);
        let (_, _, tau2) = eq34_two_link(&self.ws, self.model.gravity, Lddd);
        check_output(&[tau2])?;
        tau[0] = tau2;
        signals[0] = L_d;
        signals[1] = Lddd;
        Ok(())
    }
}
