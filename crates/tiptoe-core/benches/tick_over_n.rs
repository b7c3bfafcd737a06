//! The dynamics of one control tick against the number of links n: the robot's H and C (or only rows 0
//! and 1 of H, and C), the balance model, Eq 49 and the actuated torques (`balance_torques.rs`), on both
//! paths, for planar chains of 8 to 256 links and for the paper's robots.
//! Run: `cargo bench -p tiptoe-core --bench tick_over_n`; plot: see `tiptoe-sim`'s `bench-report` example.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use tiptoe_core::{Balance, Model, TorquePath, Workspace};

#[path = "common/lean_chain.rs"]
mod lean_chain;
use lean_chain::Case;

/// The chain lengths of the tick-over-n plot.
const LINKS: [usize; 6] = [8, 16, 32, 64, 128, 256];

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
    for n in LINKS {
        v.push((
            format!("chain-{n}"),
            Model::chain(n, 1.0 / n as f64, 1.0 / n as f64).unwrap(),
        ));
    }
    v
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("eq49_path");
    for (name, m) in robots() {
        let case = Case::of(m);
        let n = case.m.dof();
        let mut ws = Workspace::new(&case.m);
        let mut b = Balance::new(case.motion.n3());
        let mut tau = vec![0.0; n - 1];
        for path in [TorquePath::FullH, TorquePath::Recursive] {
            g.bench_function(BenchmarkId::new(format!("{path:?}"), &name), |bench| {
                bench.iter(|| {
                    case.library(path, &mut ws, &mut b, &mut tau);
                    black_box(tau[0])
                })
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
