//! The lean passes of `benches/floor.rs`: a chain's tick dynamics written as lean as we know how in
//! scalar code, and the check that they compute what the library computes. Shared by the benchmark
//! and by `tests/dynamics_floor.rs` (each includes this file as a module), so that the measuring
//! stick is checked in every test run, not only when it is timed; `benches/tick_over_n.rs` takes its
//! robots' states and the library's path from here too ([`Case`]).
#![allow(non_snake_case, dead_code)]
// the passes index several per-body arrays by body number, as the library's do
#![allow(clippy::needless_range_loop)]

use tiptoe_core::trig::sin_cos_into;
use tiptoe_core::{
    eq49, momentum_rows, Balance, BalanceMotion, Demand, Joint, Model, TorquePath, Workspace,
};

/// A planar motion [ω, v_x, v_y] or force [n, f_x, f_y] in world coordinates.
#[derive(Clone, Copy, Default)]
pub struct V3 {
    w: f64,
    x: f64,
    y: f64,
}

impl V3 {
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 {
            w: self.w + o.w,
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
    #[inline(always)]
    fn scale(self, k: f64) -> V3 {
        V3 {
            w: self.w * k,
            x: self.x * k,
            y: self.y * k,
        }
    }
    #[inline(always)]
    fn dot(self, o: V3) -> f64 {
        self.w * o.w + self.x * o.x + self.y * o.y
    }
}

/// A planar rigid-body inertia at the world origin: mass, first moment m c, second moment about the
/// origin.
#[derive(Clone, Copy, Default)]
pub struct Inr {
    m: f64,
    hx: f64,
    hy: f64,
    i: f64,
}

impl Inr {
    #[inline(always)]
    fn mul(self, v: V3) -> V3 {
        V3 {
            w: self.i * v.w + self.hx * v.y - self.hy * v.x,
            x: self.m * v.x - self.hy * v.w,
            y: self.m * v.y + self.hx * v.w,
        }
    }
    #[inline(always)]
    fn add(self, o: Inr) -> Inr {
        Inr {
            m: self.m + o.m,
            hx: self.hx + o.hx,
            hy: self.hy + o.hy,
            i: self.i + o.i,
        }
    }
}

/// The chain's constants and the scratch of the lean passes (bodies 1..=n at indices 0..n).
pub struct Lean {
    n: usize,
    g: f64,
    at: Vec<[f64; 2]>,
    com: Vec<[f64; 2]>,
    mass: Vec<f64>,
    inertia: Vec<f64>,
    W: Vec<f64>,
    y3_joints: Vec<usize>,
    theta: Vec<f64>,
    cs: Vec<(f64, f64)>,
    s: Vec<V3>,
    inr: Vec<Inr>,
    f: Vec<V3>,
    /// C1..Cn
    pub C: Vec<f64>,
    /// rows 0 and 1 of H: H0j, H1j for j = 1..n
    h0: Vec<f64>,
    h1: Vec<f64>,
    /// the y parts of F_j = I^c_j s_j (the x parts are H0j)
    fy: Vec<f64>,
    pub Y3: Vec<f64>,
    qdd: Vec<f64>,
    /// τ2..τn
    pub tau: Vec<f64>,
}

/// What the lean passes give that the check compares.
#[derive(Default)]
pub struct Out {
    pub C0: f64,
    pub L: f64,
    pub Ld: f64,
    pub Ldd: f64,
    pub D: f64,
    pub Y1: f64,
    pub Y2: f64,
    pub Tc: f64,
    pub Gv: f64,
    pub angular_gain: f64,
    pub q1dd: f64,
    pub y2dd: f64,
}

impl Lean {
    pub fn new(m: &Model, motion: &BalanceMotion) -> Lean {
        let n = m.dof();
        assert!((1..=n).all(|i| m.parent[i] == i - 1 && m.joint[i] == Joint::Revolute));
        assert!(m.angle.iter().all(|&a| a == 0.0));
        Lean {
            n,
            g: m.gravity,
            at: m.at[1..].to_vec(),
            com: m.com[1..].to_vec(),
            mass: m.mass[1..].to_vec(),
            inertia: m.inertia[1..].to_vec(),
            W: motion.W.clone(),
            y3_joints: motion.y3_joints.clone(),
            theta: vec![0.0; n],
            cs: vec![(1.0, 0.0); n],
            s: vec![V3::default(); n],
            inr: vec![Inr::default(); n],
            f: vec![V3::default(); n],
            C: vec![0.0; n],
            h0: vec![0.0; n],
            h1: vec![0.0; n],
            fy: vec![0.0; n],
            Y3: vec![0.0; motion.y3_joints.len()],
            qdd: vec![0.0; n],
            tau: vec![0.0; n - 1],
        }
    }

