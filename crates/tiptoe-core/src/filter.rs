//! The acausal filter of §4.3, computed exactly (offline, from a whole [`Command`]).
//!
//! "Starting sufficiently far in the future, pass the command signal through a first-order low-pass
//! filter with a pole at -1/Tc, running backwards in time to the current instant" (§4.3). The filtered
//! command is
//!
//! q_f(t) = (1/Tc) ∫_t^∞ exp(-(s - t)/Tc) q_c(s) ds,
//!
//! whose transfer function from q_c is 1/(1 - Tc s) (§4.3, before Eq. 40), and which satisfies
//!
//! Tc q̇_f = q_f - q_c,   bounded as t → ∞.
//!
//! It feeds u = q_f + α1 q̇_f + α2 q̈_f (Eq. 39). Three implementations:
//!
//! * [`ExactFilter`]: constant Tc, in closed form, as in §5.1 ("implemented analytically assuming a
//!   constant value for the natural time constant").
//! * [`StitchedFilter`] and [`stitched`]: piecewise-constant Tc with q_f continuous but q̇_f stepping where
//!   Tc changes, our reconstruction of §6.1 ("For each ramp, two values were used: the correct values at
//!   the beginning and end of the ramp ... stitched together in such a way that the position signal was
//!   continuous, but the velocity signal contained small steps").
//! * [`VaryingTcFilter`]: Tc(t) varying continuously along the commanded path, integrated numerically;
//!   it has no velocity steps, so the §6.1 approximation can be measured against it.
//!
//! The on-line filter for a robot, fed with samples of the future command, is in [`crate::preview`].
#![allow(non_snake_case)]

use crate::command::{piece_near, Command, Piece};
use crate::error::{Error, Result};
use crate::signal::Derivs;

fn check_Tc(Tc: f64, what: &str) -> Result<()> {
    if Tc.is_finite() && Tc > 0.0 {
        Ok(())
    } else {
        Err(Error::Command {
            reason: format!("{what}: time constant Tc = {Tc} s must be finite and > 0"),
        })
    }
}

/// K exp((t - t_ref)/Tc) and its first three derivatives: the homogeneous solution of Tc q̇ = q.
fn homogeneous(K: f64, t: f64, t_ref: f64, Tc: f64) -> Derivs {
    if K == 0.0 {
        return Derivs::default();
    }
    let e = K * ((t - t_ref) / Tc).exp();
    Derivs {
        q: e,
        qd: e / Tc,
        qdd: e / (Tc * Tc),
        qddd: e / (Tc * Tc * Tc),
    }
}

/// I_j(u) = (1/Tc) ∫_0^u s^j e^{-s/Tc} ds = Tc^j j! γ(j+1, u/Tc) (γ the regularised lower incomplete gamma
/// function), by its power series where u/Tc < j + 1 (no cancellation when the interval is short) and by
/// the complement 1 - e^{-x} Σ_{i≤j} x^i/i! otherwise (then γ ≥ ~1/2, so at most a digit is lost).
/// u = ∞ gives Tc^j j!. `decay` is e^{-u/Tc}, computed once by the caller for every j. For j = 0,
/// I_0 = 1 - e^{-x} = -expm1(-x), exact to rounding at any x.
fn kernel_moment(j: usize, u: f64, Tc: f64, inv_Tc: f64, decay: f64) -> f64 {
    let x = u * inv_Tc;
    let jf = j as f64;
    if x.is_infinite() {
        return (1..=j).fold(1.0, |acc, i| acc * Tc * i as f64);
    }
    if j == 0 {
        return -(-x).exp_m1();
    }
    if x < jf + 1.0 {
        // e^{-x} u^{j+1}/(Tc (j+1)) Σ_i x^i / ((j+2)(j+3)...(j+1+i)); terms shrink at least geometrically
        // with ratio x/(j+2) < 1.
        let mut term = 1.0;
        let mut sum = 1.0;
        let mut l = jf + 2.0;
        for _ in 0..400 {
            term *= x / l;
            sum += term;
            if term < f64::EPSILON * sum {
                break;
            }
            l += 1.0;
        }
        decay * u.powi(j as i32 + 1) / (Tc * (jf + 1.0)) * sum
    } else {
        let mut term = 1.0;
        let mut partial = 1.0;
        for i in 1..=j {
            term *= x / i as f64;
            partial += term;
        }
        let gamma = 1.0 - decay * partial;
        (1..=j).fold(gamma, |acc, i| acc * Tc * i as f64)
    }
}

/// The filtered signal on one piece of the command.
#[derive(Debug, Clone, PartialEq)]
struct FilterPiece {
    /// The command on this piece (starting at t_k = `piece.t`).
    piece: Piece,
    /// Start t_k of the piece (s).
    t: f64,
    /// End t_{k+1} of the piece (s) (+∞ for the last).
    t_next: f64,
    /// Particular solution for the sinusoid: Ps sin(ωτ + φ) + Pc cos(ωτ + φ).
    Ps: f64,
    /// See `Ps`.
    Pc: f64,
    /// q_f(t_next) from the later piece (unused for the last piece).
    q_next: f64,
    /// The sinusoid's particular solution at the piece's end (0 on the last piece).
    end_particular: f64,
}

impl FilterPiece {
    /// sin and cos of the sinusoid's phase ωτ + φ at local time τ ((0, 1) without a sinusoid): computed
    /// once per evaluation for both the command and the filtered command.
    fn phase(&self, tau: f64) -> (f64, f64) {
        if self.piece.A == 0.0 {
            return (0.0, 1.0);
        }
        (self.piece.omega * tau + self.piece.phi).sin_cos()
    }

    /// The command on this piece at local time τ, given [`FilterPiece::phase`] there.
    fn command(&self, tau: f64, phase: (f64, f64)) -> Derivs {
        self.piece.eval_local_with(tau, phase)
    }

