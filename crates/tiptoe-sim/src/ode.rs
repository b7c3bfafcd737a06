//! Adaptive Dormand-Prince 5(4) integration with MATLAB `ode45`'s error control, and beside it the
//! higher-order Dormand-Prince 8(5,3) ([`Dop853`], in `ode/dop853.rs`), chosen per run by [`Method`]
//! through [`Integrator`].
//!
//! # Why our own integrator
//!
//! The paper's simulations (§5: "Simulink, ode45, relative tolerance 10⁻⁶, start at t = -2 s") were run
//! with `ode45`. To compare our runs with the paper's we reproduce `ode45`'s step-size control exactly
//! (error norm, acceptance test, growth and shrink factors, initial step, minimum step), which general
//! purpose crates do not. We also need
//!
//! - dense output over every accepted step, for sampled-data control (sensor samples between steps) and
//!   for event location (the robot falling, a foot lifting),
//! - zero heap allocation per step and per call, so a control tick never touches the heap (all buffers are
//!   made once by [`Dopri5::new`]),
//! - counted statistics (accepted and rejected steps, right-hand-side evaluations), and
//! - a step size remembered across calls, so that a zero-order-hold simulation that calls
//!   [`Dopri5::integrate`] once per control period keeps the step it had.
//!
//! # Method
//!
//! The explicit Runge-Kutta pair of Dormand & Prince (1980), "A family of embedded Runge-Kutta formulae",
//! J. Comp. Appl. Math. 6(1): seven stages, the 5th-order solution is propagated (local extrapolation) and
//! the difference to the embedded 4th-order solution estimates the local error. The last stage is the
//! derivative at the new point (FSAL, "first same as last"), so an accepted step costs six evaluations.
//! Dense output is the 4th-order continuous extension used by `ode45`'s `ntrp45` (Shampine 1986, "Some
//! practical Runge-Kutta formulas", Math. Comp. 46): a quartic in the step fraction built from the same
//! stages, exact at both ends of the step.
//!
//! # Error control (as `ode45`)
//!
//! With `threshold = abs_tol / rel_tol`, a step of size `h` from `y` to `y_new` has error
//! `err = h · max_i |Σ_j E_j k_j,i| / max(|y_i|, |y_new,i|, threshold)` and is accepted when
//! `err ≤ rel_tol`. After an accepted step without failures, `h ← h / max(0.2, 1.25 (err/rel_tol)^(1/5))`;
//! after a first failure `h ← max(h_min, h · max(0.1, 0.8 (rel_tol/err)^(1/5)))`, after further failures
//! `h ← max(h_min, h/2)`, and a step that followed a failure does not grow the next one.
//! `h_min = 16 eps(t)`. The step is stretched or clamped to land exactly on the end time when it is within
//! 10 % of it.

use serde::{Deserialize, Serialize};
use thiserror::Error;

mod dop853;
pub use dop853::Dop853;

/// A system of first-order ordinary differential equations `dy/dt = f(t, y)`.
pub trait OdeSystem {
    /// Number of state variables (length of `y`).
    fn dim(&self) -> usize;
    /// Writes `f(t, y)` into `dydt` (both slices have length [`OdeSystem::dim`]); `t` in seconds.
    /// [`Control::Stop`] says that the system has no derivative at `(t, y)` (a controller that cannot act
    /// there, dynamics that do not exist): the integration ends at the last accepted state with
    /// [`Outcome::Halted`], and the system, which knows why, reports it. No NaN is needed for that.
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Control;
    /// Called after each accepted step from `t_old` to `t` (s), with the new state `y`, before the
    /// observer sees the step: where a system with discrete state (a controller's update) advances it,
    /// or finds that it must stop (a robot that fell). [`Control::Stop`] ends the integration after the
    /// observer has seen the step, as if the observer had stopped it. The default continues.
    fn step_accepted(&mut self, t_old: f64, t: f64, y: &[f64]) -> Control {
        let _ = (t_old, t, y);
        Control::Continue
    }
}

/// Settings of [`Dopri5`]; the defaults are the paper's (`rel_tol = 1e-6`) and otherwise `ode45`'s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Dopri5Settings {
    /// Relative tolerance (dimensionless), `ode45`'s `RelTol`. Default `1e-6`, the value of the paper's §5.
    pub rel_tol: f64,
    /// Absolute tolerance (units of the state), `ode45`'s scalar `AbsTol`. Default `1e-6`, as `ode45`.
    pub abs_tol: f64,
    /// First step size (s) of the first call, `ode45`'s `InitialStep`. `None`: `ode45`'s estimate from
    /// the initial derivative. Later calls continue with the step size the previous call left.
    pub initial_step: Option<f64>,
    /// Largest step size (s), `ode45`'s `MaxStep`. `None`: `0.1 |t1 - t0|` of each
    /// [`Dopri5::integrate`] call, as `ode45` does for its interval. A simulator that calls `integrate` once
    /// per control period should set this, or every period is cut into at least ten steps.
    pub max_step: Option<f64>,
    /// Smallest step size as a multiple of `eps(t)`, the spacing of doubles at `t`. Default `16`, as
    /// `ode45`.
    pub min_step_factor: f64,
    /// Largest number of step attempts (accepted plus rejected) per call before giving up with
    /// [`Outcome::TooManySteps`]. Default `1_000_000`.
    pub max_steps: usize,
}

impl Default for Dopri5Settings {
    fn default() -> Self {
        Self {
            rel_tol: 1e-6,
            abs_tol: 1e-6,
            initial_step: None,
            max_step: None,
            min_step_factor: 16.0,
            max_steps: 1_000_000,
        }
    }
}

/// Counters of the work done, accumulated over calls until [`Dopri5::reset_stats`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts (error above tolerance).
    pub rejected: usize,
    /// Evaluations of the right-hand side [`OdeSystem::rhs`]. A call that completes makes
    /// `6 (steps + rejected) + 1` of them: one for the derivative at its start, six per attempt.
    pub evaluations: usize,
}

/// What an observer tells the integrator after an accepted step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Go on integrating.
    Continue,
    /// Stop at the end of this step; [`Dopri5::integrate`] returns [`Outcome::Stopped`].
    Stop,
}

/// How an integration ended. Numerical trouble is an outcome, not an error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Outcome {
    /// Reached the end time; the state is the state at the end time.
    Completed,
    /// The observer returned [`Control::Stop`] after the step ending at `t` (s); the state is at `t`.
    Stopped {
        /// End of the step after which the observer stopped (s).
        t: f64,
    },
    /// The tolerance could not be met without a step below `min_step_factor · eps(t)`; the state is the
    /// last accepted state, at `t` (s).
    StepSizeTooSmall {
        /// Time of the last accepted state (s).
        t: f64,
    },
    /// The state or a derivative became infinite or NaN while stepping from `t` (s); the state is the last
    /// finite state, at `t`.
    NonFinite {
        /// Time of the last finite state (s).
        t: f64,
    },
    /// `max_steps` attempts were made in this call; the state is the last accepted state, at `t` (s).
    TooManySteps {
        /// Time of the last accepted state (s).
        t: f64,
    },
    /// The system's [`OdeSystem::rhs`] returned [`Control::Stop`] while stepping from `t` (s): it has no
    /// derivative there. The state is the last accepted state, at `t`; the system knows why.
    Halted {
        /// Time of the last accepted state (s).
        t: f64,
    },
}

