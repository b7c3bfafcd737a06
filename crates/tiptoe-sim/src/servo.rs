//! The servo between the robot and its control law: sensors, the law's timing, actuators.
//!
//! - **continuous**: the law's output is evaluated at every integrator stage on the sensed state (the
//!   paper's Simulink runs), and its `update` runs at the start and after every accepted integrator
//!   step;
//! - **sampled**: at the tick times t_k = t0 + k/rate (computed by [`SampleClock`] from k, so a tick meant
//!   to fall on a command's breakpoint does) the law's output is evaluated on the sensed values and then
//!   its `update` runs once; the output reaches the actuators after a set delay and is held
//!   (zero-order hold).
//!
//! # The conventions of the sampled loop
//! - A tick at t_k reads the true state at t_k (plus the sensor errors at t_k) and the commands' right
//!   limits at t_k: a segment that starts at t is in effect from t on, as Simulink's Step block ("the
//!   final value for t ≥ step time"), so a tick on a breakpoint sees the new segment.
//! - Its output acts from t_k + delay and is held until the next output acts. When the delay is a whole
//!   number d of periods the arrival is computed as the tick time t_{k+d} (not t_k + delay, which rounds
//!   to a time just off the grid), so an output arrives exactly when a later tick happens.
//! - Before the first output arrives (the first `delay` seconds) the actuators hold the first tick's
//!   output, as if the loop had been running at the initial state before t0
//!   ([`BeforeFirstOutput::Hold`], the default). A run starts at rest in a state the loop is meant to
//!   hold: zero torque there would be a kick that no running robot gets (for a robot whose joints need
//!   torque to hold their pose, it sags for the delay). [`BeforeFirstOutput::Zero`] is Simulink's
//!   Transport Delay with its default initial output of 0, for comparing with such models.
//! - A trajectory row at exactly an event time (a tick, an output's arrival, a law's discontinuity)
//!   shows the right side: the events at that time have been handled (see [`crate::sim`]).
//!
//! Sensors: a constant bias on q1, and (sampled only) Gaussian noise on q̇1 whose integral is the error of
//! q1. The noise is piecewise constant, drawn at its own rate (by default the servo's, one draw per tick)
//! on its own clock from t0; the q1 error is the exact integral of the q̇1 noise up to the reading. Drawn
//! at rate f_n with RMS σ, the noise has a one-sided density σ √(2/f_n) (a datasheet's °/s/√Hz) over a
//! bandwidth f_n / 2; the paper's 0.005 °/s/√Hz over 250 Hz is σ = 0.079 °/s drawn at 500 Hz
//! (ChaCha8, seeded, so runs are reproducible). Actuators: each actuated joint's torque within
//! -b q̇ ± τmax (a torque limit with viscous damping), with the saturation logged.
//!
//! The servo is generic over the law: it knows nothing of what is inside.
#![allow(non_snake_case)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use tiptoe_core::clock::SampleClock;
use tiptoe_core::short::copy;
use tiptoe_core::{ControlFailure, ControlLaw, Sensed, Workspace};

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

/// What the actuators of a sampled servo with a delay hold before its first output arrives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BeforeFirstOutput {
    /// The first tick's output, as if the loop had been running at the initial state (the default;
    /// see the module docs).
    #[default]
    Hold,
    /// Zero torque (Simulink's Transport Delay with its default initial output).
    Zero,
}

/// Everything about a servo.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoSettings {
    /// When the law is evaluated.
    pub timing: Timing,
    /// Time of the first tick, and of the noise's first draw (s).
    pub t0: f64,
    /// What the actuators hold before the first delayed output arrives (sampled only).
    pub before_first_output: BeforeFirstOutput,
    /// A constant error of the q1 reading (rad).
    pub q1_bias: f64,
    /// RMS of the noise on the q̇1 reading (rad/s) (sampled only).
    pub qd1_noise_rms: f64,
    /// Draws of the q̇1 noise per second (Hz); `None`: one per tick.
    pub noise_rate: Option<f64>,
    /// Seed of the noise.
    pub seed: u64,
    /// One limit per actuated joint τ2..τn (None: unlimited).
    pub limits: Vec<Option<TorqueLimit>>,
}

/// The q̇1 noise of a sampled servo: piecewise constant, drawn at its own rate on its own clock, and its
/// exact integral, the q1 error (see the module docs).
struct GyroNoise {
    /// RMS of each draw (rad/s).
    sigma: f64,
    clock: SampleClock,
    /// Index of the next draw.
    k: usize,
    /// The current value (rad/s), drawn at `t_value` (s).
    value: f64,
    t_value: f64,
    /// ∫ noise dt from t0 to `t_value` (rad).
    integral: f64,
    rng: ChaCha8Rng,
}

