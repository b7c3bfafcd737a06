//! H and C (and the balance quantities) for the paper's three robots and for 8-, 32- and 64-link chains.
//! Run: `cargo bench -p tiptoe-core --bench dynamics`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use tiptoe_core::{h_and_c, Balance, BalanceMotion, Model, Workspace};

fn robots() -> Vec<(String, Model)> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let mut v: Vec<(String, Model)> = ["flywheel", "double-pendulum", "triple-pendulum"]
        .iter()
        .map(|f| {
            (
                f.to_string(),
                Model::from_file(format!("{root}{f}.toml")).unwrap(),
            )
        })
        .collect();
    for n in [8, 32, 64] {
        v.push((
            format!("chain-{n}"),
            Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).unwrap(),
        ));
    }
    v
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("h_and_c");
    for (name, m) in robots() {
        let n = m.dof();
        let q: Vec<f64> = (0..n).map(|i| 0.1 + 0.01 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.02 * i as f64).collect();
        let mut ws = Workspace::new(&m);
        g.bench_function(&name, |b| {
            b.iter(|| h_and_c(&m, &mut ws, black_box(&q), black_box(&qd)))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("h_and_c_and_balance");
    for (name, m) in robots() {
        let n = m.dof();
        let q: Vec<f64> = (0..n).map(|i| 0.1 + 0.01 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.02 * i as f64).collect();
        let mut ws = Workspace::new(&m);
        let motion = BalanceMotion::default_for(&m).unwrap();
        let mut bal = Balance::new(motion.n3());
        g.bench_function(&name, |b| {
            b.iter(|| {
                h_and_c(&m, &mut ws, black_box(&q), black_box(&qd));
                let _ = bal.update(&m, &ws, &motion, &qd);
                black_box(bal.Y1)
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
