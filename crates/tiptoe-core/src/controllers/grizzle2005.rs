//! Grizzle, Moog and Chevallereau (2005), "Nonlinear control of mechanical systems with an unactuated
//! cyclic variable" (IEEE TAC 50(5)) (kind `"grizzle-2005"`): output zeroing of a relative-degree-three
//! output built from the partially integrated conjugate momentum of the unactuated joint, by a three-term
//! law, leaving a one-dimensional exponentially stable zero dynamics. Derived here for a robot of two
//! revolute joints balancing on its support point.
//!
//! ## What is reconstructed
//! The 2017 paper (§2) describes this family as "a three-term control law that seeks to control a
//! fictitious output that is a linear combination of the robot's angular momentum about the support with
//! a quantity whose derivative is algebraically related to the angular momentum", with "a
//! one-dimensional zero dynamics" that is "provably stable but nevertheless take\[s\] some time to
//! settle". The 2005 abstract adds that the output comes from "a scalar function of the configuration
//! variables ... \[that\] arises by partially integrating the conjugate momentum". The derivation below
//! follows that recipe for our robot; the 2005 article's own output, gains and examples were not
//! available to us, so the output's exact form and every gain are ours.
//!
//! ## Derivation
//! q1 (the angle of the whole robot about the support) is cyclic: H does not depend on it. Its conjugate
//! momentum is the angular momentum about the support, σ = L = H11(q2) q̇1 + H12(q2) q̇2 (Eq 6), and
//! gravity alone changes it: L̇ = -m g c_x (Eq 3). *Partially integrating* σ: the configuration function
//!
//! `γ(q) = q1 + Ψ(q2)`,   `Ψ(q2) = ∫ H12(s)/H11(s) ds`,
//!
//! has `γ̇ = q̇1 + (H12/H11) q̇2 = L / H11`: its derivative is algebraically related to L. For the
//! commanded q2c, let q* = (q1*(q2c), q2c) be its balanced configuration (c_x = 0) and γ* = γ(q*). The
//! output is
//!
//! `y = L + c (γ - γ*)`,   `c = K_z H11(q2c)`   (N m s),
//!
//! *Relative degree three.* L̇ = -m g c_x and L̈ = -m g ċ_x depend on (q, q̇) only; L⃛ = -g τ0 depends
//! on the torque (Eq 34, solvable where D ≠ 0). γ̇ = L/H11 and γ̈ = L̇/H11 - L Ḣ11/H11² have no torque
//! in them, and γ⃛ has the torque only through Ḧ11 = H11'' q̇2² + H11' q̈2, multiplied by L. So
//!
//! `ẏ = L̇ + c L/H11`,  `ÿ = L̈ + c (L̇/H11 - L Ḣ11/H11²)`,
//! `y⃛ = L⃛ + c (L̈/H11 - 2 L̇ Ḣ11/H11² - L Ḧ11/H11² + 2 L Ḣ11²/H11³)`,
//!
//! and y⃛ = v is solvable for L⃛ wherever `1 - c L H11' ∂q̈2/∂L⃛ / H11² ≠ 0` (always near balance, where
//! L is small): the relative degree is three in a neighbourhood of every balanced state.
//!
//! *The law* (three terms): `y⃛ = -k2 ÿ - k1 ẏ - k0 y`, with `s³ + k2 s² + k1 s + k0` the polynomial
//! of the three chosen poles; then L⃛ from the line above and τ2 from Eq 34.
//!
//! *Zero dynamics.* On y ≡ 0: L = -c (γ - γ*), so `γ̇ = -(c/H11)(γ - γ*)`, which near q* is
//! `γ̇ = -K_z (γ - γ*)`: one-dimensional and exponentially stable for K_z > 0, at the rate K_z (rad/s).
//! As γ → γ*, L → 0 and L̇ = -m g c_x → 0, so the robot comes to rest balanced; and a balanced
//! configuration with γ = γ* is q* itself, because along the balanced configurations
//! dγ/dq2 = -H02/H01 + H12/H11 = 1/(Y1 H11) ≠ 0 (Eq 12) wherever D ≠ 0. So q2 → q2c. Linearised at q*,
//! the closed loop's four poles are the three chosen ones and -K_z (a test checks this on the robot's
//! numerical linearisation).
//!
//! ## Computation
//! For two revolute joints, H11 and H12 are sinusoids in q2 (a constant plus a cos q2 + b sin q2), fitted
//! exactly at construction from three evaluations of the CRBA (and checked at two more); Ψ is integrated
//! between q2c and q2 by Gauss–Legendre quadrature (8 points per panel of ≤ 0.5 rad; error < 1e-12).
//! Nothing is allocated per call.
//!
//! ## Gains (defaults)
//! Three poles at -7 rad/s and K_z = 7 rad/s: all four linearised poles at -7, the speed the paper
//! calls the sweet spot for a 1 m robot without the filter (§5.2), so that the race compares structures
//! at equal pole speed; the trade-off sweep varies it.
//!
//! ## Signals
//! `y_out` (N m s): the output y; `gamma_err` (rad): γ - γ*.
#![allow(non_snake_case)]