    /// The sinusoid's bounded particular solution, given the phase's sine and cosine.
    fn sine_particular(&self, (s, c): (f64, f64)) -> f64 {
        if self.Ps == 0.0 && self.Pc == 0.0 {
            return 0.0;
        }
        self.Ps * s + self.Pc * c
    }

    /// q_f at local time τ (see [`ExactFilter`]), given [`FilterPiece::phase`] there.
    fn value(&self, tau: f64, Tc: f64, inv_Tc: f64, phase: (f64, f64)) -> f64 {
        let u = self.t_next - self.t - tau; // time left on the piece (∞ on the last)
        let c = &self.piece.coefficients;
        let n = c.len();
        // e^{-u/Tc}: 0 on the last piece
        let decay = (-u * inv_Tc).exp();
        // Polynomial part: Σ_j a_j I_j(u), a_j = p^(j)(τ)/j! = Σ_{m} C(m+j, j) c_{m+j} τ^m by Horner.
        let mut poly = 0.0;
        for j in 0..n {
            let top = n - 1 - j; // highest m
            let mut binom = (1..=top).fold(1.0, |b, m| b * (m + j) as f64 / m as f64); // C(top+j, j)
            let mut a = 0.0;
            for m in (0..=top).rev() {
                a = a * tau + binom * c[m + j];
                if m > 0 {
                    binom *= m as f64 / (m + j) as f64;
                }
            }
            if a != 0.0 {
                poly += a * kernel_moment(j, u, Tc, inv_Tc, decay);
            }
        }
        if u.is_infinite() {
            return poly + self.sine_particular(phase);
        }
        poly + self.sine_particular(phase) - decay * self.end_particular + decay * self.q_next
    }
}

/// The acausal filter with a constant Tc, in closed form (§4.3, §5.1).
///
/// On a piece [t_k, t_{k+1}) of the command, q_c = p(τ) + A sin(ωτ + φ), and
///
/// q_f(t) = (1/Tc) ∫_t^{t_{k+1}} e^{-(s-t)/Tc} q_c(s) ds + e^{-(t_{k+1}-t)/Tc} q_f(t_{k+1}),
///
/// q_f(t_{k+1}) coming from the later piece in one backward pass at construction. For the polynomial the
/// integral is Σ_j (p^(j)(τ)/j!) Tc^j j! γ(j+1, (t_{k+1}-t)/Tc) (regularised incomplete gamma); on the last,
/// unbounded piece this is the bounded particular solution Σ_k Tc^k p^(k)(τ). (Writing every piece as
/// that particular solution plus K e^{(t - t_{k+1})/Tc} is the same function, but for a fast quintic
/// smooth step the particular solution is ~Tc⁵ 5! c_5 ≈ 10⁴ times the step and cancels against K, losing
/// four digits; the incomplete-gamma form has no such cancellation.) For the sinusoid the particular
/// solution is A/(1 + ω²Tc²) [sin(ωτ + φ) + ωTc cos(ωτ + φ)]: amplitude A/√(1 + ω²Tc²), phase lead
/// atan(ωTc). Before the first piece q_f = q_c(initial) + K e^{(t - t_0)/Tc}, the rising exponential of
/// "leaning in anticipation".
#[derive(Debug, Clone, PartialEq)]
pub struct ExactFilter {
    Tc: f64,
    /// 1/Tc (1/s).
    inv_Tc: f64,
    initial: f64,
    /// Coefficient of exp((t - t_0)/Tc) before the first piece.
    K0: f64,
    pieces: Vec<FilterPiece>,
    /// The piece of the last evaluation: a simulation or a control loop evaluates at times close
    /// together, so the piece of the next is this one or the next (checked, else a binary search).
    hint: PieceHint,
}

/// The index of a piece, remembered between evaluations of an [`ExactFilter`] (which stay `&self`
/// and give the same values whatever it holds); not part of the filter's value, so every hint
/// compares equal, and a clone starts from the original's.
#[derive(Debug, Default)]
struct PieceHint(std::sync::atomic::AtomicUsize);

impl PieceHint {
    fn get(&self) -> usize {
        self.0.load(std::sync::atomic::Ordering::Relaxed)
    }
    fn set(&self, k: usize) {
        self.0.store(k, std::sync::atomic::Ordering::Relaxed)
    }
}

impl Clone for PieceHint {
    fn clone(&self) -> Self {
        PieceHint(self.get().into())
    }
}

impl PartialEq for PieceHint {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl ExactFilter {
    /// The filter of `command` with time constant `Tc` (s) (the natural time constant of the balance
    /// model, Eqs. 17, 19 and 20; 0.319275 s for the flywheel on a stick at q1 = 0, §5).
    ///
    /// Errors: `Tc` not finite and positive.
    pub fn new(command: &Command, Tc: f64) -> Result<Self> {
        check_Tc(Tc, "acausal filter")?;
        let src = command.pieces();
        let mut pieces: Vec<FilterPiece> = Vec::with_capacity(src.len());
        for (k, p) in src.iter().enumerate() {
            let wT = p.omega * Tc;
            let g = p.A / (1.0 + wT * wT);
            let mut fp = FilterPiece {
                piece: p.clone(),
                t: p.t,
                t_next: src.get(k + 1).map_or(f64::INFINITY, |n| n.t),
                Ps: g,
                Pc: g * wT,
                q_next: 0.0,
                end_particular: 0.0,
            };
            if fp.t_next.is_finite() {
                fp.end_particular = fp.sine_particular(fp.phase(fp.t_next - fp.t));
            }
            pieces.push(fp);
        }
        let inv_Tc = 1.0 / Tc;
        // Backward pass: q_f at the start of piece k+1 is q_next of piece k.
        let mut q_start = None::<f64>;
        for fp in pieces.iter_mut().rev() {
            if let Some(q) = q_start {
                fp.q_next = q;
            }
            q_start = Some(fp.value(0.0, Tc, inv_Tc, fp.phase(0.0)));
        }
        let K0 = q_start.map_or(0.0, |q0| q0 - command.initial());
        Ok(ExactFilter {
            Tc,
            inv_Tc,
            initial: command.initial(),
            K0,
            pieces,
            hint: PieceHint::default(),
        })
    }

