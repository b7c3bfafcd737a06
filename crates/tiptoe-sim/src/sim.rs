//! The closed loop: a plant ([`crate::plant`]), a control law (any [`ControlLaw`], built from the
//! scenario by [`crate::controller::build`]) and the servo between them ([`crate::servo`]), wired here
//! and run by one event loop. Drake's separation: the plant and the controller are separate objects
//! and neither knows the other.
//!
//! The event loop integrates from event to event. The events, all in one place (`next_event`):
//! the servo's ticks (t0 + k T), delayed outputs reaching the actuators, the law's own discontinuities
//! ([`ControlLaw::next_event_after`]: a redefinition of y2, a blend's start and end) and the end of the
//! run. At an event time the loop hands over due outputs, crosses the law's events, then ticks the
//! servo. The integrator runs through the continuous servo's whole span in one call (as ode45 ran the
//! paper's Simulink models), broken only at the law's events.
//!
//! A robot that falls is an [`Outcome`], and so is a law that cannot act: the servo's failure travels
//! back as [`Outcome::ControllerFailed`].
#![allow(non_snake_case)]

use crate::ode::{Control, Dopri5Settings, Integrator, OdeSystem, Outcome as OdeOutcome, Stats};
use crate::plant::{FallWatch, Plant, TreePlant};
use crate::scenario::{FirstOutput, Scenario, ServoMode};
use crate::servo::{BeforeFirstOutput, Servo, ServoSettings, Timing, TorqueLimit};
use crate::trajectory::Trajectory;
use serde::Serialize;
use tiptoe_core::clock::SampleClock;
use tiptoe_core::short::copy;
use tiptoe_core::{balanced_q1, ControlFailure, ControlLaw, Workspace};

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "kebab-case")]
pub enum Outcome {
    /// Reached the end of the time span.
    Completed,
    /// The robot fell: the CoM leaned past the limit or a body reached the ground.
    Fell {
        /// When (s).
        t: f64,
        /// How.
        reason: String,
    },
    /// The controller could not act (e.g. D = 0: the balance motion no longer moves the CoM).
    ControllerFailed {
        /// When (s).
        t: f64,
        /// Why.
        reason: String,
    },
    /// The state became non-finite or the integrator could not continue.
    Diverged {
        /// When: the time of the last good state (s).
        t: f64,
        /// Why, as data.
        cause: DivergeCause,
        /// Why, for people.
        reason: String,
    },
}

/// Why a run diverged (see [`Outcome::Diverged`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DivergeCause {
    /// The tolerance could not be met without a step below the smallest the integrator takes (e.g. a
    /// closed loop with poles far faster than the run's time scale: stiff).
    StepSizeTooSmall,
    /// The state or its derivative became infinite or NaN.
    NonFinite,
    /// The integrator took its largest number of steps in one piece.
    TooManySteps,
    /// The joint-space inertia matrix H is singular (the reason names the joint and body, e.g. a
    /// massless leaf body).
    SingularMassMatrix,
    /// The integrator refused its settings.
    IntegratorInput,
}

impl DivergeCause {
    /// A sentence for people about a divergence at t (s).
    pub fn describe(self, t: f64) -> String {
        match self {
            DivergeCause::StepSizeTooSmall => format!(
                "the integrator could not meet its tolerance without a step too small to take at t = \
                 {t} s (a stiff closed loop: poles far faster than the run, or a state leaving its \
                 range)"
            ),
            DivergeCause::NonFinite => {
                format!("the state or its derivative became infinite or NaN after t = {t} s")
            }
            DivergeCause::TooManySteps => format!(
                "the integrator took its largest number of steps before t = {t} s (a stiff or \
                 chattering closed loop; loosen integrator.rel_tol or abs_tol)"
            ),
            DivergeCause::SingularMassMatrix => format!("the inertia matrix is singular at t = {t} s"),
            DivergeCause::IntegratorInput => "the integrator refused its settings".into(),
        }
    }
}

impl Outcome {
    /// The time of a fall (or failure), if the run did not complete.
    pub fn end_time(&self) -> Option<f64> {
        match self {
            Outcome::Completed => None,
            Outcome::Fell { t, .. }
            | Outcome::ControllerFailed { t, .. }
            | Outcome::Diverged { t, .. } => Some(*t),
        }
    }
}

