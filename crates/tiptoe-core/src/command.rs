//! Command signals q_c(t): the motion the high-level controller asks the balance controller to make.
//!
//! The paper's experiments (§5.1, Fig. 5; §5.2, Fig. 6; §6.1, Fig. 14) command a balance variable with
//! steps, linear ramps and sine waves, and §5.1 recommends replacing each step by "an alternative
//! waveform, such as a fast ramp", because a step in q_c makes an infinite spike in q̈_f that breaks
//! Eq. 39. A [`Command`] is that signal, stored as [`Piece`]s: on [t_k, t_{k+1})
//!
//! q_c(t) = Σ_i c_i τ^i + A sin(ω τ + φ),   τ = t - t_k,
//!
//! equal to its initial value before the first piece, and continuing as the last piece (a final hold is a
//! degree-0 polynomial) after the last breakpoint. Users write [`Segment`]s (step, ramp, sine, ...) with
//! [`Command::builder`] or [`Command::from_segments`]; segments that do not touch leave gaps, which are
//! holds of the current value.
//!
//! Evaluation is a binary search over the pieces and allocates nothing, so it may run in a control tick.
#![allow(non_snake_case)]

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

pub use crate::signal::Derivs;

/// Value and first three derivatives of Σ c_i x^i at `x` (Horner's scheme run on the derivatives too).
pub(crate) fn poly_derivs(c: &[f64], x: f64) -> Derivs {
    // p0 = p, p1 = p', p2 = p''/2, p3 = p'''/6 (each updated from the previous, lower-order, value).
    let (mut p0, mut p1, mut p2, mut p3) = (0.0, 0.0, 0.0, 0.0);
    for &ci in c.iter().rev() {
        p3 = p3 * x + p2;
        p2 = p2 * x + p1;
        p1 = p1 * x + p0;
        p0 = p0 * x + ci;
    }
    Derivs {
        q: p0,
        qd: p1,
        qdd: 2.0 * p2,
        qddd: 6.0 * p3,
    }
}

/// One piece of a command: on [t, next piece's t) the command is
/// Σ_i `coefficients[i]` τ^i + `A` sin(`omega` τ + `phi`), with τ = t_now - `t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Piece {
    /// Start time t_k of the piece (s).
    pub t: f64,
    /// Polynomial coefficients c_0, c_1, ... of τ^0, τ^1, ... (unit/s^i); at least one.
    pub coefficients: Vec<f64>,
    /// Amplitude A of the sinusoidal part (unit); 0 for a pure polynomial.
    pub A: f64,
    /// Angular frequency ω of the sinusoidal part (rad/s).
    pub omega: f64,
    /// Phase φ of the sinusoidal part at τ = 0 (rad).
    pub phi: f64,
}

impl Piece {
    /// A hold: the constant `value` from time `t` (s).
    pub fn hold(t: f64, value: f64) -> Self {
        Piece {
            t,
            coefficients: vec![value],
            A: 0.0,
            omega: 0.0,
            phi: 0.0,
        }
    }

    /// A pure polynomial piece from time `t` (s) with coefficients of τ^0, τ^1, ...
    pub fn polynomial(t: f64, coefficients: Vec<f64>) -> Self {
        Piece {
            t,
            coefficients,
            A: 0.0,
            omega: 0.0,
            phi: 0.0,
        }
    }

    /// The piece's value and derivatives at local time τ = t - t_k (s).
    pub fn eval_local(&self, tau: f64) -> Derivs {
        let phase = if self.A != 0.0 {
            self.phase(tau).sin_cos()
        } else {
            (0.0, 1.0)
        };
        self.eval_local_with(tau, phase)
    }

    /// The sinusoid's phase ωτ + φ (rad) at local time τ (s).
    #[inline(always)]
    fn phase(&self, tau: f64) -> f64 {
        self.omega * tau + self.phi
    }

    /// [`Piece::eval_local`] given the sine and cosine of the sinusoid's phase ωτ + φ (ignored without
    /// a sinusoid), for a caller that needs them too (the exact filter).
    pub(crate) fn eval_local_with(&self, tau: f64, sin_cos: (f64, f64)) -> Derivs {
        let mut d = poly_derivs(&self.coefficients, tau);
        if self.A != 0.0 {
            self.add_sinusoid(&mut d, sin_cos);
        }
        d
    }

    /// Adds the sinusoid's value and derivatives, given the sine and cosine of its phase, to the
    /// polynomial's `d`.
    #[inline(always)]
    fn add_sinusoid(&self, d: &mut Derivs, (s, c): (f64, f64)) {
        let (A, w) = (self.A, self.omega);
        d.q += A * s;
        d.qd += A * w * c;
        d.qdd -= A * w * w * s;
        d.qddd -= A * w * w * w * c;
    }

    /// True if the piece is a constant (degree-0 polynomial, no sinusoid).
    pub fn is_constant(&self) -> bool {
        self.coefficients.len() == 1 && self.A == 0.0
    }

    fn validate(&self, k: usize) -> Result<()> {
        let bad = |what: &str| Error::Command {
            reason: format!("piece {k} (at t = {} s): {what}", self.t),
        };
        if !self.t.is_finite() {
            return Err(bad("start time is not finite"));
        }
        if self.coefficients.is_empty() {
            return Err(bad("no polynomial coefficients (a hold needs one)"));
        }
        if self.coefficients.iter().any(|c| !c.is_finite()) {
            return Err(bad("a polynomial coefficient is not finite"));
        }
        if !(self.A.is_finite() && self.omega.is_finite() && self.phi.is_finite()) {
            return Err(bad(
                "the sinusoid's amplitude, frequency or phase is not finite",
            ));
        }
        Ok(())
    }
}

