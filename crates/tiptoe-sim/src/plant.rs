//! The simulated robot: what the torques act on, how it falls, and what of it is logged.
//!
//! [`TreePlant`] is a kinematic tree standing on a point: the robot in its own coordinates q1..qn with
//! the paper's fictitious joint 0 held (the foot neither slips nor lifts) and joint 1 passive. A robot
//! with kinematic loops, or one in 3D, would be another [`Plant`] behind the same trait.
#![allow(non_snake_case)]

use tiptoe_core::balance::com_and_velocity_gain;
use tiptoe_core::crba::composite_forces;
use tiptoe_core::kinematics::{point_world, position_kinematics};
use tiptoe_core::short::copy;
use tiptoe_core::{
    forward_dynamics_from_h_and_c, h_and_c, summary, BalanceMotion, Model, Workspace,
};

/// A simulated robot of n joints q1..qn (joint 1 passive), driven by the actuated torques τ2..τn.
pub trait Plant {
    /// The number n of joints.
    fn dof(&self) -> usize;

    /// The accelerations q̈ (length n) at (q, q̇) under the actuated torques τ2..τn (length n - 1).
    /// Errors (with the reason) where the dynamics do not exist (a singular inertia matrix).
    fn forward_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        qdd: &mut [f64],
    ) -> Result<(), String>;

    /// Whether the robot has fallen at (q, q̇), and how; checked after every accepted integrator step.
    fn fall(&mut self, q: &[f64], qd: &[f64]) -> Option<String>;

    /// The names of the quantities [`Plant::signals`] logs.
    fn signal_names(&self) -> &[String];

    /// The logged quantities of the true robot at (q, q̇) (`out.len() == signal_names().len()`).
    fn signals(&mut self, q: &[f64], qd: &[f64], out: &mut [f64]);

    /// The tree model of the robot, if it is one: a control law with the same dynamics
    /// ([`Model::same_dynamics`]) that reads the state exactly can compute on the plant's dynamics
    /// ([`Plant::shared_dynamics`]). `None` (the default) for a plant that is no such tree.
    fn tree_model(&self) -> Option<&Model> {
        None
    }

    /// A workspace of [`Plant::tree_model`] holding the robot's dynamics at (q, q̇) (`h_and_c`), for a
    /// law to compute on ([`tiptoe_core::ControlLaw::output_on`], which writes only `qdd`, `a` and
    /// `f`); the plant's next call at the same state reuses them. `None` by default.
    fn shared_dynamics(&mut self, q: &[f64], qd: &[f64]) -> Option<&mut Workspace> {
        let _ = (q, qd);
        None
    }
}

/// When a [`TreePlant`] counts as fallen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallWatch {
    /// The largest lean of the CoM from the vertical through the support point (rad).
    pub max_lean: f64,
    /// Whether a body's tip (or a joint other than joint 1) below y = 0 counts as a fall.
    pub ground: bool,
}

/// A kinematic tree on a point with joint 0 held (see the module docs). Logs the CoM's lean from the
/// vertical (`lean`, rad), its horizontal offset from the support point (`cx`, m) and the linear
/// velocity gain of each actuated joint moved alone (`Gv_q2..Gv_qn`, m/rad, Eq 24), all as
/// [`tiptoe_core::Balance::update`] computes them on the true robot
/// ([`tiptoe_core::balance::com_and_velocity_gain`]).
#[derive(Clone, Debug)]
pub struct TreePlant {
    model: Model,
    ws: Workspace,
    /// The workspace of the logged quantities at output rows, apart from `ws` so that logging a row
    /// does not discard the dynamics `ws` holds for the integrator's next call.
    log_ws: Workspace,
    watch: FallWatch,
    tau_full: Vec<f64>,
    /// The state (q, q̇) whose dynamics (kinematics, H, C, the composite inertias) `ws` holds, if
    /// `memo_valid`: a call at the same state, bit for bit, reuses them. The integrator's last stage
    /// of a step is at the step's end, where the fall check follows; a sampled servo's tick restarts
    /// the integrator at that state; a law with the robot's model computes on them.
    memo: Vec<f64>,
    memo_valid: bool,
    /// One balance motion per actuated joint (y2 = q_j), for the logged Gv of each.
    single_joint: Vec<BalanceMotion>,
    names: Vec<String>,
}

