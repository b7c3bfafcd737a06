//! # tiptoe-core
//!
//! Planar rigid-body dynamics in Featherstone's planar vectors, the balance model of R. Featherstone,
//! "A Simple Model of Balancing in the Plane and a Simple Preview Balance Controller" (IJRR 2017), the
//! four-term balance controller designed by pole placement, and the reverse-time (acausal) preview filter.
//!
//! The shape follows Pinocchio: an immutable, validated [`Model`], a preallocated [`Workspace`] made from
//! it, and algorithms as free functions that write into the workspace and allocate nothing:
//!
//! ```
//! use tiptoe_core::{Model, Workspace, h_and_c, Balance, BalanceMotion};
//! let model = Model::from_toml_str(r#"
//! [[body]]
//! name = "stick"
//! parent = "ground"
//! joint = "revolute"
//! mass = 1.0
//! com = [0.0, 0.5]
//! [[body]]
//! name = "flywheel"
//! parent = "stick"
//! joint = "revolute"
//! at = [0.0, 1.0]
//! mass = 1.0
//! inertia = 0.25
//! "#, "flywheel.toml")?;
//! let mut ws = Workspace::new(&model);
//! h_and_c(&model, &mut ws, &[0.0, 0.0], &[0.0, 0.0]);
//! let motion = BalanceMotion::default_for(&model)?;
//! let mut b = Balance::new(motion.n3());
//! b.update(&model, &ws, &motion, &[0.0, 0.0])?;
//! assert!((b.Y1 - 4.0).abs() < 1e-12 && (b.Tc - 0.319275).abs() < 1e-6);
//! # Ok::<(), tiptoe_core::Error>(())
//! ```
//!
//! ## Sizes: one rule for the whole API
//!
//! Joint-space slices are q1..qn, exactly n = `model.dof()` long; a [`Workspace`], a
//! [`BalanceMotion`] and a [`Balance`] must be made for the model they are used with. Sizes are
//! checked on entry, in release builds too. A function that returns a `Result` returns
//! [`Error::Size`] (naming the function, the argument and both lengths); an allocation-free kernel
//! without a `Result` (`crba`, `rnea`, `h_and_c`, the kinematics) panics with the same message, and
//! has a checked twin ([`try_crba`], [`try_rnea`], [`try_h_and_c`]). See [`sizes`].
#![doc = include_str!("../../../README.md")]
#![warn(missing_docs)]

pub mod balance;
pub mod balance_torques;
pub mod clock;
pub mod command;
pub mod controllers;
pub mod crba;
pub mod design;
pub mod design_report;
pub mod error;
pub mod fd;
pub mod filter;
pub mod fmt;
pub mod kinematics;
pub mod loops;
pub mod model;
pub mod model_file;
pub mod plan;
pub mod preview;
pub mod preview_bank;
pub mod riccati;
pub mod rnea;
pub mod short;
pub mod signal;
pub mod sizes;
pub mod spatial;
pub mod state_space;
pub mod step_info;
pub mod trig;
pub mod units;
pub mod workspace;

pub use balance::{balanced_q1, Balance, BalanceMotion};
pub use balance_torques::{balance_torques, eq49, momentum_rows, Demand, Eq49, TorquePath};
pub use controllers::blend::Blend;
pub use controllers::featherstone::{
    DriftCompensation, Featherstone, FeatherstoneSettings, GainSchedule, Reference, Signals,
};
pub use controllers::{ControlFailure, ControlLaw, Sensed};
pub use crba::crba;
pub use error::{Error, Result, Unbalanceable};
pub use fd::{forward_dynamics, forward_dynamics_from_h_and_c};
pub use kinematics::{position_kinematics, summary, velocity_kinematics, Summary};
pub use loops::{LoopJoint, LoopModel, LoopWorkspace};
pub use model::{BodySpec, Joint, Model};
pub use plan::{FilterKind, FilterSettings, Plan, PlanSpec, Redefinition};
pub use rnea::{h_and_c, rnea};
pub use signal::Derivs;
pub use sizes::{try_crba, try_h_and_c, try_rnea};
pub use workspace::Workspace;
