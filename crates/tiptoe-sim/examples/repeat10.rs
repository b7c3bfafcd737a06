use std::path::Path;
use std::time::Instant;
use tiptoe_sim::scenario::ScenarioSet;
use tiptoe_sim::sim::run;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a[1].parse().unwrap();
    let file = a
        .get(2)
        .cloned()
        .unwrap_or("fig10-fig11-servo-noise-saturation.toml".into());
    let variant: usize = a.get(3).map(|x| x.parse().unwrap()).unwrap_or(0);
    let set = ScenarioSet::load(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(file),
    )
    .unwrap();
    let mut s = set.variants[variant].clone();
    if let Ok(t) = std::env::var("TOL") {
        let t: f64 = t.parse().unwrap();
        s.spec.integrator.rel_tol = t;
        s.spec.integrator.abs_tol = t;
    }
    if std::env::var("UNLOGGED").is_ok() {
        s.spec.time.output_dt = 12.0;
    }
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    let mut ev = 0;
    for _ in 0..n {
        let t = Instant::now();
        let r = run(&s, |_| {}).unwrap();
        ev = r.stats.evaluations;
        if std::env::var("STATS").is_ok() {
            eprintln!("{:?}", r.stats);
        }
        if std::env::var("RECYCLE").is_ok() {
            r.trajectory.recycle();
        }
        let e = t.elapsed().as_secs_f64();
        best = best.min(e);
        total += e;
    }
    println!(
        "min {:.3} ms, mean {:.3} ms, {ev} evals",
        best * 1e3,
        total / n as f64 * 1e3
    );
}