    /// The time constant Tc (s).
    pub fn Tc(&self) -> f64 {
        self.Tc
    }

    /// q_f(t) (unit).
    pub fn value(&self, t: f64) -> f64 {
        self.eval(t).q
    }

    /// q_f and its first three derivatives at `t` (s). The derivatives come from the filter's ODE,
    /// q̇_f = (q_f - q_c)/Tc, q̈_f = (q̇_f - q̇_c)/Tc, q⃛_f = (q̈_f - q̈_c)/Tc (q_c's derivatives without the
    /// Dirac deltas of steps, see [`Command::eval`]): no numerical differentiation, and the rounding error
    /// grows only by 1/Tc per order. Right-continuous at breakpoints (q_f is continuous; q̇_f steps where
    /// q_c steps). No allocation.
    pub fn eval(&self, t: f64) -> Derivs {
        if t.is_nan() {
            return Derivs::NAN;
        }
        match self.piece_at(t) {
            None => {
                let t0 = self.pieces.first().map_or(0.0, |p| p.t);
                Derivs::constant(self.initial).plus(homogeneous(self.K0, t, t0, self.Tc))
            }
            Some(k) => {
                let p = &self.pieces[k];
                let tau = t - p.t;
                let phase = p.phase(tau);
                let q = p.value(tau, self.Tc, self.inv_Tc, phase);
                let qc = p.command(tau, phase);
                let qd = (q - qc.q) * self.inv_Tc;
                let qdd = (qd - qc.qd) * self.inv_Tc;
                let qddd = (qdd - qc.qdd) * self.inv_Tc;
                Derivs { q, qd, qdd, qddd }
            }
        }
    }

    /// The last piece starting at or before `t` (`None` before the first): the hint's piece or the
    /// next where `t` falls in them, else by binary search.
    fn piece_at(&self, t: f64) -> Option<usize> {
        let k = piece_near(&self.pieces, |p| p.t, self.hint.get(), t);
        if let Some(k) = k {
            self.hint.set(k);
        }
        k
    }
}

/// Tc switches to `Tc` at time `at`: one entry of a piecewise-constant time constant for
/// [`StitchedFilter`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TcSwitch {
    /// Time from which `Tc` applies (s).
    pub at: f64,
    /// Time constant from `at` on (s).
    pub Tc: f64,
}

/// The acausal filter with a piecewise-constant Tc: on each interval the exact constant-Tc filter plus a
/// homogeneous term c exp((t - t_switch)/Tc) chosen so that q_f is continuous at each switch. It solves
/// Tc(t) q̇_f = q_f - q_c exactly for that piecewise-constant Tc(t), so q̇_f = (q_f - q_c)/Tc steps by
/// (q_f - q_c)(1/Tc_after - 1/Tc_before) at each switch: the "small steps" in velocity of §6.1.
#[derive(Debug, Clone, PartialEq)]
pub struct StitchedFilter {
    /// Region j: Tc_j on [start_j, start_{j+1}); start_0 = -∞.
    starts: Vec<f64>,
    filters: Vec<ExactFilter>,
    /// Coefficient of exp((t - start_{j+1})/Tc_j) in region j (0 in the last).
    c: Vec<f64>,
}

impl StitchedFilter {
    /// `Tc_initial` (s) before the first switch, then each switch in turn.
    ///
    /// Errors: a non-positive or non-finite Tc, or switch times not finite and strictly increasing.
    pub fn new(command: &Command, Tc_initial: f64, switches: &[TcSwitch]) -> Result<Self> {
        let mut starts = vec![f64::NEG_INFINITY];
        let mut filters = vec![ExactFilter::new(command, Tc_initial)?];
        for (i, s) in switches.iter().enumerate() {
            let last = *starts.last().unwrap_or(&f64::NEG_INFINITY);
            if !s.at.is_finite() || s.at <= last {
                return Err(Error::Command {
                    reason: format!(
                        "Tc switch {i} at t = {} s: times must be finite and increasing",
                        s.at
                    ),
                });
            }
            check_Tc(s.Tc, &format!("Tc switch {i} at t = {} s", s.at))?;
            starts.push(s.at);
            filters.push(ExactFilter::new(command, s.Tc)?);
        }
        let n = filters.len();
        let mut c = vec![0.0; n];
        for j in (0..n - 1).rev() {
            let s_next = starts[j + 1];
            let s_after = starts.get(j + 2).copied().unwrap_or(f64::INFINITY);
            let f_next = &filters[j + 1];
            let q_next =
                f_next.value(s_next) + homogeneous(c[j + 1], s_next, s_after, f_next.Tc()).q;
            c[j] = q_next - filters[j].value(s_next);
        }
        Ok(StitchedFilter { starts, filters, c })
    }

    /// q_f and its first three derivatives at `t` (s) (right-continuous at switches).
    pub fn eval(&self, t: f64) -> Derivs {
        if t.is_nan() {
            return Derivs::NAN;
        }
        let j = self.starts.partition_point(|&s| s <= t).saturating_sub(1);
        let f = &self.filters[j];
        let s_next = self.starts.get(j + 1).copied().unwrap_or(f64::INFINITY);
        f.eval(t).plus(homogeneous(self.c[j], t, s_next, f.Tc()))
    }

    /// q_f(t) (unit).
    pub fn value(&self, t: f64) -> f64 {
        self.eval(t).q
    }
}

