//! Adaptive Dormand-Prince 8(5,3) ("DOP853"), with Hairer's error control and 7th-order dense output.
//!
//! # Method
//!
//! The explicit Runge-Kutta method of Dormand & Prince (1980), "High order embedded Runge-Kutta
//! formulae", J. Comp. Appl. Math. 7(1), in the form of Hairer, Nørsett & Wanner, *Solving Ordinary
//! Differential Equations I* (2nd ed., 1993), §II.10, and their code DOP853: twelve stages give the
//! 8th-order solution, which is propagated; the 13th stage is the derivative at the new point (FSAL), so
//! an accepted step costs twelve evaluations and a rejected one eleven. Two embedded solutions, of
//! orders 5 and 3, estimate the local error. Dense output is the 7th-order continuous extension of the
//! book (§II.6 and the code's `CONTD8`): three more stages per accepted step, evaluated only where the
//! step is to be interpolated ([`Dop853::set_dense_output`]).
//!
//! # Error control (as DOP853, and SciPy's `DOP853`)
//!
//! With `sc_i = abs_tol + rel_tol · max(|y_i|, |y_new,i|)`, `e5_i` and `e3_i` the two error estimates of
//! component i, `E5 = Σ (e5_i/sc_i)²` and `E3 = Σ (e3_i/sc_i)²`, the step's error is
//! `err = |h| E5 / √(n (E5 + 0.01 E3))`, and the step is accepted when `err ≤ 1`. (A root mean square,
//! where [`Dopri5`](super::Dopri5) takes `ode45`'s largest component: the tolerances of the two are
//! comparable, not equal; the work-precision data compare them by the error they reach.) The next step
//! is `h / max(1/6, min(3, err^(1/8) / 0.9))`, not grown after a rejection; a rejected step is retried
//! with `h / min(3, err^(1/8) / 0.9)`. The first step follows DOP853's `HINIT` (one extra evaluation).
//! The step is stretched to land on the end time when within 1 % of it.
#![allow(non_snake_case)]
// The coefficients are written with the 30 digits of the published tableau; the compiler rounds each to
// the nearest double.
#![allow(clippy::excessive_precision)]

use super::{
    all_finite, check_settings, eps, eval, Control, Dense, Dopri5Settings, Eval, OdeError,
    OdeSystem, Outcome, Stats, Step,
};

/// Number of stages of the propagated solution (the 13th, FSAL, is the derivative at the new point).
const STAGES: usize = 12;
/// Stages including the FSAL stage and the three of the dense output.
const STAGES_DENSE: usize = 16;

/// Nodes `c_i` (stage 12, index 12, is the FSAL point c = 1; 13..15 are the dense output's).
const C: [f64; STAGES_DENSE] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
    1.0,
    0.1,
    0.2,
    0.777777777777777777777777777778,
];