/// What an evaluation of the right-hand side (or of a step's stages) gave.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Eval {
    /// Every value finite.
    Finite,
    /// A value is NaN or infinite.
    NonFinite,
    /// The system returned [`Control::Stop`].
    Halted,
}

impl Eval {
    /// The outcome of a call that must end here, with the last accepted state at `t`; `None` when the
    /// evaluation was good.
    pub(crate) fn outcome(self, t: f64) -> Option<Outcome> {
        match self {
            Eval::Finite => None,
            Eval::NonFinite => Some(Outcome::NonFinite { t }),
            Eval::Halted => Some(Outcome::Halted { t }),
        }
    }
}

/// One evaluation of `sys` at (t, y) into `dydt`, judged.
pub(crate) fn eval<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    dydt: &mut [f64],
) -> Eval {
    if sys.rhs(t, y, dydt) == Control::Stop {
        Eval::Halted
    } else if all_finite(dydt) {
        Eval::Finite
    } else {
        Eval::NonFinite
    }
}

/// Bad input to the integrator.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum OdeError {
    /// A setting is out of range.
    #[error("invalid integrator setting `{name}` = {value}: it must be {requirement}")]
    InvalidSetting {
        /// Field of [`Dopri5Settings`].
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        requirement: &'static str,
    },
    /// A system with no state variables.
    #[error("the system has no state variables (dimension 0)")]
    ZeroDimension,
    /// A slice or system has the wrong length.
    #[error("{what} has length {found}, but the integrator was made for dimension {expected}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// The integrator's dimension.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A start or end time is infinite or NaN.
    #[error("integration times must be finite, got t0 = {t0}, t1 = {t1}")]
    NonFiniteTime {
        /// Start time given (s).
        t0: f64,
        /// End time given (s).
        t1: f64,
    },
    /// Integration backwards in time, which this integrator does not do.
    #[error("the end time t1 = {t1} is before the start time t0 = {t0}; only forward integration is supported")]
    BackwardTime {
        /// Start time given (s).
        t0: f64,
        /// End time given (s).
        t1: f64,
    },
    /// A fixed-step integration over a non-empty interval with zero steps.
    #[error("a fixed-step integration over a non-empty interval needs at least one step")]
    ZeroSteps,
    /// Interpolation in a step of an integrator whose dense output is off
    /// ([`Dop853::set_dense_output`]).
    #[error(
        "this integrator was set up without dense output, so its steps cannot be interpolated"
    )]
    NoDenseOutput,
}

/// Nodes `c_i` of the Dormand-Prince tableau.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];

/// Rows `a_i,j` (j < i) of the Dormand-Prince tableau; the last row is the 5th-order weights `b_j`.
const A: [&[f64]; 7] = [
    &[],
    &[1.0 / 5.0],
    &[3.0 / 40.0, 9.0 / 40.0],
    &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
    &[
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
    ],
    &[
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
    &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];

/// Error weights `E_j = b_j - b̂_j` (5th minus 4th order), as `ode45`'s `E`.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Dense-output coefficients (`ode45`'s `BI`): stage `j` weighs `Σ_m BI[j][m] s^(m+1)` at fraction `s`.
const BI: [[f64; 4]; 7] = [
    [1.0, -183.0 / 64.0, 37.0 / 12.0, -145.0 / 128.0],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 1500.0 / 371.0, -1000.0 / 159.0, 1000.0 / 371.0],
    [0.0, -125.0 / 32.0, 125.0 / 12.0, -375.0 / 64.0],
    [0.0, 9477.0 / 3392.0, -729.0 / 106.0, 25515.0 / 6784.0],
    [0.0, -11.0 / 7.0, 11.0 / 3.0, -55.0 / 28.0],
    [0.0, 3.0 / 2.0, -4.0, 5.0 / 2.0],
];

/// Exponent of the step-size rules, `1/(order of the error estimate + 1)`.
const POW: f64 = 1.0 / 5.0;

/// An accepted step, with dense output over `[t_old, t_new]`. Given to the observer of
/// [`Dopri5::integrate`].
#[derive(Clone, Copy, Debug)]
pub struct Step<'a> {
    t_old: f64,
    t_new: f64,
    y_old: &'a [f64],
    y_new: &'a [f64],
    dense: Dense<'a>,
}

/// What a [`Step`] interpolates with, by method.
#[derive(Clone, Copy, Debug)]
enum Dense<'a> {
    /// Dopri5's stage derivatives, stage `j` at `[j·dim, (j+1)·dim)` (the 4th-order extension).
    Dopri5 { k: &'a [f64] },
    /// DOP853's stage derivatives (stage 12 is `f(t_new, y_new)`) and its seven dense-output vectors,
    /// if dense output is on.
    #[allow(non_snake_case)]
    Dop853 { k: &'a [f64], F: Option<&'a [f64]> },
}

