//! The servo between the robot and its control law: sensors, the law's timing, actuators.
//!
//! - **continuous**: the law's output is evaluated at every integrator stage on the sensed state (the
//!   paper's Simulink runs), and its `update` runs at the start and after every accepted integrator
//!   step;
//! - **sampled**: at the tick times t0 + k T (T = 1/rate) the law's output is evaluated on the sensed
//!   values and then its `update` runs once; the output reaches the actuators after a set delay and is
//!   held (zero-order hold).
//!
//! Sensors: a constant bias on q1, and (sampled only) Gaussian noise on q̇1 drawn once per tick, whose
//! integral is the error of q1 (ChaCha8, seeded, so runs are reproducible). Actuators: each actuated
//! joint's torque within -b q̇ ± τmax (a torque limit with viscous damping), with the saturation logged.
//!
//! The servo is generic over the law: it knows nothing of what is inside.
#![allow(non_snake_case)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use tiptoe_core::{ControlFailure, ControlLaw, Sensed};

/// How the law is evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Timing {
    /// At every integrator stage (continuous-time control).
    Continuous,
    /// At a fixed rate, with a delay before the output reaches the actuators.
    Sampled {
        /// Ticks per second (Hz).
        rate: f64,
        /// From a tick to its output reaching the actuators (s).
        delay: f64,
    },
}

/// An actuator's limit: the torque stays within -b q̇ ± τmax.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueLimit {
    /// τmax (N m, or N for a prismatic joint).
    pub max: f64,
    /// b (N m s/rad): the centre of the allowed band moves with the joint's velocity.
    pub damping: f64,
}

/// Everything about a servo.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoSettings {
    /// When the law is evaluated.
    pub timing: Timing,
    /// A constant error of the q1 reading (rad).
    pub q1_bias: f64,
    /// RMS of the noise on the q̇1 reading (rad/s), drawn once per tick (sampled only).
    pub qd1_noise_rms: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// One limit per actuated joint τ2..τn (None: unlimited).
    pub limits: Vec<Option<TorqueLimit>>,
}

/// The servo of a law (see the module docs). `n` joints, n - 1 actuated.
pub struct Servo<'l, L: ControlLaw + ?Sized> {
    law: &'l mut L,
    n: usize,
    timing: Timing,
    limits: Vec<Option<TorqueLimit>>,
    /// The torque request the actuators hold now (sampled) or the current one (continuous), τ2..τn.
    tau_cmd: Vec<f64>,
    /// The law's latest output (reaches `tau_cmd` after the delay).
    tau_new: Vec<f64>,
    tau_applied: Vec<f64>,
    saturated: Vec<bool>,
    q1_bias: f64,
    /// Sensor error in q1 from the integrated q̇1 noise (rad), and the current q̇1 noise (rad/s).
    q1_drift: f64,
    qd1_noise: f64,
    sigma: f64,
    rng: ChaCha8Rng,
    sensed_q: Vec<f64>,
    sensed_qd: Vec<f64>,
    /// The law's signals at its last output that drove the actuators.
    signals: Vec<f64>,
    /// Outputs on their way to the actuators: (when they arrive, τ2..τn).
    pending: VecDeque<(f64, Vec<f64>)>,
    outputs: usize,
    updates: usize,
}

impl<'l, L: ControlLaw + ?Sized> Servo<'l, L> {
    /// The servo of `law` with these settings.
    pub fn new(law: &'l mut L, settings: &ServoSettings) -> Self {
        let n = law.dof();
        let m = law.signal_names().len();
        Servo {
            n,
            timing: settings.timing,
            limits: settings.limits.clone(),
            tau_cmd: vec![0.0; n - 1],
            tau_new: vec![0.0; n - 1],
            tau_applied: vec![0.0; n - 1],
            saturated: vec![false; n - 1],
            q1_bias: settings.q1_bias,
            q1_drift: 0.0,
            qd1_noise: 0.0,
            sigma: settings.qd1_noise_rms,
            rng: ChaCha8Rng::seed_from_u64(settings.seed),
            sensed_q: vec![0.0; n],
            sensed_qd: vec![0.0; n],
            signals: vec![f64::NAN; m],
            pending: VecDeque::new(),
            outputs: 0,
            updates: 0,
            law,
        }
    }

    /// The law.
    pub fn law(&self) -> &L {
        self.law
    }

    /// The law, to cross its events.
    pub fn law_mut(&mut self) -> &mut L {
        self.law
    }

    /// Whether the law is evaluated at every integrator stage.
    pub fn is_continuous(&self) -> bool {
        self.timing == Timing::Continuous
    }

    /// The control period (s) of a sampled servo.
    pub fn period(&self) -> Option<f64> {
        match self.timing {
            Timing::Continuous => None,
            Timing::Sampled { rate, .. } => Some(1.0 / rate),
        }
    }

    /// The sensed state of the true state x = (q, q̇), into the servo's buffers.
    fn sense(&mut self, x: &[f64]) {
        let n = self.n;
        self.sensed_q.copy_from_slice(&x[..n]);
        self.sensed_qd.copy_from_slice(&x[n..]);
        self.sensed_q[0] += self.q1_bias + self.q1_drift;
        self.sensed_qd[0] += self.qd1_noise;
    }

    /// The law's output on the sensed state at t (into `tau_new`, and `tau_cmd` when continuous), for
    /// the actuators: counted.
    pub fn output(&mut self, t: f64, x: &[f64]) -> Result<(), ControlFailure> {
        self.outputs += 1;
        self.evaluate(t, x)
    }