use super::common::{
    balance_q1_in_place, check_input, check_output, eq34_two_link, next_breakpoint_after,
    require_two_revolute,
};
use super::{ControlFailure, ControlLaw, Sensed};
use crate::balance::{Balance, BalanceMotion};
use crate::command::Command;
use crate::crba::crba;
use crate::model::Model;
use crate::rnea::h_and_c;
use crate::workspace::Workspace;
use crate::{Error, Result};

/// The kind name of this law in scenarios.
pub const KIND: &str = "grizzle-2005";

/// How the law is designed.
#[derive(Clone, Debug, PartialEq)]
pub struct Grizzle2005Settings {
    /// The three poles (rad/s, real, negative) of the output's error dynamics y⃛ + k2 ÿ + k1 ẏ + k0 y = 0.
    pub poles: [f64; 3],
    /// The zero-dynamics pole -K_z (rad/s, negative).
    pub zero_dynamics_pole: f64,
}

impl Default for Grizzle2005Settings {
    fn default() -> Self {
        Grizzle2005Settings {
            poles: [-7.0; 3],
            zero_dynamics_pole: -7.0,
        }
    }
}

/// `a + b cos x + c sin x`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sinusoid {
    a: f64,
    b: f64,
    c: f64,
}

impl Sinusoid {
    fn fit(f0: f64, f_half_pi: f64, f_pi: f64) -> Sinusoid {
        let a = 0.5 * (f0 + f_pi);
        Sinusoid {
            a,
            b: 0.5 * (f0 - f_pi),
            c: f_half_pi - a,
        }
    }
    fn at(&self, x: f64) -> f64 {
        let (s, c) = x.sin_cos();
        self.a + self.b * c + self.c * s
    }
    fn d1(&self, x: f64) -> f64 {
        let (s, c) = x.sin_cos();
        -self.b * s + self.c * c
    }
    fn d2(&self, x: f64) -> f64 {
        let (s, c) = x.sin_cos();
        -self.b * c - self.c * s
    }
}

/// 8-point Gauss–Legendre nodes and weights on [-1, 1].
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// The Grizzle–Moog–Chevallereau (2005) law as derived here (see the module docs).
#[derive(Clone, Debug)]
pub struct Grizzle2005 {
    model: Model,
    ws: Workspace,
    ws_eq: Workspace,
    motion: BalanceMotion,
    balance: Balance,
    command: Command,
    H11: Sinusoid,
    H12: Sinusoid,
    /// Coefficients of s³ + k2 s² + k1 s + k0: [k0, k1, k2].
    k: [f64; 3],
    /// K_z (rad/s).
    Kz: f64,
    names: Vec<String>,
    q_eq: Vec<f64>,
}

impl Grizzle2005 {
    /// The law for `model` (its own copy; two revolute joints), following `command` for q2.
    pub fn new(
        model: Model,
        command: Command,
        settings: &Grizzle2005Settings,
    ) -> Result<Grizzle2005> {
        require_two_revolute(&model, KIND)?;
        for &p in settings
            .poles
            .iter()
            .chain(std::iter::once(&settings.zero_dynamics_pole))
        {
            if !(p.is_finite() && p < 0.0) {
                return Err(Error::Design {
                    reason: format!(
                        "{KIND}: pole {p} is not stable: the three output poles and the zero-dynamics pole must be negative reals (rad/s)"
                    ),
                });
            }
        }
        let [p1, p2, p3] = settings.poles;
        let k = [-p1 * p2 * p3, p1 * p2 + p1 * p3 + p2 * p3, -(p1 + p2 + p3)];
        let mut ws = Workspace::new(&model);
        let mut h = |q2: f64| {
            crba(&model, &mut ws, &[0.0, q2]);
            (ws.H[(1, 1)], ws.H[(1, 2)])
        };
        let half_pi = std::f64::consts::FRAC_PI_2;
        let (a0, b0) = h(0.0);
        let (a1, b1) = h(half_pi);
        let (a2, b2) = h(std::f64::consts::PI);
        let H11 = Sinusoid::fit(a0, a1, a2);
        let H12 = Sinusoid::fit(b0, b1, b2);
        for x in [1.0, -2.0] {
            let (e11, e12) = h(x);
            let scale = e11.abs() + e12.abs();
            if (H11.at(x) - e11).abs() > 1e-10 * scale || (H12.at(x) - e12).abs() > 1e-10 * scale {
                return Err(Error::Design {
                    reason: format!(
                        "{KIND}: H11, H12 of the model {:?} are not sinusoids in q2 (not a planar 2R robot?)",
                        model.name
                    ),
                });
            }
        }
        let motion = BalanceMotion::default_for(&model)?;
        Ok(Grizzle2005 {
            ws: Workspace::new(&model),
            ws_eq: Workspace::new(&model),
            balance: Balance::new(motion.n3()),
            motion,
            command,
            H11,
            H12,
            k,
            Kz: -settings.zero_dynamics_pole,
            names: vec!["y_out".into(), "gamma_err".into()],
            q_eq: vec![0.0; 2],
            model,
        })
    }

