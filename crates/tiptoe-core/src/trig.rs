//! The sines and cosines of many angles at once, for the kinematics.
//!
//! Every revolute body of a pose costs the sine and cosine of its absolute angle, and the angles of
//! a tree are known before any other part of its pose (they are sums, `kinematics.rs`). The C
//! library's `sincos` takes one angle per call: on the 64-link chain's control period its 64 calls
//! were 15 % of the time (`perf record`), and a call clobbers every floating-point register.
//! [`sin_cos_into`] evaluates all the angles in one loop without branches, calls or tables, which the
//! compiler runs two angles to an instruction (SSE2, the baseline of x86-64), or four where the CPU
//! has AVX2 (chosen at run time; the same operations on each angle, so the same bits).
//!
//! The method is the classic one of fdlibm (Sun, 1993; FreeBSD's msun), written for a loop:
//!
//! 1. reduction: `n` = the integer nearest x·2/π, and `x - n·π/2` as a sum `r + tail` of two
//!    doubles, with π/2 in three pieces of at most 32 significant bits and a tail (Cody and Waite),
//!    so that each product `n·piece` is exact for `|n| < 2²⁰`, and each subtraction's rounding error
//!    kept (Knuth's two-sum);
//! 2. `sin` and `cos` of `r + tail` (`|r| ≤ π/4`) by fdlibm's minimax polynomials of degree 13 and
//!    14, each within one unit in the last place;
//! 3. the quadrant `n mod 4` swaps the two and sets their signs, by bit operations.
//!
//! Batches of fewer than [`BATCH_FROM`] angles, and batches with an angle beyond [`REDUCED_UP_TO`]
//! radians, an infinity or a NaN, take the C library's `sin_cos`, angle by angle (one comparison per
//! angle decides). The fixed-size passes of short chains (`rnea.rs`) call the C library in their
//! own loop, as these short batches do, so their results are the generic passes' bit for bit.
//!
//! Tested against the C library: within one unit in the last place on a million random angles up to
//! 2¹⁹ rad and at the doubles around the multiples of π/2 (where the reduction cancels the most
//! digits); signed zeros at ±0; `sin² + cos² = 1` and the symmetries; the library's own results
//! for short batches, large angles and non-finite ones.

/// Angles up to this magnitude (rad) are reduced in-line; beyond, the C library's `sin_cos` takes
/// the batch. 2¹⁹: `n` stays under 2²⁰ (the exact products of the reduction) with room.
pub const REDUCED_UP_TO: f64 = 524_288.0;

/// `cs[i] = (cos θ_i, sin θ_i)` for every angle of `theta` (rad), within one unit in the last place
/// of the C library's. Panics if the lengths differ.
#[inline]
pub fn sin_cos_into(theta: &[f64], cs: &mut [(f64, f64)]) {
    assert_eq!(
        theta.len(),
        cs.len(),
        "sin_cos_into: slices of different lengths"
    );
    // `!(a <= b)` is true for NaN too
    if theta.len() >= BATCH_FROM
        && theta
            .iter()
            .fold(true, |ok, t| ok & (t.abs() <= REDUCED_UP_TO))
    {
        batch(theta, cs);
    } else {
        for (t, out) in theta.iter().zip(cs.iter_mut()) {
            *out = library_cos_sin(*t);
        }
    }
}

/// The loop of [`sin_cos_into`], compiled twice on x86-64: for AVX2 where the CPU has it (four
/// angles to an instruction, checked at run time), else for the baseline SSE2 (two). Both do the
/// same IEEE operations in the same order on each angle (no fused multiply-add: Rust never fuses
/// `a * b + c` by itself, and AVX2 alone has none), so they give the same bits (tested).
#[inline]
fn batch(theta: &[f64], cs: &mut [(f64, f64)]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above
        unsafe { batch_avx2(theta, cs) };
        return;
    }
    batch_loop(theta, cs);
}

/// [`batch_loop`] compiled for AVX2. Safety: only for a CPU with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn batch_avx2(theta: &[f64], cs: &mut [(f64, f64)]) {
    batch_loop(theta, cs);
}