impl GyroNoise {
    fn new(sigma: f64, t0: f64, rate: f64, seed: u64) -> Self {
        GyroNoise {
            sigma,
            clock: SampleClock::new(t0, rate),
            k: 0,
            value: 0.0,
            t_value: t0,
            integral: 0.0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The errors of the (q1, q̇1) readings at t (rad, rad/s), drawing every value due by t. Times must
    /// not decrease from call to call.
    fn at(&mut self, t: f64) -> (f64, f64) {
        if self.sigma == 0.0 {
            return (0.0, 0.0);
        }
        loop {
            let tk = self.clock.time(self.k);
            if tk > t {
                break;
            }
            self.integral += self.value * (tk - self.t_value);
            self.t_value = tk;
            self.value = self.sigma * gaussian(&mut self.rng);
            self.k += 1;
        }
        (self.integral + self.value * (t - self.t_value), self.value)
    }
}

/// The servo of a law (see the module docs). `n` joints, n - 1 actuated.
pub struct Servo<'l, L: ControlLaw + ?Sized> {
    law: &'l mut L,
    n: usize,
    timing: Timing,
    /// The tick times (sampled only), and the index of the next tick.
    clock: Option<SampleClock>,
    k_tick: usize,
    before_first_output: BeforeFirstOutput,
    limits: Vec<Option<TorqueLimit>>,
    /// The torque request the actuators hold now (sampled) or the current one (continuous), τ2..τn.
    tau_cmd: Vec<f64>,
    /// The law's latest output (reaches `tau_cmd` after the delay).
    tau_new: Vec<f64>,
    tau_applied: Vec<f64>,
    saturated: Vec<bool>,
    q1_bias: f64,
    noise: GyroNoise,
    /// The errors of the last reading: q1 (rad), q̇1 (rad/s).
    q1_noise: f64,
    qd1_noise: f64,
    sensed_q: Vec<f64>,
    sensed_qd: Vec<f64>,
    /// The law's signals at its last output that drove the actuators.
    signals: Vec<f64>,
    /// Outputs on their way to the actuators: when each arrives, and its τ2..τn (n - 1 values per
    /// output, in the same order), kept flat so that a tick allocates nothing once the queue has grown
    /// to the outputs in flight.
    pending_at: VecDeque<f64>,
    pending_tau: VecDeque<f64>,
    outputs: usize,
    updates: usize,
}

impl<'l, L: ControlLaw + ?Sized> Servo<'l, L> {
    /// The servo of `law` with these settings.
    pub fn new(law: &'l mut L, settings: &ServoSettings) -> Self {
        let n = law.dof();
        let m = law.signal_names().len();
        let clock = match settings.timing {
            Timing::Continuous => None,
            Timing::Sampled { rate, .. } => Some(SampleClock::new(settings.t0, rate)),
        };
        let noise_rate = settings
            .noise_rate
            .or(clock.map(|c| c.rate()))
            .unwrap_or(1.0);
        Servo {
            n,
            timing: settings.timing,
            clock,
            k_tick: 0,
            before_first_output: settings.before_first_output,
            limits: settings.limits.clone(),
            tau_cmd: vec![0.0; n - 1],
            tau_new: vec![0.0; n - 1],
            tau_applied: vec![0.0; n - 1],
            saturated: vec![false; n - 1],
            q1_bias: settings.q1_bias,
            noise: GyroNoise::new(
                if clock.is_some() {
                    settings.qd1_noise_rms
                } else {
                    0.0
                },
                settings.t0,
                noise_rate,
                settings.seed,
            ),
            q1_noise: 0.0,
            qd1_noise: 0.0,
            sensed_q: vec![0.0; n],
            sensed_qd: vec![0.0; n],
            signals: vec![f64::NAN; m],
            pending_at: VecDeque::new(),
            pending_tau: VecDeque::new(),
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

    /// The time of the next tick of a sampled servo (s).
    pub fn next_tick(&self) -> Option<f64> {
        self.clock.map(|c| c.time(self.k_tick))
    }

    /// The sensed state of the true state x = (q, q̇), into the servo's buffers.
    fn sense(&mut self, x: &[f64]) {
        let n = self.n;
        copy(&mut self.sensed_q, &x[..n]);
        copy(&mut self.sensed_qd, &x[n..]);
        self.sensed_q[0] += self.q1_bias + self.q1_noise;
        self.sensed_qd[0] += self.qd1_noise;
    }

    /// The law's output on the sensed state at t (into `tau_new`, and `tau_cmd` when continuous), for
    /// the actuators: counted.
    pub fn output(&mut self, t: f64, x: &[f64]) -> Result<(), ControlFailure> {
        self.outputs += 1;
        self.evaluate(t, x, None)
    }

    /// Whether the law reads the true state exactly at every integrator stage: a continuous servo
    /// without a q1 bias (its noise is drawn only at a sampled servo's ticks). Then the law's dynamics
    /// at the sensed state are the plant's at the true one, for a law with the robot's model
    /// ([`Servo::output_on`]).
    pub fn senses_exactly(&self) -> bool {
        self.timing == Timing::Continuous && self.q1_bias == 0.0
    }

    /// [`Servo::output`] for a law whose dynamics at x are already in `ws` (the plant's, computed once
    /// for both: [`ControlLaw::output_on`]). Only where [`Servo::senses_exactly`].
    pub fn output_on(
        &mut self,
        t: f64,
        x: &[f64],
        ws: &mut Workspace,
    ) -> Result<(), ControlFailure> {
        self.outputs += 1;
        self.evaluate(t, x, Some(ws))
    }

    fn evaluate(
        &mut self,
        t: f64,
        x: &[f64],
        ws: Option<&mut Workspace>,
    ) -> Result<(), ControlFailure> {
        self.sense(x);
        let s = Sensed {
            t,
            q: &self.sensed_q,
            qd: &self.sensed_qd,
        };
        match ws {
            Some(ws) => self
                .law
                .output_on(&s, ws, &mut self.tau_new, &mut self.signals)?,
            None => self.law.output(&s, &mut self.tau_new, &mut self.signals)?,
        }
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

    /// The tick of a sampled servo due at t (within `eps`), if one is: read the sensors at the tick's
    /// time, evaluate the law there, update it, and send its output on its way to the actuators. The
    /// tick's time is the clock's t_k, not `t` (the loop's time may differ from it by rounding).
    pub fn tick_if_due(&mut self, t: f64, eps: f64, x: &[f64]) -> Result<(), ControlFailure> {
        let (Some(clock), Timing::Sampled { rate, delay }) = (self.clock, self.timing) else {
            return Ok(());
        };
        let k = self.k_tick;
        let tk = clock.time(k);
        if tk > t + eps {
            return Ok(());
        }
        self.k_tick += 1;
        (self.q1_noise, self.qd1_noise) = self.noise.at(tk);
        self.output(tk, x)?;
        let s = Sensed {
            t: tk,
            q: &self.sensed_q,
            qd: &self.sensed_qd,
        };
        self.updates += 1;
        self.law.update(&s, 1.0 / clock.rate())?;
        if delay > 0.0 {
            // the output reaches the actuators after the delay; until then the previous one is held
            let periods = delay * rate;
            let arrival = if (periods - periods.round()).abs() <= 1e-9 * periods.max(1.0) {
                clock.time(k + periods.round() as usize)
            } else {
                tk + delay
            };
            self.pending_at.push_back(arrival);
            self.pending_tau.extend(&self.tau_new);
            if k == 0 && self.before_first_output == BeforeFirstOutput::Hold {
                self.tau_cmd.copy_from_slice(&self.tau_new);
            }
        } else {
            self.tau_cmd.copy_from_slice(&self.tau_new);
        }
        Ok(())
    }

    /// When the next delayed output reaches the actuators.
    pub fn next_arrival(&self) -> Option<f64> {
        self.pending_at.front().copied()
    }

    /// Hand the actuators every delayed output due by t (s); `eps` absorbs rounding of the times.
    pub fn deliver(&mut self, t: f64, eps: f64) {
        while self.pending_at.front().is_some_and(|&at| at <= t + eps) {
            self.pending_at.pop_front();
            for tau in self.tau_cmd.iter_mut() {
                *tau = self.pending_tau.pop_front().unwrap_or(*tau);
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
    /// (not counted as an output; a failure leaves the last values; on `ws` as [`Servo::output_on`]),
    /// a sampled one shows what it holds; then the actuators act on x's velocities.
    pub fn log_row(&mut self, t: f64, x: &[f64], ws: Option<&mut Workspace>) -> ServoLog<'_> {
        if self.timing == Timing::Continuous {
            let _ = self.evaluate(t, x, ws);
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
