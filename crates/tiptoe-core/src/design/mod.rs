//! Linear design and analysis of the balance controller (§4, Eqs 27-40) and of the motion
//! controller's PD gains (§6.1). Pure mathematics: no robot dynamics.
//!
//! The plant enters only through its two gains Y1, Y2 (Eq 12) and the toppling time constant Tc
//! (Tc² = -Y2/Y1, Eq 20), all held constant at the configuration of interest: the approximate
//! linearization of §4.1. With the control law of Eq 27,
//!
//! `L⃛ = kdd L̈ + kd L̇ + kL L + kq (q2 - u)`,
//!
//! the closed loop on the state `[L̈, L̇, L, q2]` is Eq 29, its characteristic polynomial Eq 30, and
//! pole placement (Eqs 31-32) gives the gains of Eq 33. The input `u = q + α1 q̇ + α2 q̈` (Eq 28, or
//! Eq 39 with the acausally filtered command) adds up to two designer-chosen zeros.
//!
//! The paper's design (§6.1): one pole at -1/Tc, three at -20 rad/s, two zeros at -20 rad/s, the
//! acausal filter on: the transfer function from `qc` to `q2` is exactly `1/(1 + 0.05 s)`.
//!
//! ```
//! use tiptoe_core::design::{Design, LinearPlant, PoleSet, ZeroSet};
//! // the flywheel on a stick at q1 = 0 (§5): Y1, Y2, and Tc from Eq 20, 0.319275 s
//! let plant = LinearPlant::new(4.0, -0.407747);
//! let d = Design::new(&PoleSet::parse("-1/Tc,-20,-20,-20")?, &ZeroSet::parse("-20,-20")?, &plant)?;
//! assert!((d.alpha1 - 0.1).abs() < 1e-12 && (d.alpha2 - 0.0025).abs() < 1e-12);
//! assert!((d.dc_gain - 1.0).abs() < 1e-12);
//! assert!((d.ramp_delay.unwrap() - 0.05).abs() < 1e-12);
//! assert_eq!(d.tf_reduced.den.coeffs().len(), 2); // 1/(1 + 0.05 s)
//! # Ok::<(), tiptoe_core::Error>(())
//! ```
//!
//! Units: L is angular momentum about the support point, N·m·s; q2 is in rad; poles and zeros are
//! in rad/s (1/s); time in s.
#![allow(non_snake_case)]

use serde::Serialize;

use crate::error::{Error, Result};

pub use nalgebra::Complex;

/// A complex frequency (pole, zero or Laplace variable `s`), rad/s.
pub type C64 = Complex<f64>;

pub(crate) fn design_err(reason: impl Into<String>) -> Error {
    Error::Design {
        reason: reason.into(),
    }
}

/// `+0` rather than `-0` when printing.
pub(crate) fn no_neg_zero(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x
    }
}

/// The linearised plant of §4.1 at the configuration of interest, as one value: its two gains
/// Y1 (rad/(N·m·s²)) and Y2 (rad/(N·m)) of Eq 12 and the time constant of toppling Tc (s), which
/// resolves a `-1/Tc` pole and which Eq 20 ties to them (Tc² = -Y2/Y1). A controller may design with a
/// Tc other than Eq 20's (a latched one where c_y ≤ 0): [`LinearPlant::with_Tc`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearPlant {
    /// Y1 (rad/(N·m·s²)), Eq 12.
    pub Y1: f64,
    /// Y2 (rad/(N·m)), Eq 12.
    pub Y2: f64,
    /// Tc (s).
    pub Tc: f64,
}

impl LinearPlant {
    /// The plant with Tc = √(-Y2/Y1) (Eq 20); NaN where that is not real (the design checks it).
    pub fn new(Y1: f64, Y2: f64) -> LinearPlant {
        LinearPlant {
            Y1,
            Y2,
            Tc: (-Y2 / Y1).sqrt(),
        }
    }

    /// The plant with the Tc given (s).
    pub fn with_Tc(Y1: f64, Y2: f64, Tc: f64) -> LinearPlant {
        LinearPlant { Y1, Y2, Tc }
    }
}

mod feedforward;
mod placement;
mod poles;
mod transfer;

pub use feedforward::*;
pub use placement::*;
pub use poles::*;
pub use transfer::*;

// ---------------------------------------------------------------------------------------------
// The design bundle
// ---------------------------------------------------------------------------------------------

/// A complete balance-controller design at one configuration, for reporting (JSON via serde).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    /// The pole specification as given (e.g. `-1/Tc,-20,-20,-20`).
    pub pole_spec: PoleSet,
    /// The zero specification as given (e.g. `-20,-20`, or `none`).
    pub zero_spec: ZeroSet,
    /// The requested poles λ1..λ4 resolved with Tc, `[re, im]` in rad/s (Eq 32).
    pub poles_requested: [[f64; 2]; 4],
    /// The closed-loop poles computed from the gains as eigenvalues of the Eq 29 matrix,
    /// `[re, im]` in rad/s; they equal `poles_requested` up to eigenvalue rounding.
    pub poles: [[f64; 2]; 4],
    /// All zeros of the chosen transfer function (`[re, im]`, rad/s): the chosen feedforward zeros,
    /// and the mechanism's -1/Tc (with the filter, Eq 40) or ±1/Tc (without, Eq 38).
    pub zeros: Vec<[f64; 2]>,
    /// The feedback gains (Eq 33).
    pub gains: BalanceGains,
    /// Velocity feedforward gain α1, s (Eqs 28, 39).
    pub alpha1: f64,
    /// Acceleration feedforward gain α2, s² (Eqs 28, 39).
    pub alpha2: f64,
    /// Toppling time constant, s (Eq 20).
    pub Tc: f64,
    /// Plant gain Y1, rad/(N·m·s²) (Eq 12).
    pub Y1: f64,
    /// Plant gain Y2, rad/(N·m) (Eq 12).
    pub Y2: f64,
    /// Coefficients `[a0, a1, a2, a3]` of the characteristic polynomial, s^(k-4) (Eq 31).
    pub a: [f64; 4],
    /// Whether the chosen transfer function is the one with the acausal filter (Eq 40).
    pub filtered: bool,
    /// `qc → q2` without the acausal filter (Eq 38).
    pub tf_without_filter: TransferFunction,
    /// `qc → q2` with the acausal filter (Eq 40).
    pub tf_with_filter: TransferFunction,
    /// The chosen transfer function after cancelling coinciding poles and zeros (relative
    /// distance ≤ 1e-9 between the exact requested values), in time-constant form: for the
    /// paper's design `1/(1 + 0.05 s)`.
    pub tf_reduced: TransferFunction,
    /// DC gain of the chosen transfer function (always 1 here: N(0) = D(0) = a0).
    pub dc_gain: f64,
    /// Ramp delay of the chosen transfer function, s ([`TransferFunction::ramp_delay`]).
    pub ramp_delay: Option<f64>,
}