/// `cs[i] = cos_sin(theta[i])`, in-line into each of [`batch`]'s two versions.
#[inline(always)]
fn batch_loop(theta: &[f64], cs: &mut [(f64, f64)]) {
    for (t, out) in theta.iter().zip(cs.iter_mut()) {
        *out = cos_sin(*t);
    }
}

/// (cos x, sin x) from the C library: what [`sin_cos_into`] gives for a short batch, and what the
/// fixed-size passes of short chains (`rnea.rs`) call body by body, so that both give the same bits.
#[inline(always)]
pub(crate) fn library_cos_sin(x: f64) -> (f64, f64) {
    let (s, c) = x.sin_cos();
    (c, s)
}

/// The fewest angles [`sin_cos_into`] evaluates in its loop; fewer take the C library's `sin_cos`,
/// one by one, whose calls then overlap. Measured (the control period, alternate runs): an 8-link
/// chain's is the same either way (0.50 µs), a 64-link chain's 5 % shorter in the loop.
pub const BATCH_FROM: usize = 8;

/// 1.5 · 2⁵²: added to and subtracted from y (|y| < 2⁵¹), it rounds y to the nearest integer, and
/// the low bits of the sum's representation are that integer's.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
// fdlibm's constants (e_rem_pio2.c, k_sin.c, k_cos.c), as it prints them; the test
// `the_constants_are_fdlibms_to_the_bit` checks each against its bit pattern there.
/// 2/π (fdlibm's `invpio2` is the same double).
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// π/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T: the first three have 31, 32 and 28 significant bits, so
/// n·PIO2_k is exact for |n| < 2²⁰.
#[allow(clippy::excessive_precision)]
const PIO2_1: f64 = 1.57079632673412561417e+00;
#[allow(clippy::excessive_precision)]
const PIO2_2: f64 = 6.07710050630396597660e-11;
#[allow(clippy::excessive_precision)]
const PIO2_3: f64 = 2.02226624871116645580e-21;
#[allow(clippy::excessive_precision)]
const PIO2_3T: f64 = 8.47842766036889956997e-32;
/// sin r ≈ r + S1 r³ + ... + S6 r¹³ on |r| ≤ π/4 (k_sin).
#[allow(clippy::excessive_precision)]
const S: [f64; 6] = [
    -1.66666666666666324348e-01,
    8.33333333332248946124e-03,
    -1.98412698298579493134e-04,
    2.75573137070700676789e-06,
    -2.50507602534068634195e-08,
    1.58969099521155010221e-10,
];
/// cos r ≈ 1 - r²/2 + C1 r⁴ + ... + C6 r¹⁴ on |r| ≤ π/4 (k_cos).
#[allow(clippy::excessive_precision)]
const C: [f64; 6] = [
    4.16666666666666019037e-02,
    -1.38888888888741095749e-03,
    2.48015872894767294178e-05,
    -2.75573143513906633035e-07,
    2.08757232129817482790e-09,
    -1.13596475577881948265e-11,
];

/// a - b = s + e exactly (Knuth's two-sum, whatever the magnitudes).
#[inline(always)]
fn two_diff(a: f64, b: f64) -> (f64, f64) {
    let s = a - b;
    let bv = s - a;
    let av = s - bv;
    (s, (a - av) - (b + bv))
}