impl Step<'_> {
    /// Start of the step (s).
    pub fn t_old(&self) -> f64 {
        self.t_old
    }

    /// End of the step (s).
    pub fn t_new(&self) -> f64 {
        self.t_new
    }

    /// State at the start of the step.
    pub fn y_old(&self) -> &[f64] {
        self.y_old
    }

    /// State at the end of the step.
    pub fn y_new(&self) -> &[f64] {
        self.y_new
    }

    /// Derivative `f(t_old, y_old)` (state units per second).
    pub fn dydt_old(&self) -> &[f64] {
        let n = self.y_old.len();
        match self.dense {
            Dense::Dopri5 { k } | Dense::Dop853 { k, .. } => &k[..n],
        }
    }

    /// Derivative `f(t_new, y_new)` (state units per second), the FSAL stage.
    pub fn dydt_new(&self) -> &[f64] {
        let n = self.y_old.len();
        match self.dense {
            Dense::Dopri5 { k } => &k[6 * n..7 * n],
            Dense::Dop853 { k, .. } => &k[12 * n..13 * n],
        }
    }

    /// Writes the continuous extension at time `t` (s) into `out`: 4th order for [`Dopri5`], 7th for
    /// [`Dop853`]. Exact (bit for bit) at `t_old` and `t_new`; `t` outside the step extrapolates the
    /// same polynomial, with rapidly growing error. `out` must have the state's length, otherwise
    /// [`OdeError::DimensionMismatch`]; [`OdeError::NoDenseOutput`] from a [`Dop853`] without it.
    pub fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), OdeError> {
        let n = self.y_old.len();
        if out.len() != n {
            return Err(OdeError::DimensionMismatch {
                what: "interpolation output",
                expected: n,
                found: out.len(),
            });
        }
        if t == self.t_old {
            out.copy_from_slice(self.y_old);
            return Ok(());
        }
        if t == self.t_new {
            out.copy_from_slice(self.y_new);
            return Ok(());
        }
        let h = self.t_new - self.t_old;
        let s = (t - self.t_old) / h;
        match self.dense {
            Dense::Dopri5 { k } => {
                let mut w = [0.0; 7];
                for (wj, b) in w.iter_mut().zip(BI.iter()) {
                    *wj = h * s * (b[0] + s * (b[1] + s * (b[2] + s * b[3])));
                }
                for (i, o) in out.iter_mut().enumerate() {
                    let mut acc = 0.0;
                    for (j, wj) in w.iter().enumerate() {
                        acc += wj * k[j * n + i];
                    }
                    *o = self.y_old[i] + acc;
                }
            }
            Dense::Dop853 { F: None, .. } => return Err(OdeError::NoDenseOutput),
            #[allow(non_snake_case)]
            Dense::Dop853 { F: Some(F), .. } => {
                // y_old + s (F0 + (1-s) (F1 + s (F2 + (1-s) (F3 + s (F4 + (1-s) (F5 + s F6))))))
                let r = 1.0 - s;
                for (i, o) in out.iter_mut().enumerate() {
                    let f = |j: usize| F[j * n + i];
                    let acc = f(5) + s * f(6);
                    let acc = f(4) + r * acc;
                    let acc = f(3) + s * acc;
                    let acc = f(2) + r * acc;
                    let acc = f(1) + s * acc;
                    let acc = f(0) + r * acc;
                    *o = self.y_old[i] + s * acc;
                }
            }
        }
        Ok(())
    }
}

/// Adaptive Dormand-Prince 5(4) integrator with `ode45`'s error control; its buffers are made once by
/// [`Dopri5::new`], so integrating allocates nothing.
#[derive(Clone, Debug)]
pub struct Dopri5 {
    dim: usize,
    settings: Dopri5Settings,
    /// Stage derivatives, stage `j` at `[j·dim, (j+1)·dim)`; stage 0 is `f(t, y)`, stage 6 `f(t_new, y_new)`.
    k: Vec<f64>,
    /// Candidate state at the end of the step being attempted.
    y_new: Vec<f64>,
    /// State at which an intermediate stage is evaluated.
    y_stage: Vec<f64>,
    /// Step size (s) to try next, remembered across calls; `None` before the first step.
    h: Option<f64>,
    stats: Stats,
}

/// Checks the arguments of an integration call for an integrator of dimension `dim`.
fn check_call<S: OdeSystem + ?Sized>(
    dim: usize,
    sys: &S,
    t0: f64,
    t1: f64,
    y: &[f64],
) -> Result<(), OdeError> {
    if sys.dim() != dim {
        return Err(OdeError::DimensionMismatch {
            what: "the system",
            expected: dim,
            found: sys.dim(),
        });
    }
    if y.len() != dim {
        return Err(OdeError::DimensionMismatch {
            what: "the state",
            expected: dim,
            found: y.len(),
        });
    }
    if !t0.is_finite() || !t1.is_finite() {
        return Err(OdeError::NonFiniteTime { t0, t1 });
    }
    if t1 < t0 {
        return Err(OdeError::BackwardTime { t0, t1 });
    }
    Ok(())
}

/// The spacing of doubles at `t`, MATLAB's `eps(t)`.
fn eps(t: f64) -> f64 {
    let a = t.abs();
    if a == 0.0 {
        f64::from_bits(1)
    } else {
        f64::from_bits(a.to_bits() + 1) - a
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn check_positive(name: &'static str, value: f64) -> Result<(), OdeError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(OdeError::InvalidSetting {
            name,
            value,
            requirement: "finite and positive",
        })
    }
}

/// The checks of [`Dopri5::new`] (and [`Dop853::new`]): a non-zero dimension and settings in range.
fn check_settings(dim: usize, settings: &Dopri5Settings) -> Result<(), OdeError> {
    if dim == 0 {
        return Err(OdeError::ZeroDimension);
    }
    check_positive("rel_tol", settings.rel_tol)?;
    if settings.rel_tol < 100.0 * f64::EPSILON {
        return Err(OdeError::InvalidSetting {
            name: "rel_tol",
            value: settings.rel_tol,
            requirement: "at least 100 eps = 2.22e-14",
        });
    }
    check_positive("abs_tol", settings.abs_tol)?;
    if let Some(h) = settings.initial_step {
        check_positive("initial_step", h)?;
    }
    if let Some(h) = settings.max_step {
        check_positive("max_step", h)?;
    }
    check_positive("min_step_factor", settings.min_step_factor)?;
    if settings.max_steps == 0 {
        return Err(OdeError::InvalidSetting {
            name: "max_steps",
            value: 0.0,
            requirement: "at least 1",
        });
    }
    Ok(())
}

impl Dopri5 {
    /// An integrator for systems of `dim` state variables. Errors on `dim = 0` or a setting out of range:
    /// tolerances, steps and `min_step_factor` must be finite and positive, `rel_tol` at least
    /// `100 ε ≈ 2.2e-14` (below that the error estimate is roundoff; `ode45` raises it to this), and
    /// `max_steps` at least 1.
    pub fn new(dim: usize, settings: Dopri5Settings) -> Result<Self, OdeError> {
        check_settings(dim, &settings)?;
        Ok(Self {
            dim,
            settings,
            k: vec![0.0; 7 * dim],
            y_new: vec![0.0; dim],
            y_stage: vec![0.0; dim],
            h: None,
            stats: Stats::default(),
        })
    }

    /// Number of state variables.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The settings.
    pub fn settings(&self) -> &Dopri5Settings {
        &self.settings
    }

    /// Work counters accumulated since creation or the last [`Dopri5::reset_stats`].
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Sets the work counters to zero.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// Step size (s) the next call will try first, if a step has been taken.
    pub fn step_size(&self) -> Option<f64> {
        self.h
    }

    /// Forgets the remembered step size and zeroes the statistics, for a new, unrelated integration
    /// (the next call estimates its first step as `ode45` does).
    pub fn reset(&mut self) {
        self.h = None;
        self.stats = Stats::default();
    }

    /// Checks the arguments of an integration call.
    fn check_call<S: OdeSystem + ?Sized>(
        &self,
        sys: &S,
        t0: f64,
        t1: f64,
        y: &[f64],
    ) -> Result<(), OdeError> {
        check_call(self.dim, sys, t0, t1, y)
    }

