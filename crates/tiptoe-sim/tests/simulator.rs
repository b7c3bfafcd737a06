//! The simulator's behaviour pinned by physics and numerics: falls are outcomes, sampled-data control
//! converges to continuous control at first order in the period, the paper's 5 ms delay is harmless,
//! noise is reproducible, torque limits hold exactly, a passive robot conserves energy, an IMU bias gives
//! the steady-state error the control law predicts (§5.3), the online preview filter agrees with the
//! exact one, and y2 can be redefined on the triple pendulum.
//!
//! Every scenario is a fixture under `tests/fixtures/`; the flywheel-on-a-stick numbers used in closed
//! forms are the paper's (§5): a 1 kg point mass at 0.5 m on a 1 m stick, and a 1 kg flywheel at its top
//! with a 0.5 m radius of gyration, g = 9.81 m/s².
#![allow(non_snake_case)]

use std::path::PathBuf;
use tiptoe_sim::runner::run_set;
use tiptoe_sim::scenario::ScenarioSet;
use tiptoe_sim::sim::{Outcome, RunResult};
use tiptoe_sim::trajectory::Trajectory;

const G: f64 = 9.81;
/// Total mass (kg), CoM distance from the support when upright (m), inertia about the support of the
/// two point masses (kg m²), flywheel inertia about its centre (kg m²).
const M: f64 = 2.0;
const C: f64 = 0.75;
const I_POINTS: f64 = 1.0 * 0.5 * 0.5 + 1.0 * 1.0 * 1.0;
const I_FLYWHEEL: f64 = 1.0 * 0.5 * 0.5;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// Load a fixture and run all its variants (in parallel); the results by label.
fn run_fixture(name: &str) -> (ScenarioSet, Vec<(String, RunResult)>) {
    let set = ScenarioSet::load(fixture(name)).unwrap_or_else(|e| panic!("{e}"));
    let run = run_set(&set, false).unwrap_or_else(|e| panic!("{e}"));
    let out = run
        .variants
        .into_iter()
        .map(|v| (v.label, v.result))
        .collect();
    (set, out)
}

fn result<'a>(runs: &'a [(String, RunResult)], label: &str) -> &'a RunResult {
    &runs
        .iter()
        .find(|(l, _)| l == label)
        .unwrap_or_else(|| panic!("no variant {label:?}"))
        .1
}

fn col<'a>(t: &'a Trajectory, name: &str) -> &'a [f64] {
    t.col(name)
        .unwrap_or_else(|| panic!("no column {name:?} in {:?}", t.columns))
}