/// Rows `a_s,j` (j < s) of the tableau: rows 1..11 the stages, row 12 the 8th-order weights `b_j`
/// (so stage 12 is evaluated at `y_new`), rows 13..15 the stages of the dense output.
const A: [&[f64]; STAGES_DENSE] = [
    &[],
    &[5.26001519587677318785587544488e-2],
    &[
        1.97250569845378994544595329183e-2,
        5.91751709536136983633785987549e-2,
    ],
    &[
        2.95875854768068491816892993775e-2,
        0.0,
        8.87627564304205475450678981324e-2,
    ],
    &[
        2.41365134159266685502369798665e-1,
        0.0,
        -8.84549479328286085344864962717e-1,
        9.24834003261792003115737966543e-1,
    ],
    &[
        3.7037037037037037037037037037e-2,
        0.0,
        0.0,
        1.70828608729473871279604482173e-1,
        1.25467687566822425016691814123e-1,
    ],
    &[
        3.7109375e-2,
        0.0,
        0.0,
        1.70252211019544039314978060272e-1,
        6.02165389804559606850219397283e-2,
        -1.7578125e-2,
    ],
    &[
        3.70920001185047927108779319836e-2,
        0.0,
        0.0,
        1.70383925712239993810214054705e-1,
        1.07262030446373284651809199168e-1,
        -1.53194377486244017527936158236e-2,
        8.27378916381402288758473766002e-3,
    ],
    &[
        6.24110958716075717114429577812e-1,
        0.0,
        0.0,
        -3.36089262944694129406857109825,
        -8.68219346841726006818189891453e-1,
        2.75920996994467083049415600797e1,
        2.01540675504778934086186788979e1,
        -4.34898841810699588477366255144e1,
    ],
    &[
        4.77662536438264365890433908527e-1,
        0.0,
        0.0,
        -2.48811461997166764192642586468,
        -5.90290826836842996371446475743e-1,
        2.12300514481811942347288949897e1,
        1.52792336328824235832596922938e1,
        -3.32882109689848629194453265587e1,
        -2.03312017085086261358222928593e-2,
    ],
    &[
        -9.3714243008598732571704021658e-1,
        0.0,
        0.0,
        5.18637242884406370830023853209,
        1.09143734899672957818500254654,
        -8.14978701074692612513997267357,
        -1.85200656599969598641566180701e1,
        2.27394870993505042818970056734e1,
        2.49360555267965238987089396762,
        -3.0467644718982195003823669022,
    ],
    &[
        2.27331014751653820792359768449,
        0.0,
        0.0,
        -1.05344954667372501984066689879e1,
        -2.00087205822486249909675718444,
        -1.79589318631187989172765950534e1,
        2.79488845294199600508499808837e1,
        -2.85899827713502369474065508674,
        -8.87285693353062954433549289258,
        1.23605671757943030647266201528e1,
        6.43392746015763530355970484046e-1,
    ],
    &B,
    &[
        5.61675022830479523392909219681e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        2.53500210216624811088794765333e-1,
        -2.46239037470802489917441475441e-1,
        -1.24191423263816360469010140626e-1,
        1.5329179827876569731206322685e-1,
        8.20105229563468988491666602057e-3,
        7.56789766054569976138603589584e-3,
        -8.298e-3,
    ],
    &[
        3.18346481635021405060768473261e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        2.83009096723667755288322961402e-2,
        5.35419883074385676223797384372e-2,
        -5.49237485713909884646569340306e-2,
        0.0,
        0.0,
        -1.08347328697249322858509316994e-4,
        3.82571090835658412954920192323e-4,
        -3.40465008687404560802977114492e-4,
        1.41312443674632500278074618366e-1,
    ],
    &[
        -4.28896301583791923408573538692e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        -4.69762141536116384314449447206,
        7.68342119606259904184240953878,
        4.06898981839711007970213554331,
        3.56727187455281109270669543021e-1,
        0.0,
        0.0,
        0.0,
        -1.39902416515901462129418009734e-3,
        2.9475147891527723389556272149,
        -9.15095847217987001081870187138,
    ],
];

/// The 8th-order weights `b_j`.
const B: [f64; STAGES] = [
    5.42937341165687622380535766363e-2,
    0.0,
    0.0,
    0.0,
    0.0,
    4.45031289275240888144113950566,
    1.89151789931450038304281599044,
    -5.8012039600105847814672114227,
    3.1116436695781989440891606237e-1,
    -1.52160949662516078556178806805e-1,
    2.01365400804030348374776537501e-1,
    4.47106157277725905176885569043e-2,
];

/// Weights of the 3rd-order embedded solution `b̂_j`, where they differ from zero (stages 1, 9, 12);
/// the 3rd-order error estimate is `Σ (b_j - b̂_j) k_j`.
const BHH: [(usize, f64); 3] = [
    (0, 0.244094488188976377952755905512),
    (8, 0.733846688281611857341361741547),
    (11, 0.220588235294117647058823529412e-1),
];

/// The 5th-order error estimate's weights `Σ E5_j k_j` (stages 1..12).
const E5: [f64; STAGES] = [
    0.1312004499419488073250102996e-1,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753e+1,
    -0.4957589496572501915214079952,
    0.1664377182454986536961530415e+1,
    -0.3503288487499736816886487290,
    0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1,
];