    /// One tick's dynamics at (q, q̇) for the demand (L⃛, ÿ3).
    pub fn tick(&mut self, q: &[f64], qd: &[f64], Lddd: f64, y3dd: &[f64]) -> Out {
        let (n, g) = (self.n, self.g);
        let (q, qd) = (&q[..n], &qd[..n]);
        let mut th = 0.0;
        for (t, q) in self.theta.iter_mut().zip(q) {
            th += q;
            *t = th;
        }
        sin_cos_into(&self.theta, &mut self.cs);
        // forward: pose, axis, inertia, velocity, the bias acceleration (gravity as the base's upward
        // acceleration) and the body force, each from the body before in registers
        let (mut o, mut cs_p) = ([0.0, 0.0], (1.0, 0.0));
        let (mut v, mut a) = (
            V3::default(),
            V3 {
                w: 0.0,
                x: 0.0,
                y: g,
            },
        );
        for i in 0..n {
            let ((cp, sp), (c, s)) = (cs_p, self.cs[i]);
            let (at, com, m) = (self.at[i], self.com[i], self.mass[i]);
            let p = [
                o[0] + cp * at[0] - sp * at[1],
                o[1] + sp * at[0] + cp * at[1],
            ];
            let axis = V3 {
                w: 1.0,
                x: p[1],
                y: -p[0],
            };
            let cx = p[0] + c * com[0] - s * com[1];
            let cy = p[1] + s * com[0] + c * com[1];
            let I = Inr {
                m,
                hx: m * cx,
                hy: m * cy,
                i: self.inertia[i] + m * (cx * cx + cy * cy),
            };
            let vj = axis.scale(qd[i]);
            v = v.add(vj);
            // a += v ×ₘ vj
            a = V3 {
                w: a.w,
                x: a.x + v.y * vj.w - v.w * vj.y,
                y: a.y - v.x * vj.w + v.w * vj.x,
            };
            let (h, Ia) = (I.mul(v), I.mul(a));
            // f = I a + v ×* I v
            self.f[i] = V3 {
                w: Ia.w - v.y * h.x + v.x * h.y,
                x: Ia.x - v.w * h.y,
                y: Ia.y + v.w * h.x,
            };
            (self.s[i], self.inr[i]) = (axis, I);
            (o, cs_p) = (p, (c, s));
        }
        // backward: the subtree sums of force and inertia, C, and H0j = s0ᵀ I^c_j s_j, H1j = s1ᵀ I^c_j s_j
        let s1 = self.s[0];
        let (mut fs, mut Ic) = (V3::default(), Inr::default());
        for i in (0..n).rev() {
            fs = fs.add(self.f[i]);
            Ic = Ic.add(self.inr[i]);
            let F = Ic.mul(self.s[i]);
            self.C[i] = self.s[i].dot(fs);
            (self.h0[i], self.fy[i]) = (F.x, F.y);
            self.h1[i] = s1.dot(F);
        }
        let C0 = fs.x;
        // the balance model (`Balance::update`)
        let m = Ic.m;
        let sp = self.at[0];
        let (cx, cy) = (Ic.hx / m - sp[0], Ic.hy / m - sp[1]);
        let (H01, H11) = (self.h0[0], self.h1[0]);
        let (mut L, mut p0) = (H11 * qd[0], H01 * qd[0]);
        let (mut H02, mut H12) = (0.0, 0.0);
        for j in 1..n {
            let (h0, h1, w) = (self.h0[j], self.h1[j], self.W[j - 1]);
            L += h1 * qd[j];
            p0 += h0 * qd[j];
            H02 += h0 * w;
            H12 += h1 * w;
        }
        let D = H12 * H01 - H11 * H02;
        for (y3, &j) in self.Y3.iter_mut().zip(&self.y3_joints) {
            *y3 = (self.h1[j - 1] * H01 - H11 * self.h0[j - 1]) / D;
        }
        // the angular velocity gain: ċ per unit ẏ2 with joint 0 and y3 held (the F_j's linear parts)
        let dq1 = -H12 / H11;
        let (mut px, mut py) = (self.h0[0] * dq1, self.fy[0] * dq1);
        for j in 1..n {
            px += self.h0[j] * self.W[j - 1];
            py += self.fy[j] * self.W[j - 1];
        }
        let angular_gain = (cx * py - cy * px) / (m * (cx * cx + cy * cy));
        let Tc = (-H11 / (g * H01)).sqrt();
        // Eq 49 and the actuated torques: a forward pass for the accelerations of q̈ alone, then the
        // subtree sums
        let (mut r0, mut r1) = (-Lddd / g - C0, -self.C[0]);
        for (&j, y3dd) in self.y3_joints.iter().zip(y3dd) {
            r0 -= self.h0[j - 1] * y3dd;
            r1 -= self.h1[j - 1] * y3dd;
        }
        let q1dd = (r0 * H12 - H02 * r1) / D;
        let y2dd = (H01 * r1 - H11 * r0) / D;
        self.qdd[0] = q1dd;
        for (qdd, w) in self.qdd[1..].iter_mut().zip(&self.W) {
            *qdd = w * y2dd;
        }
        for (&j, y3dd) in self.y3_joints.iter().zip(y3dd) {
            self.qdd[j - 1] += y3dd;
        }
        let mut a = V3::default();
        for i in 0..n {
            a = a.add(self.s[i].scale(self.qdd[i]));
            self.f[i] = self.inr[i].mul(a);
        }
        let mut fs = V3::default();
        for i in (1..n).rev() {
            fs = fs.add(self.f[i]);
            self.tau[i - 1] = self.C[i] + self.s[i].dot(fs);
        }
        Out {
            C0,
            L,
            Ld: -m * g * cx,
            Ldd: -g * p0,
            D,
            Y1: H01 / D,
            Y2: H11 / (g * D),
            Tc,
            Gv: -D / (m * H11),
            angular_gain,
            q1dd,
            y2dd,
        }
    }
}

/// A robot at the state and demand of `--bench tick_over_n` (which builds its cases here, so that
/// the floor's `library` figures and `eq49_path/Recursive` time the same thing): the model, q, q̇,
/// the balance motion (y2 = q2) and ÿ3, L⃛ = 3 N m/s².
pub struct Case {
    pub m: Model,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub motion: BalanceMotion,
    pub y3dd: Vec<f64>,
    pub Lddd: f64,
}

impl Case {
    /// `m` at a leaning, moving state at which the balance model exists (c_y > 0, D ≠ 0).
    pub fn of(m: Model) -> Case {
        let n = m.dof();
        let q: Vec<f64> = (0..n)
            .map(|i| 0.02 + 0.2 * (i as f64 * 0.7).sin() / n as f64)
            .collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.02 * i as f64).collect();
        let motion = BalanceMotion::default_for(&m).unwrap();
        let y3dd: Vec<f64> = (0..motion.n3()).map(|k| (k as f64).cos()).collect();
        Case {
            m,
            q,
            qd,
            motion,
            y3dd,
            Lddd: 3.0,
        }
    }