/// max |a - b| of a column of two runs sampled on the same output grid.
fn max_diff(a: &RunResult, b: &RunResult, name: &str) -> f64 {
    let (ta, tb) = (&a.trajectory, &b.trajectory);
    assert_eq!(ta.t(), tb.t(), "the runs are sampled on the same grid");
    col(ta, name)
        .iter()
        .zip(col(tb, name))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// The rows with t in [from, to].
fn window(t: &Trajectory, name: &str, from: f64, to: f64) -> Vec<f64> {
    t.t()
        .iter()
        .zip(col(t, name))
        .filter(|(t, _)| **t >= from && **t <= to)
        .map(|(_, v)| *v)
        .collect()
}

fn assert_completed(label: &str, r: &RunResult) {
    assert_eq!(r.outcome, Outcome::Completed, "{label}");
}

/// A fall is an outcome inside the time span with a reason, and the trajectory stops at it: its last
/// row is no later than the fall and less than one output period before it.
fn assert_fell(r: &RunResult, start: f64, end: f64, output_dt: f64) -> f64 {
    let Outcome::Fell { t, reason } = &r.outcome else {
        panic!("expected a fall, got {:?}", r.outcome);
    };
    assert!(
        *t > start && *t < end,
        "fall at {t} outside ({start}, {end})"
    );
    assert!(!reason.is_empty());
    let times = r.trajectory.t();
    let last = *times.last().expect("some rows before the fall");
    // the rows are interpolated up to the end of the step on which the fall was seen (1e-12: the grid's
    // own rounding, t0 + k dt)
    assert!(last <= t + 1e-12, "row at {last} after the fall at {t}");
    assert!(
        last > t - output_dt - 1e-12,
        "last row at {last}, fall at {t}"
    );
    *t
}

/// §5.4: the high-gain controller with the flywheel's radius of gyration believed to be 0.53 m instead of
/// 0.5 m goes unstable, and the run ends as a fall (not an error) inside the span; the low-gain
/// controller with the same model error balances to the end (the paper's Fig 9).
#[test]
fn model_error_makes_the_high_gain_controller_fall() {
    let (set, runs) = run_fixture("fall-model-error.toml");
    let time = &set.base.time;
    let high = result(&runs, "high gain");
    let t = assert_fell(high, time.start, time.end, time.output_dt);
    // the lean limit (1.2 rad) was passed: the last row is already far from upright
    let lean = col(&high.trajectory, "lean");
    assert!(lean.last().unwrap().abs() > 0.5, "fell at {t}");
    let low = result(&runs, "low gain");
    assert_completed("low gain", low);
    let y2 = col(&low.trajectory, "y2");
    eprintln!(
        "model error 0.53 m: high gain fell at t = {t:.3} s ({:?}); low gain completed, final y2 = {:.4}",
        high.outcome,
        y2.last().unwrap()
    );
}

/// A robot released 0.3 rad from balance with its torque limited to 0 N m falls over: the CoM leans past
/// the limit in well under a second (the linearised fall grows as e^{t/Tc'} with Tc' ≈ 0.29 s), and
/// every applied torque is exactly 0.
#[test]
fn robot_with_no_torque_falls() {
    let (set, runs) = run_fixture("passive.toml");
    let r = result(&runs, "falls");
    let time = &set.base.time;
    let t = assert_fell(r, time.start, time.end, time.output_dt);
    assert!(t < 1.5, "fell only at {t}");
    let tr = &r.trajectory;
    assert!(col(tr, "tau2").iter().all(|&x| x == 0.0));
    // the CoM leans away from the side it started on (q1 = 0.3 puts it at x < 0)
    assert!(*col(tr, "lean").last().unwrap() < -1.0);
}

/// The same passive robot without fall detection swings through the ground: with no applied torque its
/// energy is conserved, and so is the flywheel's absolute angular velocity q̇1 + q̇2 (its CoM is on its
/// axis, so nothing but τ2 turns it).
#[test]
fn passive_robot_conserves_energy() {
    let (_, runs) = run_fixture("passive.toml");
    let r = result(&runs, "swings");
    assert_completed("swings", r);
    let tr = &r.trajectory;
    let (q1, qd1, qd2) = (col(tr, "q1"), col(tr, "qd1"), col(tr, "qd2"));
    // hand-derived: KE of the two point masses and of the flywheel's spin, PE of the masses at heights
    // 0.5 cos q1 and cos q1
    let energy = |k: usize| {
        0.5 * I_POINTS * qd1[k] * qd1[k]
            + 0.5 * I_FLYWHEEL * (qd1[k] + qd2[k]).powi(2)
            + G * (1.0 * 0.5 + 1.0 * 1.0) * q1[k].cos()
    };
    let e0 = energy(0);
    let (mut drift, mut spin) = (0.0f64, 0.0f64);
    for k in 0..tr.len() {
        drift = drift.max((energy(k) - e0).abs());
        spin = spin.max((qd1[k] + qd2[k] - 2.0).abs());
    }
    // it really swings: q1 passes through the ground (|q1| > π/2) and the speed is high
    assert!(q1.iter().any(|x| x.abs() > 2.0));
    let peak_qd1 = qd1.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // rel/abs tolerance 1e-10 on a state of size ≤ 10 over ~400 steps bounds the global state error by
    // ~400 × 1e-9 = 4e-7; |∂E/∂q̇| ≤ 1.5 |q̇| ≈ 12 and |∂E/∂q1| ≤ 15 turn that into ≲ 1e-5 J of a
    // ~15 J energy (dense output adds errors of the same order as the local errors)
    eprintln!(
        "passive swing: E0 = {e0:.6} J, max |E - E0| = {drift:.3e} J, max |q̇1+q̇2-2| = {spin:.3e} rad/s, \
         peak |q̇1| = {peak_qd1:.2} rad/s, {} steps",
        r.stats.steps
    );
    assert!(drift < 1e-5, "energy drift {drift}");
    assert!(spin < 1e-6, "flywheel spin drift {spin}");
}

/// Sampled-data control with a zero-order hold converges to continuous control at first order in the
/// period h: the held torque differs from the continuous one by O(h) (its value at the start of the
/// period, not the current one), so the error in q2 shrinks in proportion to h. Between 200 Hz and 5 kHz
/// h shrinks 25-fold; a factor 3 of slack for the higher-order terms at 200 Hz.
#[test]
fn sampled_control_converges_to_continuous_at_first_order() {
    let (_, runs) = run_fixture("servo.toml");
    let cont = result(&runs, "continuous");
    let mut errs = Vec::new();
    for (label, rate) in [("200 Hz", 200.0), ("1 kHz", 1000.0), ("5 kHz", 5000.0)] {
        let r = result(&runs, label);
        assert_completed(label, r);
        let e = max_diff(r, cont, "q2");
        eprintln!(
            "ZOH at {rate:>6} Hz: max |Δq2| = {e:.3e} rad, e × rate = {:.3}",
            e * rate
        );
        errs.push((rate, e));
    }
    assert!(
        errs.windows(2).all(|w| w[1].1 < w[0].1),
        "not decreasing: {errs:?}"
    );
    let (e200, e5000) = (errs[0].1, errs[2].1);
    assert!(
        e5000 < 3.0 * e200 * (200.0 / 5000.0),
        "5 kHz error {e5000} vs 200 Hz {e200}"
    );
    // and it is the leading O(h) term already at 200 Hz: error × rate is the same at every rate to
    // within the O(h²) remainder (a fall faster than h, e.g. h², would make it shrink 25-fold)
    for (rate, e) in &errs {
        let ratio = e * rate / (e200 * 200.0);
        assert!(
            ratio > 0.7 && ratio < 1.4,
            "{rate} Hz: error × rate off by {ratio}"
        );
    }
}

/// §5.5: "the 5ms delay has almost no effect". A full-period delay adds a lag of 5 ms to the loop,
/// whose fastest closed-loop poles are at -20 rad/s (phase lag 20 × 0.005 = 0.1 rad there); the error it
/// causes is about the delay times the joint speed, and the smooth step (1 rad in 0.4 s, peak speed
/// 1.875 / 0.4 ≈ 4.7 rad/s) gives 5 ms × 4.7 rad/s ≈ 0.023 rad: 0.05 rad leaves a factor two for the
/// loop's amplification.
#[test]
fn a_full_period_delay_has_almost_no_effect() {
    let (_, runs) = run_fixture("servo.toml");
    let plain = result(&runs, "200 Hz");
    let delayed = result(&runs, "200 Hz, 5 ms delay");
    assert_completed("delayed", delayed);
    let e = max_diff(plain, delayed, "q2");
    eprintln!("200 Hz, 5 ms delay vs none: max |Δq2| = {e:.4} rad");
    assert!(e < 0.05, "max |Δq2| = {e}");
    // the delay is really applied: the runs differ
    assert!(e > 1e-6);
}

/// Sensor noise is reproducible: the same seed gives bit-identical trajectories, another seed another
/// one. The high-gain controller over-reacts to the noise on q̇1 (§5.5: 0.86 against 0.07 deg/s RMS of
/// q̇1 for the low-gain one, "more than 10 times"), and in both the RMS of q̇2 is six times that of q̇1,
/// the inverse of the angular velocity gain -1/6: the noise moves the robot only through impulses at
/// joint 2, each changing q̇1 by -1/6 of its change of q̇2.
#[test]
fn noise_is_reproducible_and_the_high_gain_controller_over_reacts() {
    let (_, runs) = run_fixture("noise.toml");
    for (l, r) in &runs {
        assert_completed(l, r);
    }
    let (a, b, c) = (
        result(&runs, "seed 7"),
        result(&runs, "seed 7 again"),
        result(&runs, "seed 8"),
    );
    assert_eq!(a.trajectory.columns, b.trajectory.columns);
    for (k, name) in a.trajectory.columns.iter().enumerate() {
        let (x, y) = (&a.trajectory.data[k], &b.trajectory.data[k]);
        assert!(
            x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()),
            "column {name} differs between two runs with the same seed"
        );
    }
    assert!(max_diff(a, c, "qd1") > 0.0, "seeds 7 and 8 agree");
    // the response after the start-up transient (the exact filter starts at rest, the noise at t = -1)
    let deg = |x: f64| x.to_degrees();
    let high = rms(&window(&a.trajectory, "qd1", 0.0, 4.0));
    let low_r = result(&runs, "low gain");
    let low = rms(&window(&low_r.trajectory, "qd1", 0.0, 4.0));
    let high2 = rms(&window(&a.trajectory, "qd2", 0.0, 4.0));
    let low2 = rms(&window(&low_r.trajectory, "qd2", 0.0, 4.0));
    eprintln!(
        "noise 0.08 deg/s: RMS q̇1 high gain {:.3} deg/s, low gain {:.3} deg/s (ratio {:.1}); \
         RMS q̇2/q̇1 high {:.3}, low {:.3}",
        deg(high),
        deg(low),
        high / low,
        high2 / high,
        low2 / low
    );
    // The paper's 0.86 against 0.07 deg/s (ratio 12) is one noise realisation over its run; over 4 s
    // the low-gain response, dominated by its slow poles near -3.5 rad/s, has only ~ 4 × 3.5 / π ≈ 5
    // independent samples (RMS uncertain by ~ 1/√(2·5) ≈ 30%): a factor 5 is the claim with that slack.
    assert!(high > 5.0 * low, "high {high}, low {low}");
    for ratio in [high2 / high, low2 / low] {
        // L = (I_points + I_fw) q̇1 + I_fw q̇2, so q̇1 = -q̇2/6 + L/1.5: the ratio is 6 where the noise
        // acts through joint-2 impulses faster than gravity changes L; L's share, larger under the
        // slower low-gain controller, only raises it
        assert!(ratio > 5.8 && ratio < 7.5, "RMS q̇2 / RMS q̇1 = {ratio}");
    }
}