/// One segment of a command as a user (or a scenario file) writes it.
///
/// Times are absolute (s); values are in the commanded variable's unit (rad for a joint angle). A segment
/// must start at or after the end of the previous one; a gap between them holds the current value. Each
/// segment starts from the value the command has when it begins ("the current value").
///
/// In a scenario file: `{ type = "ramp", at = 2.0, slope = 6.0, duration = 0.25 }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Segment {
    /// Jump to `to` at time `at` (a discontinuity: q̇_c and q̈_c have Dirac deltas there, which
    /// [`Command::eval`] ignores). §5.1 advises against steps: prefer [`Segment::SmoothStep`].
    Step {
        /// Time of the step (s).
        at: f64,
        /// Value after the step (unit).
        to: f64,
    },
    /// Ramp from the current value with `slope` (unit/s) for `duration` (s), then hold.
    Ramp {
        /// Start time (s).
        at: f64,
        /// Slope (unit/s).
        slope: f64,
        /// Duration (s), ≥ 0.
        duration: f64,
    },
    /// Ramp from the current value to `to` in `duration` (s), then hold (`duration` = 0 is a step).
    RampTo {
        /// Start time (s).
        at: f64,
        /// Final value (unit).
        to: f64,
        /// Duration (s), ≥ 0.
        duration: f64,
    },
    /// Sine wave around the current value, `amplitude` sin(2π `frequency` τ), starting at phase 0 so that
    /// the value is continuous; afterwards the command holds the value where the sine ended.
    Sine {
        /// Start time (s).
        at: f64,
        /// Frequency (Hz).
        frequency: f64,
        /// Amplitude (unit).
        amplitude: f64,
        /// Duration (s), ≥ 0.
        duration: f64,
    },
    /// Hold the current value from `at` on (gaps are holds anyway; this only marks time, so the next
    /// segment may not start before `at`).
    Hold {
        /// Start time (s).
        at: f64,
    },
    /// The polynomial Σ c_i τ^i, τ = t - `at`, for `duration` (s), then hold its final value. The
    /// coefficients are absolute: if c_0 differs from the current value the command jumps, like a step.
    Polynomial {
        /// Start time (s).
        at: f64,
        /// Coefficients c_0, c_1, ... of τ^0, τ^1, ... (unit/s^i); at least one.
        coefficients: Vec<f64>,
        /// Duration (s), ≥ 0.
        duration: f64,
    },
    /// The fast-ramp replacement for a step recommended in §5.1: a quintic blend
    /// q_c = q_0 + (to - q_0)(10 s³ - 15 s⁴ + 6 s⁵), s = τ/`duration`, so that q_c, q̇_c and q̈_c are
    /// continuous (C²). Peak slope 1.875 (to - q_0)/`duration`. `duration` = 0 is a step.
    SmoothStep {
        /// Start time (s).
        at: f64,
        /// Final value (unit).
        to: f64,
        /// Duration (s), ≥ 0.
        duration: f64,
    },
}

impl Segment {
    /// The segment's start time (s).
    pub fn at(&self) -> f64 {
        match self {
            Segment::Step { at, .. }
            | Segment::Ramp { at, .. }
            | Segment::RampTo { at, .. }
            | Segment::Sine { at, .. }
            | Segment::Hold { at }
            | Segment::Polynomial { at, .. }
            | Segment::SmoothStep { at, .. } => *at,
        }
    }

    /// The segment's duration (s) (0 for steps and holds).
    pub fn duration(&self) -> f64 {
        match self {
            Segment::Step { .. } | Segment::Hold { .. } => 0.0,
            Segment::Ramp { duration, .. }
            | Segment::RampTo { duration, .. }
            | Segment::Sine { duration, .. }
            | Segment::Polynomial { duration, .. }
            | Segment::SmoothStep { duration, .. } => *duration,
        }
    }

    /// The kebab-case name used in scenario files.
    pub fn kind(&self) -> &'static str {
        match self {
            Segment::Step { .. } => "step",
            Segment::Ramp { .. } => "ramp",
            Segment::RampTo { .. } => "ramp-to",
            Segment::Sine { .. } => "sine",
            Segment::Hold { .. } => "hold",
            Segment::Polynomial { .. } => "polynomial",
            Segment::SmoothStep { .. } => "smooth-step",
        }
    }
}

/// A command as a scenario file writes it: an initial value and a list of segments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandSpec {
    /// Value before the first segment (unit).
    pub initial: f64,
    /// The segments, in time order.
    #[serde(default)]
    pub segments: Vec<Segment>,
}

impl CommandSpec {
    /// Builds the command ([`Command::from_segments`]).
    pub fn build(&self) -> Result<Command> {
        Command::from_segments(self.initial, &self.segments)
    }
}

/// A scalar command signal q_c(t), piecewise polynomial plus sinusoid (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    initial: f64,
    pieces: Vec<Piece>,
}

impl Command {
    /// The constant command q_c(t) = `v` (unit) for all t.
    pub fn constant(v: f64) -> Self {
        Command {
            initial: v,
            pieces: Vec::new(),
        }
    }

    /// Starts a builder at the value `initial` (unit) (the value before the first segment).
    pub fn builder(initial: f64) -> CommandBuilder {
        CommandBuilder {
            initial,
            segments: Vec::new(),
        }
    }

    /// A command from explicit pieces: `initial` before the first piece, then each piece on
    /// [t_k, t_{k+1}), the last one continuing for ever (a sinusoid in the last piece keeps oscillating).
    ///
    /// Errors: non-finite numbers, a piece without coefficients, start times not strictly increasing.
    pub fn from_pieces(initial: f64, pieces: Vec<Piece>) -> Result<Self> {
        if !initial.is_finite() {
            return Err(Error::Command {
                reason: format!("initial value {initial} is not finite"),
            });
        }
        for (k, p) in pieces.iter().enumerate() {
            p.validate(k)?;
            if k > 0 && p.t <= pieces[k - 1].t {
                return Err(Error::Command {
                    reason: format!(
                        "piece {k} (at t = {} s) does not start after piece {} (at t = {} s)",
                        p.t,
                        k - 1,
                        pieces[k - 1].t
                    ),
                });
            }
        }
        Ok(Command { initial, pieces })
    }

