//! Many online preview filters that share their settings, ticked together: the paper's controller
//! filters the command of every y-coordinate (§4.2), with one dt, one Tc and one horizon.
//!
//! A [`PreviewBank`] of m channels computes, channel by channel, exactly what m `PreviewFilter`s
//! ([`crate::preview`]) with the same settings would compute each alone (a `PreviewFilter` is a bank
//! of one channel): the same operations in the same order, so the outputs are equal bit for bit
//! (tested). What differs is the layout. Each sample's values, suffix sums and chunk totals for all
//! channels are stored side by side ("structure of arrays"), and every step of a tick is one loop
//! over the channels, which the compiler may vectorise and whose memory is read in rows, where m
//! separate filters were m latency-bound chains through m sets of buffers (measured together with the
//! far samples' command values computed alone: a 64-link chain's control period 18 % shorter, a
//! 256-link one's 30 %, `cargo bench -p tiptoe-core --bench tick`). The filter's mathematics and its
//! cost per tick (O(1), with an O(√N) tick once per chunk) are those of the `preview` module's
//! documentation; its settings, the coefficient b and the one-sided differences live here, below it.
#![allow(non_snake_case)]

use crate::clock::SampleClock;
use crate::error::{Error, Result};
use crate::signal::Derivs;
use serde::{Deserialize, Serialize};

/// Settings of a `PreviewFilter` or a [`PreviewBank`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreviewSettings {
    /// Sample period of the command samples = control period (s).
    pub dt: f64,
    /// Time constant of the filter (s) (the natural time constant of toppling, Eqs. 17, 19 and 20).
    pub Tc: f64,
    /// Look-ahead (s); `None` means 4 Tc (98.2% coverage, §4.3). Rounded up to a whole number of samples.
    #[serde(default)]
    pub horizon: Option<f64>,
}

impl Default for PreviewSettings {
    /// 1 kHz, Tc of the flywheel on a stick at q1 = 0 (0.319275 s, §5.1), horizon 4 Tc.
    fn default() -> Self {
        PreviewSettings {
            dt: 1e-3,
            Tc: 0.319275,
            horizon: None,
        }
    }
}

/// Largest number of samples N a preview filter may hold.
pub const MAX_PREVIEW_SAMPLES: usize = 50_000_000;

/// The coefficient b = Tc(1 - ρ)/dt - ρ as a function of x = dt/Tc: (1 - e^{-x})/x - e^{-x}, by its
/// series Σ_{n≥1} (-1)^{n+1} n xⁿ/(n+1)! for small x (the direct form cancels ~log10(2/x) digits).
pub(crate) fn b_coefficient(x: f64) -> f64 {
    if x > 0.5 {
        return -(-x).exp_m1() / x - (-x).exp();
    }
    // 20 terms: the last is < 0.5²⁰·20/21! ≈ 4e-25.
    let mut term = 1.0; // xⁿ/(n+1)! for n = 0
    let mut sum = 0.0;
    for n in 1..=20 {
        term *= x / (n + 1) as f64;
        let s = if n % 2 == 1 { 1.0 } else { -1.0 };
        sum += s * n as f64 * term;
    }
    sum
}

/// q̇_c(t⁺) and q̈_c(t⁺) from the samples x(j) = q_c(t + j dt), j = 0..=`N`, by one-sided (forward)
/// differences, second-order accurate where q_c is smooth (errors dt²/3 |q⃛_c| and 11/12 dt² |q_c⁗|):
///
/// q̇_c ≈ (-3 x0 + 4 x1 - x2)/(2 dt),   q̈_c ≈ (2 x0 - 5 x1 + 4 x2 - x3)/dt².
///
/// They use no sample before t, so a tick that falls on a breakpoint of the command (a ramp's start, a
/// step) gets the right limit: exact for a ramp, 0 for q̈_c on a ramp or a hold. (Central differences would
/// give the mean of the two sides.) With fewer than 3 samples ahead they drop to first order.
#[inline(always)]
pub(crate) fn forward_derivs(dt: f64, N: usize, x: impl Fn(usize) -> f64) -> (f64, f64) {
    let (x0, x1) = (x(0), x(1));
    match N {
        0 | 1 => ((x1 - x0) / dt, 0.0),
        2 => {
            let x2 = x(2);
            (
                (-3.0 * x0 + 4.0 * x1 - x2) / (2.0 * dt),
                (x0 - 2.0 * x1 + x2) / (dt * dt),
            )
        }
        _ => {
            let (x2, x3) = (x(2), x(3));
            (
                (-3.0 * x0 + 4.0 * x1 - x2) / (2.0 * dt),
                (2.0 * x0 - 5.0 * x1 + 4.0 * x2 - x3) / (dt * dt),
            )
        }
    }
}

