//! State-space models `ẋ = A x + B u, y = C x + D u` of the balance plant (§4, Fig 2) and of the
//! closed loop (Eq 29), in the form python-control's `ss(A, B, C, D)` and MATLAB's `ss` take, and
//! their step response.
//!
//! Both act on the paper's state `x = [L̈, L̇, L, y2]` (L the angular momentum about the support
//! point, N·m·s; y2 the balance coordinate, rad for a revolute joint, m for a prismatic one):
//!
//! * the linearised plant of §4.1 (Y1, Y2 held constant), input L⃛ (N·m/s²), output y2:
//!   `d/dt [L̈, L̇, L, y2] = [L⃛, L̈, L̇, Y1 L + Y2 L̈]` (Eq 11 with the dots of ERRATA.md);
//! * the closed loop of Eq 29 under the control law of Eq 27, input u (Eq 28 or 39, units of y2),
//!   output y2: `A = [[kdd, kd, kL, kq], [1, 0, 0, 0], [0, 1, 0, 0], [Y2, 0, Y1, 0]]`,
//!   `B = [-kq, 0, 0, 0]ᵀ`, `C = [0, 0, 0, 1]`, `D = 0`.
//!
//! A proper transfer function is realised in controllable canonical form
//! ([`StateSpace::from_transfer_function`]) to take the step response of the complete `qc → q2`
//! loop (Eqs 38, 40), whose feedforward and acausal filter have no state of their own.
//!
//! The step response is exact at the sample times (zero-order hold of the constant input: the
//! discrete map `x(k+1) = Φ x(k) + Γ` with `Φ = e^(A h)` and `Γ = ∫₀ʰ e^(A s) ds B`, from one
//! matrix exponential of the augmented matrix `[[A, B], [0, 0]] h`).
#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector, RowDVector};
use serde::{Serialize, Serializer};

use crate::design::{
    closed_loop_input, closed_loop_matrix, closed_loop_output, BalanceGains, TransferFunction, C64,
};
use crate::{Error, Result};

fn ss_err(reason: impl Into<String>) -> Error {
    Error::Design {
        reason: reason.into(),
    }
}

/// A single-input single-output linear system `ẋ = A x + B u, y = C x + D u`.
///
/// Serialized as python-control and MATLAB take the matrices: `A` n×n, `B` n×1, `C` 1×n, `D` 1×1,
/// each a list of rows; with `states`, `input` and `output` naming the signals.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// The state matrix, n×n (1/s).
    pub A: DMatrix<f64>,
    /// The input vector, n×1.
    pub B: DVector<f64>,
    /// The output row, 1×n.
    pub C: RowDVector<f64>,
    /// The direct feedthrough.
    pub D: f64,
    /// Names of the states, with their units, e.g. `"L̈ (N·m/s)"`.
    pub states: Vec<String>,
    /// Name and unit of the input.
    pub input: String,
    /// Name and unit of the output.
    pub output: String,
}

impl StateSpace {
    /// The linearised balance plant of §4.1 (Fig 2, Y1 and Y2 held constant): state
    /// `[L̈, L̇, L, y2]`, input L⃛, output y2. `Y1` in `[y2]`/(N·m·s²), `Y2` in `[y2]`/(N·m) (Eq 12),
    /// `unit` the unit of y2 (`"rad"` or `"m"`).
    pub fn balance_plant(Y1: f64, Y2: f64, unit: &str) -> StateSpace {
        let mut A = DMatrix::zeros(4, 4);
        A[(1, 0)] = 1.0;
        A[(2, 1)] = 1.0;
        A[(3, 0)] = Y2;
        A[(3, 2)] = Y1;
        StateSpace {
            A,
            B: DVector::from_vec(vec![1.0, 0.0, 0.0, 0.0]),
            C: RowDVector::from_vec(vec![0.0, 0.0, 0.0, 1.0]),
            D: 0.0,
            states: balance_states(unit),
            input: "L⃛ (N·m/s²)".into(),
            output: format!("y2 ({unit})"),
        }
    }