/// The result of one run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The sampled trajectory.
    pub trajectory: Trajectory,
    /// How it ended.
    pub outcome: Outcome,
    /// Integrator statistics.
    pub stats: Stats,
    /// Number of the law's outputs that drove the actuators (not counting those made for logging).
    pub controller_ticks: usize,
    /// The acausal filter's Tc (s), for a law with one (NaN otherwise).
    pub Tc_filter: f64,
}

/// The plant and the servo as an ODE in x = (q, q̇).
struct ClosedLoop<'s, 'l, P: Plant, L: ControlLaw + ?Sized> {
    plant: &'s mut P,
    servo: &'s mut Servo<'l, L>,
    n: usize,
    /// The first failure of the law inside the integration (stage or update), with its time.
    failure: Option<(f64, ControlFailure)>,
    /// The fall the plant reported at the end of an accepted step, with its time.
    fell: Option<(f64, String)>,
    qdd: Vec<f64>,
    diverged: Option<(f64, String)>,
    /// Whether the law computes on the plant's dynamics ([`shares_dynamics`]).
    share: bool,
}

/// Whether the law can compute on the plant's dynamics at each stage instead of its own: it reads the
/// state exactly and its model has the robot's dynamics. Then one `h_and_c` per stage serves both, and
/// the torques are bit for bit those of the law computing its own (see
/// [`tiptoe_core::ControlLaw::output_on`]).
fn shares_dynamics<P: Plant, L: ControlLaw + ?Sized>(plant: &P, servo: &Servo<'_, L>) -> bool {
    servo.senses_exactly()
        && match (plant.tree_model(), servo.law().dynamics_model()) {
            (Some(robot), Some(law)) => robot.same_dynamics(law),
            _ => false,
        }
}

/// The plant's dynamics at x = (q, q̇) for the law to compute on, where it shares them.
fn shared_at<'p, P: Plant>(plant: &'p mut P, share: bool, x: &[f64]) -> Option<&'p mut Workspace> {
    let n = plant.dof();
    share
        .then(|| plant.shared_dynamics(&x[..n], &x[n..]))
        .flatten()
}

/// The law's output at (t, x) for the actuators, on the plant's dynamics where it shares them.
fn law_output<P: Plant, L: ControlLaw + ?Sized>(
    plant: &mut P,
    servo: &mut Servo<'_, L>,
    share: bool,
    t: f64,
    x: &[f64],
) -> Result<(), ControlFailure> {
    match shared_at(plant, share, x) {
        Some(ws) => servo.output_on(t, x, ws),
        None => servo.output(t, x),
    }
}