    /// A command from user segments (see [`Segment`]), starting at `initial` (unit).
    ///
    /// Errors (naming the segment's index and start time): a segment that starts before the previous one
    /// ends, a negative or non-finite duration, a non-finite value, or a command value that overflows.
    pub fn from_segments(initial: f64, segments: &[Segment]) -> Result<Self> {
        if !initial.is_finite() {
            return Err(Error::Command {
                reason: format!("initial value {initial} is not finite"),
            });
        }
        let mut pieces: Vec<Piece> = Vec::new();
        let mut value = initial; // the current value (at `end`)
        let mut end = f64::NEG_INFINITY; // end time of the previous segment
        for (i, seg) in segments.iter().enumerate() {
            let at = seg.at();
            let bad = |what: String| Error::Command {
                reason: format!("segment {i} ({} at t = {at} s): {what}", seg.kind()),
            };
            if !at.is_finite() {
                return Err(bad("start time is not finite".into()));
            }
            if at < end {
                return Err(bad(format!(
                    "overlaps the previous segment, which ends at t = {end} s"
                )));
            }
            let d = seg.duration();
            if !d.is_finite() || d < 0.0 {
                return Err(bad(format!("duration {d} s must be finite and >= 0")));
            }
            let finite = |name: &str, x: f64| {
                if x.is_finite() {
                    Ok(())
                } else {
                    Err(bad(format!("{name} {x} is not finite")))
                }
            };
            // The segment's own piece (None for a pure change of held value) and the value it ends at.
            let (piece, new_value) = match seg {
                Segment::Step { to, .. } => {
                    finite("value `to`", *to)?;
                    (None, *to)
                }
                Segment::Hold { .. } => (None, value),
                Segment::Ramp { slope, .. } => {
                    finite("slope", *slope)?;
                    (
                        Some(Piece::polynomial(at, vec![value, *slope])),
                        value + slope * d,
                    )
                }
                Segment::RampTo { to, .. } => {
                    finite("value `to`", *to)?;
                    if d == 0.0 {
                        (None, *to)
                    } else {
                        (
                            Some(Piece::polynomial(at, vec![value, (to - value) / d])),
                            *to,
                        )
                    }
                }
                Segment::Sine {
                    frequency,
                    amplitude,
                    ..
                } => {
                    finite("frequency", *frequency)?;
                    finite("amplitude", *amplitude)?;
                    let omega = TAU * frequency;
                    let p = Piece {
                        t: at,
                        coefficients: vec![value],
                        A: *amplitude,
                        omega,
                        phi: 0.0,
                    };
                    (Some(p), value + amplitude * (omega * d).sin())
                }
                Segment::Polynomial { coefficients, .. } => {
                    if coefficients.is_empty() {
                        return Err(bad("no coefficients".into()));
                    }
                    if coefficients.iter().any(|c| !c.is_finite()) {
                        return Err(bad("a coefficient is not finite".into()));
                    }
                    let p = Piece::polynomial(at, coefficients.clone());
                    let v = p.eval_local(d).q;
                    (Some(p), v)
                }
                Segment::SmoothStep { to, .. } => {
                    finite("value `to`", *to)?;
                    if d == 0.0 {
                        (None, *to)
                    } else {
                        let dq = to - value;
                        let c = vec![
                            value,
                            0.0,
                            0.0,
                            10.0 * dq / d.powi(3),
                            -15.0 * dq / d.powi(4),
                            6.0 * dq / d.powi(5),
                        ];
                        (Some(Piece::polynomial(at, c)), *to)
                    }
                }
            };
            finite("the command value at the segment's end", new_value)?;
            if let Some(p) = piece {
                if p.coefficients.iter().any(|c| !c.is_finite()) {
                    return Err(bad("the segment's coefficients overflow".into()));
                }
                if d > 0.0 {
                    push_piece(&mut pieces, initial, p);
                }
            }
            let t_end = at + d;
            push_piece(&mut pieces, initial, Piece::hold(t_end, new_value));
            value = new_value;
            end = t_end;
        }
        Ok(Command { initial, pieces })
    }

    /// The value before the first piece (unit).
    pub fn initial(&self) -> f64 {
        self.initial
    }