/// m online preview filters with one set of settings (see the module docs). Allocates only in
/// [`PreviewBank::new`].
#[derive(Debug, Clone)]
pub struct PreviewBank {
    /// Channels.
    m: usize,
    dt: f64,
    Tc: f64,
    /// 1/Tc (1/s): the output's derivatives are a chain of three products by it, where divisions
    /// would be the longest part of a tick's filter update.
    inv_Tc: f64,
    N: usize,
    B: usize,
    rho: f64,
    a: f64,
    b: f64,
    /// pow[j] = ρ^j, j = 0..=N + B.
    pow: Vec<f64>,
    /// Samples x at absolute indices n-1 ..= n+N, ring buffer: channel c of sample k at
    /// `(k & x_mask) * m + c`. The rings' lengths are powers of two at least their spans, so that a
    /// slot is a mask, not an integer division (measured, with one filter per coordinate: a 64-link
    /// chain's control period 6-12% faster).
    x: Vec<f64>,
    x_mask: usize,
    /// Chunk suffix sums by absolute segment index, laid out as `x`.
    R: Vec<f64>,
    R_mask: usize,
    /// Chunk totals by chunk index, laid out as `x`.
    G: Vec<f64>,
    G_mask: usize,
    /// Absolute index n of the current sample, the chunk cf containing segment n, and the first
    /// incomplete chunk cb (containing segment n + N), shared by the channels.
    n: usize,
    cf: usize,
    cb: usize,
    /// Per channel: the sum of the chunks between the current one and the newest, the newest
    /// incomplete chunk's forward sum, and the output.
    M: Vec<f64>,
    A_b: Vec<f64>,
    out: Vec<Derivs>,
    /// Scratch of a chunk's backward recursion, one running sum per channel.
    r: Vec<f64>,
    clock: SampleClock,
}