impl<P: Plant, L: ControlLaw + ?Sized> OdeSystem for ClosedLoop<'_, '_, P, L> {
    fn dim(&self) -> usize {
        2 * self.n
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Control {
        let n = self.n;
        if self.servo.is_continuous() {
            if let Err(e) = law_output(self.plant, self.servo, self.share, t, x) {
                // the law cannot act here: the integrator halts at the last accepted state
                self.failure.get_or_insert((t, e));
                return Control::Stop;
            }
        }
        let tau = self.servo.actuate(&x[n..]);
        copy(&mut dx[..n], &x[n..]);
        match self
            .plant
            .forward_dynamics(&x[..n], &x[n..], tau, &mut self.qdd)
        {
            Ok(()) => {
                copy(&mut dx[n..], &self.qdd);
                Control::Continue
            }
            Err(why) => {
                self.diverged.get_or_insert((t, why));
                Control::Stop
            }
        }
    }

    fn step_accepted(&mut self, t_old: f64, t: f64, x: &[f64]) -> Control {
        if let Err(e) = self.servo.step_accepted(t_old, t, x) {
            // the law's update failed: stop after this step, the failure is the outcome
            self.failure.get_or_insert((t, e));
            return Control::Stop;
        }
        let n = self.n;
        match self.plant.fall(&x[..n], &x[n..]) {
            Some(why) => {
                self.fell = Some((t, why));
                Control::Stop
            }
            None => Control::Continue,
        }
    }
}

/// Column names of a trajectory: t, the state, the applied torques, then the law's records and
/// signals, the servo's saturation flags and held requests, and the plant's quantities.
pub fn columns<P: Plant, L: ControlLaw + ?Sized>(plant: &P, law: &L) -> Vec<String> {
    let n = plant.dof();
    let each = |p: &'static str, from: usize| (from..=n).map(move |i| format!("{p}{i}"));
    let mut c = vec!["t".to_string()];
    c.extend(each("q", 1));
    c.extend(each("qd", 1));
    c.extend(each("tau", 2));
    c.extend(law.record_names().iter().cloned());
    c.extend(law.signal_names().iter().cloned());
    c.extend(each("sat", 2));
    c.extend(each("tau_cmd", 2));
    c.extend(plant.signal_names().iter().cloned());
    c
}

/// The servo settings of a scenario.
fn servo_settings(s: &Scenario) -> ServoSettings {
    let spec = &s.spec;
    let n = s.robot.dof();
    let mut limits = vec![None; n - 1];
    for a in &spec.actuator {
        limits[a.joint - 2] = Some(TorqueLimit {
            max: a.max_torque,
            damping: a.damping,
        });
    }
    ServoSettings {
        timing: match spec.servo.mode {
            ServoMode::Continuous => Timing::Continuous,
            ServoMode::Sampled => Timing::Sampled {
                rate: spec.servo.rate.unwrap_or(1000.0),
                delay: spec.servo.delay,
            },
        },
        t0: spec.time.start,
        before_first_output: match spec.servo.before_first_output {
            FirstOutput::Hold => BeforeFirstOutput::Hold,
            FirstOutput::Zero => BeforeFirstOutput::Zero,
        },
        q1_bias: spec.sensors.q1_bias,
        qd1_noise_rms: spec.sensors.qd1_noise_rms.to_radians(),
        noise_rate: spec.sensors.noise_rate,
        seed: spec.sensors.seed,
        limits,
    }
}

/// The initial state of a scenario: the commands' initial configuration (or the given q), balanced if
/// asked.
pub fn initial_state(s: &Scenario) -> Result<Vec<f64>, tiptoe_core::Error> {
    let n = s.robot.dof();
    let spec = &s.spec;
    let mut x0 = vec![0.0; 2 * n];
    match &spec.initial.q {
        Some(q) => x0[..n].copy_from_slice(q),
        None => {
            let qa = crate::controller::commanded_qa(s, spec.time.start)?;
            x0[1..n].copy_from_slice(&qa);
        }
    }
    if let Some(qd) = &spec.initial.qd {
        x0[n..].copy_from_slice(qd);
    }
    if spec.initial.balanced {
        let mut ws = Workspace::new(&s.robot);
        x0[0] = balanced_q1(&s.robot, &mut ws, &x0[..n])?;
    }
    Ok(x0)
}

/// The next event strictly after t (see the module docs): the servo's next tick, a delayed output's
/// arrival, the law's next discontinuity, or the end.
fn next_event<L: ControlLaw + ?Sized>(servo: &Servo<'_, L>, t: f64, t1: f64) -> f64 {
    let mut t_next = t1;
    for te in [
        servo.next_tick(),
        servo.next_arrival(),
        servo.law().next_event_after(t),
    ]
    .into_iter()
    .flatten()
    {
        t_next = t_next.min(te);
    }
    t_next
}

/// The trajectory columns a run of this scenario writes (its plant's and its law's), without running it.
pub fn scenario_columns(s: &Scenario) -> Result<Vec<String>, tiptoe_core::Error> {
    let x0 = initial_state(s)?;
    let built = crate::controller::build(s, &x0)?;
    let plant = TreePlant::new(
        s.robot.clone(),
        FallWatch {
            max_lean: s.spec.fall.max_lean,
            ground: s.spec.fall.ground,
        },
    )?;
    Ok(columns(&plant, &*built.law))
}

/// Run one resolved scenario. `progress` is called with the simulated time now and then.
pub fn run(s: &Scenario, progress: impl FnMut(f64)) -> Result<RunResult, tiptoe_core::Error> {
    let x0 = initial_state(s)?;
    let built = crate::controller::build(s, &x0)?;
    let mut law = built.law;
    let mut plant = TreePlant::new(
        s.robot.clone(),
        FallWatch {
            max_lean: s.spec.fall.max_lean,
            ground: s.spec.fall.ground,
        },
    )?;
    let mut r = simulate(s, &mut plant, &mut *law, x0, progress)?;
    r.Tc_filter = built.Tc_filter;
    Ok(r)
}

/// The event loop for any plant and law, with the scenario's time span, integrator, servo and output
/// grid.
pub fn simulate<P: Plant, L: ControlLaw + ?Sized>(
    s: &Scenario,
    plant: &mut P,
    law: &mut L,
    x0: Vec<f64>,
    mut progress: impl FnMut(f64),
) -> Result<RunResult, tiptoe_core::Error> {
    let n = plant.dof();
    let spec = &s.spec;
    let (t0, t1) = (spec.time.start, spec.time.end);
    let mut servo = Servo::new(law, &servo_settings(s));
    let share = shares_dynamics(plant, &servo);
    let ig = &spec.integrator;
    let mut ode = Integrator::new(
        ig.method,
        2 * n,
        Dopri5Settings {
            rel_tol: ig.rel_tol,
            abs_tol: ig.abs_tol,
            // ode45's default is a tenth of the whole span; we integrate in pieces, so state it once
            max_step: Some(ig.max_step.unwrap_or(0.1 * (t1 - t0))),
            ..Default::default()
        },
    )
    .map_err(|e| tiptoe_core::Error::InvalidState {
        what: "integrator".into(),
        reason: e.to_string(),
    })?;

    let cols = columns(plant, servo.law());
    let mut traj = Trajectory::new(cols.clone());
    // every row of the run is known in advance: reserve them so the columns never reallocate
    let rows_expected = ((t1 - t0) / spec.time.output_dt).floor();
    if rows_expected.is_finite() && rows_expected < 1e8 {
        traj.reserve(rows_expected as usize + 1);
    }
    // output rows at t0 + k dt, computed from k (as the ticks), so a row meant for an event time is at it
    let out_clock = SampleClock::from_period(t0, spec.time.output_dt);
    let mut next_out_k: usize = 0;
    let mut x = x0;
    let mut outcome = Outcome::Completed;
    let mut t = t0;
    let eps = 1e-12 * (1.0 + t1.abs());
    let mut buf = vec![0.0; 2 * n];
    let mut rows = RowBuffer::new(2 * n);
    let mut row = Vec::with_capacity(cols.len());
    let mut last_progress = t0;
    let fail = |t: f64, e: ControlFailure| Outcome::ControllerFailed {
        t,
        reason: e.to_string(),
    };

    if let Err(e) = servo.start(t0, &x) {
        return Ok(RunResult {
            trajectory: traj,
            outcome: fail(t0, e),
            stats: ode.stats(),
            controller_ticks: 0,
            Tc_filter: f64::NAN,
        });
    }
    loop {
        // events at t: delayed outputs arrive, the law's discontinuities, a servo tick
        servo.deliver(t, eps);
        if t < t1 - eps {
            if let Err(e) = servo.law_mut().cross_event(t) {
                outcome = fail(t, e);
                break;
            }
            if let Err(e) = servo.tick_if_due(t, eps, &x) {
                outcome = fail(t, e);
                break;
            }
        }
        // a row at this event time shows its right side: after the events
        let to = out_clock.time(next_out_k);
        if (to - t).abs() <= eps {
            rows.push(to, &x);
            next_out_k += 1;
        }
        if t >= t1 - eps {
            flush_rows(plant, &mut servo, share, &mut rows, &mut row, &mut traj);
            break;
        }
        // integrate to the next event; the rows strictly before it come from the steps' interpolants
        let t_next = next_event(&servo, t, t1);
        let mut lp = ClosedLoop {
            plant: &mut *plant,
            servo: &mut servo,
            n,
            failure: None,
            fell: None,
            qdd: vec![0.0; n],
            diverged: None,
            share,
        };
        let res = ode.integrate(&mut lp, t, t_next, &mut x, |step| {
            loop {
                let to = out_clock.time(next_out_k);
                if to > step.t_new() + 1e-12 || to >= t_next - eps {
                    break;
                }
                if step.interpolate(to.max(step.t_old()), &mut buf).is_ok() {
                    rows.push(to, &buf);
                }
                next_out_k += 1;
            }
            if step.t_new() - last_progress > 0.1 {
                progress(step.t_new());
                last_progress = step.t_new();
            }
            Control::Continue
        });
        let mut fell = lp.fell.take();
        let failure = lp.failure.take();
        let diverged = lp.diverged.take();
        drop(lp);
        flush_rows(plant, &mut servo, share, &mut rows, &mut row, &mut traj);
        let integrator_stop = |t_ode: f64, cause: DivergeCause| match (&failure, &diverged) {
            (Some((te, e)), _) => fail(*te, e.clone()),
            (None, Some((te, why))) => Outcome::Diverged {
                t: *te,
                cause: DivergeCause::SingularMassMatrix,
                reason: why.clone(),
            },
            (None, None) => Outcome::Diverged {
                t: t_ode,
                reason: cause.describe(t_ode),
                cause,
            },
        };
        match res {
            Ok(OdeOutcome::Completed) => {}
            Ok(OdeOutcome::Stopped { t }) => {
                outcome = match (&failure, fell.take()) {
                    (Some((te, e)), _) => fail(*te, e.clone()),
                    (None, Some((tf, reason))) => Outcome::Fell { t: tf, reason },
                    (None, None) => Outcome::Fell {
                        t,
                        reason: "stopped".into(),
                    },
                };
                break;
            }
            Ok(OdeOutcome::StepSizeTooSmall { t }) => {
                outcome = integrator_stop(t, DivergeCause::StepSizeTooSmall);
                break;
            }
            Ok(OdeOutcome::NonFinite { t }) => {
                outcome = integrator_stop(t, DivergeCause::NonFinite);
                break;
            }
            Ok(OdeOutcome::TooManySteps { t }) => {
                outcome = integrator_stop(t, DivergeCause::TooManySteps);
                break;
            }
            // the law could not act, or the dynamics do not exist: the system says which
            Ok(OdeOutcome::Halted { t }) => {
                outcome = integrator_stop(t, DivergeCause::SingularMassMatrix);
                break;
            }
            Err(e) => {
                outcome = Outcome::Diverged {
                    t,
                    cause: DivergeCause::IntegratorInput,
                    reason: e.to_string(),
                };
                break;
            }
        }
        if let Some((te, e)) = failure {
            // an update failed at the last accepted step
            outcome = fail(te, e);
            break;
        }
        t = t_next;
    }
    let stats = ode.stats();
    let (outputs, _) = servo.counts();
    Ok(RunResult {
        trajectory: traj,
        outcome,
        stats,
        controller_ticks: outputs,
        Tc_filter: f64::NAN,
    })
}

/// States waiting to become trajectory rows (one flat buffer reused over the run: no allocation per
/// row).
struct RowBuffer {
    dim: usize,
    t: Vec<f64>,
    x: Vec<f64>,
}

impl RowBuffer {
    fn new(dim: usize) -> RowBuffer {
        RowBuffer {
            dim,
            t: Vec::new(),
            x: Vec::new(),
        }
    }

