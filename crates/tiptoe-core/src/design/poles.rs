//! The pole and zero specifications: parsing `-1/Tc,-20,-5+3i`, the sets and their checks.
#![allow(non_snake_case)]

use std::fmt;
use std::str::FromStr;

use serde::{Serialize, Serializer};

use super::*;
use crate::error::{Error, Result};

// ---------------------------------------------------------------------------------------------
// Pole and zero specifications
// ---------------------------------------------------------------------------------------------

/// One entry of a pole (or zero) specification, as written on the command line.
///
/// String form (see [`PoleSet::parse`]): `-20` (real), `-5+3i` or `-5-3i` (the conjugate pair
/// -5 ± 3i; `j` is accepted for `i`), `-1/Tc` (symbolic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pole {
    /// A real pole (or zero) at `s = value`, rad/s.
    Real(f64),
    /// The conjugate pair `re ± i·im`, rad/s; counts as two poles (or zeros). Only `|im|` matters.
    ComplexPair {
        /// Real part, rad/s.
        re: f64,
        /// Imaginary part, rad/s (the pair is `re ± i·|im|`).
        im: f64,
    },
    /// The symbolic pole `-1/Tc` (rad/s), resolved with the model's toppling time constant Tc
    /// (Eq 20) at the configuration of interest. Placing a pole here cancels the mechanism's zero
    /// at -1/Tc (§4.2).
    MinusInvTc,
}

impl Pole {
    /// How many poles (or zeros) this entry stands for: 2 for a complex pair, else 1.
    pub fn count(&self) -> usize {
        match self {
            Pole::ComplexPair { .. } => 2,
            _ => 1,
        }
    }

    /// The numeric values (first `n` entries), with `Tc` in s for [`Pole::MinusInvTc`].
    pub(super) fn values(&self, Tc: f64) -> ([C64; 2], usize) {
        let z = C64::new(0.0, 0.0);
        match *self {
            Pole::Real(x) => ([C64::new(x, 0.0), z], 1),
            Pole::ComplexPair { re, im } => ([C64::new(re, im.abs()), C64::new(re, -im.abs())], 2),
            Pole::MinusInvTc => ([C64::new(-1.0 / Tc, 0.0), z], 1),
        }
    }
}

impl fmt::Display for Pole {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Pole::Real(x) => write!(f, "{:+}", no_neg_zero(x)),
            Pole::ComplexPair { re, im } => write!(f, "{:+}{:+}i", no_neg_zero(re), im.abs()),
            Pole::MinusInvTc => f.write_str("-1/Tc"),
        }
    }
}

impl Serialize for Pole {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Parse one token (whitespace already allowed anywhere). Returns the entry and the signed
/// imaginary part as written (0 for real entries), for the conjugate check.
pub(super) fn parse_token(tok: &str) -> std::result::Result<(Pole, f64), String> {
    let t: String = tok.chars().filter(|c| !c.is_whitespace()).collect();
    if t.eq_ignore_ascii_case("-1/tc") {
        return Ok((Pole::MinusInvTc, 0.0));
    }
    let num = |s: &str| -> std::result::Result<f64, String> {
        let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("'{s}' is not finite"))
        }
    };
    if let Some(body) = t.strip_suffix(|c| c == 'i' || c == 'j') {
        let b = body.as_bytes();
        // The sign that separates the real and imaginary parts: the last + or - that is neither
        // the first character nor an exponent's sign.
        let split = (1..b.len())
            .rev()
            .find(|&k| (b[k] == b'+' || b[k] == b'-') && !matches!(b[k - 1], b'e' | b'E'));
        let (re, im_s) = match split {
            Some(k) => (num(&body[..k])?, &body[k..]),
            None => (0.0, body),
        };
        let im = match im_s {
            "" | "+" => 1.0,
            "-" => -1.0,
            s => num(s)?,
        };
        if im == 0.0 {
            Ok((Pole::Real(re), 0.0))
        } else {
            Ok((Pole::ComplexPair { re, im: im.abs() }, im))
        }
    } else {
        Ok((Pole::Real(num(&t)?), 0.0))
    }
}