/// (cos x, sin x) for |x| ≤ [`REDUCED_UP_TO`], without branches.
#[inline(always)]
fn cos_sin(x: f64) -> (f64, f64) {
    // 1. n, and x - n π/2 = r + tail: each n·PIO2_k exact, each difference's rounding error kept
    let shifted = x * TWO_OVER_PI + ROUNDER;
    let n = shifted - ROUNDER;
    let quadrant = shifted.to_bits();
    let r0 = x - n * PIO2_1; // exact (Sterbenz)
    let (r1, e2) = two_diff(r0, n * PIO2_2);
    let (r2, e3) = two_diff(r1, n * PIO2_3);
    // x - n π/2 = r2 - w; as fdlibm, a subtrahend, so that -0 stays -0
    let w = n * PIO2_3T - (e2 + e3);
    let r = r2 - w;
    let tail = (r2 - r) - w;
    // 2. the kernels on r + tail
    let z = r * r;
    let zz = z * z;
    let v = z * r;
    let ps = S[1] + z * (S[2] + z * S[3]) + z * zz * (S[4] + z * S[5]);
    let sin_r = r - ((z * (0.5 * tail - v * ps) - tail) - v * S[0]);
    let pc = z * (C[0] + z * (C[1] + z * C[2])) + zz * zz * (C[3] + z * (C[4] + z * C[5]));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let cos_r = one_minus + (((1.0 - one_minus) - hz) + (z * pc - r * tail));
    // 3. the quadrant: odd swaps; sin negative in quadrants 2, 3; cos in 1, 2
    let odd = quadrant & 1 == 1;
    let (s, c) = if odd { (cos_r, sin_r) } else { (sin_r, cos_r) };
    let s_sign = (quadrant & 2) << 62;
    let c_sign = (quadrant.wrapping_add(1) & 2) << 62;
    (
        f64::from_bits(c.to_bits() ^ c_sign),
        f64::from_bits(s.to_bits() ^ s_sign),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Distance in units in the last place between a and b (of the larger's binade; 0 for equal).
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let scale = a.abs().max(b.abs());
        // one ulp of the larger magnitude, floored at the smallest normal's (zeros of sin, cos)
        let ulp = (scale.to_bits() & 0x7ff0_0000_0000_0000).max(1 << 52);
        let ulp = f64::from_bits(ulp) * f64::EPSILON;
        (a - b).abs() / ulp
    }

    fn libm(theta: &[f64]) -> Vec<(f64, f64)> {
        theta
            .iter()
            .map(|t| {
                let (s, c) = t.sin_cos();
                (c, s)
            })
            .collect()
    }

    /// `sin_cos_into` on `theta`, repeated to a batch long enough for the loop of its own.
    fn ours(theta: &[f64]) -> Vec<(f64, f64)> {
        let batch: Vec<f64> = theta
            .iter()
            .cycle()
            .take(theta.len().max(BATCH_FROM))
            .copied()
            .collect();
        let mut cs = vec![(0.0, 0.0); batch.len()];
        sin_cos_into(&batch, &mut cs);
        cs.truncate(theta.len());
        cs
    }

    /// The AVX2 build of the loop and the baseline one give the same bits (where this CPU has AVX2;
    /// elsewhere only the baseline runs, and there is nothing to compare).
    #[test]
    fn the_avx2_loop_gives_the_baseline_loops_bits() {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            // lengths that leave every remainder of the vector loops, angles of every size reduced
            for len in [8, 9, 10, 11, 64, 67, 1001] {
                let theta: Vec<f64> = (0..len)
                    .map(|k| {
                        let scale = [1.0, 10.0, 1e3, REDUCED_UP_TO][k % 4];
                        rng.random_range(-scale..=scale)
                    })
                    .collect();
                let (mut a, mut b) = (vec![(0.0, 0.0); len], vec![(0.0, 0.0); len]);
                batch_loop(&theta, &mut a);
                // SAFETY: the CPU has AVX2, checked above
                unsafe { batch_avx2(&theta, &mut b) };
                for ((t, x), y) in theta.iter().zip(&a).zip(&b) {
                    assert!(
                        x.0.to_bits() == y.0.to_bits() && x.1.to_bits() == y.1.to_bits(),
                        "θ = {t:e}: baseline {x:?}, AVX2 {y:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_constants_are_fdlibms_to_the_bit() {
        let bits = [
            (TWO_OVER_PI, 0x3FE4_5F30_6DC9_C883_u64),
            (PIO2_1, 0x3FF9_21FB_5440_0000),
            (PIO2_2, 0x3DD0_B461_1A60_0000),
            (PIO2_3, 0x3BA3_198A_2E00_0000),
            (PIO2_3T, 0x397B_839A_2520_49C1),
            (S[0], 0xBFC5_5555_5555_5549),
            (S[1], 0x3F81_1111_1110_F8A6),
            (S[2], 0xBF2A_01A0_19C1_61D5),
            (S[3], 0x3EC7_1DE3_57B1_FE7D),
            (S[4], 0xBE5A_E5E6_8A2B_9CEB),
            (S[5], 0x3DE5_D93A_5ACF_D57C),
            (C[0], 0x3FA5_5555_5555_554C),
            (C[1], 0xBF56_C16C_16C1_5177),
            (C[2], 0x3EFA_01A0_19CB_1590),
            (C[3], 0xBE92_7E4F_809C_52AD),
            (C[4], 0x3E21_EE9E_BDB4_B1C4),
            (C[5], 0xBDA8_FAE9_BE88_38D4),
        ];
        for (k, (x, b)) in bits.into_iter().enumerate() {
            assert_eq!(x.to_bits(), b, "constant {k}");
        }
        // the pieces of π/2 are short enough for exact products with n < 2²⁰
        for p in [PIO2_1, PIO2_2, PIO2_3] {
            assert!(p.to_bits().trailing_zeros() >= 20);
        }
    }

    #[test]
    fn within_an_ulp_of_the_c_library_on_a_million_angles() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        for range in [1.0, 4.0, 100.0, 1e4, REDUCED_UP_TO] {
            let theta: Vec<f64> = (0..200_000)
                .map(|_| rng.random_range(-range..range))
                .collect();
            for ((c, s), (lc, ls)) in ours(&theta).into_iter().zip(libm(&theta)) {
                worst = worst.max(ulps(c, lc)).max(ulps(s, ls));
            }
        }
        assert!(worst <= 1.0, "worst difference {worst} ulp");
    }

    #[test]
    fn near_the_multiples_of_half_pi_and_at_small_angles() {
        // the doubles around k π/2, where the reduction cancels the most digits, and tiny angles
        let mut theta = vec![0.0, -0.0, 1e-300, -1e-300, 1e-9, 5e-324, f64::MIN_POSITIVE];
        for k in -2000..=2000 {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            let mut y = x;
            for _ in 0..4 {
                theta.push(y);
                y = y.next_up();
            }
            y = x;
            for _ in 0..4 {
                y = y.next_down();
                theta.push(y);
            }
        }
        let mut worst: f64 = 0.0;
        for ((c, s), (lc, ls)) in ours(&theta).into_iter().zip(libm(&theta)) {
            worst = worst.max(ulps(c, lc)).max(ulps(s, ls));
        }
        assert!(worst <= 1.0, "worst difference {worst} ulp");
        // signed zeros and the exact values at 0
        let z = ours(&[0.0, -0.0]);
        assert_eq!(z[0], (1.0, 0.0));
        assert!(z[0].1.is_sign_positive() && z[1].1.is_sign_negative() && z[1].0 == 1.0);
    }

    #[test]
    fn the_pythagorean_identity_and_the_symmetries_hold() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let theta: Vec<f64> = (0..100_000)
            .map(|_| rng.random_range(-50.0..50.0))
            .collect();
        let neg: Vec<f64> = theta.iter().map(|t| -t).collect();
        for ((c, s), (cn, sn)) in ours(&theta).into_iter().zip(ours(&neg)) {
            assert!((c * c + s * s - 1.0).abs() <= 4.0 * f64::EPSILON);
            assert_eq!((c, s), (cn, -sn));
        }
    }

    #[test]
    fn short_batches_take_the_c_library() {
        let theta = [0.3, -0.7801146906812164, 2.0, 1e-3, 5.5, -4.0, 0.9];
        assert!(theta.len() < BATCH_FROM);
        let mut cs = [(0.0, 0.0); 7];
        sin_cos_into(&theta, &mut cs);
        assert_eq!(cs.to_vec(), libm(&theta));
        // and this batch has an angle on which the loop and the library differ, so the test can fail
        assert_ne!(ours(&theta), libm(&theta));
    }

    #[test]
    fn large_and_non_finite_angles_take_the_c_library() {
        let theta = [1e6, -3e9, 0.5];
        assert_eq!(ours(&theta), libm(&theta));
        let bad = ours(&[f64::NAN, 1.0]);
        assert!(bad[0].0.is_nan() && bad[0].1.is_nan());
        assert_eq!(bad[1], libm(&[1.0])[0]);
        let inf = ours(&[f64::INFINITY]);
        assert!(inf[0].0.is_nan() && inf[0].1.is_nan());
        // the boundary itself is reduced in-line, and agrees
        let edge = [REDUCED_UP_TO, -REDUCED_UP_TO];
        for ((c, s), (lc, ls)) in ours(&edge).into_iter().zip(libm(&edge)) {
            assert!(ulps(c, lc) <= 1.0 && ulps(s, ls) <= 1.0);
        }
    }
}