    fn push(&mut self, t: f64, x: &[f64]) {
        self.t.push(t);
        self.x.extend_from_slice(x);
    }

    fn clear(&mut self) {
        self.t.clear();
        self.x.clear();
    }
}

/// Turn buffered interpolated states into trajectory rows with every logged quantity.
fn flush_rows<P: Plant, L: ControlLaw + ?Sized>(
    plant: &mut P,
    servo: &mut Servo<'_, L>,
    share: bool,
    rows: &mut RowBuffer,
    row: &mut Vec<f64>,
    traj: &mut Trajectory,
) {
    let n = plant.dof();
    for (&t, x) in rows.t.iter().zip(rows.x.chunks_exact(rows.dim)) {
        row.clear();
        row.push(t);
        row.extend_from_slice(x);
        let log = servo.log_row(t, x, shared_at(plant, share, x));
        row.extend_from_slice(log.tau_applied);
        // the law's record goes between the applied torques and the law's signals
        let k = row.len();
        let n_record = servo.law().record_names().len();
        row.resize(k + n_record, 0.0);
        let log = servo.log();
        row.extend_from_slice(log.law_signals);
        row.extend(log.saturated.iter().map(|&b| if b { 1.0 } else { 0.0 }));
        row.extend_from_slice(log.tau_cmd);
        servo
            .law()
            .record(t, &x[..n], &x[n..], &mut row[k..k + n_record]);
        let k = row.len();
        row.resize(k + plant.signal_names().len(), 0.0);
        plant.signals(&x[..n], &x[n..], &mut row[k..]);
        traj.push(row);
    }
    rows.clear();
}
