//! The acausal filter on line, for a real robot: a preview of the command over a finite horizon.
//!
//! A robot's high-level controller knows the movements it intends to make "in the immediate future"
//! (§4.3). Each control tick it hands the balance controller one new sample of the command, `horizon`
//! seconds ahead; the filter keeps the samples x_k = q_c(t + k dt), k = 0..N (N = ⌈horizon/dt⌉), and
//! outputs q_f(t), q̇_f(t), q̈_f(t) for Eq. 39. The samples are treated as piecewise linear and the command
//! as constant (= x_N) beyond the horizon. Over one sample interval the reverse-time filter is then exact:
//!
//! q_f,k = ρ q_f,k+1 + a x_k + b x_{k+1},   ρ = e^{-dt/Tc},
//! b = Tc(1 - ρ)/dt - ρ,   a = 1 - ρ - b,   q_f,N = x_N,
//!
//! so q_f(t) = Σ_{k<N} ρ^k y_k + ρ^N x_N with y_k = a x_k + b x_{k+1}.
//!
//! Looking ahead by H captures the fraction [`coverage`] = 1 - e^{-H/Tc} of the filter's kernel: "looking
//! ahead by 3Tc is enough to get 95% of the desired effect, and looking ahead by 4Tc gets 98%" (§4.3).
//!
//! # Error against the exact filter
//!
//! The kernel is positive with unit mass, so |q_f,preview - q_f,exact| ≤ the largest interpolation error
//! of the samples, ≤ dt²/8 max|q̈_c| where q_c is smooth (plus dt²|Δq̇_c|/(4Tc) for each kink where q̇_c
//! jumps by Δq̇_c, and ≈ |Δq_c| dt/Tc for each step), plus the truncation
//! e^{-H/Tc} sup_{s≥0} |q_c(t + H + s) - q_c(t + H)|. q̇_f's error is that divided by Tc.
//!
//! # Cost
//!
//! A direct backward pass costs N operations per tick (~13 000 for 4Tc at 10 kHz). Sliding the sum by
//! dividing by ρ each tick is unstable. Instead the segments are grouped in chunks of B ≈ √N:
//! each complete chunk's suffix sums R_k = y_k + ρ R_{k+1} are computed once (a stable backward
//! recursion), the chunks between the current one and the newest are summed into M (recomputed from the
//! chunk totals whenever the current chunk changes, and otherwise only added to), and the newest,
//! incomplete chunk is accumulated forward with tabulated powers of ρ. Then
//!
//! q_f = R_n + ρ^{(c+1)B - n} M + ρ^{c_b B - n} A_b + ρ^N x_N,
//!
//! O(1) per tick, with an O(√N) tick once per chunk (worst case ~3√N operations). Every stored sum has at
//! most N positive-weighted terms and none is ever divided, so rounding error stays below ~N ε max|x|
//! however long the filter runs. All memory is allocated by [`PreviewFilter::new`]; ticks allocate nothing.
#![allow(non_snake_case)]

use crate::clock::SampleClock;
use crate::error::{Error, Result};
use crate::preview_bank::{b_coefficient, forward_derivs, PreviewBank};
pub use crate::preview_bank::{PreviewSettings, MAX_PREVIEW_SAMPLES};
use crate::signal::Derivs;

/// The fraction 1 - e^{-horizon/Tc} of the ideal (infinite-horizon) acausal filter's effect captured by
/// looking ahead `horizon` (s) with time constant `Tc` (s) (§4.3): 95.0% for 3Tc, 98.2% for 4Tc.
pub fn coverage(horizon: f64, Tc: f64) -> f64 {
    -(-horizon / Tc).exp_m1()
}

/// The on-line acausal filter (see the module documentation).
///
/// Usage: `new`, then [`prefill`](Self::prefill) with the command over the first horizon, then each tick
/// [`tick`](Self::tick) with the new far sample q_c(t + dt + N dt) (see
/// [`next_sample_time`](Self::next_sample_time)) and read [`output`](Self::output).
///
/// Non-finite samples propagate into the output until they have left the window (at most N + 2B ticks).
///
/// One filter is a [`PreviewBank`] of one channel: the sums of the module documentation are written
/// once, there, for any number of commands sharing the settings.
#[derive(Debug, Clone)]
pub struct PreviewFilter {
    bank: PreviewBank,
}