    /// The pieces, in time order.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The breakpoints t_k (s): the start times of the pieces, in increasing order.
    pub fn breakpoints(&self) -> impl Iterator<Item = f64> + '_ {
        self.pieces.iter().map(|p| p.t)
    }

    /// Index of the piece in force at `t` (right-continuous: at a breakpoint the later piece), or `None`
    /// before the first piece. NaN gives `None`.
    pub(crate) fn piece_index(&self, t: f64) -> Option<usize> {
        self.pieces.partition_point(|p| p.t <= t).checked_sub(1)
    }

    /// The signal of piece `k` (or of the initial hold for `None`) at time `t`, extended beyond the piece.
    pub(crate) fn eval_piece(&self, k: Option<usize>, t: f64) -> Derivs {
        match k {
            None => Derivs::constant(self.initial),
            Some(k) => {
                let p = &self.pieces[k];
                p.eval_local(t - p.t)
            }
        }
    }

    /// q_c(t) (unit): [`Command::eval`]'s `q`, bit for bit, without the derivatives.
    pub fn value(&self, t: f64) -> f64 {
        if t.is_nan() {
            return f64::NAN;
        }
        self.value_of_piece(self.piece_index(t), t)
    }

    /// [`Command::value`] for a caller whose times come close together (the preview's far sample,
    /// tick after tick): t's piece is looked for first at `*hint`, the piece of the caller's last
    /// time, and the next (`piece_near`), and left there. The same value, bit for bit.
    pub fn value_onward(&self, hint: &mut usize, t: f64) -> f64 {
        if t.is_nan() {
            return f64::NAN;
        }
        let k = piece_near(&self.pieces, |p| p.t, *hint, t);
        if let Some(k) = k {
            *hint = k;
        }
        self.value_of_piece(k, t)
    }

    /// Whether piece `k` (`None`: the initial hold) has a sinusoid.
    #[cfg(test)]
    fn in_sinusoid(&self, k: Option<usize>) -> bool {
        k.is_some_and(|k| self.pieces[k].A != 0.0)
    }

    /// The value alone of piece `k` (or of the initial hold for `None`) at `t`: the `q` of
    /// [`Command::eval_piece`], by the same operations.
    fn value_of_piece(&self, k: Option<usize>, t: f64) -> f64 {
        let q = self.polynomial_value(k, t);
        match k.map(|k| &self.pieces[k]) {
            Some(p) if p.A != 0.0 => q + p.A * p.phase(t - p.t).sin(),
            _ => q,
        }
    }

    /// The value of piece `k`'s polynomial (or of the initial hold for `None`) at `t`.
    #[inline(always)]
    fn polynomial_value(&self, k: Option<usize>, t: f64) -> f64 {
        match k {
            None => self.initial,
            Some(k) => {
                let p = &self.pieces[k];
                let tau = t - p.t;
                // Horner's scheme: poly_derivs's p0, which none of its other sums feeds
                let mut q = 0.0;
                for &ci in p.coefficients.iter().rev() {
                    q = q * tau + ci;
                }
                q
            }
        }
    }

    /// q_c and its first three derivatives at `t` (s); right-continuous (at a breakpoint, the later
    /// piece). The derivatives are those of the pieces: the Dirac deltas that a step puts into q̇_c (and
    /// a kink into q̈_c, ...) are ignored. NaN `t` gives NaN. Binary search; no allocation.
    pub fn eval(&self, t: f64) -> Derivs {
        if t.is_nan() {
            return Derivs::NAN;
        }
        self.eval_piece(self.piece_index(t), t)
    }

    /// The left limit q_c(t⁻) and its derivatives: at a breakpoint, the earlier piece's end.
    pub fn left_limit(&self, t: f64) -> Derivs {
        if t.is_nan() {
            return Derivs::NAN;
        }
        let k = self.pieces.partition_point(|p| p.t < t).checked_sub(1);
        self.eval_piece(k, t)
    }
}

/// Many commands evaluated at one time, with the sines and cosines of all their sinusoids in one
/// batch ([`crate::trig::sin_cos_into`]) instead of one call of the C library per command: a plan's
/// far samples and its references for every coordinate, each control period (on a 64-link chain
/// with a sine on every joint, those were 126 calls, about 30 % of the period).
///
/// One pass over the commands finds each one's piece (by a hint of its own: its times come close
/// together, as [`Command::value_onward`]'s do) and evaluates its polynomial, and notes the
/// sinusoids' phases; a second pass over the sinusoids alone adds their terms. Where
/// [`crate::trig::BATCH_FROM`] or more are in a sinusoid at that time, their sines and cosines come
/// from one batch, within one unit in the last place of the C library's, and everything else is
/// computed by the same operations as for one command alone. With fewer, each takes the C
/// library's, and every result is one command's alone, bit for bit. Fewer than `BATCH_FROM`
/// commands are simply evaluated one by one (the paper's robots have one or two). No allocation
/// after [`CommandBatch::new`].
#[derive(Debug, Clone)]
pub(crate) struct CommandBatch {
    /// Each command's piece at the last time asked (0 before any).
    hint: Vec<usize>,
    /// The commands in a sinusoid at the time of this batch, with the piece (the first `sines`
    /// entries) ...
    sine: Vec<(usize, usize)>,
    sines: usize,
    /// ... their phases ωτ + φ (rad) ...
    phase: Vec<f64>,
    /// ... and (cos, sin) of each phase.
    cs: Vec<(f64, f64)>,
}

impl CommandBatch {
    /// Scratch for `m` commands.
    pub(crate) fn new(m: usize) -> Self {
        CommandBatch {
            hint: vec![0; m],
            sine: vec![(0, 0); m],
            sines: 0,
            phase: vec![0.0; m],
            cs: vec![(1.0, 0.0); m],
        }
    }

    /// Checks that the batch was made for `all` commands and that `out` holds those from `from` on.
    fn check(&self, all: usize, from: usize, out: usize) {
        assert!(all == self.hint.len() && from <= all && out == all - from);
    }

    /// Command `i`'s piece in force at `t` (`t` not NaN), by its hint; notes its phase if the piece
    /// has a sinusoid.
    #[inline(always)]
    fn locate(&mut self, i: usize, c: &Command, t: f64) -> Option<usize> {
        let k = piece_near(&c.pieces, |p| p.t, self.hint[i], t)?;
        self.hint[i] = k;
        let p = &c.pieces[k];
        if p.A != 0.0 {
            self.sine[self.sines] = (i, k);
            self.phase[self.sines] = p.phase(t - p.t);
            self.sines += 1;
        }
        Some(k)
    }