/// §5.5, Fig 11: the applied torque stays within (-2 q̇2 ± 40) N m at every sample; it equals the
/// request exactly where the request is within the limits, and sat2 = 1 exactly where it is not.
#[test]
fn torque_limits_hold_and_saturation_is_flagged() {
    let (_, runs) = run_fixture("saturation.toml");
    let r = &runs[0].1;
    assert_completed("saturation", r);
    let tr = &r.trajectory;
    let (tau, want, sat, qd2) = (
        col(tr, "tau2"),
        col(tr, "tau_cmd2"),
        col(tr, "sat2"),
        col(tr, "qd2"),
    );
    let (max, b) = (40.0, 2.0);
    let mut n_sat = 0;
    for k in 0..tr.len() {
        let centre = -b * qd2[k];
        // 1e-9: rounding of the centre ± 40 N m (the clamp itself is exact)
        assert!(
            (tau[k] - centre).abs() <= max + 1e-9,
            "t = {}: τ2 = {}",
            tr.t()[k],
            tau[k]
        );
        let over = (want[k] - centre).abs() > max;
        assert_eq!(sat[k] == 1.0, over, "t = {}", tr.t()[k]);
        assert!(sat[k] == 0.0 || sat[k] == 1.0);
        if over {
            n_sat += 1;
            assert!(((tau[k] - centre).abs() - max).abs() < 1e-9);
        } else {
            assert_eq!(tau[k], want[k]);
        }
    }
    let peak = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    eprintln!(
        "saturation: {n_sat} of {} samples saturated, peak request {peak:.0} N m",
        tr.len()
    );
    // the fast ramp does saturate, but not everywhere
    assert!(n_sat > 0 && n_sat < tr.len() / 2);
    assert!(peak > 2.0 * max);
}