/// A ramp and the natural time constants at its two ends, for [`stitched`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RampTc {
    /// Time the ramp starts (s).
    pub t_start: f64,
    /// Time the ramp ends (s).
    pub t_end: f64,
    /// Tc in the configuration at the start of the ramp (s).
    pub Tc_start: f64,
    /// Tc in the configuration at the end of the ramp (s).
    pub Tc_end: f64,
}

/// The paper's §6.1 treatment of a ramp, as we reconstruct it: the filter uses `Tc_start` up to the
/// ramp's midpoint and `Tc_end` after it (so the exponential anticipating the ramp's start has the start
/// configuration's time constant and the one anticipating its end has the end's), stitched so that q_f
/// is continuous; q̇_f steps at the midpoint. The paper does not say where it stitched; the midpoint is
/// our choice. Compare with [`VaryingTcFilter`] to measure the approximation.
pub fn stitched(command: &Command, ramp: RampTc) -> Result<StitchedFilter> {
    if !(ramp.t_start.is_finite() && ramp.t_end.is_finite() && ramp.t_start <= ramp.t_end) {
        return Err(Error::Command {
            reason: format!(
                "ramp for stitching: need finite t_start <= t_end, got {} and {} s",
                ramp.t_start, ramp.t_end
            ),
        });
    }
    let mid = 0.5 * (ramp.t_start + ramp.t_end);
    StitchedFilter::new(
        command,
        ramp.Tc_start,
        &[TcSwitch {
            at: mid,
            Tc: ramp.Tc_end,
        }],
    )
}

/// The time grid of a [`VaryingTcFilter`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GridSettings {
    /// Start of the grid (s); before it Tc is taken as constant at Tc(t_start).
    pub t_start: f64,
    /// End of the grid (s), where the backward integration starts; after it Tc is taken as constant at
    /// Tc(t_end), and the filter is the exact constant-Tc one.
    pub t_end: f64,
    /// Largest integration step (s). Steps are shortened so that every breakpoint of the command is a grid
    /// node. 1 ms gives ~1e-12 accuracy for Tc ≈ 0.3 s and 1 Hz commands (RK4 and Hermite errors ∝ dt⁴).
    pub dt: f64,
}

impl Default for GridSettings {
    fn default() -> Self {
        GridSettings {
            t_start: -2.0,
            t_end: 20.0,
            dt: 1e-3,
        }
    }
}

/// Largest number of grid nodes a [`VaryingTcFilter`] may allocate (4 floats each).
pub const MAX_GRID_NODES: usize = 20_000_000;

/// Central-difference step for Ṫc (s): about eps^(1/3) × 1 s, balancing truncation and rounding.
const DT_TCD: f64 = 6e-6;
/// Second-difference step for T̈c (s): about eps^(1/4) × 1 s.
const DT_TCDD: f64 = 1.2e-4;

/// The acausal filter with a time constant Tc(t) that varies along the commanded path:
///
/// Tc(t) q̇_f = q_f - q_c,
///
/// integrated backwards in time from `t_end` (where q_f starts from the exact constant-Tc solution with
/// Tc(t_end), i.e. Tc is assumed constant beyond the grid) by classical RK4 on a grid whose nodes include
/// every breakpoint of the command, so each step sees a smooth q_c. Between nodes q_f is the cubic Hermite
/// interpolant of the node values and slopes (error ≤ h⁴/384 max|q_f⁗|).
///
/// The caller evaluates Tc from the commanded configuration: `Tc(t)` = Tc(q(q_c(t))), Eqs. 17, 19 and 20, at the
/// configuration the robot is commanded to be in at t. The paper used a constant Tc (§5.1), or the values
/// at the two ends of a ramp stitched together (§6.1, [`stitched`]), which leaves steps in q̇_f; this
/// filter has none where Tc(t) is continuous.
///
/// Derivatives come from the ODE rather than from differentiating the interpolant:
/// q̇_f = (q_f - q_c)/Tc, q̈_f = (q̇_f - q̇_c - Ṫc q̇_f)/Tc and
/// q⃛_f = (q̈_f - q̈_c - 2Ṫc q̈_f - T̈c q̇_f)/Tc, with Ṫc and T̈c by differences of the closure (steps 6 µs
/// and 120 µs; a non-smooth Tc(t) gives a correspondingly rough q̈_f), one-sided near a breakpoint of the
/// command so that the values at a breakpoint are the right limits.
pub struct VaryingTcFilter<F> {
    command: Command,
    Tc: F,
    t: Vec<f64>,
    q: Vec<f64>,
    /// q̇_f at node i from the right (using q_c on [t_i, t_{i+1})).
    qd_plus: Vec<f64>,
    /// q̇_f at node i from the left (using q_c on [t_{i-1}, t_i)).
    qd_minus: Vec<f64>,
    head: ExactFilter,
    head_c: f64,
    tail: ExactFilter,
}

impl<F> std::fmt::Debug for VaryingTcFilter<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VaryingTcFilter")
            .field("t_start", &self.t.first())
            .field("t_end", &self.t.last())
            .field("nodes", &self.t.len())
            .finish_non_exhaustive()
    }
}