    /// Evaluates `f(t, y)` into stage 0 (the FSAL derivative a new call must recompute, because the
    /// system's inputs may have changed).
    fn start<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, y: &[f64]) -> Eval {
        let n = self.dim;
        if !all_finite(y) {
            return Eval::NonFinite;
        }
        self.stats.evaluations += 1;
        eval(sys, t, y, &mut self.k[..n])
    }

    /// Evaluates stages 1..=6 of a step from `(t, y)` to `t_new`, given stage 0 = `f(t, y)`, leaving the
    /// 5th-order solution in `y_new` and `f(t_new, y_new)` in stage 6.
    fn stages<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        t_new: f64,
        y: &[f64],
    ) -> Eval {
        let n = self.dim;
        let h = t_new - t;
        let Self {
            k,
            y_new,
            y_stage,
            stats,
            ..
        } = self;
        for s in 1..7 {
            let target: &mut [f64] = if s == 6 { y_new } else { y_stage };
            for (i, yi) in target.iter_mut().enumerate() {
                let mut acc = 0.0;
                for (j, a) in A[s].iter().enumerate() {
                    acc += a * k[j * n + i];
                }
                *yi = y[i] + h * acc;
            }
            let ts = if s == 6 { t_new } else { t + C[s] * h };
            let (_, rest) = k.split_at_mut(s * n);
            let ks = &mut rest[..n];
            if !all_finite(target) {
                return Eval::NonFinite;
            }
            stats.evaluations += 1;
            let e = eval(sys, ts, target, ks);
            if e != Eval::Finite {
                return e;
            }
        }
        Eval::Finite
    }

    /// `ode45`'s error of the step just attempted from `y` with step size `h` (dimensionless, compared
    /// with `rel_tol`).
    fn error(&self, h: f64, y: &[f64]) -> f64 {
        let n = self.dim;
        let threshold = self.settings.abs_tol / self.settings.rel_tol;
        let mut worst = 0.0_f64;
        for (i, (yi, yn)) in y.iter().zip(&self.y_new).enumerate() {
            let mut e = 0.0;
            for (j, ej) in E.iter().enumerate() {
                e += ej * self.k[j * n + i];
            }
            let scale = yi.abs().max(yn.abs()).max(threshold);
            worst = worst.max((e / scale).abs());
        }
        h * worst
    }

    /// Integrates `sys` from `t0` to `t1` (s, `t1 ≥ t0`) with `ode45`'s error control. `y` holds the state
    /// at `t0` and receives the state at the end: `t1`, or the time given by the [`Outcome`]. After each
    /// accepted step `observer` sees the [`Step`] and may stop the integration there.
    ///
    /// The first call estimates its first step as `ode45` does (or takes `initial_step`); later calls
    /// continue with the step size the previous call left (limited by this call's maximum step), so a
    /// zero-order-hold simulator can call this once per control period. Each call evaluates the derivative
    /// at `t0` afresh, because the system's inputs may have changed. `t1 == t0` returns
    /// [`Outcome::Completed`] at once. Allocates nothing.
    ///
    /// Errors only on bad input: wrong dimensions, non-finite times, `t1 < t0`.
    pub fn integrate<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        mut observer: F,
    ) -> Result<Outcome, OdeError>
    where
        S: OdeSystem + ?Sized,
        F: FnMut(&Step<'_>) -> Control,
    {
        self.check_call(sys, t0, t1, y)?;
        if t1 == t0 {
            return Ok(Outcome::Completed);
        }
        if let Some(o) = self.start(sys, t0, y).outcome(t0) {
            return Ok(o);
        }
        let rel_tol = self.settings.rel_tol;
        let threshold = self.settings.abs_tol / rel_tol;
        let span = t1 - t0;
        let hmax = span.min(self.settings.max_step.unwrap_or(0.1 * span));
        let min_step_factor = self.settings.min_step_factor;
        let hmin_at = |t: f64| min_step_factor * eps(t);

        let mut absh = match (self.h, self.settings.initial_step) {
            (Some(h), _) => h,
            (None, Some(h)) => h.min(hmax),
            (None, None) => {
                // ode45's estimate: a step over which the derivative changes y by ~0.8 rel_tol^(1/5).
                let mut h = hmax.min(span);
                let mut rh = 0.0_f64;
                for (f, yi) in self.k[..self.dim].iter().zip(y.iter()) {
                    rh = rh.max(f.abs() / yi.abs().max(threshold));
                }
                rh /= 0.8 * rel_tol.powf(POW);
                if h * rh > 1.0 {
                    h = 1.0 / rh;
                }
                h.max(hmin_at(t0))
            }
        };

        let mut t = t0;
        let mut attempts = 0_usize;
        loop {
            let hmin = hmin_at(t);
            absh = absh.max(hmin).min(hmax);
            let planned = absh;
            // Stretch or clamp the step to land on t1 when within 10 % of it.
            let mut done = false;
            if 1.1 * absh >= t1 - t {
                absh = t1 - t;
                done = true;
            }
            let mut nofailed = true;
            let (t_new, err) = loop {
                if attempts >= self.settings.max_steps {
                    self.h = Some(absh);
                    return Ok(Outcome::TooManySteps { t });
                }
                attempts += 1;
                let t_new = if done { t1 } else { t + absh };
                absh = t_new - t;
                if let Some(o) = self.stages(sys, t, t_new, y).outcome(t) {
                    self.h = Some(absh);
                    return Ok(o);
                }
                let err = self.error(absh, y);
                if err <= rel_tol {
                    break (t_new, err);
                }
                self.stats.rejected += 1;
                if absh <= hmin {
                    self.h = Some(absh);
                    return Ok(Outcome::StepSizeTooSmall { t });
                }
                absh = if nofailed {
                    nofailed = false;
                    hmin.max(absh * 0.1_f64.max(0.8 * (rel_tol / err).powf(POW)))
                } else {
                    hmin.max(0.5 * absh)
                };
                done = false;
            };
            self.stats.steps += 1;

            if nofailed {
                // ode45: h / max(0.2, 1.25 (err/rel_tol)^(1/5)). On a step shortened to land on t1 the
                // growth limit applies to the planned step, so the next call does not inherit a tiny step
                // (err ∝ h⁵ makes h/temp the same estimate from either step).
                let temp = 1.25 * (err / rel_tol).powf(POW);
                let base = if done { planned.max(absh) } else { absh };
                absh = (absh / temp).min(5.0 * base);
            }
            self.h = Some(absh);

            let by_system = sys.step_accepted(t, t_new, &self.y_new);
            let step = Step {
                t_old: t,
                t_new,
                y_old: y,
                y_new: &self.y_new,
                dense: Dense::Dopri5 { k: &self.k },
            };
            let by_observer = observer(&step);
            let control = if by_system == Control::Stop {
                Control::Stop
            } else {
                by_observer
            };
            y.copy_from_slice(&self.y_new);
            if control == Control::Stop {
                return Ok(Outcome::Stopped { t: t_new });
            }
            if done {
                return Ok(Outcome::Completed);
            }
            self.k.copy_within(6 * self.dim..7 * self.dim, 0);
            t = t_new;
        }
    }

    /// Integrates from `t0` to `t1` (s) in `steps` equal steps without error control (for checking the
    /// order of the method, or for reproducing fixed-step runs). Same state, observer and outcome
    /// conventions as [`Dopri5::integrate`]; counts steps and evaluations; leaves the remembered step size
    /// alone. Allocates nothing.
    pub fn integrate_fixed<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        steps: usize,
        y: &mut [f64],
        mut observer: F,
    ) -> Result<Outcome, OdeError>
    where
        S: OdeSystem + ?Sized,
        F: FnMut(&Step<'_>) -> Control,
    {
        self.check_call(sys, t0, t1, y)?;
        if t1 == t0 {
            return Ok(Outcome::Completed);
        }
        if steps == 0 {
            return Err(OdeError::ZeroSteps);
        }
        if let Some(o) = self.start(sys, t0, y).outcome(t0) {
            return Ok(o);
        }
        let h = (t1 - t0) / steps as f64;
        let mut t = t0;
        for i in 1..=steps {
            let t_new = if i == steps { t1 } else { t0 + i as f64 * h };
            if let Some(o) = self.stages(sys, t, t_new, y).outcome(t) {
                return Ok(o);
            }
            self.stats.steps += 1;
            let by_system = sys.step_accepted(t, t_new, &self.y_new);
            let step = Step {
                t_old: t,
                t_new,
                y_old: y,
                y_new: &self.y_new,
                dense: Dense::Dopri5 { k: &self.k },
            };
            let by_observer = observer(&step);
            let control = if by_system == Control::Stop {
                Control::Stop
            } else {
                by_observer
            };
            y.copy_from_slice(&self.y_new);
            if control == Control::Stop {
                return Ok(Outcome::Stopped { t: t_new });
            }
            self.k.copy_within(6 * self.dim..7 * self.dim, 0);
            t = t_new;
        }
        Ok(Outcome::Completed)
    }
}