/// The steady-state error in q2 that a constant bias b in the q1 reading causes (§5.3), from the control
/// law. At rest the true CoM is above the support (true q1 = 0: the flywheel's CoM is on its axis), so
/// the flywheel must get no torque. The controller, seeing q1 = b at rest, measures L = 0, L̈ = 0 and
/// L̇ = -m g cx(b) = m g c sin b, and outputs L⃛ = kd L̇ + kq (q2 - u) with u = 0. Its model gives τ2 = 0
/// only for the L⃛ of the passive robot at q1 = b: the two point masses fall as I q̈1 = L̇ (the free
/// flywheel keeps its spin), so L⃛ = -m g c̈x = m g c cos b q̈1 = m g c cos b L̇ / I. Hence
/// q2 = (m g c cos b / I - kd) L̇ / kq.
///
/// The gains from the poles: the plant (L̈, L̇, L, q2) with input L⃛ and q̇2 = Y1 L + Y2 L̈ (Eq 11), under
/// Eq 27, has the characteristic polynomial s⁴ - kdd s³ - (kd + kq Y2) s² - kL s - kq Y1; matching it to
/// Π (s - λi) = s⁴ + a3 s³ + a2 s² + a1 s + a0 gives kq = -a0 / Y1 and kd = -a2 - kq Y2. Y1 = 1/I_fw,
/// Y2 = -(I_total / I_fw) / (m g c cos q1) (from L = I_total q̇1 + I_fw q̇2 and L̈ = m g c cos q1 q̇1), and
/// Tc² = I_total / (m g c cos q1), all at the sensed q1 = b (the gains are scheduled on it).
fn bias_error(bias: f64, slow: f64) -> f64 {
    let i_total = I_POINTS + I_FLYWHEEL;
    let mgc = M * G * C * bias.cos();
    let tc = (i_total / mgc).sqrt();
    let (y1, y2) = (1.0 / I_FLYWHEEL, -(i_total / I_FLYWHEEL) / mgc);
    let poles = [-1.0 / tc, -20.0, slow, slow];
    let a0: f64 = poles.iter().product();
    let mut a2 = 0.0;
    for i in 0..4 {
        for j in i + 1..4 {
            a2 += poles[i] * poles[j];
        }
    }
    let kq = -a0 / y1;
    let kd = -a2 - kq * y2;
    let ld = M * G * C * bias.sin();
    (mgc / I_POINTS - kd) * ld / kq
}