/// Dense output: the last four of the seven coefficient vectors are `h Σ_j D[r][j] k_j` over all
/// sixteen stages (book §II.6, DOP853's `CONTD8`).
const D: [[f64; STAGES_DENSE]; 4] = [
    [
        -0.84289382761090128651353491142e+1,
        0.0,
        0.0,
        0.0,
        0.0,
        0.56671495351937776962531783590,
        -0.30689499459498916912797304727e+1,
        0.23846676565120698287728149680e+1,
        0.21170345824450282767155149946e+1,
        -0.87139158377797299206789907490,
        0.22404374302607882758541771650e+1,
        0.63157877876946881815570249290,
        -0.88990336451333310820698117400e-1,
        0.18148505520854727256656404962e+2,
        -0.91946323924783554000451984436e+1,
        -0.44360363875948939664310572000e+1,
    ],
    [
        0.10427508642579134603413151009e+2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.24228349177525818288430175319e+3,
        0.16520045171727028198505394887e+3,
        -0.37454675472269020279518312152e+3,
        -0.22113666853125306036270938578e+2,
        0.77334326684722638389603898808e+1,
        -0.30674084731089398182061213626e+2,
        -0.93321305264302278729567221706e+1,
        0.15697238121770843886131091075e+2,
        -0.31139403219565177677282850411e+2,
        -0.93529243588444783865713862664e+1,
        0.35816841486394083752465898540e+2,
    ],
    [
        0.19985053242002433820987653617e+2,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.38703730874935176555105901742e+3,
        -0.18917813819516756882830838328e+3,
        0.52780815920542364900561016686e+3,
        -0.11573902539959630126141871134e+2,
        0.68812326946963000169666922661e+1,
        -0.10006050966910838403183860980e+1,
        0.77771377980534432092869265740,
        -0.27782057523535084065932004339e+1,
        -0.60196695231264120758267380846e+2,
        0.84320405506677161018159903784e+2,
        0.11992291136182789328035130030e+2,
    ],
    [
        -0.25693933462703749003312586129e+2,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.15418974869023643374053993627e+3,
        -0.23152937917604549567536039109e+3,
        0.35763911791061412378285349910e+3,
        0.93405324183624310003907691704e+2,
        -0.37458323136451633156875139351e+2,
        0.10409964950896230045147246184e+3,
        0.29840293426660503123344363579e+2,
        -0.43533456590011143754432175058e+2,
        0.96324553959188282948394950600e+2,
        -0.39177261675615439165231486172e+2,
        -0.14972683625798562581422125276e+3,
    ],
];

/// Exponent of the step-size rule, `1/8`.
const POW: f64 = 1.0 / 8.0;
/// Safety factor of the step-size rule.
const SAFE: f64 = 0.9;
/// Largest shrink (1/3) and growth (6) of the step-size rule, as `h_new = h / fac` bounds on `fac`.
const FAC_MAX: f64 = 1.0 / 0.333;
const FAC_MIN: f64 = 1.0 / 6.0;

/// The seven coefficient vectors of the dense output of one step, `F_r` at `[r·dim, (r+1)·dim)`:
/// `y(t_old + s h) = y_old + s (F0 + (1-s) (F1 + s (F2 + (1-s) (F3 + s (F4 + (1-s) (F5 + s F6))))))`.
pub(super) const DENSE_VECTORS: usize = 7;

/// Adaptive Dormand-Prince 8(5,3) integrator (see the module docs); its buffers are made once by
/// [`Dop853::new`], so integrating allocates nothing. Takes the same settings as
/// [`Dopri5`](super::Dopri5), with the error control of the module docs.
#[derive(Clone, Debug)]
pub struct Dop853 {
    dim: usize,
    settings: Dopri5Settings,
    /// Stage derivatives, stage `j` at `[j·dim, (j+1)·dim)`; stage 0 is `f(t, y)`, stage 12
    /// `f(t_new, y_new)`, stages 13..15 those of the dense output.
    k: Vec<f64>,
    /// The dense output's coefficient vectors of the last accepted step.
    dense: Vec<f64>,
    y_new: Vec<f64>,
    y_stage: Vec<f64>,
    /// Step size (s) to try next, remembered across calls; `None` before the first step.
    h: Option<f64>,
    /// Whether accepted steps get dense output (three evaluations more each).
    dense_output: bool,
    stats: Stats,
}

impl Dop853 {
    /// An integrator for systems of `dim` state variables, with dense output. Errors as
    /// [`Dopri5::new`](super::Dopri5::new).
    pub fn new(dim: usize, settings: Dopri5Settings) -> Result<Self, OdeError> {
        check_settings(dim, &settings)?;
        Ok(Self {
            dim,
            settings,
            k: vec![0.0; STAGES_DENSE * dim],
            dense: vec![0.0; DENSE_VECTORS * dim],
            y_new: vec![0.0; dim],
            y_stage: vec![0.0; dim],
            h: None,
            dense_output: true,
            stats: Stats::default(),
        })
    }

    /// Whether accepted steps get dense output (default on). Off, each accepted step saves three
    /// evaluations, and [`Step::interpolate`] returns [`OdeError::NoDenseOutput`].
    pub fn set_dense_output(&mut self, on: bool) {
        self.dense_output = on;
    }

    /// Number of state variables.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The settings.
    pub fn settings(&self) -> &Dopri5Settings {
        &self.settings
    }

    /// Work counters accumulated since creation or the last [`Dop853::reset_stats`].
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Sets the work counters to zero.
    pub fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    /// Step size (s) the next call will try first, if a step has been taken.
    pub fn step_size(&self) -> Option<f64> {
        self.h
    }