/// Parse a comma-separated list; `kind` is "pole" or "zero" for messages.
///
/// Rule for complex entries: each complex entry stands for its conjugate pair. Listing both
/// `-5+3i` and `-5-3i` is rejected (it would silently mean the pair twice); a repeated pair is
/// written by repeating the same entry.
pub(super) fn parse_list(s: &str, kind: &str) -> Result<Vec<Pole>> {
    let trimmed = s.trim();
    if trimmed.is_empty() || trimmed.eq_ignore_ascii_case("none") {
        return Ok(Vec::new());
    }
    let mut out: Vec<(Pole, f64, &str)> = Vec::new();
    for (k, tok) in trimmed.split(',').enumerate() {
        let tok = tok.trim();
        if tok.is_empty() {
            return Err(design_err(format!(
                "{kind} list '{s}': entry {} is empty",
                k + 1
            )));
        }
        let (p, im) = parse_token(tok).map_err(|why| {
            design_err(format!(
                "{kind} list '{s}': entry {} '{tok}': {why}; expected a real number (-20), a \
                 complex number (-5+3i, meaning the pair -5±3i), or -1/Tc",
                k + 1
            ))
        })?;
        if let Pole::ComplexPair { re, .. } = p {
            if let Some((_, _, other)) = out.iter().find(|(q, qim, _)| {
                matches!(q, Pole::ComplexPair { re: qre, .. } if *qre == re) && *qim == -im
            }) {
                return Err(design_err(format!(
                    "{kind} list '{s}': '{tok}' is the conjugate of '{other}', which already \
                     stands for the pair {}; list each pair once (repeat the same entry for a \
                     repeated pair)",
                    p
                )));
            }
        }
        out.push((p, im, tok));
    }
    Ok(out.into_iter().map(|(p, _, _)| p).collect())
}

/// The largest real or imaginary part of a pole or zero that tiptoe accepts, rad/s: a hundred
/// times faster than a 1 kHz servo can act on. One limit for `design`, scenarios and the library
/// (beyond it the coefficients of Eq 31 grow as |λ|⁴ and the closed loop computed back from the
/// gains no longer has the poles asked for).
pub const MAX_POLE: f64 = 1e5;

/// How far the closed-loop poles computed back from the gains (eigenvalues of Eq 29) may lie from
/// the requested ones, relative to the largest requested |λ|. A k-fold pole moves by about
/// ε^(1/k) of its size under rounding of the gains (about 1e-4 for the fourfold poles of a
/// typical design, magnified by the spread of Eq 29's entries: measured 3e-2 for four poles at
/// -1e5 rad/s, 2.5e-5 for the paper's -1/Tc,-20,-20,-20); 5 % leaves room for that and still
/// catches a design whose poles cannot be realised in floating point.
pub const POLE_TOLERANCE: f64 = 0.05;

/// Normalize (|im|, complex pair with im = 0 becomes two reals) and check finiteness and size.
pub(super) fn normalize(entries: Vec<Pole>, kind: &str) -> Result<Vec<Pole>> {
    for p in &entries {
        let (re, im) = match *p {
            Pole::Real(x) => (x, 0.0),
            Pole::ComplexPair { re, im } => (re, im),
            Pole::MinusInvTc => continue,
        };
        if re.abs() > MAX_POLE || im.abs() > MAX_POLE {
            let shown = if im == 0.0 {
                format!("{re:e}")
            } else {
                format!("{re:e}±{im:e}i")
            };
            return Err(design_err(format!(
                "{kind} {shown} is beyond ±{MAX_POLE:e} rad/s, the fastest that tiptoe accepts (a \
                 hundred times a 1 kHz servo; beyond it the closed loop cannot be computed back \
                 from the gains)"
            )));
        }
    }
    let mut out = Vec::with_capacity(entries.len());
    for p in entries {
        match p {
            Pole::Real(x) if !x.is_finite() => {
                return Err(design_err(format!("{kind} {x} is not finite")))
            }
            Pole::ComplexPair { re, im } if !(re.is_finite() && im.is_finite()) => {
                return Err(design_err(format!("{kind} {re}±{im}i is not finite")))
            }
            Pole::ComplexPair { re, im: 0.0 } => {
                out.push(Pole::Real(re));
                out.push(Pole::Real(re));
            }
            Pole::ComplexPair { re, im } => out.push(Pole::ComplexPair { re, im: im.abs() }),
            other => out.push(other),
        }
    }
    Ok(out)
}

pub(super) fn join(entries: &[Pole], f: &mut fmt::Formatter<'_>) -> fmt::Result {
    for (k, p) in entries.iter().enumerate() {
        if k > 0 {
            f.write_str(",")?;
        }
        write!(f, "{p}")?;
    }
    Ok(())
}

