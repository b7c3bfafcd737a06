//! # tiptoe-sim
//!
//! The simulator (our own adaptive Dormand-Prince integrator), servo, sensor and actuator models,
//! scenarios, metrics, CSV/JSON output and plots.
#![warn(missing_docs)]
pub mod animate;
pub mod atlas;
pub mod bundled;
pub mod checks;
pub mod columns;
pub mod controller;
pub mod filmstrip;
pub mod limits;
pub mod marks;
pub mod metrics;
pub mod ode;
pub mod output;
pub mod overrides;
pub mod plant;
pub mod plot;
pub mod pose;
pub mod provenance;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod servo;
pub mod sim;
pub mod step_info;
pub mod sweep;
pub mod tradeoff;
pub mod trajectory;
pub mod urdf;
