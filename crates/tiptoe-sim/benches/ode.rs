//! Dormand-Prince 5(4) with ode45 error control on the Kepler problem (e = 0.5) over one period at the
//! paper's rel_tol = 1e-6, free-running and as a 1 kHz zero-order-hold loop (one call per period); and
//! Dormand-Prince 8(5,3) free-running at rel_tol = abs_tol = 1e-6 and 1e-10.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use tiptoe_sim::ode::{Control, Dop853, Dopri5, Dopri5Settings, OdeSystem};

/// Two-body problem with `μ = 1`, state `(x, y, vx, vy)`.
struct Kepler;

impl OdeSystem for Kepler {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) -> Control {
        let r2 = y[0] * y[0] + y[1] * y[1];
        let r3 = r2 * r2.sqrt();
        dydt[0] = y[2];
        dydt[1] = y[3];
        dydt[2] = -y[0] / r3;
        dydt[3] = -y[1] / r3;
        Control::Continue
    }
}

const E: f64 = 0.5;
const PERIOD: f64 = 2.0 * std::f64::consts::PI;

fn y0() -> [f64; 4] {
    [1.0 - E, 0.0, 0.0, ((1.0 + E) / (1.0 - E)).sqrt()]
}

fn bench(c: &mut Criterion) {
    c.bench_function("ode/kepler_one_period_rtol1e-6", |b| {
        let mut ode = Dopri5::new(4, Dopri5Settings::default()).expect("valid settings");
        b.iter(|| {
            ode.reset();
            let mut y = y0();
            let out = ode.integrate(&mut Kepler, 0.0, PERIOD, &mut y, |_| Control::Continue);
            black_box((out, y))
        })
    });
    for tol in [1e-6, 1e-10] {
        c.bench_function(&format!("ode/kepler_one_period_rtol{tol:e}_dop853"), |b| {
            let settings = Dopri5Settings {
                rel_tol: tol,
                abs_tol: tol,
                ..Dopri5Settings::default()
            };
            let mut ode = Dop853::new(4, settings).expect("valid settings");
            b.iter(|| {
                ode.reset();
                let mut y = y0();
                let out = ode.integrate(&mut Kepler, 0.0, PERIOD, &mut y, |_| Control::Continue);
                black_box((out, y))
            })
        });
    }
    c.bench_function("ode/kepler_one_period_1khz_zoh", |b| {
        let settings = Dopri5Settings {
            max_step: Some(1.0),
            ..Dopri5Settings::default()
        };
        let mut ode = Dopri5::new(4, settings).expect("valid settings");
        let periods = (PERIOD / 1e-3) as usize;
        b.iter(|| {
            ode.reset();
            let mut y = y0();
            for i in 0..periods {
                let t = i as f64 * 1e-3;
                let out = ode.integrate(&mut Kepler, t, t + 1e-3, &mut y, |_| Control::Continue);
                black_box(out).ok();
            }
            black_box(y)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
