//! Planar spatial (Plücker) algebra, Featherstone, *Rigid Body Dynamics Algorithms* (2008), §2.16.
//!
//! A planar motion vector is `[ω, vx, vy]`: the angular velocity and the linear velocity of the body-fixed
//! point that coincides with the origin of the coordinate frame. A planar force vector is `[n, fx, fy]`:
//! the moment about that origin and the force. Motion and force vectors are different types, so the
//! compiler rejects a force where a motion belongs. All of tiptoe's dynamics work in *world* (absolute)
//! coordinates with the origin at the ground frame's origin (book §5.3 "RNEA in absolute coordinates"),
//! so no coordinate transforms are needed between bodies, only sums.
#![allow(non_snake_case)]

use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// A planar motion vector `[ω, vx, vy]` (rad/s, m/s), or an acceleration, or a joint axis `s`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion(pub [f64; 3]);

/// A planar force vector `[n, fx, fy]` (N m, N), or a momentum `[L, px, py]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force(pub [f64; 3]);

impl Motion {
    /// The zero motion.
    pub const ZERO: Motion = Motion([0.0; 3]);

    /// `v ×m m` (the motion cross product `crm(v) m`, book Eq 2.86 in planar form).
    #[inline(always)]
    pub fn cross_motion(self, m: Motion) -> Motion {
        let [w, vx, vy] = self.0;
        let [mw, mx, my] = m.0;
        Motion([0.0, vy * mw - w * my, -vx * mw + w * mx])
    }

    /// `v ×f f` (the force cross product `crf(v) f = -crm(v)ᵀ f`).
    #[inline(always)]
    pub fn cross_force(self, f: Force) -> Force {
        let [w, vx, vy] = self.0;
        let [_, fx, fy] = f.0;
        Force([-vy * fx + vx * fy, -w * fy, w * fx])
    }

    /// The scalar product `m · f` (power, or `sᵀ f` for a joint axis).
    #[inline(always)]
    pub fn dot(self, f: Force) -> f64 {
        self.0[0] * f.0[0] + self.0[1] * f.0[1] + self.0[2] * f.0[2]
    }
}