    fn evaluate(&mut self, t: f64, x: &[f64]) -> Result<(), ControlFailure> {
        self.sense(x);
        let s = Sensed {
            t,
            q: &self.sensed_q,
            qd: &self.sensed_qd,
        };
        self.law.output(&s, &mut self.tau_new, &mut self.signals)?;
        if self.timing == Timing::Continuous {
            self.tau_cmd.copy_from_slice(&self.tau_new);
        }
        Ok(())
    }

    /// The law's update at the start of the run (continuous servo only, with dt = 0: the law's state
    /// starts from the initial state, e.g. the latched Tc is the initial one before the integrator's
    /// first trial step).
    pub fn start(&mut self, t: f64, x: &[f64]) -> Result<(), ControlFailure> {
        self.step_accepted(t, t, x)
    }

    /// The law's update after an accepted integrator step from `t_old` to `t` (continuous servo only;
    /// the sampled one updates at its ticks).
    pub fn step_accepted(&mut self, t_old: f64, t: f64, x: &[f64]) -> Result<(), ControlFailure> {
        if self.timing != Timing::Continuous {
            return Ok(());
        }
        self.sense(x);
        let s = Sensed {
            t,
            q: &self.sensed_q,
            qd: &self.sensed_qd,
        };
        self.updates += 1;
        self.law.update(&s, t - t_old)
    }

    /// A tick of the sampled servo at t: draw the sensor noise, evaluate the law, update it, and send
    /// its output on its way to the actuators.
    pub fn tick(&mut self, t: f64, x: &[f64]) -> Result<(), ControlFailure> {
        let Timing::Sampled { rate, delay } = self.timing else {
            return Ok(());
        };
        let period = 1.0 / rate;
        if self.sigma > 0.0 {
            let z = gaussian(&mut self.rng);
            self.qd1_noise = self.sigma * z;
            self.q1_drift += self.qd1_noise * period;
        }
        self.output(t, x)?;
        let s = Sensed {
            t,
            q: &self.sensed_q,
            qd: &self.sensed_qd,
        };
        self.updates += 1;
        self.law.update(&s, period)?;
        if delay > 0.0 {
            // the output reaches the actuators after the delay; until then the previous one is held
            self.pending.push_back((t + delay, self.tau_new.clone()));
        } else {
            self.tau_cmd.copy_from_slice(&self.tau_new);
        }
        Ok(())
    }

    /// When the next delayed output reaches the actuators.
    pub fn next_arrival(&self) -> Option<f64> {
        self.pending.front().map(|p| p.0)
    }

    /// Hand the actuators every delayed output due by t (s); `eps` absorbs rounding of the times.
    pub fn deliver(&mut self, t: f64, eps: f64) {
        while self.pending.front().is_some_and(|p| p.0 <= t + eps) {
            if let Some((_, tau)) = self.pending.pop_front() {
                self.tau_cmd.copy_from_slice(&tau);
            }
        }
    }

    /// The actuators at joint velocities q̇ (q̇1..q̇n): the held request within the limits. Returns the
    /// applied torques τ2..τn.
    pub fn actuate(&mut self, qd: &[f64]) -> &[f64] {
        for k in 0..self.n - 1 {
            let want = self.tau_cmd[k];
            let (tau, sat) = match self.limits[k] {
                Some(TorqueLimit { max, damping }) => {
                    let centre = -damping * qd[k + 1];
                    let t = want.clamp(centre - max, centre + max);
                    (t, t != want)
                }
                None => (want, false),
            };
            self.tau_applied[k] = tau;
            self.saturated[k] = sat;
        }
        &self.tau_applied
    }

    /// What is logged at a row at time t with true state x: a continuous servo evaluates the law there
    /// (not counted as an output; a failure leaves the last values), a sampled one shows what it holds;
    /// then the actuators act on x's velocities.
    pub fn log_row(&mut self, t: f64, x: &[f64]) -> ServoLog<'_> {
        if self.timing == Timing::Continuous {
            let _ = self.evaluate(t, x);
        }
        let n = self.n;
        self.actuate(&x[n..]);
        self.log()
    }

    /// The applied torques, the law's signals of its last output, the saturation flags (1 or 0) and the
    /// held requests, after [`Servo::actuate`].
    pub fn log(&self) -> ServoLog<'_> {
        ServoLog {
            tau_applied: &self.tau_applied,
            law_signals: &self.signals,
            saturated: &self.saturated,
            tau_cmd: &self.tau_cmd,
        }
    }

    /// How many outputs drove the actuators (logging excluded), and how many updates the law had.
    pub fn counts(&self) -> (usize, usize) {
        (self.outputs, self.updates)
    }
}

/// What a servo logs at one row (see [`Servo::log`]).
#[derive(Debug)]
pub struct ServoLog<'a> {
    /// Applied torques τ2..τn.
    pub tau_applied: &'a [f64],
    /// The law's signals at its last output.
    pub law_signals: &'a [f64],
    /// Saturation of each actuator.
    pub saturated: &'a [bool],
    /// The requests the actuators hold.
    pub tau_cmd: &'a [f64],
}

/// A standard normal variate (Box-Muller), from ChaCha8 so runs are reproducible.
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // A uniform draw in [0, 1): the 53 high bits of one 64-bit word of the stream, times 2^-53 (rand's
    // own f64 conversion, written out so that the realisation depends on the ChaCha8 stream alone;
    // pinned in tests/noise_realisation.rs).
    let mut uniform = || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let u1: f64 = 1.0 - uniform();
    let u2: f64 = uniform();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