    /// Ψ(b) - Ψ(a) = ∫_a^b H12/H11 ds (rad), by Gauss–Legendre quadrature.
    fn psi(&self, a: f64, b: f64) -> f64 {
        let panels = ((b - a).abs() / 0.5).ceil().max(1.0) as usize;
        let h = (b - a) / panels as f64;
        let mut sum = 0.0;
        for p in 0..panels {
            let mid = a + (p as f64 + 0.5) * h;
            for (x, w) in GL8 {
                let s = mid + 0.5 * h * x;
                sum += w * self.H12.at(s) / self.H11.at(s);
            }
        }
        0.5 * h * sum
    }
}

impl ControlLaw for Grizzle2005 {
    fn kind(&self) -> &'static str {
        KIND
    }

    fn dof(&self) -> usize {
        2
    }

    fn signal_names(&self) -> &[String] {
        &self.names
    }

    fn next_event_after(&self, t: f64) -> Option<f64> {
        next_breakpoint_after(std::iter::once(&self.command), t)
    }

    fn output(
        &mut self,
        s: &Sensed,
        tau: &mut [f64],
        signals: &mut [f64],
    ) -> Result<(), ControlFailure> {
        check_input(s, 2, tau, signals, self.names.len())?;
        // the target: γ* at the balanced configuration of q2c
        let q2c = self.command.value(s.t);
        self.q_eq[1] = q2c;
        balance_q1_in_place(&self.model, &mut self.ws_eq, &mut self.q_eq)?;
        let gamma_err = (s.q[0] - self.q_eq[0]) + self.psi(q2c, s.q[1]);
        let c = self.Kz * self.H11.at(q2c);
        // the sensed L, L̇, L̈ and H
        h_and_c(&self.model, &mut self.ws, s.q, s.qd);
        let b = &mut self.balance;
        b.update(&self.model, &self.ws, &self.motion, s.qd)?;
        let (L, Ld, Ldd) = (b.L, b.Ld, b.Ldd);
        let q2 = s.q[1];
        let q2d = s.qd[1];
        let H = self.ws.H[(1, 1)];
        let H1 = self.H11.d1(q2);
        let H2 = self.H11.d2(q2);
        let Hd = H1 * q2d;
        // y and its first two derivatives
        let y = L + c * gamma_err;
        let yd = Ld + c * L / H;
        let ydd = Ldd + c * (Ld / H - L * Hd / (H * H));
        let v = -(self.k[2] * ydd + self.k[1] * yd + self.k[0] * y);
        // q̈2 = a2 + b2 L⃛ (Eq 34 is affine in L⃛)
        let g = self.model.gravity;
        let (_, a2, _) = eq34_two_link(&self.ws, g, 0.0);
        let (_, a2_plus, _) = eq34_two_link(&self.ws, g, 1.0);
        let b2 = a2_plus - a2;
        let rest = c
            * (Ldd / H - 2.0 * Ld * Hd / (H * H) - L * (H2 * q2d * q2d + H1 * a2) / (H * H)
                + 2.0 * L * Hd * Hd / (H * H * H));
        let Lddd = (v - rest) / (1.0 - c * L * H1 * b2 / (H * H));
        let (_, _, tau2) = eq34_two_link(&self.ws, g, Lddd);
        check_output(&[tau2])?;
        tau[0] = tau2;
        signals[0] = y;
        signals[1] = gamma_err;
        Ok(())
    }
}
