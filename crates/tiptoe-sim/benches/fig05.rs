//! The whole Fig 5 run (§5.1): the flywheel on a stick tracking steps, ramps and a sine from t = -2 s to
//! 12 s under continuous control, integrated at the paper's rel_tol = 1e-6 — scenario loading excluded,
//! the controller, filter set-up, integration and trajectory logging included.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::path::PathBuf;
use std::time::Duration;
use tiptoe_sim::ode::Method;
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
    // the same run logging two rows instead of 7,001: the cost of the integration alone
    let mut sparse = scenario.clone();
    sparse.spec.time.output_dt = sparse.spec.time.end - sparse.spec.time.start;
    c.bench_function("sim/fig05_tracking_unlogged", |b| {
        b.iter(|| black_box(run(black_box(&sparse), |_| {}).map(|r| r.stats.evaluations)))
    });
    // the same run at the accuracy the paper's tolerance gave before the integration stopped at the
    // command's breakpoints: dopri5 at rel_tol = abs_tol = 1e-5 reaches a largest error in q of
    // 3.28e-6 rad against the 1e-12 run, where rel_tol 1e-6 reached 3.30e-6 without the breakpoints
    // and reaches 3.7e-7 with them (`bench_report work-precision`)
    let mut equal = scenario.clone();
    equal.spec.integrator.rel_tol = 1e-5;
    equal.spec.integrator.abs_tol = 1e-5;
    c.bench_function("sim/fig05_tracking_equal_accuracy", |b| {
        b.iter(|| black_box(run(black_box(&equal), |_| {}).map(|r| r.stats.evaluations)))
    });
    // that run as a sweep runs it, each run giving its columns back for the next
    // (`Trajectory::recycle`): freed, 1.3 MB of columns go back to the system, and the next run's
    // first writes page-fault them in again, as a single run's do
    c.bench_function("sim/fig05_tracking_equal_accuracy_recycled", |b| {
        b.iter(|| {
            black_box(run(black_box(&equal), |_| {}).map(|r| {
                let evaluations = r.stats.evaluations;
                r.trajectory.recycle();
                evaluations
            }))
        })
    });
    // and that run logging two rows: what the 7,001 rows cost at this accuracy is the difference
    let mut equal_sparse = equal.clone();
    equal_sparse.spec.time.output_dt = sparse.spec.time.output_dt;
    c.bench_function("sim/fig05_tracking_equal_accuracy_unlogged", |b| {
        b.iter(|| black_box(run(black_box(&equal_sparse), |_| {}).map(|r| r.stats.evaluations)))
    });
    // the same run with Dormand-Prince 8(5,3) at rel_tol = abs_tol = 1e-6 (`bench_report
    // work-precision` gives its error)
    let mut dop853 = scenario.clone();
    dop853.spec.integrator.method = Method::Dop853;
    let once = run(&dop853, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(once.outcome, Outcome::Completed);
    println!(
        "fig05 dop853: {} steps ({} rejected), {} function evaluations",
        once.stats.steps, once.stats.rejected, once.stats.evaluations
    );
    c.bench_function("sim/fig05_tracking_dop853", |b| {
        b.iter(|| black_box(run(black_box(&dop853), |_| {}).map(|r| r.stats.evaluations)))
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