impl PreviewBank {
    /// `m` filters with these settings, all samples zero (call [`PreviewBank::prefill`] next).
    ///
    /// Errors: `dt`, `Tc` or `horizon` not finite and positive, more than [`MAX_PREVIEW_SAMPLES`],
    /// or `m = 0`.
    pub fn new(settings: PreviewSettings, m: usize) -> Result<PreviewBank> {
        let PreviewSettings { dt, Tc, horizon } = settings;
        let bad = |reason: String| Error::Command {
            reason: format!("preview filter: {reason}"),
        };
        if m == 0 {
            return Err(bad("a bank needs at least one channel".into()));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad(format!(
                "sample period dt = {dt} s must be finite and > 0"
            )));
        }
        if !(Tc.is_finite() && Tc > 0.0) {
            return Err(bad(format!(
                "time constant Tc = {Tc} s must be finite and > 0"
            )));
        }
        let H = horizon.unwrap_or(4.0 * Tc);
        if !(H.is_finite() && H > 0.0) {
            return Err(bad(format!("horizon = {H} s must be finite and > 0")));
        }
        let Nf = (H / dt * (1.0 - 4.0 * f64::EPSILON)).ceil().max(1.0); // 4ε: 0.3/0.001 is not 300.000..01
        if Nf > MAX_PREVIEW_SAMPLES as f64 {
            return Err(bad(format!(
                "horizon/dt = {Nf:.0} samples exceeds {MAX_PREVIEW_SAMPLES}"
            )));
        }
        let N = Nf as usize;
        let B = ((N as f64).sqrt().round() as usize).clamp(1, N);
        let xr = dt / Tc;
        let rho = (-xr).exp();
        let b = b_coefficient(xr);
        let a = -(-xr).exp_m1() - b;
        let mut pow = Vec::with_capacity(N + B + 1);
        let mut p = 1.0;
        for j in 0..=N + B {
            // Recomputed by exp every 64 steps, so each entry is within ~64 ulps.
            if j % 64 == 0 {
                p = (-(j as f64) * xr).exp();
            }
            pow.push(p);
            p *= rho;
        }
        let (x_len, R_len, G_len) = (
            (N + 2).next_power_of_two(),
            (N + 2 * B + 1).next_power_of_two(),
            (N / B + 3).next_power_of_two(),
        );
        Ok(PreviewBank {
            m,
            dt,
            Tc,
            inv_Tc: 1.0 / Tc,
            N,
            B,
            rho,
            a,
            b,
            pow,
            x: vec![0.0; x_len * m],
            x_mask: x_len - 1,
            R: vec![0.0; R_len * m],
            R_mask: R_len - 1,
            G: vec![0.0; G_len * m],
            G_mask: G_len - 1,
            n: 1,
            cf: 0,
            cb: 0,
            M: vec![0.0; m],
            A_b: vec![0.0; m],
            out: vec![Derivs::default(); m],
            r: vec![0.0; m],
            clock: SampleClock::from_period(0.0, dt),
        })
    }

    /// The number of channels.
    pub fn channels(&self) -> usize {
        self.m
    }

    /// The number of sample intervals N in the window.
    pub fn len(&self) -> usize {
        self.N
    }

    /// Always false: the window has at least one interval.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The horizon actually used, N dt (s).
    pub fn horizon(&self) -> f64 {
        self.N as f64 * self.dt
    }

    /// The sample period dt (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The time constant Tc (s).
    pub fn Tc(&self) -> f64 {
        self.Tc
    }

    /// ρ = e^{-dt/Tc}, the one-sample decay of the filters.
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// The recursion's coefficients (a, b) ([`crate::preview`]).
    #[cfg(test)]
    pub(crate) fn coefficients(&self) -> (f64, f64) {
        (self.a, self.b)
    }

    /// The current time t of the outputs (s).
    pub fn time(&self) -> f64 {
        self.clock.time(self.n - 1)
    }

    /// The time whose command values the next [`PreviewBank::tick`] needs: t + dt + N dt (s).
    pub fn next_sample_time(&self) -> f64 {
        self.clock.time(self.n + self.N)
    }

    /// Channel c's q_f, q̇_f, q̈_f, q⃛_f at the current time (`PreviewFilter::output`).
    pub fn output(&self, c: usize) -> Derivs {
        self.out[c]
    }

    /// Channel c's exact backward pass over the window, O(N): the reference the fast sums are
    /// checked against (`PreviewFilter::output_direct`).
    pub fn output_direct(&self, c: usize) -> f64 {
        let (n, m, mask) = (self.n, self.m, self.x_mask);
        let x = |k: usize| self.x[(k & mask) * m + c];
        let mut q = x(n + self.N);
        for k in (n..n + self.N).rev() {
            q = (self.a * x(k) + self.b * x(k + 1)) + self.rho * q;
        }
        q
    }

    /// Fills every window from the commands: channel c's sample j is `qc(c, t + (j - 1) dt)`,
    /// j = 0..=N + 1, and sets the current time to `t` (s). Allocates nothing.
    pub fn prefill(&mut self, t: f64, mut qc: impl FnMut(usize, f64) -> f64) {
        self.clock = SampleClock::from_period(t, self.dt);
        self.n = 1;
        let m = self.m;
        for i in 0..self.N + 2 {
            let ti = self.clock.time_signed(i as i64 - 1);
            for c in 0..m {
                self.x[i * m + c] = qc(c, ti);
            }
        }
        self.rebuild();
    }

    /// Suffix sums of chunk c from its end down to segment max(cB, lo), for every channel; the
    /// chunk totals are left in `r` (meaningful if the whole chunk was summed).
    fn build_chunk(&mut self, c: usize, lo: usize) {
        let (start, end) = (c * self.B, (c + 1) * self.B);
        let lo = lo.max(start);
        let (m, a, b, rho) = (self.m, self.a, self.b, self.rho);
        self.r.fill(0.0);
        for k in (lo..end).rev() {
            let (s0, s1) = ((k & self.x_mask) * m, ((k + 1) & self.x_mask) * m);
            let sr = (k & self.R_mask) * m;
            let (x0, x1) = (&self.x[s0..s0 + m], &self.x[s1..s1 + m]);
            let R = &mut self.R[sr..sr + m];
            for (((r, R), x0), x1) in self.r.iter_mut().zip(R).zip(x0).zip(x1) {
                // y_k + ρ r, y_k = a x_k + b x_{k+1}
                *r = (a * x0 + b * x1) + rho * *r;
                *R = *r;
            }
        }
    }

    /// Stores the totals in `r` as chunk c's.
    fn store_totals(&mut self, c: usize) {
        let sg = (c & self.G_mask) * self.m;
        self.G[sg..sg + self.m].copy_from_slice(&self.r);
    }

    /// M from the stored chunk totals, O(N/B) per channel.
    fn recompute_M(&mut self) {
        self.M.fill(0.0);
        for c in self.cf + 1..self.cb {
            let w = self.pow[(c - self.cf - 1) * self.B];
            let sg = (c & self.G_mask) * self.m;
            for (M, G) in self.M.iter_mut().zip(&self.G[sg..sg + self.m]) {
                *M += w * G;
            }
        }
    }

    /// Recomputes every sum from the samples (O(N) per channel).
    fn rebuild(&mut self) {
        let (n, N, B) = (self.n, self.N, self.B);
        self.cf = n / B;
        self.cb = (n + N) / B;
        for c in self.cf..self.cb {
            self.build_chunk(c, n);
            self.store_totals(c);
        }
        self.recompute_M();
        self.A_b.fill(0.0);
        let (a, b) = (self.a, self.b);
        for k in self.cb * B..n + N {
            let w = self.pow[k - self.cb * B];
            let (s0, s1) = ((k & self.x_mask) * self.m, ((k + 1) & self.x_mask) * self.m);
            for ((A, x0), x1) in self
                .A_b
                .iter_mut()
                .zip(&self.x[s0..s0 + self.m])
                .zip(&self.x[s1..s1 + self.m])
            {
                *A += w * (a * x0 + b * x1);
            }
        }
        self.update_output();
    }

    /// Advances time by dt, taking each channel's new far sample `x_far[c]` = q_c(t + dt + N dt) (at
    /// [`PreviewBank::next_sample_time`] before the call), and updates the outputs
    /// (`PreviewFilter::tick`, channel by channel). Panics unless `x_far.len()` is the number of
    /// channels.
    pub fn tick(&mut self, x_far: &[f64]) {
        assert_eq!(
            x_far.len(),
            self.m,
            "PreviewBank::tick: one sample per channel"
        );
        self.n += 1;
        let (n, N, B, m) = (self.n, self.N, self.B, self.m);
        // the new segment n+N-1 (from x_{n+N-1} to the new x_{n+N}) joins the newest chunk; the new
        // sample is stored in the same loop (a copy of its own would be a library call)
        let k = n + N - 1;
        let w = self.pow[k - self.cb * B];
        let (a, b) = (self.a, self.b);
        let (s0, sf) = ((k & self.x_mask) * m, ((n + N) & self.x_mask) * m);
        for (c, &x1) in x_far.iter().enumerate() {
            self.x[sf + c] = x1;
            self.A_b[c] += w * (a * self.x[s0 + c] + b * x1);
        }
        if k + 1 == (self.cb + 1) * B {
            // chunk cb is complete: its suffix sums, its totals, and their place in M
            let c = self.cb;
            self.build_chunk(c, c * B);
            self.store_totals(c);
            let w = self.pow[(c - self.cf - 1) * B];
            for (M, r) in self.M.iter_mut().zip(&self.r) {
                *M += w * r;
            }
            self.cb += 1;
            self.A_b.fill(0.0);
        }
        if n / B != self.cf {
            self.cf = n / B;
            self.recompute_M();
        }
        self.update_output();
    }

    fn update_output(&mut self) {
        let (n, N, m) = (self.n, self.N, self.m);
        let wM = self.pow[(self.cf + 1) * self.B - n];
        let wA = self.pow[self.cb * self.B - n];
        let wN = self.pow[N];
        let sR = (n & self.R_mask) * m;
        let inv_Tc = self.inv_Tc;
        // the samples the one-sided differences read: x_n .. x_{n+3} (fewer for a short window)
        let (x, x_mask) = (&self.x, self.x_mask);
        let row = |k: usize| &x[(k & x_mask) * m..(k & x_mask) * m + m];
        let rows: [&[f64]; 4] = std::array::from_fn(|j| row(n + j.min(N)));
        let far = row(n + N);
        for c in 0..m {
            let qf = self.R[sR + c] + wM * self.M[c] + wA * self.A_b[c] + wN * far[c];
            let x0 = rows[0][c];
            let qd = (qf - x0) * inv_Tc;
            let (qcd, qcdd) = forward_derivs(self.dt, N, |j| rows[j][c]);
            let qdd = (qd - qcd) * inv_Tc;
            let qddd = (qdd - qcdd) * inv_Tc;
            self.out[c] = Derivs {
                q: qf,
                qd,
                qdd,
                qddd,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::preview::PreviewFilter;

    /// Channel c's command: a different mix of a ramp, a sine and steps for each channel.
    fn command(c: usize, t: f64) -> f64 {
        let k = c as f64;
        0.3 * k * t
            + (2.0 + k).mul_add(t, k).sin() * 0.5
            + if t > 0.37 * (k + 1.0) { 1.0 } else { 0.0 }
    }

    /// The bank against one `PreviewFilter` (a bank of one) per channel with the same settings:
    /// every output equal bit for bit, tick after tick, over several turns of every ring, so that
    /// the channels of a bank are independent and its layout changes no result.
    fn equal_to_separate_filters(settings: PreviewSettings, m: usize, ticks: usize) {
        let mut bank = PreviewBank::new(settings, m).unwrap();
        let mut alone: Vec<PreviewFilter> = (0..m)
            .map(|_| PreviewFilter::new(settings).unwrap())
            .collect();
        let t0 = -0.25;
        bank.prefill(t0, command);
        for (c, f) in alone.iter_mut().enumerate() {
            f.prefill(t0, |t| command(c, t));
        }
        let mut far = vec![0.0; m];
        for tick in 0..=ticks {
            assert_eq!(bank.time().to_bits(), alone[0].time().to_bits());
            for (c, f) in alone.iter().enumerate() {
                let (a, b) = (bank.output(c), f.output());
                for (x, y) in [(a.q, b.q), (a.qd, b.qd), (a.qdd, b.qdd), (a.qddd, b.qddd)] {
                    assert_eq!(
                        x.to_bits(),
                        y.to_bits(),
                        "tick {tick}, channel {c}: {x} against {y} ({settings:?})"
                    );
                }
            }
            let t = bank.next_sample_time();
            assert_eq!(t.to_bits(), alone[0].next_sample_time().to_bits());
            for (c, (x, f)) in far.iter_mut().zip(&mut alone).enumerate() {
                *x = command(c, t);
                f.tick(*x);
            }
            bank.tick(&far);
        }
    }

    #[test]
    fn a_bank_computes_what_separate_filters_compute_bit_for_bit() {
        // the paper's 1 kHz with a 4 Tc horizon (N = 1000, B = 32), and short windows where the
        // one-sided differences have fewer samples (N = 1, 2, 3) and every chunk is a sample or two
        for (dt, Tc, horizon, m) in [
            (1e-3, 0.25, None, 5),
            (1e-3, 0.319275, None, 1),
            (2e-3, 0.1, Some(0.031), 9),
            (0.01, 0.05, Some(0.01), 3),
            (0.01, 0.05, Some(0.02), 2),
            (0.01, 0.05, Some(0.03), 4),
        ] {
            let settings = PreviewSettings { dt, Tc, horizon };
            let N = PreviewFilter::new(settings).unwrap().len();
            equal_to_separate_filters(settings, m, 3 * N + 200);
        }
    }

    #[test]
    fn a_bank_needs_a_channel_and_valid_settings() {
        let ok = PreviewSettings::default();
        let e = PreviewBank::new(ok, 0).unwrap_err().to_string();
        assert!(e.contains("at least one channel"), "{e}");
        let bad = PreviewSettings { Tc: -1.0, ..ok };
        let e = PreviewBank::new(bad, 3).unwrap_err().to_string();
        assert!(e.contains("Tc = -1"), "{e}");
    }
}