    /// Forgets the remembered step size and zeroes the statistics.
    pub fn reset(&mut self) {
        self.h = None;
        self.stats = Stats::default();
    }

    /// Evaluates stages `from..to` of a step of size `h` from `(t, y)`; stage `s` at `t + c_s h` and
    /// `y + h Σ_j a_s,j k_j` (stage 12 at `y_new`, which it leaves in `y_new`).
    fn stages<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &[f64],
        range: std::ops::Range<usize>,
    ) -> Eval {
        let n = self.dim;
        let Self {
            k,
            y_new,
            y_stage,
            stats,
            ..
        } = self;
        for s in range {
            let target: &mut [f64] = if s == STAGES { y_new } else { y_stage };
            for (i, yi) in target.iter_mut().enumerate() {
                let mut acc = 0.0;
                for (j, a) in A[s].iter().enumerate() {
                    if *a != 0.0 {
                        acc += a * k[j * n + i];
                    }
                }
                *yi = y[i] + h * acc;
            }
            if !all_finite(target) {
                return Eval::NonFinite;
            }
            let ts = if s == STAGES { t + h } else { t + C[s] * h };
            let (_, rest) = k.split_at_mut(s * n);
            let ks = &mut rest[..n];
            stats.evaluations += 1;
            let e = eval(sys, ts, target, ks);
            if e != Eval::Finite {
                return e;
            }
        }
        Eval::Finite
    }

    /// The 8th-order solution of the step into `y_new` (without evaluating the FSAL stage).
    fn solution(&mut self, h: f64, y: &[f64]) {
        let n = self.dim;
        for (i, yi) in self.y_new.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (j, b) in B.iter().enumerate() {
                if *b != 0.0 {
                    acc += b * self.k[j * n + i];
                }
            }
            *yi = y[i] + h * acc;
        }
    }

    /// The step's error (module docs; accepted when ≤ 1), after [`Dop853::solution`].
    fn error(&self, h: f64, y: &[f64]) -> f64 {
        let n = self.dim;
        let (rtol, atol) = (self.settings.rel_tol, self.settings.abs_tol);
        let (mut e5, mut e3) = (0.0, 0.0);
        for (i, (yi, yn)) in y.iter().zip(&self.y_new).enumerate() {
            let sc = atol + rtol * yi.abs().max(yn.abs());
            let (mut r5, mut r3) = (0.0, 0.0);
            for j in 0..STAGES {
                let kj = self.k[j * n + i];
                r5 += E5[j] * kj;
                r3 += B[j] * kj;
            }
            for (j, bhh) in BHH {
                r3 -= bhh * self.k[j * n + i];
            }
            e5 += (r5 / sc) * (r5 / sc);
            e3 += (r3 / sc) * (r3 / sc);
        }
        if e5 == 0.0 && e3 == 0.0 {
            return 0.0;
        }
        h.abs() * e5 / (n as f64 * (e5 + 0.01 * e3)).sqrt()
    }

    /// The dense output of the accepted step from `(t, y)` of size `h` (`y_new` and the FSAL stage
    /// already there): three more stages, then the seven coefficient vectors.
    fn dense_output<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        y: &[f64],
    ) -> Eval {
        let e = self.stages(sys, t, h, y, STAGES + 1..STAGES_DENSE);
        if e != Eval::Finite {
            return e;
        }
        let n = self.dim;
        let (k, F) = (&self.k, &mut self.dense);
        for i in 0..n {
            let dy = self.y_new[i] - y[i];
            let (f_old, f_new) = (k[i], k[STAGES * n + i]);
            F[i] = dy;
            F[n + i] = h * f_old - dy;
            F[2 * n + i] = 2.0 * dy - h * (f_new + f_old);
            for (r, row) in D.iter().enumerate() {
                let mut acc = 0.0;
                for (j, d) in row.iter().enumerate() {
                    if *d != 0.0 {
                        acc += d * k[j * n + i];
                    }
                }
                F[(3 + r) * n + i] = h * acc;
            }
        }
        Eval::Finite
    }

    /// DOP853's `HINIT`: a first step from the sizes of y, f(t0, y) and an estimate of the second
    /// derivative from one explicit Euler step (one evaluation, into stage 1).
    fn initial_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y: &[f64],
        hmax: f64,
    ) -> f64 {
        let n = self.dim;
        let (rtol, atol) = (self.settings.rel_tol, self.settings.abs_tol);
        let rms = |v: &mut dyn Iterator<Item = f64>| (v.sum::<f64>() / n as f64).sqrt();
        let sc = |yi: f64| atol + rtol * yi.abs();
        let dnf = rms(&mut (0..n).map(|i| (self.k[i] / sc(y[i])).powi(2)));
        let dny = rms(&mut (0..n).map(|i| (y[i] / sc(y[i])).powi(2)));
        let mut h = if dnf <= 1e-5 || dny <= 1e-5 {
            1e-6
        } else {
            0.01 * dny / dnf
        };
        h = h.min(hmax);
        for ((ys, yi), f) in self.y_stage.iter_mut().zip(y).zip(&self.k[..n]) {
            *ys = yi + h * f;
        }
        let (f0, f1) = self.k.split_at_mut(n);
        // a system that cannot act at the trial point leaves f1 as it is: the estimate then rests
        // on f0, and the first step's own stages report the halt
        let _ = sys.rhs(t0 + h, &self.y_stage, &mut f1[..n]);
        self.stats.evaluations += 1;
        let der2 = rms(&mut (0..n).map(|i| ((f1[i] - f0[i]) / sc(y[i])).powi(2))) / h;
        let der12 = der2.abs().max(dnf);
        let h1 = if !der12.is_finite() {
            h
        } else if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(POW)
        };
        (100.0 * h).min(h1).min(hmax)
    }

    /// Integrates `sys` from `t0` to `t1` (s, `t1 ≥ t0`) with the error control of the module docs. Same
    /// conventions as [`Dopri5::integrate`](super::Dopri5::integrate): `y` in and out, an observer after
    /// each accepted step, the remembered step size, an outcome for numerical trouble, errors only for
    /// bad input. Allocates nothing.
    pub fn integrate<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        y: &mut [f64],
        mut observer: F,
    ) -> Result<Outcome, OdeError>
    where
        S: OdeSystem + ?Sized,
        F: FnMut(&Step<'_>) -> Control,
    {
        super::check_call(self.dim, sys, t0, t1, y)?;
        if t1 == t0 {
            return Ok(Outcome::Completed);
        }
        let n = self.dim;
        if !all_finite(y) {
            return Ok(Outcome::NonFinite { t: t0 });
        }
        self.stats.evaluations += 1;
        if let Some(o) = eval(sys, t0, y, &mut self.k[..n]).outcome(t0) {
            return Ok(o);
        }
        let span = t1 - t0;
        let hmax = span.min(self.settings.max_step.unwrap_or(0.1 * span));
        let min_step_factor = self.settings.min_step_factor;
        let mut h = match (self.h, self.settings.initial_step) {
            (Some(h), _) => h,
            (None, Some(h)) => h,
            (None, None) => self.initial_step(sys, t0, y, hmax),
        };
        let mut t = t0;
        let mut attempts = 0_usize;
        let mut last_rejected = false;
        loop {
            let hmin = min_step_factor * eps(t);
            h = h.min(hmax).max(hmin);
            let planned = h;
            let done = t + 1.01 * h >= t1;
            if done {
                h = t1 - t;
            }
            if attempts >= self.settings.max_steps {
                self.h = Some(h);
                return Ok(Outcome::TooManySteps { t });
            }
            attempts += 1;
            if let Some(o) = self.stages(sys, t, h, y, 1..STAGES).outcome(t) {
                self.h = Some(h);
                return Ok(o);
            }
            self.solution(h, y);
            if !all_finite(&self.y_new) {
                self.h = Some(h);
                return Ok(Outcome::NonFinite { t });
            }
            let err = self.error(h, y);
            let fac11 = err.powf(POW);
            if err > 1.0 || err.is_nan() {
                self.stats.rejected += 1;
                if h <= hmin {
                    self.h = Some(h);
                    return Ok(Outcome::StepSizeTooSmall { t });
                }
                h /= FAC_MAX.min(fac11 / SAFE);
                last_rejected = true;
                continue;
            }
            // accepted: the FSAL stage at y_new, then dense output if wanted
            let t_new = if done { t1 } else { t + h };
            let (_, rest) = self.k.split_at_mut(STAGES * n);
            self.stats.evaluations += 1;
            let mut e = eval(sys, t_new, &self.y_new, &mut rest[..n]);
            if e == Eval::Finite && self.dense_output {
                e = self.dense_output(sys, t, h, y);
            }
            if let Some(o) = e.outcome(t) {
                self.h = Some(h);
                return Ok(o);
            }
            self.stats.steps += 1;
            // h / max(1/6, min(3, err^(1/8)/0.9)). On a step shortened to land on t1 the growth limit
            // applies to the planned step, so the next call does not inherit a tiny step (err ∝ h⁸
            // makes h/err^(1/8) the same estimate from either step).
            let base = if done { planned.max(h) } else { h };
            let mut h_new = (h / FAC_MAX.min(fac11 / SAFE)).min(base / FAC_MIN);
            if last_rejected {
                h_new = h_new.min(h);
            }
            last_rejected = false;
            self.h = Some(h_new);
            let by_system = sys.step_accepted(t, t_new, &self.y_new);
            let step = Step {
                t_old: t,
                t_new,
                y_old: y,
                y_new: &self.y_new,
                dense: Dense::Dop853 {
                    k: &self.k,
                    F: if self.dense_output {
                        Some(&self.dense)
                    } else {
                        None
                    },
                },
            };
            let by_observer = observer(&step);
            let control = if by_system == Control::Stop {
                Control::Stop
            } else {
                by_observer
            };
            y.copy_from_slice(&self.y_new);
            if control == Control::Stop {
                return Ok(Outcome::Stopped { t: t_new });
            }
            if done {
                return Ok(Outcome::Completed);
            }
            self.k.copy_within(STAGES * n..(STAGES + 1) * n, 0);
            t = t_new;
            h = h_new;
        }
    }

    /// Integrates from `t0` to `t1` (s) in `steps` equal steps without error control (for checking the
    /// order of the method). Same conventions as [`Dop853::integrate`]; leaves the remembered step size
    /// alone.
    pub fn integrate_fixed<S, F>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        steps: usize,
        y: &mut [f64],
        mut observer: F,
    ) -> Result<Outcome, OdeError>
    where
        S: OdeSystem + ?Sized,
        F: FnMut(&Step<'_>) -> Control,
    {
        super::check_call(self.dim, sys, t0, t1, y)?;
        if t1 == t0 {
            return Ok(Outcome::Completed);
        }
        if steps == 0 {
            return Err(OdeError::ZeroSteps);
        }
        let n = self.dim;
        self.stats.evaluations += 1;
        if let Some(o) = eval(sys, t0, y, &mut self.k[..n]).outcome(t0) {
            return Ok(o);
        }
        let h = (t1 - t0) / steps as f64;
        let mut t = t0;
        for i in 1..=steps {
            let t_new = if i == steps { t1 } else { t0 + i as f64 * h };
            let h = t_new - t;
            let mut e = self.stages(sys, t, h, y, 1..STAGES + 1);
            if e == Eval::Finite && self.dense_output {
                e = self.dense_output(sys, t, h, y);
            }
            if let Some(o) = e.outcome(t) {
                return Ok(o);
            }
            self.stats.steps += 1;
            let by_system = sys.step_accepted(t, t_new, &self.y_new);
            let step = Step {
                t_old: t,
                t_new,
                y_old: y,
                y_new: &self.y_new,
                dense: Dense::Dop853 {
                    k: &self.k,
                    F: if self.dense_output {
                        Some(&self.dense)
                    } else {
                        None
                    },
                },
            };
            let by_observer = observer(&step);
            let control = if by_system == Control::Stop {
                Control::Stop
            } else {
                by_observer
            };
            y.copy_from_slice(&self.y_new);
            if control == Control::Stop {
                return Ok(Outcome::Stopped { t: t_new });
            }
            self.k.copy_within(STAGES * n..(STAGES + 1) * n, 0);
            t = t_new;
        }
        Ok(Outcome::Completed)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::*;
    use super::*;

    fn settings(tol: f64) -> Dopri5Settings {
        Dopri5Settings {
            rel_tol: tol,
            abs_tol: tol,
            ..Dopri5Settings::default()
        }
    }

    /// The 8th-order weights and each stage's row sum as the nodes (`Σ_j a_s,j = c_s`): a typo in a
    /// coefficient shows here before it shows as a lost order.
    #[test]
    fn tableau_is_consistent() {
        let sum: f64 = B.iter().sum();
        assert!((sum - 1.0).abs() < 1e-14, "Σ b = {sum}");
        for (s, row) in A.iter().enumerate() {
            let c: f64 = row.iter().sum();
            assert!((c - C[s]).abs() < 1e-13, "row {s}: Σ a = {c}, c = {}", C[s]);
        }
        // the embedded solutions are consistent too: Σ b̂ = 1, and E5 weighs a difference (Σ = 0)
        let bhh: f64 = BHH.iter().map(|(_, b)| b).sum();
        assert!((bhh - 1.0).abs() < 1e-14, "Σ b̂ = {bhh}");
        let e5: f64 = E5.iter().sum();
        assert!(e5.abs() < 1e-13, "Σ E5 = {e5}");
    }

    #[test]
    fn global_error_is_eighth_order() {
        // Fixed steps over [0, 2] on y' = y cos t. The step counts keep the error between ~1e-7 and
        // ~1e-13, above roundoff (~1e-15); ±0.4 on the slope allows for the next-order terms at the
        // coarsest step.
        let t1: f64 = 2.0;
        let exact = t1.sin().exp();
        let (mut hs, mut errs) = (Vec::new(), Vec::new());
        for n in [4, 6, 8, 12, 16] {
            let mut ode = Dop853::new(1, Dopri5Settings::default()).expect("valid");
            ode.set_dense_output(false);
            let mut y = [1.0];
            let out = ode
                .integrate_fixed(&mut ExpSin, 0.0, t1, n, &mut y, |_| Control::Continue)
                .expect("valid");
            assert_eq!(out, Outcome::Completed);
            assert_eq!(ode.stats().evaluations, 12 * n + 1);
            hs.push(t1 / n as f64);
            errs.push((y[0] - exact).abs());
        }
        let p = slope(&hs, &errs);
        println!("dop853 global order: errors {errs:?}, slope {p}");
        assert!((p - 8.0).abs() < 0.4, "slope {p}");
    }

    #[test]
    fn dense_output_is_seventh_order() {
        // One step of size h from the exact state of y' = -y: the interpolant's error at an interior
        // point is O(h⁸) for a 7th-order continuous extension, the end point's O(h⁹) (8th order). The
        // errors stay above ~3e-14, above roundoff (~1e-16); ±0.4 on the slopes for the next-order
        // terms.
        let mut hs = Vec::new();
        let mut errs = [Vec::new(), Vec::new(), Vec::new()];
        for h in [0.8, 0.6, 0.4, 0.3, 0.2] {
            let mut ode = Dop853::new(1, Dopri5Settings::default()).expect("valid");
            let mut y = [1.0];
            let mut e = [0.0; 2];
            ode.integrate_fixed(&mut Decay, 0.0, h, 1, &mut y, |step| {
                for (ei, s) in e.iter_mut().zip([0.3, 0.5]) {
                    let mut out = [0.0];
                    step.interpolate(s * h, &mut out).expect("right length");
                    *ei = (out[0] - (-s * h).exp()).abs();
                }
                Control::Continue
            })
            .expect("valid");
            assert_eq!(ode.stats().evaluations, 15 + 1);
            hs.push(h);
            errs[0].push(e[0]);
            errs[1].push(e[1]);
            errs[2].push((y[0] - (-h).exp()).abs());
        }
        let p: Vec<f64> = errs.iter().map(|e| slope(&hs, e)).collect();
        println!("dop853 dense: errors {errs:?}, slopes (s = 0.3, s = 0.5, end) {p:?}");
        assert!((p[0] - 8.0).abs() < 0.4, "interior slope {}", p[0]);
        assert!((p[1] - 8.0).abs() < 0.4, "mid-step slope {}", p[1]);
        assert!((p[2] - 9.0).abs() < 0.4, "end-point slope {}", p[2]);
    }

    #[test]
    fn kepler_orbit_closes_with_less_work_than_dopri5() {
        // Over one period of the e = 0.5 orbit, at each tolerance: the nodes and the dense output
        // (sampled at 200 points) within 300 tol of the exact orbit (the global error of an RMS
        // control is a modest multiple of the tolerance), and a third fewer evaluations than Dopri5
        // at 1e-10.
        let period = 2.0 * std::f64::consts::PI;
        let y0 = kepler_exact(0.0);
        for tol in [1e-6, 1e-10] {
            let mut ode = Dop853::new(4, settings(tol)).expect("valid");
            let mut y = y0;
            let (mut node, mut dense) = (0.0_f64, 0.0_f64);
            let mut next = 0;
            ode.integrate(&mut Kepler, 0.0, period, &mut y, |step| {
                node = node.max(max_abs_diff(step.y_new(), &kepler_exact(step.t_new())));
                while next <= 200 && next as f64 * period / 200.0 <= step.t_new() {
                    let t = next as f64 * period / 200.0;
                    let mut out = [0.0; 4];
                    step.interpolate(t, &mut out).expect("len");
                    dense = dense.max(max_abs_diff(&out, &kepler_exact(t)));
                    next += 1;
                }
                Control::Continue
            })
            .expect("valid");
            println!(
                "dop853 kepler tol {tol:e}: node {node:e}, dense {dense:e}, {:?}",
                ode.stats()
            );
            assert!(node < 300.0 * tol, "node error {node:e}");
            assert!(dense < 300.0 * tol, "dense error {dense:e}");
            assert_eq!(next, 201, "every sample interpolated");
            if tol == 1e-10 {
                let mut d5 = super::super::Dopri5::new(4, settings(tol)).expect("valid");
                let mut y5 = y0;
                d5.integrate(&mut Kepler, 0.0, period, &mut y5, |_| Control::Continue)
                    .expect("valid");
                // measured: 685 against 1369 (dense output's 3 per step included); SciPy's DOP853
                // takes 590 without dense output and reaches the same 4.486e-9 at the end
                assert!(
                    ode.stats().evaluations * 3 < d5.stats().evaluations * 2,
                    "dop853 {:?} vs dopri5 {:?}",
                    ode.stats(),
                    d5.stats()
                );
            }
        }
    }

    #[test]
    fn evaluation_count_and_ends() {
        // per call: one at t0, one for the first step estimate (first call only); per accepted step
        // 12 (11 stages + FSAL) and 3 for the dense output; per rejected step 11.
        let mut ode = Dop853::new(
            4,
            Dopri5Settings {
                initial_step: Some(1.0),
                max_step: Some(10.0),
                ..settings(1e-10)
            },
        )
        .expect("valid");
        let mut y = kepler_exact(0.0);
        let mut prev_end = 0.0;
        ode.integrate(&mut Kepler, 0.0, 6.0, &mut y, |step| {
            assert_eq!(step.t_old(), prev_end, "steps are contiguous");
            prev_end = step.t_new();
            let mut out = [0.0; 4];
            step.interpolate(step.t_old(), &mut out).expect("len");
            assert_eq!(out, step.y_old());
            step.interpolate(step.t_new(), &mut out).expect("len");
            assert_eq!(out, step.y_new());
            Control::Continue
        })
        .expect("valid");
        assert_eq!(prev_end, 6.0);
        let s = ode.stats();
        assert!(s.rejected > 0, "a large first step is rejected: {s:?}");
        assert_eq!(s.evaluations, 15 * s.steps + 11 * s.rejected + 1);
        // without dense output: 12 per accepted step, and interpolation is an error
        let mut ode = Dop853::new(4, settings(1e-8)).expect("valid");
        ode.set_dense_output(false);
        let mut y = kepler_exact(0.0);
        let mut refused = false;
        ode.integrate(&mut Kepler, 0.0, 1.0, &mut y, |step| {
            refused |= step.interpolate(step.t_old(), &mut [0.0; 4]).is_ok()
                && step.interpolate(0.5 * (step.t_old() + step.t_new()), &mut [0.0; 4])
                    == Err(OdeError::NoDenseOutput);
            Control::Continue
        })
        .expect("valid");
        assert!(refused);
        let s = ode.stats();
        assert_eq!(s.evaluations, 12 * s.steps + 11 * s.rejected + 2);
    }

    /// `y' = y²`, `y(0) = 1`: `y = 1/(1 - t)` is infinite at t = 1.
    struct Blow;
    impl OdeSystem for Blow {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Control {
            dydt[0] = y[0] * y[0];
            Control::Continue
        }
    }

    #[test]
    fn trouble_is_an_outcome() {
        let mut ode = Dop853::new(1, Dopri5Settings::default()).expect("valid");
        let mut y = [1.0];
        match ode
            .integrate(&mut Blow, 0.0, 2.0, &mut y, |_| Control::Continue)
            .expect("valid")
        {
            Outcome::StepSizeTooSmall { t } | Outcome::NonFinite { t } => {
                assert!((t - 1.0).abs() < 1e-3, "stopped at {t}");
                assert!(y[0].is_finite());
            }
            other => panic!("unexpected {other:?}"),
        }
        let mut ode = Dop853::new(
            2,
            Dopri5Settings {
                max_steps: 3,
                ..Dopri5Settings::default()
            },
        )
        .expect("valid");
        let mut y = [1.0, 0.0];
        let out = ode
            .integrate(&mut Oscillator, 0.0, 10.0, &mut y, |_| Control::Continue)
            .expect("valid");
        assert!(matches!(out, Outcome::TooManySteps { t } if t > 0.0 && t < 10.0));
        assert!(Dop853::new(0, Dopri5Settings::default()).is_err());
        assert!(ode
            .integrate(&mut Oscillator, 1.0, 0.0, &mut y, |_| Control::Continue)
            .is_err());
    }
}
