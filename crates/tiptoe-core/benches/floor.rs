//! A measuring stick for the O(n) tick's dynamics on a chain of revolute joints: everything that
//! [`momentum_rows`](tiptoe_core::momentum_rows), [`Balance::update`](tiptoe_core::Balance::update)
//! and [`eq49`](tiptoe_core::eq49) compute for a tick (C, rows 0 and 1 of H, the balance model with
//! its y3 gains, Eq 49's accelerations, the actuated torques), written as lean as we know how in
//! scalar code (`common/lean_chain.rs`): two passes over the chain and the solve, every per-body
//! value in registers along the chain, no checks, no trees, no prismatic joints. It is not a second
//! implementation to use (it knows only this shape of robot, and rounds differently from the
//! library); it answers how fast the library's passes could be on this machine without vectorising
//! across bodies, and so whether a speed aim is within reach of scalar code.
//!
//! Before timing, each chain's results are checked against the library's at the same state (to
//! 1e-12 of the size of their terms; `tests/dynamics_floor.rs` checks the same in every test run),
//! so the stick measures the same computation.
//!
//! Run: `cargo bench -p tiptoe-core --bench floor` (group `dynamics_floor`: `lean/chain-n` beside
//! `library/chain-n`, the library's path that `--bench tick_over_n` times as
//! `eq49_path/Recursive/chain-n`).

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use tiptoe_core::{Balance, TorquePath, Workspace};

#[path = "common/lean_chain.rs"]
mod lean_chain;
use lean_chain::{Case, Lean};

const LINKS: [usize; 4] = [8, 32, 64, 256];

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("dynamics_floor");
    for n in LINKS {
        let case = Case::chain(n);
        let mut lean = Lean::new(&case.m, &case.motion);
        case.check(&mut lean);
        let mut ws = Workspace::new(&case.m);
        let mut b = Balance::new(case.motion.n3());
        let mut tau = vec![0.0; n - 1];
        let name = format!("chain-{n}");
        g.bench_function(BenchmarkId::new("lean", &name), |bench| {
            bench.iter(|| {
                let o = lean.tick(
                    black_box(&case.q),
                    black_box(&case.qd),
                    case.Lddd,
                    &case.y3dd,
                );
                black_box((o.q1dd, lean.tau[0]))
            })
        });
        g.bench_function(BenchmarkId::new("library", &name), |bench| {
            bench.iter(|| {
                black_box(case.library(TorquePath::Recursive, &mut ws, &mut b, &mut tau));
                black_box(tau[0])
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