impl PreviewFilter {
    /// A filter with all samples zero (call [`prefill`](Self::prefill) next).
    ///
    /// Errors: `dt`, `Tc` or `horizon` not finite and positive, or more than [`MAX_PREVIEW_SAMPLES`].
    pub fn new(settings: PreviewSettings) -> Result<Self> {
        Ok(PreviewFilter {
            bank: PreviewBank::new(settings, 1)?,
        })
    }

    /// Number of sample intervals N in the window (the horizon is N dt).
    pub fn len(&self) -> usize {
        self.bank.len()
    }

    /// Always false: the window has at least one interval.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The horizon actually used, N dt (s).
    pub fn horizon(&self) -> f64 {
        self.bank.horizon()
    }

    /// The sample period dt (s).
    pub fn dt(&self) -> f64 {
        self.bank.dt()
    }

    /// The time constant Tc (s).
    pub fn Tc(&self) -> f64 {
        self.bank.Tc()
    }

    /// ρ = e^{-dt/Tc}, the one-sample decay of the filter.
    pub fn rho(&self) -> f64 {
        self.bank.rho()
    }

    /// The current time t of the output (s).
    pub fn time(&self) -> f64 {
        self.bank.time()
    }

    /// The time whose command value the next [`tick`](Self::tick) needs: t + dt + N dt (s).
    pub fn next_sample_time(&self) -> f64 {
        self.bank.next_sample_time()
    }

    /// Fills the window from the command: x_k = `qc`(t + k dt) for k = -1..=N, and sets the current time
    /// to `t` (s). Evaluates `qc` N + 2 times; allocates nothing.
    pub fn prefill(&mut self, t: f64, mut qc: impl FnMut(f64) -> f64) {
        self.bank.prefill(t, |_, t| qc(t));
    }

    /// Advances time by dt, taking the new far sample `x_far` = q_c(t + dt + N dt) (the value at
    /// [`next_sample_time`](Self::next_sample_time) before the call), and updates the output.
    /// O(1), with an O(√N) tick once every B ticks; no allocation.
    pub fn tick(&mut self, x_far: f64) {
        self.bank.tick(&[x_far]);
    }

    /// q_f, q̇_f, q̈_f (and q⃛_f) at the current time (module documentation), right limits at a breakpoint
    /// of the command. q̇_f = (q_f - x_0)/Tc exactly; q̈_f and q⃛_f use one-sided differences of the current
    /// and later samples for q̇_c and q̈_c, so they carry an extra error
    /// ~dt²/3 max|q⃛_c|/Tc (exact at a ramp's start on a sample; smeared over the next 2 dt by a kink
    /// between samples).
    pub fn output(&self) -> Derivs {
        self.bank.output(0)
    }

    /// The exact backward pass over the window, O(N): the reference the fast sums are checked against.
    pub fn output_direct(&self) -> f64 {
        self.bank.output_direct(0)
    }
}