impl Add for Motion {
    type Output = Motion;
    #[inline(always)]
    fn add(self, o: Motion) -> Motion {
        Motion([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl Sub for Motion {
    type Output = Motion;
    #[inline(always)]
    fn sub(self, o: Motion) -> Motion {
        Motion([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl Mul<f64> for Motion {
    type Output = Motion;
    #[inline(always)]
    fn mul(self, k: f64) -> Motion {
        Motion([self.0[0] * k, self.0[1] * k, self.0[2] * k])
    }
}
impl Neg for Motion {
    type Output = Motion;
    #[inline(always)]
    fn neg(self) -> Motion {
        self * -1.0
    }
}
impl Add for Force {
    type Output = Force;
    #[inline(always)]
    fn add(self, o: Force) -> Force {
        Force([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl AddAssign for Force {
    #[inline(always)]
    fn add_assign(&mut self, o: Force) {
        *self = *self + o;
    }
}
impl Mul<f64> for Force {
    type Output = Force;
    #[inline(always)]
    fn mul(self, k: f64) -> Force {
        Force([self.0[0] * k, self.0[1] * k, self.0[2] * k])
    }
}

/// A planar rigid-body inertia about the frame origin, `mcI(m, c, I_c)` of paper Eq 18 / book Eq 2.90:
///
/// ```text
/// [[I_c + m c·c, -m cy, m cx],
///  [-m cy,        m,    0   ],
///  [ m cx,        0,    m   ]]
/// ```
///
/// stored as the three numbers it is made of: `m` (kg), `h = m c` (kg m) and `I_o = I_c + m c·c` (kg m²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inertia {
    /// Mass (kg).
    pub m: f64,
    /// First moment of mass `m c` about the origin (kg m).
    pub h: [f64; 2],
    /// Rotational inertia about the origin (kg m²).
    pub I_o: f64,
}

impl Inertia {
    /// `mcI(m, c, I_c)`: a body of mass `m` with its CoM at `c` and inertia `I_c` about its CoM.
    #[inline]
    pub fn from_com(m: f64, c: [f64; 2], I_c: f64) -> Inertia {
        Inertia {
            m,
            h: [m * c[0], m * c[1]],
            I_o: I_c + m * (c[0] * c[0] + c[1] * c[1]),
        }
    }

    /// `I v`: the momentum of a body with this inertia moving with velocity `v`.
    #[inline(always)]
    pub fn mul_motion(&self, v: Motion) -> Force {
        let [w, vx, vy] = v.0;
        let [hx, hy] = self.h;
        Force([
            self.I_o * w - hy * vx + hx * vy,
            self.m * vx - hy * w,
            self.m * vy + hx * w,
        ])
    }
}

impl Add for Inertia {
    type Output = Inertia;
    #[inline(always)]
    fn add(self, o: Inertia) -> Inertia {
        Inertia {
            m: self.m + o.m,
            h: [self.h[0] + o.h[0], self.h[1] + o.h[1]],
            I_o: self.I_o + o.I_o,
        }
    }
}
impl AddAssign for Inertia {
    #[inline(always)]
    fn add_assign(&mut self, o: Inertia) {
        *self = *self + o;
    }
}

/// Many planar vectors stored by component (structure of arrays: all first components, all x, all y),
/// so that a loop of dot products over a run of them compiles to SIMD instructions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Components {
    /// First components (ω of a motion, n of a force).
    pub w: Vec<f64>,
    /// x components.
    pub x: Vec<f64>,
    /// y components.
    pub y: Vec<f64>,
}

impl Components {
    /// `len` zero vectors.
    pub fn zeros(len: usize) -> Components {
        Components {
            w: vec![0.0; len],
            x: vec![0.0; len],
            y: vec![0.0; len],
        }
    }

    /// Store the three components of each of `v` (which has as many vectors as `self`).
    #[inline]
    pub fn copy_from<V: Copy + Into<[f64; 3]>>(&mut self, v: &[V]) {
        for (((w, x), y), v) in self.w.iter_mut().zip(&mut self.x).zip(&mut self.y).zip(v) {
            [*w, *x, *y] = (*v).into();
        }
    }
}

impl From<Motion> for [f64; 3] {
    #[inline(always)]
    fn from(m: Motion) -> [f64; 3] {
        m.0
    }
}
impl From<Force> for [f64; 3] {
    #[inline(always)]
    fn from(f: Force) -> [f64; 3] {
        f.0
    }
}

/// Rotate a 2-vector by the angle whose cosine and sine are `c`, `s`.
#[inline(always)]
pub fn rotate(c: f64, s: f64, v: [f64; 2]) -> [f64; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The structured inertia must act exactly like the 3×3 matrix of Eq 18.
    #[test]
    fn inertia_matches_eq18_matrix() {
        let (m, c, ic) = (1.3, [0.2, -0.7], 0.05);
        let big = Inertia::from_com(m, c, ic);
        let mat = [
            [ic + m * (c[0] * c[0] + c[1] * c[1]), -m * c[1], m * c[0]],
            [-m * c[1], m, 0.0],
            [m * c[0], 0.0, m],
        ];
        let v = Motion([0.3, -1.1, 2.0]);
        let f = big.mul_motion(v);
        for (fi, row) in f.0.iter().zip(&mat) {
            let want: f64 = row.iter().zip(&v.0).map(|(a, b)| a * b).sum();
            // a handful of flops on O(1) numbers: rounding is ~1e-16
            assert!((fi - want).abs() < 1e-14);
        }
    }

    /// crf(v) = -crm(v)ᵀ: (v ×m m)·f = -m·(v ×f f) for all m, f.
    #[test]
    fn cross_products_are_dual() {
        let v = Motion([0.7, -0.2, 1.5]);
        let m = Motion([-0.4, 0.9, 0.3]);
        let f = Force([1.2, -0.5, 0.8]);
        let lhs = v.cross_motion(m).dot(f);
        let rhs = -m.dot(v.cross_force(f));
        assert!((lhs - rhs).abs() < 1e-14);
    }
}
