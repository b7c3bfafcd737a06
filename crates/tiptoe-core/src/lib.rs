//! # tiptoe-core
//!
//! Planar rigid-body dynamics in Featherstone's planar vectors, the balance model of R. Featherstone,
//! "A Simple Model of Balancing in the Plane and a Simple Preview Balance Controller" (IJRR 2017), the
//! four-term balance controller designed by pole placement, and the reverse-time (acausal) preview filter.
#![warn(missing_docs)]

pub mod error;
pub use error::{Error, Result};