    /// The closed loop of Eq 29 under the gains of Eq 27: state `[L̈, L̇, L, y2]`, input u
    /// (Eq 28 or 39), output y2; `unit` the unit of y2 and u.
    pub fn closed_loop(gains: &BalanceGains, Y1: f64, Y2: f64, unit: &str) -> StateSpace {
        let A4 = closed_loop_matrix(gains, Y1, Y2);
        let B4 = closed_loop_input(gains);
        let C4 = closed_loop_output();
        StateSpace {
            A: DMatrix::from_fn(4, 4, |i, j| A4[(i, j)]),
            B: DVector::from_fn(4, |i, _| B4[i]),
            C: RowDVector::from_fn(4, |_, j| C4[j]),
            D: 0.0,
            states: balance_states(unit),
            input: format!("u ({unit})"),
            output: format!("y2 ({unit})"),
        }
    }

    /// The controllable canonical realisation of a proper transfer function `num/den`: with
    /// `den = s^n + d(n-1) s^(n-1) + ... + d0` (normalised) and `num = b_n s^n + ... + b0`,
    /// `A` is the companion matrix with last row `[-d0, ..., -d(n-1)]`, `B = [0, ..., 0, 1]ᵀ`,
    /// `C = [b0 - b_n d0, ..., b(n-1) - b_n d(n-1)]` and `D = b_n`. States are the phase
    /// variables `z, ż, ..., z^(n-1)` of `den(s) z = u`.
    ///
    /// Errors: an improper transfer function (numerator degree above the denominator's).
    pub fn from_transfer_function(
        tf: &TransferFunction,
        input: &str,
        output: &str,
    ) -> Result<StateSpace> {
        let den = tf.den.coeffs();
        let num = tf.num.coeffs();
        let n = tf.den.degree();
        if tf.num.degree() > n {
            return Err(ss_err(format!(
                "the transfer function is improper (numerator degree {} above the denominator's \
                 {n}): it has no state-space realisation",
                tf.num.degree()
            )));
        }
        let lead = den[n];
        let d: Vec<f64> = den.iter().map(|c| c / lead).collect();
        let b: Vec<f64> = (0..=n)
            .map(|k| num.get(k).copied().unwrap_or(0.0) / lead)
            .collect();
        let bn = b[n];
        let A = DMatrix::from_fn(n, n, |i, j| {
            if i + 1 == n {
                -d[j]
            } else if j == i + 1 {
                1.0
            } else {
                0.0
            }
        });
        let mut B = DVector::zeros(n);
        if n > 0 {
            B[n - 1] = 1.0;
        }
        let C = RowDVector::from_fn(n, |_, j| b[j] - bn * d[j]);
        Ok(StateSpace {
            A,
            B,
            C,
            D: bn,
            states: (0..n).map(|k| format!("z^({k})")).collect(),
            input: input.into(),
            output: output.into(),
        })
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.A.nrows()
    }

    /// The poles (rad/s): the eigenvalues of `A`, sorted by real then imaginary part.
    pub fn poles(&self) -> Vec<C64> {
        let mut ev: Vec<C64> = self.A.complex_eigenvalues().iter().copied().collect();
        ev.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
        ev
    }

    /// The DC gain `D - C A⁻¹ B`. Errors: `A` singular (a pole at s = 0).
    pub fn dc_gain(&self) -> Result<f64> {
        let Ainv = self
            .A
            .clone()
            .try_inverse()
            .ok_or_else(|| ss_err("A is singular (a pole at s = 0): no DC gain"))?;
        Ok(self.D - (&self.C * Ainv * &self.B)[(0, 0)])
    }

    /// The response `y(t_k)` to a unit step `u(t) = 1` for `t ≥ 0` from `x(0) = 0`, at
    /// `t_k = k t_end / samples`, `k = 0..=samples` (exact at those times; see the module docs).
    /// Errors: `t_end` not positive and finite, `samples = 0`, a non-finite response.
    pub fn step_response(&self, t_end: f64, samples: usize) -> Result<(Vec<f64>, Vec<f64>)> {
        if !(t_end > 0.0 && t_end.is_finite()) || samples == 0 {
            return Err(ss_err(format!(
                "step response over t_end = {t_end} s in {samples} samples: t_end must be \
                 positive and finite, samples at least 1"
            )));
        }
        let n = self.order();
        let h = t_end / samples as f64;
        let mut M = DMatrix::zeros(n + 1, n + 1);
        M.view_mut((0, 0), (n, n)).copy_from(&(&self.A * h));
        M.view_mut((0, n), (n, 1)).copy_from(&(&self.B * h));
        let E = M.exp();
        let Phi = E.view((0, 0), (n, n)).into_owned();
        let Gamma = E.view((0, n), (n, 1)).into_owned();
        let mut x = DVector::zeros(n);
        let mut t = Vec::with_capacity(samples + 1);
        let mut y = Vec::with_capacity(samples + 1);
        for k in 0..=samples {
            t.push(k as f64 * h);
            y.push((&self.C * &x)[(0, 0)] + self.D);
            x = &Phi * &x + &Gamma;
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(ss_err("the step response is not finite"));
        }
        Ok((t, y))
    }
}