    /// The planar chain of `n` links of length and mass 1/n.
    pub fn chain(n: usize) -> Case {
        Case::of(Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).unwrap())
    }

    /// The library's tick dynamics for this case on `path`: `momentum_rows`, `Balance::update`,
    /// `eq49`, the state behind `black_box`.
    pub fn library(
        &self,
        path: TorquePath,
        ws: &mut Workspace,
        b: &mut Balance,
        tau: &mut [f64],
    ) -> tiptoe_core::Eq49 {
        use std::hint::black_box;
        let demand = Demand {
            Lddd: self.Lddd,
            y3dd: &self.y3dd,
        };
        momentum_rows(&self.m, ws, black_box(&self.q), black_box(&self.qd), path);
        b.update(&self.m, ws, &self.motion, &self.qd).unwrap();
        eq49(&self.m, ws, &self.motion, b, &demand, path, tau)
    }

    /// Every result of the lean passes against the library's at this case (within 1e-12 of the size
    /// of their terms); panics naming the first that differs.
    pub fn check(&self, lean: &mut Lean) {
        let n = self.m.dof();
        let mut ws = Workspace::new(&self.m);
        let mut b = Balance::new(self.motion.n3());
        let mut tau = vec![0.0; n - 1];
        let s = self.library(TorquePath::Recursive, &mut ws, &mut b, &mut tau);
        let o = lean.tick(&self.q, &self.qd, self.Lddd, &self.y3dd);
        let scale_C = ws.C.iter().fold(0.0f64, |s, c| s.max(c.abs()));
        close("C0", o.C0, ws.C[0], scale_C);
        for i in 1..=n {
            close("C", lean.C[i - 1], ws.C[i], scale_C);
        }
        for (what, a, b_) in [
            ("L", o.L, b.L),
            ("L̇", o.Ld, b.Ld),
            ("L̈", o.Ldd, b.Ldd),
            ("D", o.D, b.D),
            ("Y1", o.Y1, b.Y1),
            ("Y2", o.Y2, b.Y2),
            ("Tc", o.Tc, b.Tc),
            ("Gv", o.Gv, b.Gv),
            ("angular gain", o.angular_gain, b.angular_velocity_gain),
            ("q̈1", o.q1dd, s.q1dd),
            ("ÿ2", o.y2dd, s.y2dd),
        ] {
            close(what, a, b_, b_.abs());
        }
        let scale_Y3 = b.Y3.iter().fold(0.0f64, |s, y| s.max(y.abs()));
        for (a, b_) in lean.Y3.iter().zip(&b.Y3) {
            close("Y3", *a, *b_, scale_Y3);
        }
        // τ = C + (H q̈)_a: its terms are the size of C (gravity) where τ itself may be small
        let scale_tau = tau.iter().fold(scale_C, |s, t| s.max(t.abs()));
        for (a, b_) in lean.tau.iter().zip(&tau) {
            close("τ", *a, *b_, scale_tau);
        }
    }
}

/// |a - b| within 1e-12 of `scale`, or panics naming `what`.
fn close(what: &str, a: f64, b: f64, scale: f64) {
    assert!(
        (a - b).abs() <= 1e-12 * scale.max(f64::MIN_POSITIVE),
        "{what}: lean {a:e}, library {b:e}"
    );
}
