//! One full control tick: the controller's dynamics (H, C), balance model, gains from the poles, the
//! control law and Eq 49, plus the online preview filter of every commanded coordinate.
//! Run: `cargo bench -p tiptoe-core --bench tick`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use tiptoe_core::command::Derivs;
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::preview::{PreviewFilter, PreviewSettings};
use tiptoe_core::{Controller, ControllerSettings, GainSchedule, Model, Reference};

fn bench(c: &mut Criterion) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let robots = vec![
        (
            "flywheel",
            Model::from_file(format!("{root}flywheel.toml")).unwrap(),
        ),
        (
            "triple-pendulum",
            Model::from_file(format!("{root}triple-pendulum.toml")).unwrap(),
        ),
        (
            "chain-32",
            Model::chain(32, 1.0 / 32.0, 1.0 / 32.0).unwrap(),
        ),
    ];
    let mut g = c.benchmark_group("control_tick");
    for (name, m) in robots {
        let n = m.dof();
        let settings = ControllerSettings {
            poles: PoleSet::parse("-1/Tc,-20,-20,-20").unwrap(),
            zeros: ZeroSet::parse("-20,-20").unwrap(),
            motion: MotionGains::parse("-20,-20").unwrap(),
            balance_motion: None,
            schedule: GainSchedule::EveryTick,
            drift: None,
        };
        let mut controller = Controller::new(m, &settings).unwrap();
        // 1 kHz preview filters with a 4 Tc horizon, one per commanded coordinate (y2 and each y3)
        let mut filters: Vec<PreviewFilter> = (0..n - 1)
            .map(|k| {
                let mut p = PreviewFilter::new(PreviewSettings {
                    dt: 1e-3,
                    Tc: 0.25,
                    horizon: None,
                })
                .unwrap();
                p.prefill(0.0, |t| 0.1 * (t + k as f64).sin());
                p
            })
            .collect();
        let q: Vec<f64> = (0..n).map(|i| 0.05 + 0.01 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.1 - 0.01 * i as f64).collect();
        let mut y3c = vec![Derivs::default(); n - 2];
        let mut y3d_f = vec![0.0; n - 2];
        let mut tau = vec![0.0; n - 1];
        let mut t = 0.0;
        g.bench_function(name, |b| {
            b.iter(|| {
                t += 1e-3;
                for (k, f) in filters.iter_mut().enumerate() {
                    f.tick(0.1 * (f.next_sample_time() + k as f64).sin());
                }
                for k in 0..n - 2 {
                    let d = filters[k + 1].output();
                    y3c[k] = Derivs {
                        q: 0.1 * (t + (k + 1) as f64).sin(),
                        qd: 0.0,
                        qdd: 0.0,
                        qddd: 0.0,
                    };
                    y3d_f[k] = d.qd;
                }
                let r = Reference {
                    y2f: filters[0].output(),
                    y3c: &y3c,
                    y3d_f: &y3d_f,
                };
                let _ = controller.tick(black_box(&q), black_box(&qd), &r, &mut tau);
                black_box(tau[0])
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