fn pair(z: &C64) -> [f64; 2] {
    [z.re, z.im]
}

impl Design {
    /// The design with the acausal filter (Eq 40, the paper's preview controller) as the chosen
    /// transfer function, for poles `poles`, zeros `zeros`, plant gains `Y1` (rad/(N·m·s²)),
    /// `Y2` (rad/(N·m)) and `Tc` (s).
    ///
    /// Errors: `Y1 = 0` or non-finite plant gains; `-Y2/Y1 ≤ 0` (Tc not real, §3.2); `Tc`
    /// disagreeing with Eq 20 (`Tc² = -Y2/Y1`) by more than 1e-4 relative (the closed forms of
    /// Eqs 37-40 assume it; 1e-4 allows a Tc printed to 5 or more digits); bad poles or zeros.
    pub fn new(poles: &PoleSet, zeros: &ZeroSet, plant: &LinearPlant) -> Result<Design> {
        Design::build(poles, zeros, plant, true)
    }

    /// As [`Design::new`], with the transfer function without the filter (Eq 38) as the chosen one.
    pub fn new_unfiltered(poles: &PoleSet, zeros: &ZeroSet, plant: &LinearPlant) -> Result<Design> {
        Design::build(poles, zeros, plant, false)
    }

    fn build(
        poles: &PoleSet,
        zeros: &ZeroSet,
        plant: &LinearPlant,
        filtered: bool,
    ) -> Result<Design> {
        let LinearPlant { Y1, Y2, Tc } = *plant;
        check_plant(Y1, Y2)?;
        let tc2 = -Y2 / Y1;
        if tc2 <= 0.0 || !tc2.is_finite() {
            return Err(design_err(format!(
                "-Y2/Y1 = {tc2} ≤ 0: Tc is not real (c_y ≤ 0, §3.2); the robot is not balancing \
                 above its support"
            )));
        }
        check_tc(Tc)?;
        if (Tc * Tc - tc2).abs() > 1e-4 * tc2 {
            return Err(design_err(format!(
                "Tc = {Tc} s disagrees with Eq 20: sqrt(-Y2/Y1) = {} s",
                tc2.sqrt()
            )));
        }
        let lambda = poles.resolve(Tc)?;
        let a = characteristic_coefficients(&lambda)?;
        let gains = BalanceGains::new(&a, Y1, Y2)?;
        let eig = closed_loop_poles(&gains, Y1, Y2)?;
        check_realised(&lambda, &eig)?;
        let z_ff = zeros.resolve(Tc)?;
        let ff = FeedforwardGains::from_zeros(&z_ff)?;
        let tf_without_filter = TransferFunction::qc_to_q2(&a, Tc, &ff);
        let tf_with_filter = TransferFunction::qc_to_q2_filtered(&a, Tc, &ff);
        let mut all_zeros = z_ff;
        all_zeros.push(C64::new(-1.0 / Tc, 0.0));
        if !filtered {
            all_zeros.push(C64::new(1.0 / Tc, 0.0));
        }
        let chosen = if filtered {
            &tf_with_filter
        } else {
            &tf_without_filter
        };
        let dc_gain = chosen.dc_gain();
        let ramp_delay = chosen.ramp_delay();
        // Cancel coinciding pole-zero pairs among the exact values.
        let mut rem_poles: Vec<C64> = lambda.to_vec();
        let mut rem_zeros: Vec<C64> = Vec::new();
        for z in &all_zeros {
            let hit = rem_poles
                .iter()
                .position(|p| (p - z).norm() <= 1e-9 * p.norm().max(z.norm()));
            match hit {
                Some(i) => {
                    rem_poles.remove(i);
                }
                None => rem_zeros.push(*z),
            }
        }
        let tf_reduced = TransferFunction::from_zeros_poles(dc_gain, &rem_zeros, &rem_poles)?;
        Ok(Design {
            pole_spec: poles.clone(),
            zero_spec: zeros.clone(),
            poles_requested: lambda.map(|p| pair(&p)),
            poles: eig.map(|p| pair(&p)),
            zeros: all_zeros.iter().map(pair).collect(),
            gains,
            alpha1: ff.alpha1,
            alpha2: ff.alpha2,
            Tc,
            Y1,
            Y2,
            a,
            filtered,
            tf_without_filter,
            tf_with_filter,
            tf_reduced,
            dc_gain,
            ramp_delay,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};
    use proptest::prelude::*;

    /// Flywheel on a stick at q1 = 0 (§5, ERRATA): Y1 (rad/(N·m·s²)), Y2 (rad/(N·m)).
    const Y1: f64 = 4.0;
    const Y2: f64 = -0.407747;
    /// Tc exactly consistent with Eq 20 for the values above (0.3192748...; the ERRATA's 0.319275 is
    /// this rounded to 6 digits).
    fn tc() -> f64 {
        (-Y2 / Y1).sqrt()
    }

    fn c(re: f64, im: f64) -> C64 {
        C64::new(re, im)
    }

    /// Largest distance from each requested pole to its nearest not-yet-used computed pole
    /// (greedy multiset matching), relative to `scale`.
    fn match_err(requested: &[C64], got: &[C64], scale: f64) -> f64 {
        assert_eq!(requested.len(), got.len());
        let mut used = vec![false; got.len()];
        let mut worst = 0.0f64;
        for r in requested {
            let (k, d) = got
                .iter()
                .enumerate()
                .filter(|(k, _)| !used[*k])
                .map(|(k, g)| (k, (g - r).norm()))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap();
            used[k] = true;
            worst = worst.max(d / scale);
        }
        worst
    }

    fn design_err_text(e: Error) -> String {
        match e {
            Error::Design { reason } => reason,
            other => panic!("expected Error::Design, got {other:?}"),
        }
    }

    // ---------------------------------------------------------------- parsing

    #[test]
    fn parses_the_cli_forms() {
        let p = PoleSet::parse("-1/Tc,-20,-20,-20").unwrap();
        assert_eq!(
            p.poles(),
            &[
                Pole::MinusInvTc,
                Pole::Real(-20.0),
                Pole::Real(-20.0),
                Pole::Real(-20.0)
            ]
        );
        assert_eq!(p.to_string(), "-1/Tc,-20,-20,-20");
        let p = PoleSet::parse("  -1/tc , -5 + 3i ,-20 ").unwrap();
        assert_eq!(
            p.poles(),
            &[
                Pole::MinusInvTc,
                Pole::ComplexPair { re: -5.0, im: 3.0 },
                Pole::Real(-20.0)
            ]
        );
        assert_eq!(p.to_string(), "-1/Tc,-5+3i,-20");
        // A complex entry with either sign stands for the pair; j works as i; exponents work.
        let q = PoleSet::parse("-1/Tc,-5-3j,-2e1").unwrap();
        assert_eq!(q, p);
        let r = p.resolve(0.5).unwrap();
        assert_eq!(
            r,
            [c(-2.0, 0.0), c(-5.0, 3.0), c(-5.0, -3.0), c(-20.0, 0.0)]
        );
        // A repeated pair is the same entry twice; unit imaginary parts may be omitted.
        let rp = PoleSet::parse("-1+i,-1+i").unwrap();
        assert_eq!(rp.resolve(f64::NAN).unwrap()[3], c(-1.0, -1.0));
        assert_eq!(ZeroSet::parse("").unwrap().count(), 0);
        assert_eq!(ZeroSet::parse(" none ").unwrap().count(), 0);
        assert_eq!(ZeroSet::parse("-20, -20").unwrap().count(), 2);
        assert_eq!(ZeroSet::parse("-5+3i").unwrap().count(), 2);
        assert_eq!(ZeroSet::parse("4").unwrap().count(), 1); // right-half-plane zeros are allowed
        assert_eq!(
            "-3+4i,-1/Tc,-2"
                .parse::<PoleSet>()
                .unwrap()
                .resolve(1.0)
                .unwrap()[2],
            c(-1.0, 0.0)
        );
    }

    #[test]
    fn parser_errors_name_the_bad_entry() {
        let cases = [
            ("-20,abc,-20,-20", "'abc'"),
            ("-20,,-20,-20", "entry 2 is empty"),
            ("-20,-5+xi,-20", "'-5+xi'"),
            ("-20,-20,-20,inf", "not finite"),
            ("-20,-20,-20,nan", "not finite"),
            ("-1/Tc,-20,-20", "3 poles given"),
            ("-1/Tc,-5+3i,-20,-20", "5 poles given"),
            ("-5+3i,-5-3i", "is the conjugate of '-5+3i'"),
            ("-20,-20,-20,+3", "pole +3 is not stable"),
            ("-20,-20,-20,0", "pole +0 is not stable"),
            ("-20,-20,1+2i", "pole +1+2i is not stable"),
            ("-20,-20,4i", "pole +0+4i is not stable"),
        ];
        for (s, want) in cases {
            let msg = design_err_text(PoleSet::parse(s).unwrap_err());
            assert!(msg.contains(want), "{s:?}: {msg:?} lacks {want:?}");
        }
        for (s, want) in [
            ("0", "zero +0 is not allowed"),
            ("-20,-20,-20", "3 zeros given"),
            ("-20,-5+3i", "3 zeros given"),
            ("-20;-20", "'-20;-20'"),
        ] {
            let msg = design_err_text(ZeroSet::parse(s).unwrap_err());
            assert!(msg.contains(want), "{s:?}: {msg:?} lacks {want:?}");
        }
        // -1/Tc needs a positive, finite Tc.
        let p = PoleSet::parse("-1/Tc,-20,-20,-20").unwrap();
        for bad in [0.0, -0.3, f64::NAN, f64::INFINITY] {
            assert!(design_err_text(p.resolve(bad).unwrap_err()).contains("-1/Tc"));
            assert!(p.placement().coefficients(bad).is_err());
        }
    }

    // ---------------------------------------------------------------- Eqs 31-33

    #[test]
    fn characteristic_coefficients_expand_the_product() {
        // (λ+1)(λ+2)(λ+3)(λ+4) = λ⁴ + 10λ³ + 35λ² + 50λ + 24: small integers, exact in floating point.
        let a =
            characteristic_coefficients(&[c(-1., 0.), c(-2., 0.), c(-3., 0.), c(-4., 0.)]).unwrap();
        assert_eq!(a, [24.0, 50.0, 35.0, 10.0]);
        // (λ² + 10λ + 34)(λ² + 4λ + 5) for -5±3i, -2±i = λ⁴ + 14λ³ + 79λ² + 186λ + 170. Exact: the
        // imaginary parts cancel exactly for these small integers.
        let a = characteristic_coefficients(&[c(-5., 3.), c(-5., -3.), c(-2., 1.), c(-2., -1.)])
            .unwrap();
        assert_eq!(a, [170.0, 186.0, 79.0, 14.0]);
        // Not closed under conjugation.
        let e = characteristic_coefficients(&[c(-5., 3.), c(-5., 3.), c(-2., 0.), c(-1., 0.)]);
        assert!(design_err_text(e.unwrap_err()).contains("conjugation"));
    }

    #[test]
    fn paper_gains() {
        // Poles -1/Tc, -20, -20, -20 (§6.1): a = (λ + 1/Tc)(λ + 20)³, so with w = 1/Tc:
        // a3 = 60 + w, a2 = 1200 + 60 w, a1 = 8000 + 1200 w, a0 = 8000 w.
        let Tc = tc();
        let w = 1.0 / Tc;
        let p = PoleSet::parse("-1/Tc,-20,-20,-20").unwrap();
        let a = characteristic_coefficients(&p.resolve(Tc).unwrap()).unwrap();
        let want = [8000.0 * w, 8000.0 + 1200.0 * w, 1200.0 + 60.0 * w, 60.0 + w];
        // A few roundings on numbers ≤ 2.6e4: 1e-14 relative is ~50 ulps of headroom.
        for k in 0..4 {
            assert!((a[k] - want[k]).abs() <= 1e-14 * want[k], "a{k}");
        }
        let g = BalanceGains::new(&a, Y1, Y2).unwrap();
        // Eq 33 by hand, same roundings.
        assert!((g.kdd - -(60.0 + w)).abs() < 1e-12);
        assert!((g.kL - -(8000.0 + 1200.0 * w)).abs() < 1e-9);
        assert!((g.kq - -(8000.0 * w / Y1)).abs() < 1e-9);
        assert!((g.kd - (-(1200.0 + 60.0 * w) + 8000.0 * w * Y2 / Y1)).abs() < 1e-9);
        // kdd = -(60 + 1/0.3192748) = -63.13210 to 7 digits.
        assert!((g.kdd + 63.132_10).abs() < 1e-5);
    }

    #[test]
    fn eq33_satisfies_eq30() {
        // Substituting Eq 33 into Eq 30 must return the requested coefficients: a0 and a1, a3 come
        // back exactly up to one rounding each; a2 = -(kd + kq Y2) = a2 - a0 Y2/Y1 + a0 Y2/Y1 loses
        // at most a few ulps of max(a2, a0 |Y2/Y1|).
        for spec in [
            "-1/Tc,-20,-20,-20",
            "-1,-2,-3,-4",
            "-5+3i,-2+1i",
            "-1/Tc,-7+7i,-30",
            "-0.5,-50,-50+40i",
        ] {
            let p = PoleSet::parse(spec).unwrap();
            let a = characteristic_coefficients(&p.resolve(tc()).unwrap()).unwrap();
            for (y1, y2) in [(Y1, Y2), (-2.5, 0.7), (0.01, -3.0)] {
                let g = BalanceGains::new(&a, y1, y2).unwrap();
                let back = g.characteristic_coefficients(y1, y2);
                let scale2 = a[2].abs() + (a[0] * y2 / y1).abs();
                for k in 0..4 {
                    let scale = if k == 2 { scale2 } else { a[k].abs() };
                    assert!(
                        (back[k] - a[k]).abs() <= 8.0 * f64::EPSILON * scale,
                        "{spec} a{k}"
                    );
                }
            }
        }
    }

    #[test]
    fn fast_path_matches_full_expansion() {
        // Same products in a different order: agreement to ~10 ulps of each coefficient's scale.
        for spec in [
            "-1/Tc,-20,-20,-20",
            "-1/Tc,-5+3i,-20",
            "-1/Tc,-1/Tc,-4,-9",
            "-1,-2,-3+1i",
        ] {
            let p = PoleSet::parse(spec).unwrap();
            let pl = p.placement();
            for Tc in [0.05, 0.2130, tc(), 1.7] {
                let full = characteristic_coefficients(&p.resolve(Tc).unwrap()).unwrap();
                let fast = pl.coefficients(Tc).unwrap();
                for k in 0..4 {
                    assert!(
                        (full[k] - fast[k]).abs() <= 1e-14 * full[k].abs(),
                        "{spec} Tc={Tc} a{k}"
                    );
                }
                let g1 = pl.gains(&LinearPlant::with_Tc(Y1, Y2, Tc)).unwrap();
                let g2 = BalanceGains::place(&p, &LinearPlant::with_Tc(Y1, Y2, Tc)).unwrap();
                assert!((g1.kq - g2.kq).abs() <= 1e-13 * g2.kq.abs());
                assert!((g1.kd - g2.kd).abs() <= 1e-13 * (g2.kd.abs() + g2.kq.abs() * Y2.abs()));
            }
        }
    }

    #[test]
    fn y1_zero_and_bad_plant_rejected() {
        let a = [1.0, 4.0, 6.0, 4.0];
        let msg = design_err_text(BalanceGains::new(&a, 0.0, Y2).unwrap_err());
        assert!(msg.starts_with("Y1 = 0: c_y = 0, the boundary between stable and unstable equilibrium; no gains place the poles"));
        assert!(BalanceGains::new(&a, -0.0, Y2).is_err());
        assert!(BalanceGains::new(&a, f64::NAN, Y2).is_err());
        assert!(BalanceGains::new(&a, Y1, f64::INFINITY).is_err());
        assert!(BalanceGains::new(&a, 1e-320, Y2).is_err()); // kq overflows
        let p = PoleSet::parse("-1/Tc,-20,-20,-20").unwrap();
        let z = ZeroSet::parse("-20,-20").unwrap();
        assert!(design_err_text(
            Design::new(&p, &z, &LinearPlant::with_Tc(0.0, Y2, tc())).unwrap_err()
        )
        .starts_with("Y1 = 0"));
        // c_y < 0 (Y2/Y1 > 0): Tc not real.
        assert!(design_err_text(
            Design::new(&p, &z, &LinearPlant::with_Tc(Y1, -Y2, tc())).unwrap_err()
        )
        .contains("not real"));
        // Tc inconsistent with Eq 20 (a 20 % error belongs in the simulator's model-error study).
        assert!(design_err_text(
            Design::new(&p, &z, &LinearPlant::with_Tc(Y1, Y2, 1.2 * tc())).unwrap_err()
        )
        .contains("Eq 20"));
        // The ERRATA's rounded 0.319275 is accepted (2e-6 relative in Tc²).
        assert!(Design::new(&p, &z, &LinearPlant::with_Tc(Y1, Y2, 0.319275)).is_ok());
    }

    // ---------------------------------------------------------------- Eq 29 poles reproduced

    #[test]
    fn requested_poles_reproduced() {
        // Tolerances, relative to the largest |λ|:
        // - distinct poles are well conditioned after balancing: backward error ~eps ‖A‖ moves them
        //   by ~eps × (a modest condition number), so 1e-12 (observed ≤ 2e-14);
        // - an m-fold repeated pole is a defective eigenvalue (a single Jordan block, since the
        //   matrix is a companion-like form); a perturbation ε splits it by ~ε^(1/m) times a
        //   constant of order 1-10: m = 2 gives sqrt(eps) ≈ 1.5e-8, so 1e-6 (observed ≤ 8e-8);
        //   m = 3 gives eps^(1/3) ≈ 6e-6, so 1e-4 (observed ≤ 2e-5); m = 4 gives eps^(1/4) ≈
        //   1.2e-4, so 1e-3 (observed ≤ 3e-4).
        let Tc = tc();
        let cases: [(&str, f64); 8] = [
            ("-1,-2,-3,-4", 1e-12),
            ("-5+3i,-2+1i", 1e-12),
            ("-1/Tc,-5+3i,-20", 1e-12),
            ("-0.5,-50,-10+40i", 1e-12),
            ("-1/Tc,-20,-20,-20", 1e-4),
            ("-10,-10,-10,-10", 1e-3),
            ("-3+2i,-3+2i", 1e-6),
            ("-1/Tc,-1/Tc,-8,-8", 1e-6),
        ];
        for (spec, tol) in cases {
            let want = PoleSet::parse(spec).unwrap().resolve(Tc).unwrap();
            let scale = want.iter().map(|p| p.norm()).fold(0.0, f64::max);
            for (y1, y2) in [(Y1, Y2), (-1.5, 0.3), (40.0, -0.01)] {
                let d = BalanceGains::place(
                    &PoleSet::parse(spec).unwrap(),
                    &LinearPlant::with_Tc(y1, y2, Tc),
                )
                .unwrap();
                let got = closed_loop_poles(&d, y1, y2).unwrap();
                let err = match_err(&want, &got, scale);
                assert!(
                    err <= tol,
                    "{spec} (Y1={y1}): relative error {err:e} > {tol:e}: {got:?}"
                );
            }
        }
    }

    // ---------------------------------------------------------------- feedforward and motion gains

    #[test]
    fn alphas_from_zeros() {
        // §6.1: two zeros at -20 give α1 = 0.1, α2 = 0.0025 (one rounding each).
        let ff = ZeroSet::parse("-20,-20")
            .unwrap()
            .feedforward(tc())
            .unwrap();
        assert!((ff.alpha1 - 0.1).abs() < 1e-15 && (ff.alpha2 - 0.0025).abs() < 1e-17);
        let ff = ZeroSet::parse("-10").unwrap().feedforward(tc()).unwrap();
        assert_eq!((ff.alpha1, ff.alpha2), (0.1, 0.0));
        assert_eq!(
            ZeroSet::none().feedforward(tc()).unwrap(),
            FeedforwardGains::default()
        );
        // Roots of 1 + α1 s + α2 s² are the chosen zeros: residual at the zero ~ a few ulps of the
        // polynomial's terms (each ≤ ~2 in size here).
        for spec in ["-5+3i", "-20,-7", "4,-3", "-1/Tc"] {
            let zs = ZeroSet::parse(spec).unwrap();
            let ff = zs.feedforward(tc()).unwrap();
            for z in zs.resolve(tc()).unwrap() {
                assert!(ff.polynomial().eval(z).norm() < 1e-14, "{spec}");
            }
        }
        assert!(FeedforwardGains::from_zeros(&[c(-5., 3.)]).is_err());
        assert!(FeedforwardGains::from_zeros(&[c(-5., 3.), c(-5., 2.)]).is_err());
        assert!(FeedforwardGains::from_zeros(&[c(-1., 0.); 3]).is_err());
    }

    #[test]
    fn motion_gains() {
        // §6.1: poles at -20, -20 give kp = 400, kd = 40 (exact in floating point).
        let g = MotionGains::parse("-20,-20").unwrap();
        assert_eq!((g.kp, g.kd), (400.0, 40.0));
        let g = MotionGains::parse("-3+4i").unwrap();
        assert_eq!((g.kp, g.kd), (25.0, 6.0));
        assert_eq!(
            MotionGains::from_poles(c(-2., 0.), c(-5., 0.)).unwrap(),
            MotionGains { kp: 10.0, kd: 7.0 }
        );
        assert!(design_err_text(MotionGains::parse("-20,3").unwrap_err()).contains("not stable"));
        assert!(MotionGains::parse("-20").is_err());
        assert!(MotionGains::parse("-1/Tc,-20").is_err());
        assert!(MotionGains::from_poles(c(-2., 1.), c(-2., 1.)).is_err());
    }

    // ---------------------------------------------------------------- transfer functions

    #[test]
    fn closed_form_equals_state_space() {
        // Faddeev-LeVerrier on Eq 29 yields Eq 30 and C adj(sI - A) B = a0 (1 + (Y2/Y1) s²), which
        // is Eq 37 when Tc² = -Y2/Y1 (Eq 20). The recursion sums products of entries up to
        // ~|λ|⁴ in size, so agreement to 1e-10 of each coefficient's scale (Σ|a_k|) is generous
        // against ~1e-14 rounding while far below any real discrepancy.
        let Tc = tc();
        for spec in [
            "-1/Tc,-20,-20,-20",
            "-1,-2,-3,-4",
            "-5+3i,-2+1i",
            "-1/Tc,-7+7i,-30",
        ] {
            let p = PoleSet::parse(spec).unwrap();
            let a = characteristic_coefficients(&p.resolve(Tc).unwrap()).unwrap();
            let g = BalanceGains::new(&a, Y1, Y2).unwrap();
            let ss = TransferFunction::from_state_space(
                &closed_loop_matrix(&g, Y1, Y2),
                &closed_loop_input(&g),
                &closed_loop_output(),
            )
            .unwrap();
            let cf = TransferFunction::u_to_q2(&a, Tc);
            let scale: f64 = a.iter().map(|x| x.abs()).sum::<f64>() + 1.0;
            let (n1, n2) = (ss.num.coeffs(), cf.num.coeffs());
            let (d1, d2) = (ss.den.coeffs(), cf.den.coeffs());
            assert_eq!(d1.len(), 5);
            for k in 0..5 {
                assert!(
                    (d1[k] - d2[k]).abs() <= 1e-10 * scale,
                    "{spec} den s^{k}: {d1:?} vs {d2:?}"
                );
            }
            for k in 0..4 {
                let (x, y) = (
                    n1.get(k).copied().unwrap_or(0.0),
                    n2.get(k).copied().unwrap_or(0.0),
                );
                assert!(
                    (x - y).abs() <= 1e-10 * scale,
                    "{spec} num s^{k}: {n1:?} vs {n2:?}"
                );
            }
            // And pointwise, including near the imaginary axis where it matters.
            for s in [
                c(0.0, 1.0),
                c(0.0, 20.0),
                c(-3.0, 7.0),
                c(5.0, 0.0),
                c(0.1, 300.0),
            ] {
                let (x, y) = (ss.eval(s), cf.eval(s));
                assert!((x - y).norm() <= 1e-9 * y.norm().max(1.0), "{spec} at {s}");
            }
        }
    }

    #[test]
    fn paper_transfer_function_is_first_order() {
        // §6.1: poles -1/Tc, -20, -20, -20 and zeros -20, -20 with the filter: 1/(1 + 0.05 s).
        let Tc = tc();
        let d = Design::new(
            &PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
            &ZeroSet::parse("-20,-20").unwrap(),
            &LinearPlant::with_Tc(Y1, Y2, Tc),
        )
        .unwrap();
        // DC gain N(0)/D(0) = a0/a0: exactly 1. Ramp delay (Tc + 0.15) - (Tc + 0.1): a few ulps.
        assert_eq!(d.dc_gain, 1.0);
        assert!((d.ramp_delay.unwrap() - 0.05).abs() < 1e-14);
        assert_eq!(d.tf_reduced.num.coeffs(), &[1.0]);
        assert_eq!(d.tf_reduced.den.coeffs().len(), 2);
        assert!((d.tf_reduced.den.coeffs()[1] - 0.05).abs() < 1e-16);
        // The full Eq 40 evaluated on the imaginary axis (no cancellation performed numerically):
        // each factor is evaluated to a few ulps, so 1e-12 relative.
        for w in [0.01, 0.3, 1.0, 6.0, 20.0, 100.0, 1e3] {
            let g = d.tf_with_filter.frequency_response(w);
            let want = C64::new(1.0, 0.0) / C64::new(1.0, 0.05 * w);
            assert!((g - want).norm() <= 1e-12 * want.norm(), "ω = {w}");
        }
        // Gains as pinned in the paper's §6.1.
        assert!((d.alpha1 - 0.1).abs() < 1e-15 && (d.alpha2 - 0.0025).abs() < 1e-17);
        // Zeros of the chosen TF: -20, -20 and -1/Tc. Computed roots of the numerator agree (the
        // double zero at -20 is split by ~sqrt(eps) relative, so 1e-6).
        let computed = d.tf_with_filter.zeros().unwrap();
        let listed: Vec<C64> = d.zeros.iter().map(|z| c(z[0], z[1])).collect();
        assert_eq!(
            listed,
            vec![c(-20.0, 0.0), c(-20.0, 0.0), c(-1.0 / Tc, 0.0)]
        );
        assert!(match_err(&listed, &computed, 20.0) < 1e-6);
        // Serializable for the report.
        let json = serde_json::to_string(&d).unwrap();
        assert!(json.contains("\"pole_spec\":\"-1/Tc,-20,-20,-20\"") && json.contains("\"kdd\""));
        // Transfer functions in descending powers of s, as python-control's tf(num, den) takes
        // them: the reduced one is 1/(0.05 s + 1), so den = [0.05, 1].
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let den: Vec<f64> = serde_json::from_value(v["tf_reduced"]["den"].clone()).unwrap();
        assert_eq!(den.len(), 2);
        assert!(
            (den[0] - 0.05).abs() < 1e-12 && (den[1] - 1.0).abs() < 1e-12,
            "{den:?}"
        );
        let den: Vec<f64> = serde_json::from_value(v["tf_with_filter"]["den"].clone()).unwrap();
        assert_eq!(
            den[0], 1.0,
            "monic quartic s^4 + a3 s^3 + ...: leading 1 first"
        );
    }

    #[test]
    fn mechanism_zeros_and_unfiltered_tf() {
        let Tc = tc();
        let p = PoleSet::parse("-1/Tc,-20,-20,-20").unwrap();
        let a = characteristic_coefficients(&p.resolve(Tc).unwrap()).unwrap();
        // Eq 37's zeros are ±1/Tc (roots of a quadratic: ~1e-15 relative).
        let mut z = TransferFunction::u_to_q2(&a, Tc).zeros().unwrap();
        z.sort_by(|x, y| x.re.total_cmp(&y.re));
        assert!(
            (z[0] - c(-1.0 / Tc, 0.0)).norm() < 1e-12 && (z[1] - c(1.0 / Tc, 0.0)).norm() < 1e-12
        );
        // Unfiltered design: the zeros are the chosen ones plus ±1/Tc; -1/Tc cancels the pole, so
        // the reduced TF is (1 - Tc s)(1 + α1 s + α2 s²)/(1 + s/20)³ ... here with no zeros chosen.
        let d = Design::new_unfiltered(&p, &ZeroSet::none(), &LinearPlant::with_Tc(Y1, Y2, Tc))
            .unwrap();
        assert!(!d.filtered && d.zeros.len() == 2);
        assert_eq!(d.dc_gain, 1.0);
        // Ramp delay a1/a0 - α1 = (Tc + 0.15) - 0.
        assert!((d.ramp_delay.unwrap() - (Tc + 0.15)).abs() < 1e-14);
        assert_eq!(d.tf_reduced.num.degree(), 1);
        assert_eq!(d.tf_reduced.den.degree(), 3);
        // Reduced and full agree everywhere off the cancelled pole (exact algebra; 1e-11 for
        // rounding in the cubic and quartic evaluations).
        for s in [c(0.0, 0.5), c(0.0, 20.0), c(-1.0, 3.0)] {
            let (x, y) = (d.tf_reduced.eval(s), d.tf_without_filter.eval(s));
            assert!((x - y).norm() <= 1e-11 * y.norm());
        }
    }

    #[test]
    fn ramp_tracking_alpha_gives_zero_delay() {
        let Tc = tc();
        for spec in ["-1/Tc,-20,-20,-20", "-1/Tc,-5+3i,-20", "-4,-6,-8+2i"] {
            let a =
                characteristic_coefficients(&PoleSet::parse(spec).unwrap().resolve(Tc).unwrap())
                    .unwrap();
            let ff = FeedforwardGains {
                alpha1: ramp_tracking_alpha1(&a).unwrap(),
                alpha2: 0.0,
            };
            // a1/a0 - α1 with α1 = a1/a0: one subtraction of equal numbers, exactly 0.
            assert_eq!(
                TransferFunction::qc_to_q2(&a, Tc, &ff).ramp_delay(),
                Some(0.0)
            );
            let ff = FeedforwardGains {
                alpha1: ramp_tracking_alpha1_filtered(&a, Tc).unwrap(),
                alpha2: 0.3,
            };
            assert!(
                TransferFunction::qc_to_q2_filtered(&a, Tc, &ff)
                    .ramp_delay()
                    .unwrap()
                    .abs()
                    < 1e-15
            );
        }
        assert!(ramp_tracking_alpha1(&[0.0, 1.0, 1.0, 1.0]).is_err());
    }

    #[test]
    fn polynomial_basics() {
        let p = Polynomial::new(vec![2.0, -3.0, 1.0, 0.0, 0.0]); // (s-1)(s-2)
        assert_eq!(p.degree(), 2);
        assert_eq!(p.derivative().coeffs(), &[-3.0, 2.0]);
        assert_eq!(
            (&p * &Polynomial::new(vec![1.0, 1.0])).coeffs(),
            &[2.0, -1.0, -2.0, 1.0]
        );
        let mut r = p.roots().unwrap();
        r.sort_by(|x, y| x.re.total_cmp(&y.re));
        assert!((r[0] - c(1., 0.)).norm() < 1e-14 && (r[1] - c(2., 0.)).norm() < 1e-14);
        assert_eq!(Polynomial::from_roots(&[c(1., 0.), c(2., 0.)]).unwrap(), p);
        // Π(1 - s/r): (1 - s)(1 - s/2) = 1 - 1.5 s + 0.5 s².
        assert_eq!(
            Polynomial::from_roots_unit_dc(&[c(1., 0.), c(2., 0.)])
                .unwrap()
                .coeffs(),
            &[1.0, -1.5, 0.5]
        );
        assert!(Polynomial::new(vec![]).is_zero());
        assert!(Polynomial::new(vec![0.0]).roots().is_err());
        assert!(Polynomial::new(vec![3.0]).roots().unwrap().is_empty());
        assert!(Polynomial::new(vec![1.0, f64::NAN]).roots().is_err());
        assert!(
            TransferFunction::new(Polynomial::new(vec![1.0]), Polynomial::new(vec![0.0])).is_err()
        );
        assert_eq!(
            TransferFunction::new(Polynomial::new(vec![0.0]), Polynomial::new(vec![1.0, 1.0]))
                .unwrap()
                .ramp_delay(),
            None
        );
    }

    // ---------------------------------------------------------------- simulated linear response

    /// Fixed-step RK4 on ẋ = A x + B u(t) from x(t0) = 0; calls `each(t, x)` after every step.
    /// `u(t, m)` gets the midpoint `m` of the current step too, so that an input with a jump at a
    /// grid point can take the correct one-sided limit at the step's ends (RK4's k1 and k4).
    fn simulate(
        A: &Matrix4<f64>,
        B: &Vector4<f64>,
        u: impl Fn(f64, f64) -> f64,
        t0: f64,
        steps: usize,
        dt: f64,
        mut each: impl FnMut(f64, &Vector4<f64>),
    ) {
        let mut x = Vector4::zeros();
        for i in 0..steps {
            let t = t0 + i as f64 * dt;
            let m = t + dt / 2.0;
            let f = |t: f64, x: &Vector4<f64>| A * x + B * u(t, m);
            let k1 = f(t, &x);
            let k2 = f(t + dt / 2.0, &(x + k1 * (dt / 2.0)));
            let k3 = f(t + dt / 2.0, &(x + k2 * (dt / 2.0)));
            let k4 = f(t + dt, &(x + k3 * dt));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
            each(t0 + (i + 1) as f64 * dt, &x);
        }
    }

    /// The reverse-time filter 1/(1 - Tc s) applied to the ramp `r t` for t ≥ 0 (0 before), and
    /// Eq 39's u from it: q_f = r (t + Tc) for t ≥ 0, r Tc e^(t/Tc) before. u jumps at t = 0
    /// (q̈_f does, by r/Tc); the branch follows the step's midpoint `m`.
    fn filtered_ramp_u(r: f64, Tc: f64, ff: FeedforwardGains) -> impl Fn(f64, f64) -> f64 {
        move |t: f64, m: f64| {
            let (qf, qfd, qfdd) = if m >= 0.0 {
                (r * (t + Tc), r, 0.0)
            } else {
                let e = (t / Tc).exp();
                (r * Tc * e, r * e, r * e / Tc)
            };
            qf + ff.alpha1 * qfd + ff.alpha2 * qfdd
        }
    }

    #[test]
    fn simulated_paper_design_is_first_order_and_causal() {
        // Eq 29 + Eq 39 with the filtered ramp: q2 must be 0 before the ramp starts (the leaning is
        // all in L, L̇, L̈) and r (t - τ + τ e^(-t/τ)) after, τ = 0.05 s: the ramp response of
        // 1/(1 + 0.05 s). Error budget: the start at t0 = -20 Tc truncates the filter's tail
        // (e^-20 ≈ 2e-9 relative: the dominant term, observed 1.5e-9 r); RK4 with dt = 1e-4 and
        // poles at 20 rad/s has global error ~(20 dt)^4 ≈ 1e-11; u jumps at t = 0 (a grid point;
        // each step takes the one-sided limit). So 1e-8 r.
        let Tc = tc();
        let d = Design::new(
            &PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
            &ZeroSet::parse("-20,-20").unwrap(),
            &LinearPlant::with_Tc(Y1, Y2, Tc),
        )
        .unwrap();
        let A = closed_loop_matrix(&d.gains, Y1, Y2);
        let B = closed_loop_input(&d.gains);
        let ff = FeedforwardGains {
            alpha1: d.alpha1,
            alpha2: d.alpha2,
        };
        let (r, dt, tau) = (2.0, 1e-4, 0.05);
        let n0 = (20.0 * Tc / dt).round() as usize;
        let mut worst = 0.0f64;
        let mut lean = 0.0f64;
        simulate(
            &A,
            &B,
            filtered_ramp_u(r, Tc, ff),
            -(n0 as f64) * dt,
            n0 + 10_000,
            dt,
            |t, x| {
                let want = if t <= 0.0 {
                    0.0
                } else {
                    r * (t - tau + tau * (-t / tau).exp())
                };
                worst = worst.max((x[3] - want).abs());
                if t <= 0.0 {
                    lean = lean.max(x[2].abs());
                }
            },
        );
        assert!(
            worst < 1e-8 * r,
            "max |q2 - ramp response of 1/(1+0.05s)| = {worst:e}"
        );
        assert!(
            lean > 1e-3,
            "the robot should lean (L ≠ 0) before the ramp starts"
        );
    }

    #[test]
    fn simulated_step_matches_transfer_function() {
        // No filter, α = 0, distinct poles: the step response of G = N/D is
        // y(t) = G(0) + Σ_i N(p_i)/(p_i D'(p_i)) e^(p_i t) (partial fractions of G(s)/s). RK4 with
        // dt = 1e-3 and |p| ≤ 6.3 has global error ≲ (6.3 dt)^4 ≈ 2e-9 (observed 2e-11); 1e-9. The response
        // must also start in the wrong direction (non-minimum phase zero at +1/Tc, Fig 4).
        let Tc = tc();
        let p = PoleSet::parse("-3+2i,-4,-6").unwrap();
        let d = Design::new_unfiltered(&p, &ZeroSet::none(), &LinearPlant::with_Tc(Y1, Y2, Tc))
            .unwrap();
        let tf = &d.tf_without_filter;
        let poles = p.resolve(Tc).unwrap();
        let dd = tf.den.derivative();
        let step = |t: f64| {
            let mut y = C64::new(tf.dc_gain(), 0.0);
            for pi in &poles {
                y += tf.num.eval(*pi) / (pi * dd.eval(*pi)) * (pi * t).exp();
            }
            y.re
        };
        let (A, B) = (
            closed_loop_matrix(&d.gains, Y1, Y2),
            closed_loop_input(&d.gains),
        );
        let (mut worst, mut min_q2, mut last) = (0.0f64, 0.0f64, 0.0);
        simulate(
            &A,
            &B,
            |_, _| 1.0,
            0.0,
            10_000,
            1e-3,
            |t, x| {
                worst = worst.max((x[3] - step(t)).abs());
                min_q2 = min_q2.min(x[3]);
                last = x[3];
            },
        );
        assert!(worst < 1e-9, "max |q2 - TF step response| = {worst:e}");
        assert!(min_q2 < -0.01, "no initial undershoot: {min_q2}");
        // Final value = DC gain: slowest mode e^(-3·10) ≈ 1e-13.
        assert!((last - d.dc_gain).abs() < 1e-9);
    }

    #[test]
    fn simulated_ramp_lag_equals_ramp_delay() {
        // After the transients (slowest pole ≥ 3 rad/s, run 10 s: e^-30), the ramp response is
        // r (t - τ) with τ = ramp_delay(). Errors: the filter tail truncated at -25 Tc (e^-25 ≈
        // 1e-11), RK4 (dt = 1e-3, |p| ≤ 40, smooth input after t = 0; observed ≤ 3e-13 r); 1e-10 r.
        let Tc = tc();
        let cases = [
            ("-1/Tc,-20,-20,-20", "-20,-20", true),
            ("-1/Tc,-8,-12,-15", "-10", true),
            ("-4,-6,-8+2i", "-5+1i", true),
            ("-4,-6,-8+2i", "none", false),
            ("-1/Tc,-5+3i,-40", "-7", false),
        ];
        for (ps, zs, filtered) in cases {
            let (p, z) = (PoleSet::parse(ps).unwrap(), ZeroSet::parse(zs).unwrap());
            let d = if filtered {
                Design::new(&p, &z, &LinearPlant::with_Tc(Y1, Y2, Tc))
            } else {
                Design::new_unfiltered(&p, &z, &LinearPlant::with_Tc(Y1, Y2, Tc))
            }
            .unwrap();
            let ff = FeedforwardGains {
                alpha1: d.alpha1,
                alpha2: d.alpha2,
            };
            let tau = d.ramp_delay.unwrap();
            let r = 1.5;
            let (A, B) = (
                closed_loop_matrix(&d.gains, Y1, Y2),
                closed_loop_input(&d.gains),
            );
            let dt = 1e-3;
            let mut end = (0.0, 0.0);
            if filtered {
                let n0 = (25.0 * Tc / dt).round() as usize;
                simulate(
                    &A,
                    &B,
                    filtered_ramp_u(r, Tc, ff),
                    -(n0 as f64) * dt,
                    n0 + 10_000,
                    dt,
                    |t, x| end = (t, x[3]),
                );
            } else {
                // Eq 28 with qc = r t from t = 0: u = r t + α1 r. A nonzero α2 would add an impulse
                // α2 r δ(t), which this simulation omits, so these cases use at most one zero.
                assert_eq!(ff.alpha2, 0.0);
                simulate(
                    &A,
                    &B,
                    |t, _| r * t + ff.alpha1 * r,
                    0.0,
                    10_000,
                    dt,
                    |t, x| end = (t, x[3]),
                );
            }
            let (t, q2) = end;
            assert!(
                (q2 - r * (t - tau)).abs() < 1e-10 * r,
                "{ps} / {zs}: q2 = {q2}, r (t - τ) = {}",
                r * (t - tau)
            );
        }
    }

    // ---------------------------------------------------------------- property tests

    fn pole_set() -> impl Strategy<Value = (Vec<Pole>, f64)> {
        let real = -50.0..-0.5f64;
        let im = 0.5..40.0f64;
        (
            0..4usize,
            prop::array::uniform4(real.clone()),
            prop::array::uniform2(im),
            any::<bool>(),
            0.05..2.0f64,
        )
            .prop_map(|(shape, re, im, with_tc, Tc)| {
                let mut v = Vec::new();
                let n_real = match shape {
                    0 => 4,
                    1 => 2,
                    _ => 0,
                };
                for &x in re.iter().take(n_real) {
                    v.push(Pole::Real(x));
                }
                for k in 0..(4 - n_real) / 2 {
                    v.push(Pole::ComplexPair {
                        re: re[2 + k],
                        im: im[k],
                    });
                }
                if with_tc && n_real > 0 {
                    v[0] = Pole::MinusInvTc;
                }
                (v, Tc)
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn random_stable_pole_sets((spec, Tc) in pole_set(), y1 in 0.1..10.0f64, neg in any::<bool>()) {
            let Y1r = if neg { -y1 } else { y1 };
            let Y2r = -Tc * Tc * Y1r;
            let p = PoleSet::new(spec).unwrap();
            let want = p.resolve(Tc).unwrap();
            let a = characteristic_coefficients(&want).unwrap();
            let g = p.placement().gains(&LinearPlant::with_Tc(Y1r, Y2r, Tc)).unwrap();
            // (1) Eq 33 into Eq 30 gives back a (see eq33_satisfies_eq30 for the bound).
            let back = g.characteristic_coefficients(Y1r, Y2r);
            let (_, e) = expand_roots(&want);
            for k in 0..4 {
                let scale = e[k] + if k == 2 { (a[0] * Y2r / Y1r).abs() } else { 0.0 };
                prop_assert!((back[k] - a[k]).abs() <= 1e-13 * scale);
            }
            // (2) Eigenvalues of Eq 29 are the requested poles. Random poles can nearly coincide,
            // up to a 4-fold cluster, whose eigenvalues are perturbed by ~eps^(1/4) ≈ 1e-4 of the
            // scale; 1e-3 relative covers that. The backward error (each computed eigenvalue is a
            // root of the requested polynomial up to rounding of its terms) is tight: 1e-9.
            let got = closed_loop_poles(&g, Y1r, Y2r).unwrap();
            let scale = want.iter().map(|x| x.norm()).fold(0.0, f64::max);
            let err = match_err(&want, &got, scale);
            prop_assert!(err <= 1e-3, "relative error {:e}", err);
            let desired = Polynomial::new(vec![a[0], a[1], a[2], a[3], 1.0]);
            let terms = Polynomial::new(e.clone());
            for mu in got {
                let resid = desired.eval(mu).norm() / terms.eval(C64::new(mu.norm(), 0.0)).re;
                prop_assert!(resid <= 1e-9, "backward error {:e} at {}", resid, mu);
            }
            // (3) State-space TF = Eq 37 (Tc² = -Y2r/Y1r here by construction), with the state-space
            // side evaluated directly as C (sI - A)⁻¹ B by a pivoted LU solve at each s (stable), not
            // through the characteristic-polynomial recursion. Near a lightly damped pole both sides
            // lose cond = Σ|terms|/|D(s)| in relative accuracy; the LU solve loses about the
            // condition number of sI - A. 1e-9 plus 1e-12·(cond + κ) covers both with margin.
            let A = closed_loop_matrix(&g, Y1r, Y2r);
            let B = closed_loop_input(&g);
            let Cr = closed_loop_output();
            let cf = TransferFunction::u_to_q2(&a, Tc);
            for s in [C64::new(0.0, 1.0), C64::new(0.0, 10.0), C64::new(-1.0, 30.0)] {
                let M = Matrix4::<C64>::identity() * s - A.map(|x| C64::new(x, 0.0));
                let Bc = B.map(|x| C64::new(x, 0.0));
                let Some(xs) = M.lu().solve(&Bc) else { continue };
                let x = (Cr.map(|v| C64::new(v, 0.0)) * xs)[(0, 0)];
                let y = cf.eval(s);
                let cond = terms.eval(C64::new(s.norm(), 0.0)).re / desired.eval(s).norm();
                let kappa = M.norm() * M.try_inverse().map_or(f64::INFINITY, |i| i.norm());
                let tol = 1e-9 + 1e-12 * (cond + kappa);
                prop_assert!((x - y).norm() <= tol * y.norm().max(1e-300), "{} vs {} (cond {:e}, kappa {:e})", x, y, cond, kappa);
            }
            // (4) With the filter and zeros, DC gain is 1 to rounding.
            let ff = ZeroSet::parse("-20,-20").unwrap().feedforward(Tc).unwrap();
            prop_assert!((TransferFunction::qc_to_q2_filtered(&a, Tc, &ff).dc_gain() - 1.0).abs() < 1e-15);
        }
    }
}