/// Check that `Tc` (s) can resolve the symbolic -1/Tc.
pub(super) fn check_tc(Tc: f64) -> Result<()> {
    if Tc.is_finite() && Tc > 0.0 && 1.0 / Tc > MAX_POLE {
        return Err(design_err(format!(
            "-1/Tc with Tc = {Tc} s is beyond -{MAX_POLE:e} rad/s, the fastest pole tiptoe accepts"
        )));
    }
    if Tc.is_finite() && Tc > 0.0 {
        Ok(())
    } else {
        Err(design_err(format!(
            "-1/Tc with Tc = {Tc} s: Tc must be positive and finite (c_y > 0, §3.2), else the \
             pole -1/Tc is not stable"
        )))
    }
}

/// The four closed-loop poles requested for the balance controller (Eqs 31-32), validated:
/// exactly four (a complex pair counts as two) and every numeric pole strictly in the left
/// half-plane. The symbolic `-1/Tc` is checked when resolved ([`PoleSet::resolve`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PoleSet {
    pub(super) poles: Vec<Pole>,
}

impl PoleSet {
    /// The number of poles of the balance controller (Eq 30 is a quartic).
    pub const COUNT: usize = 4;

    /// Validate a list of entries.
    ///
    /// Errors ([`Error::Design`]): not exactly four poles; a non-finite pole; a pole with a
    /// non-negative real part (`"pole +3 is not stable"`).
    pub fn new(poles: Vec<Pole>) -> Result<PoleSet> {
        let poles = normalize(poles, "pole")?;
        let n: usize = poles.iter().map(Pole::count).sum();
        if n != Self::COUNT {
            return Err(design_err(format!(
                "{n} poles given, the balance controller needs exactly {} (a complex entry such \
                 as -5+3i counts as the pair -5±3i, two poles)",
                Self::COUNT
            )));
        }
        for p in &poles {
            let re = match *p {
                Pole::Real(x) => x,
                Pole::ComplexPair { re, .. } => re,
                Pole::MinusInvTc => continue,
            };
            if re >= 0.0 {
                return Err(design_err(format!(
                    "pole {p} is not stable: every pole must have a negative real part (§4.1)"
                )));
            }
        }
        Ok(PoleSet { poles })
    }

    /// Parse the command-line form, e.g. `-1/Tc,-20,-20,-20` or `-1/Tc, -5+3i, -20`.
    ///
    /// Comma-separated; whitespace anywhere is ignored. Entries: a real number; a complex number
    /// `a+bi` / `a-bi` (`j` also accepted), which means the conjugate pair `a ± bi` and counts as
    /// two poles; or `-1/Tc` (case-insensitive). Listing a complex entry together with its
    /// explicit conjugate is an error (it would mean the pair twice); a repeated pair is written
    /// by repeating the entry (`-5+3i,-5+3i`). Errors name the offending entry.
    pub fn parse(s: &str) -> Result<PoleSet> {
        PoleSet::new(parse_list(s, "pole")?)
    }

    /// The entries as given (complex pairs normalized to `im > 0`).
    pub fn poles(&self) -> &[Pole] {
        &self.poles
    }

    /// The four poles λ1..λ4 (rad/s), with `Tc` (s) resolving `-1/Tc`; pairs appear as `re + i·im`
    /// then `re - i·im`, in the order listed.
    ///
    /// Errors: `-1/Tc` is listed and `Tc` is not positive and finite.
    pub fn resolve(&self, Tc: f64) -> Result<[C64; 4]> {
        if self.poles.contains(&Pole::MinusInvTc) {
            check_tc(Tc)?;
        }
        let mut out = [C64::new(0.0, 0.0); 4];
        let mut k = 0;
        for p in &self.poles {
            let (v, n) = p.values(Tc);
            out[k..k + n].copy_from_slice(&v[..n]);
            k += n;
        }
        Ok(out)
    }

    /// The allocation-free evaluator of Eqs 31-33 for this pole set at any Tc (the fast path for
    /// gain scheduling, evaluated every control tick).
    pub fn placement(&self) -> PolePlacement {
        // Monic polynomial of the numeric poles, ascending coefficients.
        let mut p = [1.0, 0.0, 0.0, 0.0, 0.0];
        let mut n_tc = 0;
        for pole in &self.poles {
            match *pole {
                Pole::Real(x) => mul_real_poly(&mut p, &[-x]),
                Pole::ComplexPair { re, im } => {
                    mul_real_poly(&mut p, &[re * re + im * im, -2.0 * re])
                }
                Pole::MinusInvTc => n_tc += 1,
            }
        }
        PolePlacement { fixed: p, n_tc }
    }
}