    /// The sines and cosines of the noted phases by `sin_cos_into` (one batch from `BATCH_FROM` on,
    /// the C library's `sin_cos` one by one below), except that fewer than `BATCH_FROM` sines alone
    /// (not `cosines`) are the C library's `sin`, as [`Command::value`] takes them (the cosine then
    /// NaN).
    fn sines_and_cosines(&mut self, cosines: bool) {
        let s = self.sines;
        let (phase, cs) = (&self.phase[..s], &mut self.cs[..s]);
        if cosines || s >= crate::trig::BATCH_FROM {
            crate::trig::sin_cos_into(phase, cs);
        } else {
            for (&x, cs) in phase.iter().zip(cs) {
                *cs = (f64::NAN, x.sin());
            }
        }
    }

    /// `out[i]` = `commands[i]`'s value at `t` ([`Command::value`]; see the type's documentation for
    /// the bits). Panics if the lengths differ from `new`'s.
    #[inline]
    pub(crate) fn values(&mut self, commands: &[Command], t: f64, out: &mut [f64]) {
        self.check(commands.len(), 0, out.len());
        if commands.len() < crate::trig::BATCH_FROM {
            // too few for a batch: each alone, as they were before there was one
            for ((o, c), hint) in out.iter_mut().zip(commands).zip(&mut self.hint) {
                *o = c.value_onward(hint, t);
            }
            return;
        }
        if t.is_nan() {
            out.fill(f64::NAN);
            return;
        }
        self.sines = 0;
        for (i, (c, o)) in commands.iter().zip(out.iter_mut()).enumerate() {
            let k = self.locate(i, c, t);
            *o = c.polynomial_value(k, t);
        }
        self.sines_and_cosines(false);
        for (&(i, k), &(_, sin)) in self.sine[..self.sines].iter().zip(&self.cs) {
            out[i] += commands[i].pieces[k].A * sin;
        }
    }

    /// `out[i]` = `commands[from + i]`'s value and derivatives at `t` ([`Command::eval`]; see the
    /// type's documentation for the bits). Panics if the batch is not of `commands.len()` commands or
    /// `out` not of those from `from` on.
    #[inline]
    pub(crate) fn evals(&mut self, commands: &[Command], from: usize, t: f64, out: &mut [Derivs]) {
        self.check(commands.len(), from, out.len());
        if commands.len() - from < crate::trig::BATCH_FROM {
            for (o, c) in out.iter_mut().zip(&commands[from..]) {
                *o = c.eval(t);
            }
            return;
        }
        if t.is_nan() {
            out.fill(Derivs::NAN);
            return;
        }
        self.sines = 0;
        for ((i, c), o) in commands.iter().enumerate().skip(from).zip(out.iter_mut()) {
            *o = match self.locate(i, c, t) {
                None => Derivs::constant(c.initial),
                Some(k) => {
                    let p = &c.pieces[k];
                    poly_derivs(&p.coefficients, t - p.t)
                }
            };
        }
        self.sines_and_cosines(true);
        for (&(i, k), &(cos, sin)) in self.sine[..self.sines].iter().zip(&self.cs) {
            commands[i].pieces[k].add_sinusoid(&mut out[i - from], (sin, cos));
        }
    }
}

/// The last of `pieces` that starts at or before `t` (`None` before the first), for a caller whose
/// times come close together: the piece `hint` or the next if `t` falls in it, else by binary
/// search. `start` gives a piece's start time (s), increasing along the slice. Shared by
/// [`Command::value_onward`] and the exact filter, whose pieces are a command's.
pub(crate) fn piece_near<P>(
    pieces: &[P],
    start: impl Fn(&P) -> f64,
    hint: usize,
    t: f64,
) -> Option<usize> {
    let started = |k: usize| pieces.get(k).is_some_and(|p| start(p) <= t);
    let within = |k: usize| started(k) && !started(k + 1);
    if within(hint) {
        Some(hint)
    } else if within(hint + 1) {
        Some(hint + 1)
    } else {
        pieces.partition_point(|p| start(p) <= t).checked_sub(1)
    }
}

/// Appends `p`, replacing a last piece that starts at the same instant (a zero-length piece) and skipping
/// a hold that repeats the value already held.
fn push_piece(pieces: &mut Vec<Piece>, initial: f64, p: Piece) {
    if let Some(last) = pieces.last() {
        if last.t == p.t {
            pieces.pop();
        }
    }
    let held = match pieces.last() {
        Some(last) if last.is_constant() => Some(last.coefficients[0]),
        Some(_) => None,
        None => Some(initial),
    };
    if p.is_constant() && held == Some(p.coefficients[0]) {
        return;
    }
    pieces.push(p);
}

/// Builder for a [`Command`]: chain segments, then [`CommandBuilder::build`]. Errors are reported by
/// `build`, naming the offending segment's index (from 0) and start time.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandBuilder {
    initial: f64,
    segments: Vec<Segment>,
}

impl CommandBuilder {
    /// Appends any segment.
    pub fn segment(mut self, s: Segment) -> Self {
        self.segments.push(s);
        self
    }

    /// Step to `to` (unit) at time `at` (s) ([`Segment::Step`]).
    pub fn step(self, at: f64, to: f64) -> Self {
        self.segment(Segment::Step { at, to })
    }

    /// Ramp with `slope` (unit/s) from the current value, from `at` (s) for `duration` (s).
    pub fn ramp(self, at: f64, slope: f64, duration: f64) -> Self {
        self.segment(Segment::Ramp {
            at,
            slope,
            duration,
        })
    }

    /// Ramp from the current value to `to` (unit), from `at` (s) for `duration` (s).
    pub fn ramp_to(self, at: f64, to: f64, duration: f64) -> Self {
        self.segment(Segment::RampTo { at, to, duration })
    }

    /// Sine of `frequency_hz` (Hz) and `amplitude` (unit) around the current value, phase 0 at `at` (s),
    /// for `duration` (s); then hold where it ended.
    pub fn sine(self, at: f64, frequency_hz: f64, amplitude: f64, duration: f64) -> Self {
        self.segment(Segment::Sine {
            at,
            frequency: frequency_hz,
            amplitude,
            duration,
        })
    }