/// Which integration method a run uses (a scenario's `[integrator] method`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Dormand-Prince 5(4) with `ode45`'s error control ([`Dopri5`]): the paper's integrator, the
    /// default.
    #[default]
    Dopri5,
    /// Dormand-Prince 8(5,3) with Hairer's error control ([`Dop853`]): fewer evaluations for the same
    /// accuracy at tight tolerances.
    Dop853,
}

impl Method {
    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Dopri5 => "dopri5",
            Method::Dop853 => "dop853",
        }
    }
}

/// One of the adaptive integrators, chosen by [`Method`], behind one interface.
#[derive(Clone, Debug)]
pub enum Integrator {
    /// [`Dopri5`].
    Dopri5(Dopri5),
    /// [`Dop853`].
    Dop853(Dop853),
}

impl Integrator {
    /// An integrator of the given method for `dim` state variables (errors as [`Dopri5::new`]).
    pub fn new(method: Method, dim: usize, settings: Dopri5Settings) -> Result<Self, OdeError> {
        Ok(match method {
            Method::Dopri5 => Integrator::Dopri5(Dopri5::new(dim, settings)?),
            Method::Dop853 => Integrator::Dop853(Dop853::new(dim, settings)?),
        })
    }

    /// The method.
    pub fn method(&self) -> Method {
        match self {
            Integrator::Dopri5(_) => Method::Dopri5,
            Integrator::Dop853(_) => Method::Dop853,
        }
    }