/// §5.3, Fig 8: a 0.009 rad IMU bias gives a constant error in q2, larger for the low-gain controller
/// (the paper: 0.09 and 0.23 rad), and equal to the closed form of [`bias_error`].
#[test]
fn imu_bias_gives_the_predicted_steady_state_error() {
    let (set, runs) = run_fixture("imu-bias.toml");
    let bias = set.variants[0].spec.sensors.q1_bias;
    let end = set.base.time.end;
    let mut errors = Vec::new();
    for (label, slow, paper) in [("high gain", -20.0, 0.09), ("low gain", -3.5, 0.23)] {
        let r = result(&runs, label);
        assert_completed(label, r);
        let last = window(&r.trajectory, "q2", end - 1.0, end);
        let mean = last.iter().sum::<f64>() / last.len() as f64;
        let std = (last.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / last.len() as f64).sqrt();
        let q1 = window(&r.trajectory, "q1", end - 1.0, end);
        let predicted = bias_error(bias, slow);
        let rel = (mean - predicted) / predicted;
        eprintln!(
            "IMU bias {bias} rad, {label}: q2 settles at {mean:.6} rad (std {std:.1e}), closed form \
             {predicted:.6} rad (relative difference {rel:.1e}), paper {paper} rad; true q1 {:.1e} rad",
            q1.last().unwrap()
        );
        // settled: the slowest closed-loop pole is -1/Tc ≈ -3.1 rad/s, so after 5 s the transient is
        // e^{-15} ≈ 3e-7 of its size
        assert!(std < 1e-4, "{label}: std {std}");
        assert!(mean.abs() > 0.01);
        // the closed form neglects nothing at rest; what is left is the transient (e^{-15} ≈ 3e-7 of
        // the error's size, see above) and the integrator's tolerance (1e-6 relative): 1e-5 relative
        assert!(
            rel.abs() < 1e-5,
            "{label}: simulated {mean}, predicted {predicted}"
        );
        // the paper's numbers are rounded to 0.01 rad, read off its Fig 8
        assert!((mean.abs() - paper).abs() < 0.015, "{label}: {mean}");
        // the robot is really balanced: its true q1 is 0
        assert!(q1.iter().all(|x| x.abs() < 1e-4));
        errors.push(mean.abs());
    }
    assert!(errors[1] > 2.0 * errors[0]);
}