impl fmt::Display for PoleSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        join(&self.poles, f)
    }
}

impl FromStr for PoleSet {
    type Err = Error;
    fn from_str(s: &str) -> Result<PoleSet> {
        PoleSet::parse(s)
    }
}

impl Serialize for PoleSet {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Multiply the ascending coefficients `p` (degree < 5) in place by the monic polynomial with
/// lower coefficients `q` (ascending, leading 1 implied): `λ^m + q[m-1] λ^(m-1) + ... + q[0]`.
#[inline]
pub(super) fn mul_real_poly(p: &mut [f64; 5], q: &[f64]) {
    let m = q.len();
    for k in (0..5).rev() {
        let mut acc = if k >= m { p[k - m] } else { 0.0 };
        for (j, qj) in q.iter().enumerate() {
            if k >= j {
                acc += qj * p[k - j];
            }
        }
        p[k] = acc;
    }
}

/// The chosen feedforward zeros (0, 1 or 2 of them; Eqs 28, 39), validated: finite and nonzero
/// (`1 + α1 s + α2 s²` has no root at 0). Zeros may lie anywhere else, including the right
/// half-plane. Same string form as [`PoleSet`]; an empty string or `none` means no zeros.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ZeroSet {
    pub(super) zeros: Vec<Pole>,
}

impl ZeroSet {
    /// The most zeros that `1 + α1 s + α2 s²` can have.
    pub const MAX: usize = 2;

    /// No zeros: α1 = α2 = 0.
    pub fn none() -> ZeroSet {
        ZeroSet::default()
    }

    /// Validate a list of entries. Errors: more than two zeros; a zero at 0; a non-finite zero.
    pub fn new(zeros: Vec<Pole>) -> Result<ZeroSet> {
        let zeros = normalize(zeros, "zero")?;
        let n: usize = zeros.iter().map(Pole::count).sum();
        if n > Self::MAX {
            return Err(design_err(format!(
                "{n} zeros given, at most {} are possible (1 + α1 s + α2 s², Eq 28; a complex \
                 entry counts as two)",
                Self::MAX
            )));
        }
        if let Some(z) = zeros
            .iter()
            .find(|z| matches!(z, Pole::Real(x) if *x == 0.0))
        {
            return Err(design_err(format!(
                "zero {z} is not allowed: 1 + α1 s + α2 s² has no root at s = 0 (Eq 28)"
            )));
        }
        Ok(ZeroSet { zeros })
    }

    /// Parse the command-line form (see [`PoleSet::parse`]), e.g. `-20,-20`, `-5+3i`, `none`.
    pub fn parse(s: &str) -> Result<ZeroSet> {
        ZeroSet::new(parse_list(s, "zero")?)
    }

    /// The entries as given.
    pub fn zeros(&self) -> &[Pole] {
        &self.zeros
    }

    /// The number of zeros (0, 1 or 2).
    pub fn count(&self) -> usize {
        self.zeros.iter().map(Pole::count).sum()
    }

    /// The zeros (rad/s), with `Tc` (s) resolving `-1/Tc`.
    pub fn resolve(&self, Tc: f64) -> Result<Vec<C64>> {
        if self.zeros.contains(&Pole::MinusInvTc) {
            check_tc(Tc)?;
        }
        let mut out = Vec::with_capacity(2);
        for z in &self.zeros {
            let (v, n) = z.values(Tc);
            out.extend_from_slice(&v[..n]);
        }
        Ok(out)
    }

    /// The feedforward gains α1, α2 placing these zeros (Eqs 28, 39).
    pub fn feedforward(&self, Tc: f64) -> Result<FeedforwardGains> {
        FeedforwardGains::from_zeros(&self.resolve(Tc)?)
    }
}

impl fmt::Display for ZeroSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.zeros.is_empty() {
            f.write_str("none")
        } else {
            join(&self.zeros, f)
        }
    }
}

impl FromStr for ZeroSet {
    type Err = Error;
    fn from_str(s: &str) -> Result<ZeroSet> {
        ZeroSet::parse(s)
    }
}

impl Serialize for ZeroSet {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}