    /// Polynomial Σ c_i (t - `at`)^i for `duration` (s) ([`Segment::Polynomial`]).
    pub fn polynomial(self, at: f64, coefficients: &[f64], duration: f64) -> Self {
        self.segment(Segment::Polynomial {
            at,
            coefficients: coefficients.to_vec(),
            duration,
        })
    }

    /// Hold the current value from `at` (s) ([`Segment::Hold`]).
    pub fn hold(self, at: f64) -> Self {
        self.segment(Segment::Hold { at })
    }

    /// C² quintic blend to `to` (unit) over `duration` (s) from `at` (s) ([`Segment::SmoothStep`]).
    pub fn smooth_step(self, at: f64, to: f64, duration: f64) -> Self {
        self.segment(Segment::SmoothStep { at, to, duration })
    }

    /// The segments written so far.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Validates the segments and builds the command ([`Command::from_segments`]).
    pub fn build(self) -> Result<Command> {
        Command::from_segments(self.initial, &self.segments)
    }
}

/// Roughly the command of Fig. 5: steps, three ramps of slopes 6, 2, 1 rad/s, and a 1 Hz sine
/// (shared by the tests of the filters).
#[cfg(test)]
pub(crate) fn fig5_like() -> Command {
    Command::builder(0.0)
        .step(1.0, 0.5)
        .step(2.0, -0.5)
        .step(2.3, 0.0)
        .ramp(3.0, 6.0, 0.25)
        .ramp(4.0, -2.0, 0.75)
        .ramp(5.5, 1.0, 0.5)
        .sine(7.0, 1.0, 1.0, 2.0)
        .build()
        .unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A command from eight numbers in [0, 1): a hold, then a ramp, a sine, a step and a smooth
    /// step, or (for `r[7]` ≥ 0.5) pieces that end in a sinusoid of phase φ going on for ever.
    fn mixed_command(r: [f64; 8]) -> Command {
        if r[7] >= 0.5 {
            let sine = Piece {
                t: 2.0 * r[0],
                coefficients: vec![r[1] - 0.5, 0.1 * r[2]],
                A: r[3] - 0.5,
                omega: 30.0 * r[4],
                phi: 6.0 * r[5] - 3.0,
            };
            let ramp = Piece::polynomial(-1.0 + r[6], vec![0.2, -0.3 * r[6]]);
            return Command::from_pieces(r[1], vec![ramp, sine]).unwrap();
        }
        let a = 3.0 * r[0];
        Command::from_segments(
            r[1] - 0.5,
            &[
                Segment::Ramp {
                    at: a,
                    slope: r[2] - 0.5,
                    duration: 0.5 + r[3],
                },
                Segment::Sine {
                    at: a + 2.0,
                    frequency: 0.2 + 5.0 * r[4],
                    amplitude: r[5] - 0.5,
                    duration: 1.0 + 2.0 * r[6],
                },
                Segment::Step {
                    at: a + 6.0,
                    to: r[6],
                },
                Segment::SmoothStep {
                    at: a + 7.0,
                    to: -r[2],
                    duration: 0.5 + r[7],
                },
            ],
        )
        .unwrap()
    }

    /// The bound on how far a batch's value (derivative `d`) may be from one command's alone: the
    /// sine or cosine within one unit in the last place (≤ ε), carried by the sinusoid's term
    /// A ω^d, and one rounding of the product and of the sum each, of the result's size.
    fn batch_bound(c: &Command, d: i32, x: f64) -> f64 {
        let term = c
            .pieces()
            .iter()
            .map(|p| p.A.abs() * p.omega.abs().powi(d))
            .fold(0.0, f64::max);
        4.0 * f64::EPSILON * (term + x.abs())
    }

    /// Of twelve commands, three in a sinusoid (fewer than `BATCH_FROM`): their sines and cosines
    /// are the C library's, so every value is one command's alone, bit for bit, at a thousand times
    /// (had the batch's own loop taken them, which differs from the library by one unit in the last
    /// place on about 6 % of angles, this would show).
    #[test]
    fn few_sinusoids_among_many_commands_take_the_librarys_sines() {
        let commands: Vec<Command> = (0..12)
            .map(|i| {
                let x = i as f64 / 12.0;
                let mut r = [x, 0.3, 0.7 * x, 0.5, x, 0.9 - x, 0.2, 0.2];
                r[7] = if i < 3 { 0.7 } else { 0.2 };
                let c = mixed_command(r);
                if i < 3 {
                    c
                } else {
                    Command::builder(x).ramp(0.0, 0.1, 100.0).build().unwrap()
                }
            })
            .collect();
        let mut batch = CommandBatch::new(12);
        let (mut values, mut evals) = (vec![0.0; 12], vec![Derivs::default(); 12]);
        for j in 0..1000 {
            let t = 3.0 + 1.234e-3 * j as f64;
            batch.values(&commands, t, &mut values);
            batch.evals(&commands, 0, t, &mut evals);
            for (i, c) in commands.iter().enumerate() {
                let alone = c.eval(t);
                assert_eq!(
                    values[i].to_bits(),
                    c.value(t).to_bits(),
                    "value {i} at t = {t}"
                );
                assert_eq!(evals[i], alone, "command {i} at t = {t}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// A batch gives each command's value and derivatives as the command alone does: bit for bit
        /// where fewer than `BATCH_FROM` of them are in a sinusoid (and at a NaN time), within
        /// `batch_bound` otherwise; at times that go forward, jump back, fall before the first piece
        /// and onto the breakpoints.
        #[test]
        fn a_batch_of_commands_is_each_command_alone(
            r in prop::collection::vec(prop::array::uniform8(0.0f64..1.0), 1..24),
            times in prop::collection::vec(-2.0f64..14.0, 1..24),
            from_r in 0.0f64..1.0,
            far in prop::bool::ANY,
        ) {
            let commands: Vec<Command> = r.into_iter().map(mixed_command).collect();
            let m = commands.len();
            let from = ((m as f64 * from_r) as usize).min(m);
            let mut times = times;
            // a breakpoint of the first command, a NaN, and (far) times where the phases pass 2¹⁹ rad
            times.extend(commands[0].breakpoints().take(2));
            times.push(f64::NAN);
            if far {
                times.extend([2.0e4, 2.0e4 + 1e-3, 1.0]);
            }
            let mut batch = CommandBatch::new(m);
            let mut values = vec![0.0; m];
            let mut evals = vec![Derivs::default(); m - from];
            // fewer than BATCH_FROM commands in a sinusoid at t: each alone, bit for bit
            let few = |cs: &[Command], t: f64| {
                cs.iter().filter(|c| c.in_sinusoid(c.piece_index(t))).count() < crate::trig::BATCH_FROM
            };
            for &t in &times {
                batch.values(&commands, t, &mut values);
                batch.evals(&commands, from, t, &mut evals);
                let exact = few(&commands[from..], t) || t.is_nan();
                for (i, c) in commands.iter().enumerate() {
                    let alone = c.eval(t);
                    let v = values[i];
                    if few(&commands, t) || t.is_nan() {
                        prop_assert_eq!(v.to_bits(), c.value(t).to_bits(), "value {} at t = {}", i, t);
                    } else {
                        prop_assert!((v - alone.q).abs() <= batch_bound(c, 0, alone.q),
                            "value {} at t = {}: {} against {}", i, t, v, alone.q);
                    }
                    if i < from {
                        continue;
                    }
                    let e = evals[i - from];
                    let pairs = [(e.q, alone.q), (e.qd, alone.qd), (e.qdd, alone.qdd), (e.qddd, alone.qddd)];
                    for (d, (b, a)) in pairs.into_iter().enumerate() {
                        if exact {
                            prop_assert_eq!(b.to_bits(), a.to_bits(), "derivative {} of {} at t = {}", d, i, t);
                        } else {
                            prop_assert!((b - a).abs() <= batch_bound(c, d as i32, a),
                                "derivative {} of {} at t = {}: {} against {}", d, i, t, b, a);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_value_alone_is_evals_q_bit_for_bit_and_so_is_the_onward_search() {
        // steps, ramps and sines, and a piece with both a cubic and a sinusoid
        let mixed = Command::builder(0.3)
            .ramp(-1.0, 0.5, 1.0)
            .sine(0.0, 2.5, 0.4, 3.0)
            .step(3.5, -1.0)
            .sine(4.0, 0.7, 1.1, 1e3)
            .build()
            .unwrap();
        let both = Command {
            initial: -0.2,
            pieces: vec![Piece {
                t: 0.25,
                coefficients: vec![0.1, 0.2, -0.3, 0.05],
                A: 0.5,
                omega: 3.0,
                phi: 0.2,
            }],
        };
        for c in [fig5_like(), mixed, both, Command::constant(2.0)] {
            let mut hint = 0;
            // forward on a 1 ms grid over every breakpoint (and exactly on them), then backwards
            let forward = (-3000..12_000).map(|k| k as f64 * 1e-3);
            let breakpoints = c.pieces.iter().map(|p| p.t);
            let mut times: Vec<f64> = forward.chain(breakpoints).collect();
            times.sort_by(f64::total_cmp);
            times.extend([11.0, 5.5, 2.3, 1.0, -7.0, 3.0]);
            for t in times {
                let q = c.eval(t).q;
                assert_eq!(c.value(t).to_bits(), q.to_bits(), "value at t = {t}");
                assert_eq!(
                    c.value_onward(&mut hint, t).to_bits(),
                    q.to_bits(),
                    "value_onward at t = {t}"
                );
            }
            assert!(c.value(f64::NAN).is_nan() && c.value_onward(&mut hint, f64::NAN).is_nan());
        }
    }

    #[test]
    fn values_of_the_segments() {
        let c = fig5_like();
        assert_eq!(c.value(-5.0), 0.0);
        assert_eq!(c.value(0.999), 0.0);
        assert_eq!(c.value(1.0), 0.5); // right-continuous at the step
        assert_eq!(c.left_limit(1.0).q, 0.0);
        assert_eq!(c.value(2.1), -0.5);
        assert_eq!(c.value(2.5), 0.0);
        // Ramps: exact in binary up to one rounding of slope*τ (1e-15 is a few ulps of 1.5).
        assert!((c.value(3.125) - 0.75).abs() < 1e-15);
        assert!((c.value(3.5) - 1.5).abs() < 1e-15);
        assert_eq!(c.eval(3.1).qd, 6.0);
        assert!((c.value(4.75) - 0.0).abs() < 1e-15);
        assert!((c.value(6.0) - 0.5).abs() < 1e-15);
        // Sine around 0.5, continuous at its start, and holding its end value (sin(2π·2) ≈ 0) afterwards.
        assert!((c.value(7.25) - 1.5).abs() < 1e-14);
        assert!((c.eval(7.0).qd - TAU).abs() < 1e-13);
        assert!((c.value(20.0) - 0.5).abs() < 1e-12);
        assert_eq!(c.eval(20.0).qd, 0.0);
        let b: Vec<f64> = c.breakpoints().collect();
        assert_eq!(
            b,
            vec![1.0, 2.0, 2.3, 3.0, 3.25, 4.0, 4.75, 5.5, 6.0, 7.0, 9.0]
        );
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let c = Command::builder(0.2)
            .polynomial(0.0, &[0.2, -1.0, 0.5, 3.0, -2.0], 2.0)
            .sine(2.0, 0.7, 0.3, 3.0)
            .build()
            .unwrap();
        // Central differences with h = 1e-4: truncation h²/6·|q⁽⁵⁾| ~ 1e-8·O(10), rounding eps/h ~ 1e-12;
        // tolerance 1e-6 relative to derivative magnitudes of order 10-100.
        let h = 1e-4;
        for &t in &[0.3, 1.1, 1.9, 2.4, 3.7, 4.9] {
            let d = c.eval(t);
            let m = c.eval(t - h);
            let p = c.eval(t + h);
            assert!((d.qd - (p.q - m.q) / (2.0 * h)).abs() < 1e-6, "qd at {t}");
            assert!(
                (d.qdd - (p.qd - m.qd) / (2.0 * h)).abs() < 1e-6,
                "qdd at {t}"
            );
            assert!(
                (d.qddd - (p.qdd - m.qdd) / (2.0 * h)).abs() < 1e-5,
                "qddd at {t}"
            );
        }
    }

    #[test]
    fn smooth_step_is_c2() {
        let c = Command::builder(0.0)
            .smooth_step(1.0, 2.0, 0.1)
            .build()
            .unwrap();
        // At both ends q, q̇, q̈ agree across the joint; tolerance: a few ulps of the polynomial's terms,
        // which are of size |Δq|/d^k ~ 2/0.1^5 = 2e5 times τ^k ~ 1e-5·2e5 → rounding ~1e-10 on q̈.
        for &tb in &[1.0, 1.1] {
            let l = c.left_limit(tb);
            let r = c.eval(tb);
            assert!((l.q - r.q).abs() < 1e-12, "q at {tb}");
            assert!((l.qd - r.qd).abs() < 1e-10, "qd at {tb}");
            assert!((l.qdd - r.qdd).abs() < 1e-8, "qdd at {tb}");
        }
        assert!((c.value(1.05) - 1.0).abs() < 1e-12); // symmetric blend: half way at mid time
        assert!((c.eval(1.05).qd - 1.875 * 2.0 / 0.1).abs() < 1e-9); // peak slope 1.875 Δ/d
        assert_eq!(c.value(5.0), 2.0);
    }

    #[test]
    fn builder_errors_name_the_segment() {
        let e = Command::builder(0.0)
            .ramp(1.0, 1.0, 1.0)
            .step(1.5, 0.0)
            .build()
            .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("segment 1")
                && msg.contains("step")
                && msg.contains("1.5")
                && msg.contains("overlaps"),
            "{msg}"
        );
        let e = Command::builder(0.0)
            .ramp(1.0, 1.0, -1.0)
            .build()
            .unwrap_err();
        assert!(
            e.to_string().contains("segment 0") && e.to_string().contains("duration"),
            "{e}"
        );
        let e = Command::builder(0.0)
            .step(1.0, f64::NAN)
            .build()
            .unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        assert!(Command::builder(0.0)
            .sine(0.0, f64::INFINITY, 1.0, 1.0)
            .build()
            .is_err());
        assert!(Command::builder(0.0)
            .polynomial(0.0, &[], 1.0)
            .build()
            .is_err());
        assert!(Command::builder(f64::NAN).build().is_err());
        assert!(Command::builder(0.0)
            .ramp(0.0, 1e300, 1e300)
            .build()
            .is_err()); // overflows
        assert!(matches!(
            Command::builder(0.0).hold(f64::NAN).build(),
            Err(Error::Command { .. })
        ));
        assert!(
            Command::from_pieces(0.0, vec![Piece::hold(1.0, 1.0), Piece::hold(1.0, 2.0)]).is_err()
        );
    }

    #[test]
    fn gaps_holds_and_coincident_steps() {
        // Two steps at the same instant: the later wins. Touching segments are allowed.
        let c = Command::builder(1.0)
            .step(1.0, 2.0)
            .step(1.0, 3.0)
            .ramp(1.0, 1.0, 1.0)
            .hold(5.0)
            .ramp(5.0, -1.0, 1.0)
            .build()
            .unwrap();
        assert_eq!(c.value(1.0), 3.0);
        assert_eq!(c.value(1.5), 3.5);
        assert_eq!(c.value(3.0), 4.0);
        assert_eq!(c.value(5.5), 3.5);
        assert_eq!(c.value(9.0), 3.0);
        assert_eq!(Command::constant(2.5).eval(7.0), Derivs::constant(2.5));
        assert!(Command::constant(1.0).eval(f64::NAN).q.is_nan());
    }

    #[test]
    fn segments_from_toml_and_json() {
        let spec: CommandSpec = toml::from_str(
            r#"
            initial = 0.0
            segments = [
              { type = "smooth-step", at = 1.0, to = 0.5, duration = 0.05 },
              { type = "ramp", at = 2.0, slope = -2.0, duration = 0.5 },
              { type = "sine", at = 3.0, frequency = 1.0, amplitude = 1.0, duration = 2.0 },
              { type = "polynomial", at = 6.0, coefficients = [0.0, 0.0, 1.0], duration = 1.0 },
              { type = "hold", at = 8.0 },
              { type = "step", at = 9.0, to = 0.0 },
            ]
            "#,
        )
        .unwrap();
        let c = spec.build().unwrap();
        assert!((c.value(2.5) + 0.5).abs() < 1e-15);
        let json = serde_json::to_string(&spec).unwrap();
        assert!(json.contains(r#""type":"smooth-step""#));
        let back: CommandSpec = serde_json::from_str(&json).unwrap();
        assert_eq!(back, spec);
        let bad = r#"{"type":"step","at":1.0,"to":2.0,"slope":3.0}"#;
        assert!(
            serde_json::from_str::<Segment>(bad).is_err(),
            "unknown fields are rejected"
        );
    }
}