impl<F: Fn(f64) -> f64> VaryingTcFilter<F> {
    /// Integrates the filter of `command` with time constant `Tc(t)` (s) over `grid`.
    ///
    /// Errors: a bad grid (non-finite, t_start ≥ t_end, dt ≤ 0, more than [`MAX_GRID_NODES`] nodes) or a
    /// `Tc(t)` that is not finite and positive at some time the integrator needs (the message names it).
    pub fn new(command: &Command, Tc: F, grid: GridSettings) -> Result<Self> {
        let GridSettings { t_start, t_end, dt } = grid;
        if !(t_start.is_finite() && t_end.is_finite() && t_start < t_end) {
            return Err(Error::Command {
                reason: format!(
                    "filter grid: need finite t_start < t_end, got {t_start} and {t_end} s"
                ),
            });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::Command {
                reason: format!("filter grid: step dt = {dt} s must be finite and > 0"),
            });
        }
        let inner: Vec<f64> = command
            .breakpoints()
            .filter(|&b| b > t_start && b < t_end)
            .collect();
        let estimate = (t_end - t_start) / dt + inner.len() as f64 + 2.0;
        if estimate > MAX_GRID_NODES as f64 {
            return Err(Error::Command {
                reason: format!("filter grid: {estimate:.0} nodes exceed the limit of {MAX_GRID_NODES}; use a larger dt"),
            });
        }
        let Tc_at = |t: f64| -> Result<f64> {
            let v = Tc(t);
            check_Tc(v, &format!("varying-Tc filter at t = {t} s"))?;
            Ok(v)
        };
        // Grid: each interval between consecutive breakpoints split into equal steps ≤ dt.
        let mut ts = Vec::with_capacity(estimate as usize + 1);
        ts.push(t_start);
        let mut a = t_start;
        for b in inner.iter().copied().chain(std::iter::once(t_end)) {
            let n = ((b - a) / dt).ceil().max(1.0) as usize;
            let h = (b - a) / n as f64;
            for i in 1..n {
                ts.push(a + i as f64 * h);
            }
            ts.push(b);
            a = b;
        }
        let m = ts.len();
        let Tc_end = Tc_at(t_end)?;
        let tail = ExactFilter::new(command, Tc_end)?;
        let mut q = vec![0.0; m];
        let mut qd_plus = vec![0.0; m];
        let mut qd_minus = vec![0.0; m];
        q[m - 1] = tail.value(t_end);
        let tail_d = tail.eval(t_end);
        qd_plus[m - 1] = tail_d.qd;
        for i in (0..m - 1).rev() {
            let (t0, t1) = (ts[i], ts[i + 1]);
            let k = command.piece_index(0.5 * (t0 + t1));
            let f = |t: f64, y: f64| -> Result<f64> {
                Ok((y - command.eval_piece(k, t).q) / Tc_at(t)?)
            };
            let h = t0 - t1; // negative: backwards in time
            let y1 = q[i + 1];
            let k1 = f(t1, y1)?;
            let k2 = f(t1 + 0.5 * h, y1 + 0.5 * h * k1)?;
            let k3 = f(t1 + 0.5 * h, y1 + 0.5 * h * k2)?;
            let k4 = f(t0, y1 + h * k3)?;
            let y0 = y1 + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            qd_minus[i + 1] = k1;
            q[i] = y0;
            qd_plus[i] = f(t0, y0)?;
        }
        let Tc_start = Tc_at(t_start)?;
        let head = ExactFilter::new(command, Tc_start)?;
        qd_minus[0] = (q[0] - command.left_limit(t_start).q) / Tc_start;
        let head_c = q[0] - head.value(t_start);
        Ok(VaryingTcFilter {
            command: command.clone(),
            Tc,
            t: ts,
            q,
            qd_plus,
            qd_minus,
            head,
            head_c,
            tail,
        })
    }

    /// Ṫc(t) and T̈c(t) by differences of the closure, taken inside the command's piece at `t`: central
    /// where the stencil fits, one-sided (second order) where it would cross a breakpoint. At a
    /// breakpoint they are the right limits, like everything else the filter returns: a ramp that starts
    /// at t moves the commanded configuration, and so Tc, from t on.
    fn Tc_derivs(&self, t: f64, T: f64) -> (f64, f64) {
        let Tc = &self.Tc;
        let k = self.command.piece_index(t);
        let pieces = self.command.pieces();
        let start = k.map_or(f64::NEG_INFINITY, |k| pieces[k].t);
        let end = pieces
            .get(k.map_or(0, |k| k + 1))
            .map_or(f64::INFINITY, |p| p.t);
        let (h1, h2) = (DT_TCD, DT_TCDD);
        if t - h2 >= start && t + h2 < end {
            let d1 = (Tc(t + h1) - Tc(t - h1)) / (2.0 * h1);
            let d2 = (Tc(t + h2) - 2.0 * T + Tc(t - h2)) / (h2 * h2);
            (d1, d2)
        } else if t - h2 < start {
            // forward: the piece starts within a stencil's width before t (or at t)
            let d1 = (-3.0 * T + 4.0 * Tc(t + h1) - Tc(t + 2.0 * h1)) / (2.0 * h1);
            let d2 = (2.0 * T - 5.0 * Tc(t + h2) + 4.0 * Tc(t + 2.0 * h2) - Tc(t + 3.0 * h2))
                / (h2 * h2);
            (d1, d2)
        } else {
            // backward: the next breakpoint is within a stencil's width after t
            let d1 = (3.0 * T - 4.0 * Tc(t - h1) + Tc(t - 2.0 * h1)) / (2.0 * h1);
            let d2 = (2.0 * T - 5.0 * Tc(t - h2) + 4.0 * Tc(t - 2.0 * h2) - Tc(t - 3.0 * h2))
                / (h2 * h2);
            (d1, d2)
        }
    }

    /// The grid nodes (s).
    pub fn nodes(&self) -> &[f64] {
        &self.t
    }

    /// q_f(t) (unit).
    pub fn value(&self, t: f64) -> f64 {
        self.eval(t).q
    }

    /// q_f and its first three derivatives at `t` (s) (see the type's documentation for how the
    /// derivatives are obtained). Before the grid, Tc = Tc(t_start) is used; after it, Tc(t_end).
    pub fn eval(&self, t: f64) -> Derivs {
        let (t_start, t_end) = (self.t[0], self.t[self.t.len() - 1]);
        if t.is_nan() {
            return Derivs::NAN;
        }
        if t > t_end {
            return self.tail.eval(t);
        }
        if t < t_start {
            return self
                .head
                .eval(t)
                .plus(homogeneous(self.head_c, t, t_start, self.head.Tc()));
        }
        let i = self
            .t
            .partition_point(|&x| x <= t)
            .saturating_sub(1)
            .min(self.t.len() - 2);
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let h = t1 - t0;
        let s = (t - t0) / h;
        let (s2, s3) = (s * s, s * s * s);
        let q = (2.0 * s3 - 3.0 * s2 + 1.0) * self.q[i]
            + (s3 - 2.0 * s2 + s) * h * self.qd_plus[i]
            + (-2.0 * s3 + 3.0 * s2) * self.q[i + 1]
            + (s3 - s2) * h * self.qd_minus[i + 1];
        let qc = self.command.eval(t);
        let T = (self.Tc)(t);
        let (Tcd, Tcdd) = self.Tc_derivs(t, T);
        let qd = (q - qc.q) / T;
        let qdd = (qd - qc.qd - Tcd * qd) / T;
        let qddd = (qdd - qc.qdd - 2.0 * Tcd * qdd - Tcdd * qd) / T;
        Derivs { q, qd, qdd, qddd }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::command::{fig5_like, Piece};

    /// Tc of the flywheel on a stick at q1 = 0 (§5, ERRATA.md).
    const TC: f64 = 0.319275;

    /// q_f by Simpson's rule on the definition (1/Tc) ∫_t^{t+40Tc} e^{-(s-t)/Tc} q_c(s) ds, split at the
    /// command's breakpoints (so each panel sees a smooth integrand). The truncated tail e^{-40} ~ 4e-18.
    fn quadrature(c: &Command, Tc: f64, t: f64) -> f64 {
        let end = t + 40.0 * Tc;
        let mut cuts: Vec<f64> = c.breakpoints().filter(|&b| b > t && b < end).collect();
        cuts.insert(0, t);
        cuts.push(end);
        let mut sum = 0.0;
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            // At least 2000 panels per smooth interval, so a 20 ms smooth step gets h = 1e-5 s.
            let n = 2 * ((b - a) / 2e-4).ceil().max(1000.0) as usize;
            let h = (b - a) / n as f64;
            let k = c.piece_index(0.5 * (a + b));
            let g = |s: f64| (-(s - t) / Tc).exp() * c.eval_piece(k, s).q / Tc;
            let mut acc = g(a) + g(b);
            for i in 1..n {
                acc += g(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
            }
            sum += acc * h / 3.0;
        }
        sum
    }

    #[test]
    fn constant_is_unchanged() {
        let f = ExactFilter::new(&Command::constant(0.7), TC).unwrap();
        assert_eq!(f.eval(-3.0), Derivs::constant(0.7));
        let c = Command::builder(0.7)
            .hold(1.0)
            .ramp(2.0, 0.0, 1.0)
            .build()
            .unwrap();
        let f = ExactFilter::new(&c, TC).unwrap();
        assert_eq!(f.eval(2.5), Derivs::constant(0.7));
    }

    #[test]
    fn ramp_leads_by_Tc() {
        // Unbounded ramp a·t from t = 0: q_f = a (t + Tc) on the ramp, a Tc e^{t/Tc} before it.
        let a = 2.0;
        let c = Command::from_pieces(0.0, vec![Piece::polynomial(0.0, vec![0.0, a])]).unwrap();
        let f = ExactFilter::new(&c, TC).unwrap();
        // Tolerances: a few ulps of values of order 10.
        for &t in &[0.0, 0.3, 1.0, 5.0] {
            assert!((f.value(t) - a * (t + TC)).abs() < 1e-14, "t = {t}");
            assert!((f.eval(t).qd - a).abs() < 1e-14);
        }
        for &t in &[-0.1, -1.0] {
            assert!(
                (f.value(t) - a * TC * (t / TC).exp()).abs() < 1e-15,
                "t = {t}"
            );
        }
    }

    #[test]
    fn step_is_led_by_a_rising_exponential() {
        let (ts, h) = (1.5, 0.8);
        let c = Command::builder(0.0).step(ts, h).build().unwrap();
        let f = ExactFilter::new(&c, TC).unwrap();
        for &t in &[-1.0, 0.5, 1.4, 1.5 - 1e-9] {
            let want = h * ((t - ts) / TC).exp();
            assert!((f.value(t) - want).abs() < 1e-15, "t = {t}");
            assert!((f.eval(t).qd - want / TC).abs() < 1e-14);
        }
        assert_eq!(f.eval(ts), Derivs::constant(h));
        assert_eq!(f.value(3.0), h);
    }

    #[test]
    fn sine_gain_and_phase_lead() {
        // Unbounded sine A sin(ωt) from t = 0: for t ≥ 0, q_f = A/√(1+ω²Tc²) sin(ωt + atan(ωTc)).
        let (A, w) = (0.6, std::f64::consts::TAU * 1.0);
        let p = Piece {
            t: 0.0,
            coefficients: vec![0.0],
            A,
            omega: w,
            phi: 0.0,
        };
        let c = Command::from_pieces(0.0, vec![p]).unwrap();
        let f = ExactFilter::new(&c, TC).unwrap();
        let gain = 1.0 / (1.0 + (w * TC).powi(2)).sqrt();
        let lead = (w * TC).atan();
        // Tolerance: ulps of sin/cos of arguments up to ~60 rad.
        for i in 0..100 {
            let t = 0.097 * i as f64;
            assert!(
                (f.value(t) - A * gain * (w * t + lead).sin()).abs() < 1e-13,
                "t = {t}"
            );
        }
        assert!((gain - 0.44613).abs() < 1e-5 && (lead - 1.10836).abs() < 1e-5);
        // ωTc = 2.006 at 1 Hz
    }

    #[test]
    fn closed_form_matches_the_integral_definition() {
        let c = fig5_like();
        let f = ExactFilter::new(&c, TC).unwrap();
        // Simpson with h <= 1e-4 s: error h⁴/180 max|g⁗| ~ 1e-18·(1/Tc⁴ + ω⁴) ~ 1e-15 per unit length;
        // summation rounding over ~1e5 terms ~ 1e-12. Tolerance 1e-10.
        for &t in &[-1.0, 0.9, 1.0, 2.2, 3.1, 4.5, 5.9, 6.5, 7.3, 8.9, 10.0] {
            let e = (f.value(t) - quadrature(&c, TC, t)).abs();
            assert!(e < 1e-10, "t = {t}: error {e}");
        }
    }

    #[test]
    fn fast_smooth_step_is_well_conditioned() {
        // A 20 ms quintic smooth step (the §5.2 fast ramp of 20 rad/s, C² version): the particular solution
        // alone would be ~Tc⁵·5!·c_5 ≈ 4e8 times larger than the step. Against quadrature (error ~1e-12,
        // see above) the closed form must hold to 1e-12, and q_f must stay within [0, Δ] (monotone q_c).
        let c = Command::builder(0.0)
            .smooth_step(1.0, 0.4, 0.02)
            .build()
            .unwrap();
        let f = ExactFilter::new(&c, TC).unwrap();
        for i in 0..=20 {
            let t = 0.99 + 0.0015 * i as f64;
            let (q, r) = (f.value(t), quadrature(&c, TC, t));
            assert!((q - r).abs() < 1e-12, "t = {t}: {q} vs {r}");
            assert!((0.0..=0.4).contains(&q));
        }
    }

    #[test]
    fn derivatives_satisfy_the_ode_and_finite_differences() {
        let c = Command::builder(0.1)
            .smooth_step(0.5, 0.6, 0.2)
            .polynomial(1.0, &[0.6, 1.0, -2.0, 0.5], 1.0)
            .sine(2.5, 1.3, 0.4, 1.7)
            .ramp(4.5, -1.0, 0.3)
            .build()
            .unwrap();
        let f = ExactFilter::new(&c, TC).unwrap();
        let h = 1e-5;
        let mut t = -1.0;
        while t < 6.0 {
            let d = f.eval(t);
            let qc = c.eval(t);
            // ODE identities. Rounding: q_f on the smooth step is a polynomial whose monomial terms reach
            // ~Σ|d_i|τ^i ~ 1e2 (c_5 = 6Δ/d⁵ ≈ 9e3 times Tc⁵5! ≈ 0.4), so q_f carries ~1e2·ε ≈ 2e-14 of
            // rounding, amplified by 1/Tc per derivative order: tolerances 1e-12, 1e-11, 1e-10 (absolute,
            // plus relative to the derivative's own size).
            let e1 = (d.qd - (d.q - qc.q) / TC).abs();
            let e2 = (d.qdd - (d.qd - qc.qd) / TC).abs();
            let e3 = (d.qddd - (d.qdd - qc.qdd) / TC).abs();
            assert!(e1 < 1e-12 * (1.0 + d.qd.abs()), "qd at {t}: {e1:e}");
            assert!(e2 < 1e-11 * (1.0 + d.qdd.abs()), "qdd at {t}: {e2:e}");
            assert!(e3 < 1e-10 * (1.0 + d.qddd.abs()), "qddd at {t}: {e3:e}");
            // Central differences of q_f (h = 1e-5, away from breakpoints): truncation h²/6 |q_f⁽³⁾| ~ 1e-9,
            // rounding eps/h ~ 2e-11.
            if c.breakpoints().all(|b| (b - t).abs() > 2.0 * h) {
                let fd = (f.value(t + h) - f.value(t - h)) / (2.0 * h);
                assert!((d.qd - fd).abs() < 1e-7, "fd qd at {t}: {} vs {fd}", d.qd);
            }
            t += 0.0137;
        }
        // q_f is continuous at every breakpoint, including the steps of fig5_like.
        let c = fig5_like();
        let f = ExactFilter::new(&c, TC).unwrap();
        for b in c.breakpoints() {
            let jump = f.value(b) - f.value(b - 1e-12);
            assert!(jump.abs() < 1e-10, "jump {jump} at {b}");
        }
    }

    #[test]
    fn bad_time_constant() {
        let c = fig5_like();
        for Tc in [0.0, -0.3, f64::NAN, f64::INFINITY] {
            assert!(
                matches!(ExactFilter::new(&c, Tc), Err(Error::Command { .. })),
                "Tc = {Tc}"
            );
        }
        assert!(ExactFilter::new(&c, TC).unwrap().eval(f64::NAN).q.is_nan());
    }

    #[test]
    fn varying_filter_with_constant_Tc_matches_exact() {
        let c = fig5_like();
        let exact = ExactFilter::new(&c, TC).unwrap();
        let grid = GridSettings {
            t_start: -2.0,
            t_end: 12.0,
            dt: 1e-3,
        };
        let v = VaryingTcFilter::new(&c, |_| TC, grid).unwrap();
        // RK4: global error ~ (h/Tc)⁴ × |q| ~ 1e-10·O(1)/120; Hermite: h⁴/384 · max|q_f⁗| ≤ 1e-12/384 ·
        // (1/Tc⁴ + (2π)⁴) ~ 1e-11. Tolerance 1e-9 on q_f, over 1/Tc and 1/Tc² more on q̇_f and q̈_f.
        let (mut e0, mut e1, mut e2) = (0.0f64, 0.0f64, 0.0f64);
        let mut t = -3.0;
        while t < 14.0 {
            let (a, b) = (v.eval(t), exact.eval(t));
            e0 = e0.max((a.q - b.q).abs());
            e1 = e1.max((a.qd - b.qd).abs());
            e2 = e2.max((a.qdd - b.qdd).abs());
            t += 0.000_731;
        }
        assert!(
            e0 < 1e-9 && e1 < 4e-9 && e2 < 2e-8,
            "errors {e0:e} {e1:e} {e2:e}"
        );
    }

    #[test]
    fn varying_filter_satisfies_its_ode() {
        let c = Command::builder(0.0)
            .ramp_to(1.0, 1.2, 0.6)
            .sine(2.0, 1.0, 0.5, 1.0)
            .build()
            .unwrap();
        // Tc from the commanded configuration, here a made-up smooth function of q_c.
        let cc = c.clone();
        let Tc = move |t: f64| 0.3 * (1.0 + 0.2 * cc.value(t).sin());
        let v = VaryingTcFilter::new(
            &c,
            &Tc,
            GridSettings {
                t_start: -1.0,
                t_end: 6.0,
                dt: 1e-3,
            },
        )
        .unwrap();
        let h = 1e-5;
        let mut t = -0.9;
        while t < 5.9 {
            if c.breakpoints().all(|b| (b - t).abs() > 2.0 * h) {
                let d = v.eval(t);
                let fd1 = (v.value(t + h) - v.value(t - h)) / (2.0 * h);
                let fd2 = (v.eval(t + h).qd - v.eval(t - h).qd) / (2.0 * h);
                // Hermite-interpolant differences (error ~ h³ q_f⁗ / h) plus h²/6 q_f⁽³⁾: 1e-7 relative.
                assert!(
                    (d.qd - fd1).abs() < 1e-6 * (1.0 + d.qd.abs()),
                    "qd at {t}: {} vs {fd1}",
                    d.qd
                );
                // q̈_f via Ṫc by differences of the closure: error ~1e-9 relative; 1e-5 allows fd2's own.
                assert!(
                    (d.qdd - fd2).abs() < 1e-5 * (1.0 + d.qdd.abs()),
                    "qdd at {t}: {} vs {fd2}",
                    d.qdd
                );
            }
            t += 0.0093;
        }
        // No velocity steps where Tc(t) is continuous (even at the ramp's kinks q̇_f is continuous).
        for &b in &[1.0, 1.6, 2.0, 3.0] {
            assert!(
                (v.eval(b).qd - v.eval(b - 1e-9).qd).abs() < 1e-6,
                "qd step at {b}"
            );
        }
    }

    #[test]
    fn varying_filter_rejects_bad_input() {
        let c = fig5_like();
        let g = |t_start, t_end, dt| GridSettings { t_start, t_end, dt };
        assert!(VaryingTcFilter::new(&c, |_| TC, g(1.0, 0.0, 1e-3)).is_err());
        assert!(VaryingTcFilter::new(&c, |_| TC, g(0.0, 1.0, 0.0)).is_err());
        assert!(VaryingTcFilter::new(&c, |_| TC, g(0.0, f64::INFINITY, 1e-3)).is_err());
        assert!(VaryingTcFilter::new(&c, |_| TC, g(0.0, 1e9, 1e-3)).is_err()); // too many nodes
        let e = VaryingTcFilter::new(&c, |t| if t < 5.0 { TC } else { -1.0 }, g(0.0, 10.0, 1e-3))
            .unwrap_err();
        assert!(e.to_string().contains("t = "), "{e}");
    }

    #[test]
    fn stitched_ramp_against_varying_Tc() {
        // A ramp during which Tc changes from 0.25 s to 0.35 s (linearly in the commanded value).
        let (t0, t1) = (1.0, 2.0);
        let c = Command::builder(0.0)
            .ramp(t0, 1.5, t1 - t0)
            .build()
            .unwrap();
        let (Ta, Tb) = (0.25, 0.35);
        let same = stitched(
            &c,
            RampTc {
                t_start: t0,
                t_end: t1,
                Tc_start: TC,
                Tc_end: TC,
            },
        )
        .unwrap();
        let exact = ExactFilter::new(&c, TC).unwrap();
        for i in 0..60 {
            let t = -0.5 + 0.05 * i as f64;
            assert!(
                (same.value(t) - exact.value(t)).abs() < 1e-14,
                "equal Tc gives the exact filter"
            );
        }
        let s = stitched(
            &c,
            RampTc {
                t_start: t0,
                t_end: t1,
                Tc_start: Ta,
                Tc_end: Tb,
            },
        )
        .unwrap();
        let mid = 0.5 * (t0 + t1);
        let (l, r) = (s.eval(mid - 1e-12), s.eval(mid));
        assert!((l.q - r.q).abs() < 1e-11, "position continuous");
        let gap = r.q - c.value(mid);
        let step = r.qd - l.qd;
        assert!(
            (step - gap * (1.0 / Tb - 1.0 / Ta)).abs() < 1e-9,
            "velocity step {step}"
        );
        assert!(step.abs() > 0.1, "a visible velocity step: {step}");
        let cc = c.clone();
        let Tc = move |t: f64| Ta + (Tb - Ta) * cc.value(t) / 1.5;
        let v = VaryingTcFilter::new(
            &c,
            Tc,
            GridSettings {
                t_start: -1.0,
                t_end: 4.0,
                dt: 1e-3,
            },
        )
        .unwrap();
        let mut dq = 0.0f64;
        for i in 0..500 {
            let t = -0.5 + 0.007 * i as f64;
            dq = dq.max((s.value(t) - v.value(t)).abs());
        }
        // They differ (measured: 0.025 rad here, for a 40% change of Tc), by less than the difference
        // slope × |Tc_end - Tc_start| = 0.15 rad of the two constant-Tc leads a·Tc.
        assert!(
            dq > 1e-3 && dq < 1.5 * (Tb - Ta),
            "max |stitched - varying| = {dq}"
        );
        assert!((v.eval(mid).qd - v.eval(mid - 1e-9).qd).abs() < 1e-6);
    }
}