fn balance_states(unit: &str) -> Vec<String> {
    vec![
        "L̈ (N·m/s)".into(),
        "L̇ (N·m)".into(),
        "L (N·m·s)".into(),
        format!("y2 ({unit})"),
    ]
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

impl Serialize for StateSpace {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let n = self.order();
        let B: Vec<Vec<f64>> = self.B.iter().map(|b| vec![*b]).collect();
        let C: Vec<Vec<f64>> = vec![self.C.iter().copied().collect()];
        let mut st = s.serialize_struct("StateSpace", 7)?;
        st.serialize_field("A", &rows(&self.A))?;
        st.serialize_field("B", &B)?;
        st.serialize_field("C", &C)?;
        st.serialize_field("D", &vec![vec![self.D]])?;
        st.serialize_field("states", &self.states)?;
        st.serialize_field("input", &self.input)?;
        st.serialize_field("output", &self.output)?;
        debug_assert_eq!(B.len(), n);
        st.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{Design, PoleSet, ZeroSet};

    fn flywheel() -> Design {
        let (Y1, Y2) = (4.0, -0.407747);
        Design::new(
            &PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
            &ZeroSet::parse("-20,-20").unwrap(),
            &crate::design::LinearPlant::new(Y1, Y2),
        )
        .unwrap()
    }

    #[test]
    fn closed_loop_has_the_requested_poles_and_unit_dc_gain() {
        let d = flywheel();
        let ss = StateSpace::closed_loop(&d.gains, d.Y1, d.Y2, "rad");
        let p = ss.poles();
        // -20 is a triple pole: eigenvalues split by ~eps^(1/3) of its scale (~1e-4 here)
        assert!((p[3].re + 1.0 / d.Tc).abs() < 1e-9, "{p:?}");
        for z in &p[..3] {
            assert!((z - C64::new(-20.0, 0.0)).norm() < 1e-3, "{p:?}");
        }
        // Eq 37 at s = 0: a0 / a0
        assert!((ss.dc_gain().unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn canonical_realisation_has_the_transfer_function() {
        let d = flywheel();
        let ss =
            StateSpace::from_transfer_function(&d.tf_with_filter, "qc (rad)", "q2 (rad)").unwrap();
        let back = TransferFunction::from_state_space::<4>(
            &nalgebra::SMatrix::<f64, 4, 4>::from_fn(|i, j| ss.A[(i, j)]),
            &nalgebra::SVector::<f64, 4>::from_fn(|i, _| ss.B[i]),
            &nalgebra::SMatrix::<f64, 1, 4>::from_fn(|_, j| ss.C[j]),
        )
        .unwrap();
        let s = C64::new(0.3, 2.0);
        let rel = (back.eval(s) + ss.D - d.tf_with_filter.eval(s)).norm()
            / d.tf_with_filter.eval(s).norm();
        assert!(rel < 1e-12, "{rel}");
    }

    #[test]
    fn step_response_of_a_first_order_lag_is_exact() {
        // 1/(1 + 0.05 s): y = 1 - exp(-t/0.05)
        let tf = TransferFunction::from_zeros_poles(1.0, &[], &[C64::new(-20.0, 0.0)]).unwrap();
        let ss = StateSpace::from_transfer_function(&tf, "u", "y").unwrap();
        let (t, y) = ss.step_response(0.5, 500).unwrap();
        for (t, y) in t.iter().zip(&y) {
            assert!((y - (1.0 - (-t / 0.05).exp())).abs() < 1e-13, "t = {t}");
        }
    }

    #[test]
    fn improper_and_bad_horizon_are_errors() {
        let tf = TransferFunction::new(
            crate::design::Polynomial::new(vec![1.0, 1.0]),
            crate::design::Polynomial::new(vec![1.0]),
        )
        .unwrap();
        let e = StateSpace::from_transfer_function(&tf, "u", "y").unwrap_err();
        assert!(e.to_string().contains("improper"), "{e}");
        let ss = StateSpace::balance_plant(4.0, -0.4, "rad");
        assert!(ss.step_response(0.0, 10).is_err());
        assert!(ss.step_response(1.0, 0).is_err());
    }
}