    /// See [`Dopri5::integrate`] and [`Dop853::integrate`].
    pub fn integrate<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        observer: F,
    ) -> Result<Outcome, OdeError>
    where
        S: OdeSystem + ?Sized,
        F: FnMut(&Step<'_>) -> Control,
    {
        match self {
            Integrator::Dopri5(i) => i.integrate(sys, t0, t1, y, observer),
            Integrator::Dop853(i) => i.integrate(sys, t0, t1, y, observer),
        }
    }

    /// Work counters accumulated since creation or the last reset.
    pub fn stats(&self) -> Stats {
        match self {
            Integrator::Dopri5(i) => i.stats(),
            Integrator::Dop853(i) => i.stats(),
        }
    }

    /// Step size (s) the next call will try first, if a step has been taken.
    pub fn step_size(&self) -> Option<f64> {
        match self {
            Integrator::Dopri5(i) => i.step_size(),
            Integrator::Dop853(i) => i.step_size(),
        }
    }

    /// Forgets the remembered step size and zeroes the statistics.
    pub fn reset(&mut self) {
        match self {
            Integrator::Dopri5(i) => i.reset(),
            Integrator::Dop853(i) => i.reset(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y' = -y`.
    pub(super) struct Decay;
    impl OdeSystem for Decay {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Control {
            dydt[0] = -y[0];
            Control::Continue
        }
    }

    /// `x'' = -x` as `(x, v)`.
    pub(super) struct Oscillator;
    impl OdeSystem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Control {
            dydt[0] = y[1];
            dydt[1] = -y[0];
            Control::Continue
        }
    }

    /// Two-body problem with `μ = 1`, state `(x, y, vx, vy)`.
    pub(super) struct Kepler;
    impl OdeSystem for Kepler {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Control {
            let r2 = y[0] * y[0] + y[1] * y[1];
            let r3 = r2 * r2.sqrt();
            dydt[0] = y[2];
            dydt[1] = y[3];
            dydt[2] = -y[0] / r3;
            dydt[3] = -y[1] / r3;
            Control::Continue
        }
    }

    /// `y' = y cos t`, `y = exp(sin t)`: smooth and non-polynomial, for order tests.
    pub(super) struct ExpSin;
    impl OdeSystem for ExpSin {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Control {
            dydt[0] = y[0] * t.cos();
            Control::Continue
        }
    }

    const ECC: f64 = 0.5;

    /// Kepler orbit with semi-major axis 1, eccentricity `ECC`, starting at periapsis: period 2π.
    pub(super) fn kepler_exact(t: f64) -> [f64; 4] {
        // Newton on Kepler's equation E - e sin E = t; converges to roundoff in a few iterations.
        let mut ea = t;
        for _ in 0..50 {
            ea -= (ea - ECC * ea.sin() - t) / (1.0 - ECC * ea.cos());
        }
        let b = (1.0 - ECC * ECC).sqrt();
        let d = 1.0 - ECC * ea.cos();
        [
            ea.cos() - ECC,
            b * ea.sin(),
            -ea.sin() / d,
            b * ea.cos() / d,
        ]
    }

    fn settings(tol: f64) -> Dopri5Settings {
        Dopri5Settings {
            rel_tol: tol,
            abs_tol: tol,
            ..Dopri5Settings::default()
        }
    }

    pub(super) fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    /// Least-squares slope of log(err) against log(h).
    pub(super) fn slope(hs: &[f64], errs: &[f64]) -> f64 {
        let xs: Vec<f64> = hs.iter().map(|h| h.ln()).collect();
        let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
        let n = xs.len() as f64;
        let mx = xs.iter().sum::<f64>() / n;
        let my = ys.iter().sum::<f64>() / n;
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
        sxy / sxx
    }

    /// Integrates and returns the largest error against `exact` at every accepted step end and at three
    /// interior points of each step (dense output), together with the final state.
    fn run_against<S: OdeSystem>(
        sys: &mut S,
        tol: f64,
        t1: f64,
        y0: &[f64],
        exact: impl Fn(f64) -> Vec<f64>,
    ) -> (f64, f64, Vec<f64>) {
        let mut ode = Dopri5::new(y0.len(), settings(tol)).expect("valid settings");
        let mut y = y0.to_vec();
        let mut worst_node = 0.0_f64;
        let mut worst_dense = 0.0_f64;
        let mut buf = vec![0.0; y0.len()];
        let outcome = ode
            .integrate(sys, 0.0, t1, &mut y, |step| {
                worst_node = worst_node.max(max_abs_diff(step.y_new(), &exact(step.t_new())));
                for s in [0.25, 0.5, 0.75] {
                    let t = step.t_old() + s * (step.t_new() - step.t_old());
                    step.interpolate(t, &mut buf).expect("right length");
                    worst_dense = worst_dense.max(max_abs_diff(&buf, &exact(t)));
                }
                Control::Continue
            })
            .expect("valid call");
        assert_eq!(outcome, Outcome::Completed);
        (worst_node, worst_dense, y)
    }

    // Global-error bounds. The tolerance bounds the *local* error per step (relative to max(|y|, 1) here,
    // as abs_tol = rel_tol); the global error is the accumulation of those local errors, damped or
    // carried by the problem's flow, so the bounds are a multiple of tol × solution scale (the scale is 1
    // in all three problems) chosen per problem. Decay damps old errors: observed ≤ 0.25 tol, bound
    // 10 tol. The oscillator carries them undamped over three periods: observed ≈ 2.5 tol, bound 30 tol.
    // The Kepler orbit turns an energy error into a phase error that grows along the orbit (the period
    // depends on the energy) and is largest after periapsis, where the speed is √3: observed ≈ 100 tol at
    // 1e-6 and ≈ 40 tol at 1e-10 (ode45's error is not proportional to its tolerance), bound 300 tol.
    // The observed errors are printed by `cargo test -- --nocapture`.

    #[test]
    fn decay_matches_exp() {
        for tol in [1e-6, 1e-10] {
            let (node, dense, y) = run_against(&mut Decay, tol, 10.0, &[1.0], |t| vec![(-t).exp()]);
            println!("decay tol {tol:e}: node {node:e}, dense {dense:e}");
            assert!(node < 10.0 * tol, "node error {node:e} at tol {tol:e}");
            assert!(dense < 10.0 * tol, "dense error {dense:e} at tol {tol:e}");
            assert!((y[0] - (-10.0_f64).exp()).abs() < 10.0 * tol);
        }
    }

    #[test]
    fn oscillator_matches_cos_sin() {
        let t1 = 20.0;
        for tol in [1e-6, 1e-10] {
            let (node, dense, y) = run_against(&mut Oscillator, tol, t1, &[1.0, 0.0], |t| {
                vec![t.cos(), -t.sin()]
            });
            println!("oscillator tol {tol:e}: node {node:e}, dense {dense:e}");
            assert!(node < 30.0 * tol, "node error {node:e} at tol {tol:e}");
            assert!(dense < 30.0 * tol, "dense error {dense:e} at tol {tol:e}");
            assert!(max_abs_diff(&y, &[t1.cos(), -t1.sin()]) < 30.0 * tol);
        }
    }

    #[test]
    fn kepler_orbit_closes() {
        let period = 2.0 * std::f64::consts::PI;
        let y0 = kepler_exact(0.0);
        for tol in [1e-6, 1e-10] {
            let (node, dense, y) =
                run_against(&mut Kepler, tol, period, &y0, |t| kepler_exact(t).to_vec());
            println!("kepler tol {tol:e}: node {node:e}, dense {dense:e}");
            assert!(node < 300.0 * tol, "node error {node:e} at tol {tol:e}");
            assert!(dense < 300.0 * tol, "dense error {dense:e} at tol {tol:e}");
            assert!(max_abs_diff(&y, &y0) < 300.0 * tol);
        }
    }

    #[test]
    fn global_error_is_fifth_order() {
        // Fixed steps over [0, 2] on y' = y cos t. Step counts keep the error between ~1e-7 and ~1e-12,
        // far above roundoff (~1e-15), so the fit sees the truncation error only; an asymptotic slope of
        // 5 within ±0.3 allows for the higher-order terms at the coarsest step.
        let t1: f64 = 2.0;
        let exact = t1.sin().exp();
        let mut hs = Vec::new();
        let mut errs = Vec::new();
        for n in [10, 20, 40, 80, 160] {
            let mut ode = Dopri5::new(1, Dopri5Settings::default()).expect("valid");
            let mut y = [1.0];
            let out = ode
                .integrate_fixed(&mut ExpSin, 0.0, t1, n, &mut y, |_| Control::Continue)
                .expect("valid");
            assert_eq!(out, Outcome::Completed);
            assert_eq!(ode.stats().evaluations, 6 * n + 1);
            hs.push(t1 / n as f64);
            errs.push((y[0] - exact).abs());
        }
        let p = slope(&hs, &errs);
        println!("global order: errors {errs:?}, slope {p}");
        assert!((p - 5.0).abs() < 0.3, "slope {p}");
    }

    #[test]
    fn dense_output_is_fourth_order() {
        // One step of size h from the exact state of y' = -y: the interpolant's error at an interior
        // point is its local error, O(h⁵) for a 4th-order continuous extension, while the step's end point
        // is 5th order (local error O(h⁶)). On this linear problem every error is a polynomial in h with
        // a nonzero leading coefficient, so the slopes are clean (a nonlinear problem can nearly cancel
        // the leading term at a particular t and s). Checked at mid-step and at s = 0.3. The errors stay
        // above ~1e-13, well above roundoff (~1e-16); ±0.3 on the slope allows for the next-order terms
        // at the coarsest step. (Globally the interpolation error does not accumulate, so dense output
        // over a run is as accurate as the nodes: see the `dense` errors of the problems above.)
        let mut hs = Vec::new();
        let mut errs = [Vec::new(), Vec::new(), Vec::new()];
        for h in [0.4, 0.2, 0.1, 0.05, 0.025] {
            let mut ode = Dopri5::new(1, Dopri5Settings::default()).expect("valid");
            let mut y = [1.0];
            let mut e = [0.0; 2];
            ode.integrate_fixed(&mut Decay, 0.0, h, 1, &mut y, |step| {
                for (ei, s) in e.iter_mut().zip([0.3, 0.5]) {
                    let mut out = [0.0];
                    step.interpolate(s * h, &mut out).expect("right length");
                    *ei = (out[0] - (-s * h).exp()).abs();
                }
                Control::Continue
            })
            .expect("valid");
            hs.push(h);
            errs[0].push(e[0]);
            errs[1].push(e[1]);
            errs[2].push((y[0] - (-h).exp()).abs());
        }
        let p: Vec<f64> = errs.iter().map(|e| slope(&hs, e)).collect();
        println!("dense: errors {errs:?}, slopes (s = 0.3, s = 0.5, end) {p:?}");
        assert!((p[0] - 5.0).abs() < 0.3, "interior slope {}", p[0]);
        assert!((p[1] - 5.0).abs() < 0.3, "mid-step slope {}", p[1]);
        assert!((p[2] - 6.0).abs() < 0.3, "end-point slope {}", p[2]);
    }

    #[test]
    fn interpolation_is_exact_at_both_ends() {
        let mut ode = Dopri5::new(4, Dopri5Settings::default()).expect("valid");
        let mut y = kepler_exact(0.0);
        let mut checked = 0;
        ode.integrate(&mut Kepler, 0.0, 1.0, &mut y, |step| {
            let mut out = [0.0; 4];
            step.interpolate(step.t_old(), &mut out).expect("len");
            assert_eq!(out, step.y_old());
            step.interpolate(step.t_new(), &mut out).expect("len");
            assert_eq!(out, step.y_new());
            assert!(step.interpolate(step.t_new(), &mut [0.0; 3]).is_err());
            checked += 1;
            Control::Continue
        })
        .expect("valid");
        assert!(checked > 0);
    }

    #[test]
    fn evaluation_count_is_fsal() {
        // Each call: one evaluation at t0, six per attempt (accepted or rejected).
        let mut ode = Dopri5::new(4, Dopri5Settings::default()).expect("valid");
        let mut y = kepler_exact(0.0);
        let mut calls = 0;
        for i in 0..5 {
            let before = ode.stats();
            ode.integrate(&mut Kepler, i as f64, i as f64 + 1.0, &mut y, |_| {
                Control::Continue
            })
            .expect("valid");
            let after = ode.stats();
            let attempts = (after.steps - before.steps) + (after.rejected - before.rejected);
            assert_eq!(after.evaluations - before.evaluations, 6 * attempts + 1);
            calls += 1;
        }
        let s = ode.stats();
        assert_eq!(s.evaluations, 6 * (s.steps + s.rejected) + calls);
        // A tight tolerance from a large first step forces rejections somewhere on the orbit.
        let mut ode = Dopri5::new(
            4,
            Dopri5Settings {
                initial_step: Some(1.0),
                max_step: Some(10.0),
                ..settings(1e-10)
            },
        )
        .expect("valid");
        let mut y = kepler_exact(0.0);
        ode.integrate(&mut Kepler, 0.0, 6.0, &mut y, |_| Control::Continue)
            .expect("valid");
        let s = ode.stats();
        assert!(s.rejected > 0);
        assert_eq!(s.evaluations, 6 * (s.steps + s.rejected) + 1);
        ode.reset_stats();
        assert_eq!(ode.stats(), Stats::default());
    }

    #[test]
    fn lands_exactly_on_end_time() {
        let mut ode = Dopri5::new(2, Dopri5Settings::default()).expect("valid");
        let mut y = [1.0, 0.0];
        let mut last = f64::NAN;
        let mut prev_end = 0.0;
        ode.integrate(&mut Oscillator, 0.0, 0.7, &mut y, |step| {
            assert_eq!(step.t_old(), prev_end, "steps are contiguous");
            prev_end = step.t_new();
            last = step.t_new();
            Control::Continue
        })
        .expect("valid");
        assert_eq!(last, 0.7);
    }

    #[test]
    fn observer_stop() {
        let mut ode = Dopri5::new(2, Dopri5Settings::default()).expect("valid");
        let mut y = [1.0, 0.0];
        let mut stop_at = f64::NAN;
        let mut y_at_stop = [0.0; 2];
        // Stop at the first step that reaches t ≥ 1.
        let out = ode
            .integrate(&mut Oscillator, 0.0, 5.0, &mut y, |step| {
                if step.t_new() >= 1.0 {
                    stop_at = step.t_new();
                    y_at_stop.copy_from_slice(step.y_new());
                    Control::Stop
                } else {
                    Control::Continue
                }
            })
            .expect("valid");
        assert_eq!(out, Outcome::Stopped { t: stop_at });
        assert!((1.0..1.5).contains(&stop_at));
        assert_eq!(y, y_at_stop);
    }

    #[test]
    fn blow_up_is_an_outcome() {
        // y' = y², y(0) = 1: y = 1/(1 - t) is infinite at t = 1. The integrator must stop near t = 1
        // with StepSizeTooSmall or NonFinite, not panic or run past it.
        struct Blow;
        impl OdeSystem for Blow {
            fn dim(&self) -> usize {
                1
            }
            fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Control {
                dydt[0] = y[0] * y[0];
                Control::Continue
            }
        }
        let mut ode = Dopri5::new(1, Dopri5Settings::default()).expect("valid");
        let mut y = [1.0];
        let out = ode
            .integrate(&mut Blow, 0.0, 2.0, &mut y, |_| Control::Continue)
            .expect("valid");
        match out {
            Outcome::StepSizeTooSmall { t } | Outcome::NonFinite { t } => {
                assert!((t - 1.0).abs() < 1e-3, "stopped at {t}");
                assert!(y[0].is_finite());
            }
            other => panic!("unexpected {other:?}"),
        }

        // A right-hand side that returns NaN past t = 0.5 (e.g. sqrt of a negative number).
        struct NanAfter;
        impl OdeSystem for NanAfter {
            fn dim(&self) -> usize {
                1
            }
            fn rhs(&mut self, t: f64, _y: &[f64], dydt: &mut [f64]) -> Control {
                dydt[0] = (0.5 - t).sqrt();
                Control::Continue
            }
        }
        let mut ode = Dopri5::new(1, Dopri5Settings::default()).expect("valid");
        let mut y = [0.0];
        let out = ode
            .integrate(&mut NanAfter, 0.0, 1.0, &mut y, |_| Control::Continue)
            .expect("valid");
        match out {
            Outcome::NonFinite { t } => assert!(t <= 0.5 && y[0].is_finite()),
            other => panic!("unexpected {other:?}"),
        }
        // A system that has no derivative past t = 0.5 says so (no NaN needed): both integrators halt
        // at an accepted state before it, with that state's time, and do not evaluate past the halt.
        struct RefusesAfter(usize);
        impl OdeSystem for RefusesAfter {
            fn dim(&self) -> usize {
                1
            }
            fn rhs(&mut self, t: f64, _y: &[f64], dydt: &mut [f64]) -> Control {
                if t > 0.5 {
                    self.0 += 1;
                    return Control::Stop;
                }
                dydt[0] = 1.0;
                Control::Continue
            }
        }
        for method in [Method::Dopri5, Method::Dop853] {
            let mut ode = Integrator::new(method, 1, Dopri5Settings::default()).expect("valid");
            let mut sys = RefusesAfter(0);
            let mut y = [0.0];
            let out = ode
                .integrate(&mut sys, 0.0, 1.0, &mut y, |_| Control::Continue)
                .expect("valid");
            match out {
                Outcome::Halted { t } => {
                    assert!(
                        t <= 0.5 && (y[0] - t).abs() < 1e-12,
                        "{method:?}: {t}, {y:?}"
                    );
                    assert_eq!(
                        sys.0, 1,
                        "{method:?}: evaluated {} times past the halt",
                        sys.0
                    );
                }
                other => panic!("{method:?}: unexpected {other:?}"),
            }
        }
        // Non-finite from the start.
        let mut y = [f64::NAN];
        let out = ode
            .integrate(&mut NanAfter, 0.0, 1.0, &mut y, |_| Control::Continue)
            .expect("valid");
        assert_eq!(out, Outcome::NonFinite { t: 0.0 });
    }

    #[test]
    fn continuing_calls_reuse_step_size() {
        let big = Dopri5Settings {
            max_step: Some(100.0),
            ..Dopri5Settings::default()
        };
        let mut ode = Dopri5::new(2, big).expect("valid");
        let mut y = [1.0, 0.0];
        ode.integrate(&mut Oscillator, 0.0, 10.0, &mut y, |_| Control::Continue)
            .expect("valid");
        let h = ode.step_size().expect("a step was taken");
        let mut first = None;
        ode.integrate(&mut Oscillator, 10.0, 20.0, &mut y, |step| {
            first.get_or_insert(step.t_new() - step.t_old());
            Control::Continue
        })
        .expect("valid");
        let first = first.expect("a step");
        // The second call's first step is the remembered one (t_new - t_old differs from h by rounding).
        assert!((first - h).abs() < 1e-12, "first {first}, remembered {h}");
        // A fresh integrator would start from ode45's initial estimate, a different and smaller step.
        let mut fresh = Dopri5::new(2, ode.settings().clone()).expect("valid");
        let mut y2 = y;
        let mut fresh_first = None;
        fresh
            .integrate(&mut Oscillator, 20.0, 30.0, &mut y2, |step| {
                fresh_first.get_or_insert(step.t_new() - step.t_old());
                Control::Continue
            })
            .expect("valid");
        assert!(fresh_first.expect("a step") < 0.5 * h);

        // Many short calls (zero-order hold at 100 Hz) still cover [0, 1] exactly and accurately.
        let mut ode = Dopri5::new(2, big_tol_settings()).expect("valid");
        let mut y = [1.0, 0.0];
        for i in 0..100 {
            let (a, b) = (i as f64 * 0.01, (i + 1) as f64 * 0.01);
            let out = ode
                .integrate(&mut Oscillator, a, b, &mut y, |_| Control::Continue)
                .expect("valid");
            assert_eq!(out, Outcome::Completed);
        }
        assert!(max_abs_diff(&y, &[1.0_f64.cos(), -1.0_f64.sin()]) < 1e-5);
        // Step size survives the short calls: one step per 10 ms period suffices at rel_tol 1e-6.
        assert_eq!(ode.stats().steps, 100);
    }

    fn big_tol_settings() -> Dopri5Settings {
        Dopri5Settings {
            max_step: Some(1.0),
            ..Dopri5Settings::default()
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let bad = |s: Dopri5Settings| Dopri5::new(2, s).is_err();
        let d = Dopri5Settings::default;
        assert!(bad(Dopri5Settings {
            rel_tol: 0.0,
            ..d()
        }));
        assert!(bad(Dopri5Settings {
            rel_tol: f64::NAN,
            ..d()
        }));
        assert!(bad(Dopri5Settings {
            rel_tol: 1e-16,
            ..d()
        }));
        assert!(bad(Dopri5Settings {
            abs_tol: -1.0,
            ..d()
        }));
        assert!(bad(Dopri5Settings {
            initial_step: Some(0.0),
            ..d()
        }));
        assert!(bad(Dopri5Settings {
            max_step: Some(f64::INFINITY),
            ..d()
        }));
        assert!(bad(Dopri5Settings {
            min_step_factor: 0.0,
            ..d()
        }));
        assert!(bad(Dopri5Settings {
            max_steps: 0,
            ..d()
        }));
        assert_eq!(Dopri5::new(0, d()).err(), Some(OdeError::ZeroDimension));
        let msg = Dopri5::new(
            2,
            Dopri5Settings {
                rel_tol: -1.0,
                ..d()
            },
        )
        .err()
        .map(|e| e.to_string());
        assert_eq!(
            msg.as_deref(),
            Some("invalid integrator setting `rel_tol` = -1: it must be finite and positive")
        );

        let mut ode = Dopri5::new(2, d()).expect("valid");
        let mut y = [1.0, 0.0];
        let go = |_: &Step<'_>| Control::Continue;
        assert_eq!(
            ode.integrate(&mut Oscillator, 1.0, 0.0, &mut y, go),
            Err(OdeError::BackwardTime { t0: 1.0, t1: 0.0 })
        );
        assert!(ode
            .integrate(&mut Oscillator, 0.0, f64::NAN, &mut y, go)
            .is_err());
        assert!(ode
            .integrate(&mut Oscillator, 0.0, 1.0, &mut [1.0], go)
            .is_err());
        assert!(ode.integrate(&mut Decay, 0.0, 1.0, &mut y, go).is_err());
        assert!(ode
            .integrate_fixed(&mut Oscillator, 0.0, 1.0, 0, &mut y, go)
            .is_err());
        // An empty interval completes at once without evaluating anything.
        assert_eq!(
            ode.integrate(&mut Oscillator, 1.0, 1.0, &mut y, go),
            Ok(Outcome::Completed)
        );
        assert_eq!(ode.stats(), Stats::default());
        assert_eq!(y, [1.0, 0.0]);
    }

    #[test]
    fn too_many_steps_is_an_outcome() {
        let s = Dopri5Settings {
            max_steps: 3,
            ..Dopri5Settings::default()
        };
        let mut ode = Dopri5::new(2, s).expect("valid");
        let mut y = [1.0, 0.0];
        let out = ode
            .integrate(&mut Oscillator, 0.0, 10.0, &mut y, |_| Control::Continue)
            .expect("valid");
        assert!(matches!(out, Outcome::TooManySteps { t } if t > 0.0 && t < 10.0));
    }

    #[test]
    fn eps_matches_matlab() {
        assert_eq!(eps(1.0), f64::EPSILON);
        assert_eq!(eps(-2.0), 2.0 * f64::EPSILON);
        assert_eq!(eps(0.0), f64::from_bits(1));
    }
}