/// The online filter with a time constant that varies along the previewed path, for a real robot whose Tc
/// changes as it moves (beyond the paper, which used a constant Tc or stitched constant pieces).
///
/// Each preview sample carries, besides q_c(t + k dt), the Tc of the configuration the command reaches
/// there. On each sample interval Tc is taken as constant, the mean of its two ends (a midpoint rule, so
/// the error is second order in dt like the interpolation's), and the exact recursion of
/// [`PreviewFilter`] runs backwards over the whole window each tick:
///
/// q_f,k = ρ_k q_f,k+1 + a_k x_k + b_k x_{k+1},   ρ_k = e^{-dt/T_k},   T_k = (Tc_k + Tc_{k+1})/2.
///
/// The coefficients of a segment are computed once, when its far sample arrives, so a tick costs about
/// 3N flops (N = horizon/dt; ~3000 at 1 kHz with a 1 s horizon, about a microsecond): the chunked sums of
/// [`PreviewFilter`] need one ρ for the whole window. q̇_f = (q_f - q_c)/Tc exactly at the current time,
/// and q̈_f = (q̇_f (1 - Ṫc) - q̇_c)/Tc from differentiating Tc q̇_f = q_f - q_c, with q̇_c and Ṫc by
/// one-sided differences of the current and later samples (right limits at a breakpoint, as in
/// [`PreviewFilter::output`]); q⃛_f is not computed (0). Allocates only in `new`.
#[derive(Debug, Clone)]
pub struct VaryingPreviewFilter {
    dt: f64,
    N: usize,
    /// Ring buffers of length N + 2: sample j of the window (j = 0 is t - dt, 1 is t, N + 1 is t + N dt).
    x: Vec<f64>,
    tc: Vec<f64>,
    /// Coefficients (ρ, a, b) of the segment from window sample j to j + 1, stored at j's ring slot.
    coef: Vec<[f64; 3]>,
    head: usize,
    /// Sample times: tick 0 is the prefill, the current time is tick `ticks` (not a running sum).
    clock: SampleClock,
    /// Ticks since the prefill.
    ticks: usize,
    out: Derivs,
}