/// The online preview filter (what a robot runs, one tick at a time) against the exact acausal filter,
/// both under a 1 kHz servo. The preview holds the command constant beyond its horizon H, which costs
/// e^{-H/Tc} × (the command's variation beyond the horizon, ≤ 1.3 rad here: 0 to 1, then a 0.3 rad sine)
/// in qf; its piecewise-linear samples add dt²/8 max|q̈c| ≈ 1e-6 × 36 / 8 ≈ 5e-6 rad (the smooth step's
/// q̈c peaks at 5.77 rad / (0.4 s)²) plus dt²|Δq̇c|/(4Tc) ≈ 1.5e-6 at each end of the sine. With the
/// default H = 4 Tc the truncation (≤ 0.024 rad) dominates; with H = 8 Tc (2.6 s) it is ≤ 4.4e-4 rad and
/// q2 agrees to a few mrad.
#[test]
fn online_filter_agrees_with_the_exact_one() {
    let (set, runs) = run_fixture("filters.toml");
    let exact = result(&runs, "exact");
    let long = result(&runs, "online");
    let short = result(&runs, "online, 4 Tc");
    for (l, r) in &runs {
        assert_completed(l, r);
    }
    let tc = exact.Tc_filter;
    let variation = 1.3;
    let smooth =
        1e-6 * 5.77 / (0.4 * 0.4) / 8.0 + 2.0 * 1e-6 * (std::f64::consts::TAU * 0.3) / (4.0 * tc);
    let h_long = set.variants[1].spec.controller.filter.horizon.unwrap();
    for (label, r, h) in [("8 Tc", long, h_long), ("4 Tc", short, 4.0 * tc)] {
        let eqf = max_diff(exact, r, "qf");
        let e = max_diff(exact, r, "q2");
        let bound = (-h / tc).exp() * variation + smooth;
        eprintln!(
            "online ({label}, H = {h:.3} s) vs exact filter at 1 kHz: max |Δqf| = {eqf:.2e} rad \
             (bound {bound:.2e}), max |Δq2| = {e:.2e} rad"
        );
        assert!(eqf <= bound, "{label}: max |Δqf| = {eqf} > {bound}");
        if label == "8 Tc" {
            assert!(e < 5e-3, "max |Δq2| = {e}");
        }
    }
}

/// §6.1: the triple pendulum balances with y2 = q2, y3 = q3, has its balance motion redefined as the
/// direction W = (1, -1) (the paper's "y2 = q2 - q3": q2 and q3 move oppositely) at t = 2 s, and keeps
/// balancing and tracking small commands in the new coordinates, where y2 = q2 and y3 = q3 + q2 (y = G⁻¹ q:
/// y2 = q_pivot / W_pivot, y3 = q3 - W3 y2).
#[test]
fn triple_pendulum_survives_a_redefinition_of_y2() {
    let (_, runs) = run_fixture("triple-redefine.toml");
    let r = &runs[0].1;
    assert_completed("triple", r);
    let tr = &r.trajectory;
    let (t, q2, q3) = (tr.t(), col(tr, "q2"), col(tr, "q3"));
    let (y2, y2c) = (col(tr, "y2"), col(tr, "y2c"));
    let last = tr.len() - 1;
    assert!((t[last] - 4.0).abs() < 1e-9);
    let y3 = col(tr, "y3");
    // before the redefinition y3 = q3, after it y3 = q2 + q3 (y2 = q2 throughout); 1e-12: rounding
    let k1 = t.iter().position(|&x| x >= 1.9).unwrap();
    assert!((y2[k1] - q2[k1]).abs() < 1e-12 && (y3[k1] - q3[k1]).abs() < 1e-12);
    assert!((y2[last] - q2[last]).abs() < 1e-12);
    assert!((y3[last] - (q2[last] + q3[last])).abs() < 1e-12);
    // the move after the redefinition is in the new coordinates: q3 goes opposite to q2
    assert!(
        q2[last] > 0.05 && q3[last] < -0.05,
        "q2 {}, q3 {}",
        q2[last],
        q3[last]
    );
    // the last move (0.1 rad, ending at 3 s) is tracked: the y2 response is 1/(1 + 0.05 s), settled to
    // e^{-20} after 1 s, so only the filter's and the nonlinearity's small errors remain
    let e = (y2[last] - y2c[last]).abs();
    let lean = col(tr, "lean").iter().fold(0.0f64, |m, x| m.max(x.abs()));
    eprintln!("triple pendulum: final |y2 - y2c| = {e:.2e} rad, peak lean {lean:.3} rad");
    assert!(e < 5e-3, "final y2 error {e}");
    assert!(lean < 0.3);
}
