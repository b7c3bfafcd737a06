//! The one error type of `tiptoe-core`.
//!
//! Errors are for bad input (a model file with a typo, a pole in the right half-plane, a configuration in
//! which the balance model does not exist). Numerical *outcomes* of a run (a fall, a saturated actuator)
//! are data, reported by the simulator, never errors.

use std::path::PathBuf;

/// Everything that can go wrong in `tiptoe-core`, with the cause and where it is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A model file could not be read from disk.
    #[error("{path}: cannot read the model file: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        reason: String,
    },
    /// A model file is not valid TOML / JSON, or has a field of the wrong type.
    #[error("{source_name}: {location}{reason}")]
    Syntax {
        /// The file (or a description of where the text came from).
        source_name: String,
        /// "body 2 (\"flywheel\"): " or "" for the top level.
        location: String,
        /// What is wrong.
        reason: String,
    },
    /// A model file parses but describes an invalid robot.
    #[error("{source_name}: body {index} ({body:?}): field `{field}`: {reason}")]
    InvalidBody {
        /// The file (or a description of where the text came from).
        source_name: String,
        /// 1-based position of the body in the file (= its joint number).
        index: usize,
        /// The body's name.
        body: String,
        /// The offending field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A model that is invalid as a whole (no body on the ground, a bad gravity value, ...).
    #[error("{source_name}: {reason}")]
    InvalidModel {
        /// The file (or a description of where the text came from).
        source_name: String,
        /// What is wrong.
        reason: String,
    },
    /// A state vector of the wrong length or with a non-finite entry.
    #[error("{what}: {reason}")]
    InvalidState {
        /// Which vector (`q`, `qd`, `tau`, ...).
        what: String,
        /// What is wrong.
        reason: String,
    },
    /// A slice argument of the wrong length, or a workspace, balance motion or balance result made
    /// for another model (see the crate documentation's rule on sizes).
    #[error("{function}: argument `{argument}` has length {found}, expected {expected} ({why})")]
    Size {
        /// The function called, e.g. `forward_dynamics`.
        function: &'static str,
        /// The argument, e.g. `qd` or `ws.H rows`.
        argument: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        found: usize,
        /// Where the expected length comes from, e.g. `the model "flywheel" has 2 joints`.
        why: String,
    },
    /// The balance model does not exist in this configuration (D = 0, c_y <= 0, ...).
    #[error("balance model undefined: {cause}")]
    Unbalanceable {
        /// Why, as data (its `Display` says it in physical terms).
        cause: Unbalanceable,
    },
    /// A controller design request that cannot be met (wrong number of poles, unstable poles, ...).
    #[error("controller design: {reason}")]
    Design {
        /// Why.
        reason: String,
    },
    /// A command or filter specification that is inconsistent (overlapping segments, non-finite values, ...).
    #[error("command: {reason}")]
    Command {
        /// Why.
        reason: String,
    },
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Why the balance model does not exist (see [`Error::Unbalanceable`]): each cause carries the numbers
/// that show it, so a caller matches on the cause instead of guessing it from NaN fields.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
#[allow(non_snake_case)]
pub enum Unbalanceable {
    /// The model has no actuated joint (only joint 1).
    NoActuatedJoint {
        /// Where the model came from.
        source: String,
        /// Its name.
        model: String,
    },
    /// D = 0 (Eq 13) within rounding: the balance motion does not move the CoM horizontally (the
    /// velocity gain Gv = 0), so no control law exists here. Y1, Y2 and Tc are undefined.
    NoHorizontalGain {
        /// D (kg m²).
        D: f64,
        /// The balance motion's direction over q2..qn.
        W: Vec<f64>,
    },
    /// c_y ≤ 0: the CoM is not above the support point, so Tc² = I/(m g c_y) is not positive and Tc is
    /// not real (Eq 20). Y1 and Y2 exist; Tc does not.
    CoMNotAbove {
        /// The CoM's height above the support point (m).
        cy: f64,
        /// Tc² (s²), ≤ 0 or NaN.
        Tc2: f64,
    },
    /// The CoM is at the support point: every q1 balances (none is upright).
    CoMAtSupport,
}

impl std::fmt::Display for Unbalanceable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unbalanceable::NoActuatedJoint { source, model } => write!(
                f,
                "{source}: the model {model:?} has no actuated joint (only joint 1): nothing can balance it"
            ),
            Unbalanceable::NoHorizontalGain { D, W } => write!(
                f,
                "D = {D:.3e} is zero within rounding: the balance motion W = {W:?} does not move the CoM \
                 horizontally (velocity gain Gv = 0), so the robot cannot balance in this configuration"
            ),
            Unbalanceable::CoMNotAbove { cy, Tc2 } => write!(
                f,
                "c_y = {cy:.4} m ≤ 0: the CoM is not above the support point, so Tc is not real \
                 (Tc² = I/(m g c_y) = {Tc2:.4} s²)"
            ),
            Unbalanceable::CoMAtSupport => write!(
                f,
                "the CoM is at the support point: no q1 puts it above the support (every q1 balances, \
                 none is upright)"
            ),
        }
    }
}