impl TreePlant {
    /// The plant of a robot model with its fall watch.
    pub fn new(model: Model, watch: FallWatch) -> Result<TreePlant, tiptoe_core::Error> {
        let n = model.dof();
        let mut single_joint = Vec::new();
        for j in 2..=n {
            let mut w = vec![0.0; n - 1];
            w[j - 2] = 1.0;
            single_joint.push(BalanceMotion::new(&model, &w)?);
        }
        let mut names = vec!["lean".to_string(), "cx".to_string()];
        names.extend((2..=n).map(|j| format!("Gv_q{j}")));
        Ok(TreePlant {
            ws: Workspace::new(&model),
            log_ws: Workspace::new(&model),
            tau_full: vec![0.0; n],
            memo: vec![0.0; 2 * n],
            memo_valid: false,
            single_joint,
            names,
            watch,
            model,
        })
    }

    /// The robot's model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Whether `ws` holds the dynamics at exactly (q, q̇).
    fn holds(&self, q: &[f64], qd: &[f64]) -> bool {
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        let n = q.len();
        self.memo_valid && same(&self.memo[..n], q) && same(&self.memo[n..], qd)
    }

    /// H, C and everything `h_and_c` leaves in `ws`, at (q, q̇): computed unless `ws` holds them.
    fn dynamics_at(&mut self, q: &[f64], qd: &[f64]) {
        if !self.holds(q, qd) {
            h_and_c(&self.model, &mut self.ws, q, qd);
            let n = q.len();
            copy(&mut self.memo[..n], q);
            copy(&mut self.memo[n..], qd);
            self.memo_valid = true;
        }
    }

    /// The body poses and inertias at q, in `ws`: those of the dynamics it holds if at this state.
    fn kinematics_at(&mut self, q: &[f64], qd: &[f64]) {
        if !self.holds(q, qd) {
            position_kinematics(&self.model, &mut self.ws, q);
            // the poses no longer belong to the state of the dynamics held
            self.memo_valid = false;
        }
    }
}

impl Plant for TreePlant {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn forward_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        qdd: &mut [f64],
    ) -> Result<(), String> {
        // joint 1 is passive
        self.tau_full[0] = 0.0;
        copy(&mut self.tau_full[1..], tau);
        self.dynamics_at(q, qd);
        let a = forward_dynamics_from_h_and_c(&self.model, &mut self.ws, &self.tau_full)
            .map_err(|e| e.to_string())?;
        copy(qdd, a);
        Ok(())
    }

    fn fall(&mut self, q: &[f64], qd: &[f64]) -> Option<String> {
        let n = self.model.dof();
        if q.iter().chain(qd).any(|v| !v.is_finite()) {
            return Some("the state is not finite".into());
        }
        // the CoM and the tips need only the poses (summary's momenta, which need the velocities,
        // are not read)
        self.kinematics_at(q, qd);
        let s = summary(&self.model, &self.ws);
        let lean = s.com[0].atan2(s.com[1]);
        if lean.abs() > self.watch.max_lean {
            return Some(format!(
                "the CoM leaned {lean:.3} rad from the vertical (limit {:.3})",
                self.watch.max_lean
            ));
        }
        if self.watch.ground {
            for i in 1..=n {
                let tip = point_world(&self.ws, i, self.model.tip[i]);
                let origin = self.ws.origin[i];
                if tip[1] < -1e-9 || (i > 1 && origin[1] < -1e-9) {
                    return Some(format!("body {:?} reached the ground", self.model.names[i]));
                }
            }
        }
        None
    }

    fn signal_names(&self) -> &[String] {
        &self.names
    }

    fn signals(&mut self, q: &[f64], qd: &[f64], out: &mut [f64]) {
        // the balance model reads the poses and the composite inertias (rows 0 and 1 of H from
        // ws.F), not C: the dynamics held if at this state (a law computed on them), else those alone
        let ws = if self.holds(q, qd) {
            &self.ws
        } else {
            position_kinematics(&self.model, &mut self.log_ws, q);
            composite_forces(&self.model, &mut self.log_ws);
            &self.log_ws
        };
        // c_x, c_y and Gv exist even where the balance model does not (D = 0, c_y ≤ 0)
        let mut com = (0.0, 0.0);
        for (k, m) in self.single_joint.iter().enumerate() {
            let (cx, cy, Gv) = com_and_velocity_gain(&self.model, ws, m);
            out[2 + k] = Gv;
            com = (cx, cy);
        }
        out[0] = com.0.atan2(com.1);
        out[1] = com.0;
    }

    fn tree_model(&self) -> Option<&Model> {
        Some(&self.model)
    }

    fn shared_dynamics(&mut self, q: &[f64], qd: &[f64]) -> Option<&mut Workspace> {
        self.dynamics_at(q, qd);
        Some(&mut self.ws)
    }
}
