//! The noise realisations pinned: the sensor noise of Figs 10 and 11 (§5.5) comes from ChaCha8 seeded
//! with `sensors.seed`, one standard normal variate per draw (by default one draw per control tick) by
//! Box-Muller on two uniform draws. Its stream is a property of the `rand` and `rand_chacha` crates (the ChaCha8 key stream and
//! the conversion of 64 random bits to an f64 in [0, 1)), so a dependency upgrade could change it, and
//! with it every noisy result, without any test of the physics noticing.
//!
//! The values below were computed once and written in; they were recorded with rand 0.8.8 /
//! rand_chacha 0.3.1, and rand 0.10.5 / rand_chacha 0.10.0 give the same ones. **If one of these tests
//! fails, the noise realisations (Figs 10 and 11, the seed spreads of `docs/results`) have changed: the
//! results must be regenerated and the README's noisy numbers checked, not these values edited alone.**

use std::path::PathBuf;
use tiptoe_sim::overrides::Override;
use tiptoe_sim::scenario::ScenarioSource;

/// Fig 10's seed.
const SEED: u64 = 2017;

/// The first uniform draws of ChaCha8 seeded with 2017, as the servo makes them (f64 in [0, 1)).
#[test]
fn chacha8_uniform_draws_from_fig10s_seed() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(SEED);
    let got: Vec<f64> = (0..4).map(|_| rng.random::<f64>()).collect();
    let want: [f64; 4] = [
        0.5979249246514684,
        0.9203002790079082,
        0.2531231631142413,
        0.13201020521624318,
    ];
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        // the same bits: a uniform draw is one u64 scaled by 2^-53, nothing to round
        assert_eq!(g.to_bits(), w.to_bits(), "draw {k}: {g:?}, recorded {w:?}");
    }
}

/// Fig 10's scenario ("q2 fast", seed 2017) cut before its first command: from the balanced start at
/// t = -2 s the robot moves only by the exact filter's anticipation (the same in every run) and the
/// noise on the q̇1 reading. q1 and q̇1 at t = 0 against the same run without noise: the difference is
/// the response to this realisation alone.
#[test]
fn fig10s_noise_response_at_t_0() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/fig10-fig11-servo-noise-saturation.toml");
    let src = ScenarioSource::read(&path).unwrap_or_else(|e| panic!("{e}"));
    let at_0 = |noise: f64| {
        let ov: Vec<Override> = [
            "time.end=0.0".to_string(),
            format!("sensors.qd1_noise_rms={noise}"),
        ]
        .iter()
        .map(|s| Override::parse(s).unwrap())
        .collect();
        let s = src
            .variant(Some("q2 fast"), &ov)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.spec.sensors.seed, SEED);
        let r = tiptoe_sim::sim::run(&s, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        let t = &r.trajectory;
        let last = t.len() - 1;
        assert_eq!(t.t()[last], 0.0);
        (t.col("q1").unwrap()[last], t.col("qd1").unwrap()[last])
    };
    let (q1, qd1) = at_0(0.08);
    let (q1_clean, qd1_clean) = at_0(0.0);
    let got = [q1 - q1_clean, qd1 - qd1_clean];
    // Recorded when the q1 error became the exact integral of the q̇1 noise up to the reading (issue
    // 14's servo; it had been ahead by one period's draw: -5.507644023597371e-4, -3.0138270724003394e-3)
    let want: [f64; 2] = [-5.422803841757867e-4, -2.993277122646111e-3];
    for (name, (g, w)) in ["q1", "qd1"].iter().zip(got.iter().zip(want)) {
        // A different realisation changes these by their own size; 1e-9 relative leaves room only
        // for the last bits of the libm functions and the integrator's arithmetic on another machine.
        assert!(
            (g - w).abs() <= 1e-9 * w.abs(),
            "{name}: noise response {g:e}, recorded {w:e}"
        );
    }
}