impl VaryingPreviewFilter {
    /// A filter ticking every `dt` (s) and looking `horizon` (s) ahead (rounded up to whole samples).
    pub fn new(dt: f64, horizon: f64) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0 && horizon.is_finite() && horizon > 0.0) {
            return Err(Error::Command {
                reason: format!("varying preview filter: dt and horizon must be positive, got dt = {dt} s, horizon = {horizon} s"),
            });
        }
        let N = ((horizon / dt) - 1e-9).ceil().max(1.0) as usize;
        let len = N + 2;
        Ok(VaryingPreviewFilter {
            dt,
            N,
            x: vec![0.0; len],
            tc: vec![1.0; len],
            coef: vec![[0.0; 3]; len],
            head: 0,
            clock: SampleClock::from_period(0.0, dt),
            ticks: 0,
            out: Derivs::default(),
        })
    }

    fn slot(&self, j: usize) -> usize {
        (self.head + j) % self.x.len()
    }

    fn segment(&mut self, j: usize) {
        let (i, k) = (self.slot(j), self.slot(j + 1));
        let T = 0.5 * (self.tc[i] + self.tc[k]);
        let xr = self.dt / T;
        let rho = (-xr).exp();
        let b = b_coefficient(xr);
        self.coef[i] = [rho, 1.0 - rho - b, b];
    }

    fn check_tc(tc: f64, t: f64) -> Result<()> {
        if tc.is_finite() && tc > 0.0 {
            Ok(())
        } else {
            Err(Error::Command { reason: format!("varying preview filter: Tc must be positive and finite, got {tc} s at t = {t} s") })
        }
    }

    /// Fill the window from the command and its Tc at time `t` (s): samples at t + k dt, k = -1..=N.
    pub fn prefill(
        &mut self,
        t: f64,
        mut qc: impl FnMut(f64) -> f64,
        mut tc: impl FnMut(f64) -> f64,
    ) -> Result<()> {
        self.clock = SampleClock::from_period(t, self.dt);
        self.ticks = 0;
        self.head = 0;
        for j in 0..self.x.len() {
            let tj = self.clock.time_signed(j as i64 - 1);
            let v = tc(tj);
            Self::check_tc(v, tj)?;
            self.x[j] = qc(tj);
            self.tc[j] = v;
        }
        for j in 0..self.N + 1 {
            self.segment(j);
        }
        self.update();
        Ok(())
    }

    /// The time of the sample the next [`VaryingPreviewFilter::tick`] takes (s).
    pub fn next_sample_time(&self) -> f64 {
        self.clock.time(self.ticks + self.N + 1)
    }

    /// Advance by dt with the new far sample q_c and its Tc at [`next_sample_time`](Self::next_sample_time).
    /// A Tc that is not positive keeps the previous far sample's (and says so in the error).
    pub fn tick(&mut self, x_far: f64, tc_far: f64) -> Result<()> {
        let t_far = self.next_sample_time();
        let ok = Self::check_tc(tc_far, t_far);
        let last_tc = self.tc[self.slot(self.N + 1)];
        self.head = (self.head + 1) % self.x.len();
        self.ticks += 1;
        let far = self.slot(self.N + 1);
        self.x[far] = x_far;
        self.tc[far] = if ok.is_ok() { tc_far } else { last_tc };
        self.segment(self.N);
        self.update();
        ok
    }

    fn update(&mut self) {
        let mut q = self.x[self.slot(self.N + 1)];
        for j in (1..=self.N).rev() {
            let [rho, a, b] = self.coef[self.slot(j)];
            q = rho * q + a * self.x[self.slot(j)] + b * self.x[self.slot(j + 1)];
        }
        // window sample 1 is the current time; right limits from it and the later samples
        let (x1, t1) = (self.x[self.slot(1)], self.tc[self.slot(1)]);
        let qd = (q - x1) / t1;
        let (qcd, _) = forward_derivs(self.dt, self.N, |j| self.x[self.slot(1 + j)]);
        let (tcd, _) = forward_derivs(self.dt, self.N, |j| self.tc[self.slot(1 + j)]);
        self.out = Derivs {
            q,
            qd,
            qdd: (qd * (1.0 - tcd) - qcd) / t1,
            qddd: 0.0,
        };
    }

    /// q_f, q̇_f, q̈_f at the current time.
    pub fn output(&self) -> Derivs {
        self.out
    }

    /// The current time (s): tick k after the prefill at t0 is at t0 + k dt ([`SampleClock`]).
    pub fn time(&self) -> f64 {
        self.clock.time(self.ticks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::command::{Command, Piece};
    use crate::filter::ExactFilter;

    const TC: f64 = 0.319275;

    #[test]
    fn coverage_matches_the_paper() {
        // §4.3: "3Tc is enough to get 95% of the desired effect, and 4Tc gets 98%" (to one decimal of %).
        assert_eq!(format!("{:.1}", 100.0 * coverage(3.0 * TC, TC)), "95.0");
        assert_eq!(format!("{:.1}", 100.0 * coverage(4.0 * TC, TC)), "98.2");
        assert!((coverage(4.0, 1.0) - (1.0 - (-4.0f64).exp())).abs() < 1e-16);
    }

    #[test]
    fn recursion_coefficients() {
        // b by series and directly agree where both are accurate; a + b + ρ = 1 (a constant passes).
        for &x in &[1e-6_f64, 1e-3, 0.1, 0.49, 0.51, 2.0] {
            let direct = -(-x).exp_m1() / x - (-x).exp();
            let tol = if x < 1e-2 { 1e-9 * x } else { 1e-15 };
            assert!(
                (b_coefficient(x) - direct).abs() < tol.max(1e-16),
                "x = {x}"
            );
        }
        let x = 1e-3_f64; // b = x/2 - x²/3 + x³/8 - x⁴/30 + ...: the series to x⁴ leaves x⁵/144 ~ 7e-18
        assert!(
            (b_coefficient(x) - (x / 2.0 - x * x / 3.0 + x.powi(3) / 8.0 - x.powi(4) / 30.0)).abs()
                < 1e-17
        );
        let f = PreviewFilter::new(PreviewSettings {
            dt: 1e-3,
            Tc: TC,
            horizon: None,
        })
        .unwrap();
        let (a, b) = f.bank.coefficients();
        assert!((a + b + f.rho() - 1.0).abs() < 1e-16);
        assert_eq!(f.len(), 1278); // ⌈4·0.319275/0.001⌉
        let f = PreviewFilter::new(PreviewSettings {
            dt: 1e-3,
            Tc: 0.3,
            horizon: Some(0.3),
        })
        .unwrap();
        assert_eq!(f.len(), 300);
    }

    #[test]
    fn bad_settings() {
        let s = |dt, Tc, horizon| PreviewSettings { dt, Tc, horizon };
        assert!(PreviewFilter::new(s(0.0, TC, None)).is_err());
        assert!(PreviewFilter::new(s(1e-3, -1.0, None)).is_err());
        assert!(PreviewFilter::new(s(1e-3, TC, Some(f64::NAN))).is_err());
        assert!(PreviewFilter::new(s(1e-3, TC, Some(0.0))).is_err());
        assert!(PreviewFilter::new(s(1e-12, TC, Some(1e3))).is_err());
    }

    /// Runs the filter along `c` from `t_start` for `ticks` ticks; calls `check(t, &filter)` each tick.
    fn run(
        c: &Command,
        s: PreviewSettings,
        t_start: f64,
        ticks: usize,
        mut check: impl FnMut(f64, &PreviewFilter),
    ) {
        let mut f = PreviewFilter::new(s).unwrap();
        f.prefill(t_start, |t| c.value(t));
        check(f.time(), &f);
        for _ in 0..ticks {
            let x = c.value(f.next_sample_time());
            f.tick(x);
            check(f.time(), &f);
        }
    }

    #[test]
    fn fast_sums_equal_the_direct_pass() {
        // Every tick, across many chunk boundaries, for window sizes that are and are not multiples of B.
        let c = crate::command::fig5_like();
        for &(dt, h) in &[
            (5e-3, None),
            (1e-3, Some(0.1)),
            (1e-2, Some(0.01)),
            (1e-2, Some(0.02)),
            (1e-3, Some(0.0371)),
        ] {
            run(
                &c,
                PreviewSettings {
                    dt,
                    Tc: TC,
                    horizon: h,
                },
                -0.5,
                (10.0 / dt) as usize,
                |t, f| {
                    // Both sum the same ≤ N positive terms of size ≤ 1.5 in different orders: ≤ N ε · 1.5.
                    let e = (f.output().q - f.output_direct()).abs();
                    assert!(e < 1e-13, "dt {dt} t {t}: {e}");
                },
            );
        }
    }

    /// max|q_f,preview - q_f,exact| over a run, with the bound of the module documentation.
    fn compare(c: &Command, dt: f64, horizon: Option<f64>, t0: f64, t1: f64, bound: f64) {
        let exact = ExactFilter::new(c, TC).unwrap();
        let (mut e0, mut e1) = (0.0f64, 0.0f64);
        run(
            c,
            PreviewSettings {
                dt,
                Tc: TC,
                horizon,
            },
            t0,
            ((t1 - t0) / dt) as usize,
            |t, f| {
                let (p, x) = (f.output(), exact.eval(t));
                e0 = e0.max((p.q - x.q).abs());
                e1 = e1.max((p.qd - x.qd).abs());
            },
        );
        assert!(e0 <= bound, "dt {dt}: q_f error {e0:e} > bound {bound:e}");
        // q̇_f error = q_f error / Tc, plus the sample time rounding (t = t0 + n dt exact to 1e-15).
        assert!(
            e1 <= bound / TC + 1e-12,
            "dt {dt}: q̇_f error {e1:e} > {:e}",
            bound / TC
        );
    }

    #[test]
    fn agrees_with_exact_filter_on_ramps() {
        // Ramps of slopes 6 and -2 rad/s (kinks Δq̇_c = 6, 6, 2, 2), starting at sample-unaligned times.
        let c = Command::builder(0.0)
            .ramp(1.0003, 6.0, 0.25)
            .ramp(2.0, -2.0, 0.7504)
            .build()
            .unwrap();
        for &dt in &[1e-3, 5e-3] {
            // Long horizon (16 Tc, truncation e^{-16}·1.5 = 1.7e-7) to expose the interpolation term:
            // q̈_c = 0 between kinks, so the bound is Σ_kinks dt²|Δq̇_c|/(4Tc) (+ rounding 1e-13).
            let interp = dt * dt * (6.0 + 6.0 + 2.0 + 2.0) / (4.0 * TC);
            compare(
                &c,
                dt,
                Some(16.0 * TC),
                -1.0,
                5.0,
                interp + 1.5 * (-16.0f64).exp() + 1e-13,
            );
            // Default 4Tc horizon: add the truncation e^{-4} × (variation of q_c beyond the horizon ≤ 1.5).
            compare(
                &c,
                dt,
                None,
                -1.0,
                5.0,
                interp + 1.5 * (-4.0f64).exp() + 1e-13,
            );
        }
    }

    #[test]
    fn agrees_with_exact_filter_on_sines() {
        // A 1 Hz sine of amplitude 1 held for ever (last piece unbounded): no truncation variation beyond
        // ±1, kink Δq̇_c = 2π at its start.
        let w = std::f64::consts::TAU;
        let p = Piece {
            t: 0.50037,
            coefficients: vec![0.2],
            A: 1.0,
            omega: w,
            phi: 0.0,
        };
        let c = Command::from_pieces(0.2, vec![p]).unwrap();
        for &dt in &[1e-3, 5e-3] {
            let interp = dt * dt / 8.0 * w * w + dt * dt * w / (4.0 * TC);
            compare(
                &c,
                dt,
                Some(20.0 * TC),
                -1.0,
                6.0,
                interp + 2.0 * (-20.0f64).exp() + 1e-13,
            );
            compare(
                &c,
                dt,
                None,
                -1.0,
                6.0,
                interp + 2.0 * (-4.0f64).exp() + 1e-13,
            );
        }
    }

    #[test]
    fn q_dd_away_from_kinks() {
        // Smooth command (C² smooth step, then a sine starting at zero slope via phase π/2 shift):
        // q̈_f error ≤ (q̇_f error + dt²/3 max|q⃛_c|)/Tc (dt²/3: the one-sided difference for q̇_c).
        let c = Command::builder(0.0)
            .smooth_step(1.0, 0.5, 0.3)
            .build()
            .unwrap();
        let exact = ExactFilter::new(&c, TC).unwrap();
        let dt = 1e-3;
        // Smooth step of 0.5 over 0.3 s: |q̈_c| ≤ 5.77·0.5/0.09 = 32, |q⃛_c| ≤ 60·0.5/0.027 = 1111.
        let eq = dt * dt / 8.0 * 32.1 + 0.5 * (-12.0f64).exp();
        let bound = (eq / TC + dt * dt / 3.0 * 1111.2) / TC;
        let mut e2 = 0.0f64;
        run(
            &c,
            PreviewSettings {
                dt,
                Tc: TC,
                horizon: Some(12.0 * TC),
            },
            -1.0,
            4000,
            |t, f| {
                e2 = e2.max((f.output().qdd - exact.eval(t).qdd).abs());
            },
        );
        assert!(e2 <= bound, "q̈_f error {e2:e} > {bound:e}");
    }

    #[test]
    fn million_ticks_without_drift() {
        // 1e6 ticks at 1 ms (1000 s) of a 1 Hz sine: the error at the end is no larger than at the start,
        // and the fast sums still equal the direct pass to rounding.
        let w = std::f64::consts::TAU;
        let p = Piece {
            t: 0.0,
            coefficients: vec![0.3],
            A: 0.8,
            omega: w,
            phi: 0.4,
        };
        let c = Command::from_pieces(0.3, vec![p]).unwrap();
        let exact = ExactFilter::new(&c, TC).unwrap();
        let dt = 1e-3;
        let bound = dt * dt / 8.0 * 0.8 * w * w + 1.6 * (-4.0f64).exp() + 1e-12;
        let mut worst_late = 0.0f64;
        let mut i = 0usize;
        run(
            &c,
            PreviewSettings {
                dt,
                Tc: TC,
                horizon: None,
            },
            1.0,
            1_000_000,
            |t, f| {
                i += 1;
                if i % 997 == 1 || i > 999_000 {
                    let e = (f.output().q - exact.value(t)).abs();
                    assert!(e <= bound, "tick {i}: {e:e}");
                    if i > 999_000 {
                        worst_late = worst_late.max(e);
                        // Same ≤ 1278 terms in two orders: 1e-13 is ~400 ε.
                        assert!((f.output().q - f.output_direct()).abs() < 1e-13, "tick {i}");
                    }
                }
            },
        );
        assert_eq!(i, 1_000_001); // prefill + 1e6 ticks
        assert!(worst_late > 0.0);
    }

    #[test]
    fn prefill_then_constant_is_constant() {
        let mut f = PreviewFilter::new(PreviewSettings {
            dt: 1e-3,
            Tc: TC,
            horizon: None,
        })
        .unwrap();
        f.prefill(0.0, |_| 0.42);
        for _ in 0..5000 {
            f.tick(0.42);
            let d = f.output();
            // a + b + ρ = 1 to 1 ulp, N terms: ~N ε relative.
            assert!((d.q - 0.42).abs() < 1e-13 && d.qd.abs() < 1e-12 && d.qdd.abs() < 1e-11);
        }
        assert!((f.time() - 5.0).abs() < 1e-12);
        // A non-finite sample poisons the output only while it is in the window.
        f.tick(f64::NAN);
        assert!(f.output().q.is_nan());
        for _ in 0..(f.len() + 200) {
            f.tick(0.42);
        }
        assert!((f.output().q - 0.42).abs() < 1e-13);
    }

    #[test]
    fn varying_preview_with_constant_tc_is_the_preview_filter() {
        let dt = 1e-3;
        let qc = |t: f64| 0.3 * (2.0 * t).sin() + 0.1 * t;
        let mut p = PreviewFilter::new(PreviewSettings {
            dt,
            Tc: TC,
            horizon: Some(4.0 * TC),
        })
        .unwrap();
        let mut v = VaryingPreviewFilter::new(dt, 4.0 * TC).unwrap();
        p.prefill(0.0, qc);
        v.prefill(0.0, qc, |_| TC).unwrap();
        for _ in 0..3000 {
            let t = p.next_sample_time();
            assert!((v.next_sample_time() - t).abs() < 1e-9);
            p.tick(qc(t));
            v.tick(qc(t), TC).unwrap();
            let (a, b) = (p.output(), v.output());
            // the same exact recursion summed in a different order: rounding only (~N ε)
            assert!((a.q - b.q).abs() < 1e-11, "{} vs {}", a.q, b.q);
            assert!((a.qd - b.qd).abs() < 1e-9);
            assert!((a.qdd - b.qdd).abs() < 1e-6 * (1.0 + a.qdd.abs()));
        }
    }

    #[test]
    fn varying_preview_matches_the_offline_varying_filter() {
        use crate::filter::{GridSettings, VaryingTcFilter};
        // a ramp and a sine while Tc drifts from 0.25 to 0.35 s and back
        let cmd = Command::builder(0.0)
            .ramp(0.5, 1.0, 1.0)
            .sine(2.0, 1.0, 0.3, 2.0)
            .build()
            .unwrap();
        let tc = |t: f64| 0.3 + 0.05 * (0.7 * t).sin();
        let off = VaryingTcFilter::new(
            &cmd,
            tc,
            GridSettings {
                t_start: -1.0,
                t_end: 12.0,
                dt: 1e-3,
            },
        )
        .unwrap();
        let dt = 1e-3;
        let mut v = VaryingPreviewFilter::new(dt, 12.0 * 0.35).unwrap();
        v.prefill(-1.0, |t| cmd.value(t), tc).unwrap();
        let mut worst: f64 = 0.0;
        while v.time() < 5.0 {
            let t = v.next_sample_time();
            v.tick(cmd.value(t), tc(t)).unwrap();
            worst = worst.max((v.output().q - off.eval(v.time()).q).abs());
        }
        // sampling: dt²/8 max|q̈c| (sine: 0.3 (2π)² ≈ 12 → 1.5e-6) plus the kinks of the ramp (dt²/4Tc ≈ 1e-6)
        // plus the piecewise-constant Tc (second order); truncation e^{-12} ≈ 6e-6 × the later change (< 1)
        assert!(worst < 2e-5, "largest difference {worst}");
    }

    #[test]
    fn varying_preview_rejects_bad_tc() {
        let mut v = VaryingPreviewFilter::new(1e-3, 1.0).unwrap();
        assert!(v.prefill(0.0, |_| 0.0, |_| -1.0).is_err());
        v.prefill(0.0, |_| 0.0, |_| 0.3).unwrap();
        let e = v.tick(0.0, f64::NAN).unwrap_err().to_string();
        assert!(e.contains("Tc"), "{e}");
        assert!(v.output().q.is_finite());
        assert!(VaryingPreviewFilter::new(0.0, 1.0).is_err());
    }
}
