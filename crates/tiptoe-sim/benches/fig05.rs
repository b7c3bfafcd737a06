//! The whole Fig 5 run (§5.1): the flywheel on a stick tracking steps, ramps and a sine from t = -2 s to
//! 12 s under continuous control, integrated at the paper's rel_tol = 1e-6 — scenario loading excluded,
//! the controller, filter set-up, integration and trajectory logging included.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::path::PathBuf;
use std::time::Duration;
use tiptoe_sim::scenario::ScenarioSet;
use tiptoe_sim::sim::{run, Outcome};

fn bench(c: &mut Criterion) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/fig05-tracking.toml");
    let set = ScenarioSet::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let scenario = &set.variants[0];
    let once = run(scenario, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(once.outcome, Outcome::Completed);
    println!(
        "fig05: t = {} to {} s, rel_tol {:e}: {} steps ({} rejected), {} function evaluations, {} rows",
        scenario.spec.time.start,
        scenario.spec.time.end,
        scenario.spec.integrator.rel_tol,
        once.stats.steps,
        once.stats.rejected,
        once.stats.evaluations,
        once.trajectory.len()
    );
    c.bench_function("sim/fig05_tracking", |b| {
        b.iter(|| black_box(run(black_box(scenario), |_| {}).map(|r| r.stats.evaluations)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(8));
    targets = bench
}
criterion_main!(benches);
