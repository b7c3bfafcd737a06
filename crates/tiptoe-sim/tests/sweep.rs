//! Sweeps through the library: the rows do not depend on the thread count or the slicing, a panic in one
//! run is that run's outcome, slices of different sweeps are not merged, and a bad `--vary` names its key.
//!
//! The sweeps are Fig 10's scenario cut to 1.5 s (through the fast ramp, 3.5 s simulated per run).

mod own_scenario;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use tiptoe_sim::overrides::Override;
use tiptoe_sim::sweep::{self, Param, RunSettings, Shard, Sweep, SweepDef, SweepTable};

struct TempDir(PathBuf);
impl TempDir {
    fn new(tag: &str) -> TempDir {
        static N: AtomicUsize = AtomicUsize::new(0);
        let d = std::env::temp_dir().join(format!(
            "tiptoe-sweep-{}-{}-{tag}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&d);
        TempDir(d)
    }
    fn join(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn fig10() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/fig10-fig11-servo-noise-saturation.toml")
}

fn def(vary: &[&str], seeds: Option<usize>) -> SweepDef {
    let table = SweepTable {
        scenario: fig10(),
        seeds,
        samples: Some(1),
        ..Default::default()
    };
    let vary: Vec<Param> = vary.iter().map(|v| Param::parse(v).unwrap()).collect();
    SweepDef::new(table, &vary, &[Override::parse("time.end=1.5").unwrap()]).unwrap()
}

fn settings(dir: &Path, shard: Shard, threads: usize) -> RunSettings {
    RunSettings {
        dir: dir.to_path_buf(),
        shard,
        threads,
        progress: false,
        finish: true,
    }
}

fn csv(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("runs.csv")).unwrap()
}

#[test]
fn same_rows_with_one_and_two_threads_and_across_shards() {
    let t = TempDir::new("threads");
    let s = Sweep::prepare(def(
        &["servo.rate=100,250", "servo.delay=0:0.01:3"],
        Some(2),
    ))
    .unwrap();
    assert_eq!(s.def.runs(), 12);
    let one = sweep::run(&s, &settings(&t.join("one"), Shard::ALL, 1)).unwrap();
    assert_eq!((one.ran, one.skipped, one.threads), (12, 0, 1));
    let two = sweep::run(&s, &settings(&t.join("two"), Shard::ALL, 2)).unwrap();
    assert_eq!(two.threads, 2);
    let a = csv(&t.join("one"));
    assert_eq!(a.lines().count(), 13, "a header and 12 rows:\n{a}");
    assert_eq!(a, csv(&t.join("two")));
    // the noise seeds are the scenario's 2017 and 2018, and they matter
    assert!(a.contains(",2017,") && a.contains(",2018,"), "{a}");
    // three slices into three directories, merged
    let dirs: Vec<PathBuf> = (0..3).map(|k| t.join(&format!("shard{k}"))).collect();
    for (k, d) in dirs.iter().enumerate() {
        let r = sweep::run(&s, &settings(d, Shard { index: k, count: 3 }, 1)).unwrap();
        assert_eq!(r.slice_runs, 4);
        assert!(r.written.is_empty(), "a slice writes only its rows");
    }
    sweep::merge(&dirs, &t.join("merged")).unwrap();
    assert_eq!(a, csv(&t.join("merged")));
    // and the Parquet file holds the same rows
    let pq = std::fs::read(t.join("merged/runs.parquet")).unwrap();
    assert_eq!(&pq[..4], b"PAR1");
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let reader =
        SerializedFileReader::new(std::fs::File::open(t.join("merged/runs.parquet")).unwrap())
            .unwrap();
    let md = reader.metadata();
    assert_eq!(md.file_metadata().num_rows(), 12);
    let names: Vec<String> = md
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let header: Vec<String> = a
        .lines()
        .next()
        .unwrap()
        .split(',')
        .map(String::from)
        .collect();
    assert_eq!(names, header);
}

/// The in-memory run (the Python package's) gives the table the directory run writes, with one thread
/// or two, and the same typed columns as `runs.parquet`.
#[test]
fn in_memory_rows_are_the_rows_on_disk() {
    let t = TempDir::new("memory");
    let s = Sweep::prepare(def(&["servo.rate=100,250"], Some(2))).unwrap();
    sweep::run(&s, &settings(&t.0, Shard::ALL, 2)).unwrap();
    let meta = sweep::Meta::of(&s);
    let two = sweep::run_in_memory(&s, 2).unwrap();
    assert_eq!(two.iter().map(|r| r.run).collect::<Vec<_>>(), [0, 1, 2, 3]);
    assert_eq!(sweep::table::csv(&meta, &two), csv(&t.0));
    assert_eq!(sweep::run_in_memory(&s, 1).unwrap(), two);
    let cols = sweep::table::typed_columns(&meta, &two);
    let names: Vec<&str> = cols.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, sweep::table::columns(&meta));
    let col = |name: &str| &cols.iter().find(|(n, _)| n == name).unwrap().1;
    use sweep::table::Column;
    assert_eq!(col("servo.rate"), &Column::Int(vec![100, 100, 250, 250]));
    assert_eq!(
        col("sensors.seed"),
        &Column::Int(vec![2017, 2018, 2017, 2018])
    );
    assert!(matches!(col("stayed_up"), Column::Bool(v) if v.len() == 4));
}

#[test]
fn a_rerun_skips_what_is_on_disk() {
    let t = TempDir::new("rerun");
    let s = Sweep::prepare(def(&["servo.delay=0,0.005,0.01"], None)).unwrap();
    let first = sweep::run(&s, &settings(&t.0, Shard::ALL, 2)).unwrap();
    assert_eq!(first.ran, 3);
    let again = sweep::run(&s, &settings(&t.0, Shard::ALL, 2)).unwrap();
    assert_eq!((again.ran, again.skipped), (0, 3));
}

#[test]
fn a_panic_in_one_run_is_its_outcome_and_the_sweep_goes_on() {
    let t = TempDir::new("panic");
    let s = Sweep::prepare(def(&["servo.delay=0,0.005,0.01"], None)).unwrap();
    let r = sweep::run_with(&s, &settings(&t.0, Shard::ALL, 2), |i| {
        if i == 1 {
            panic!("injected failure in run {i}");
        }
        s.run_one(i)
    })
    .unwrap();
    assert_eq!(r.ran, 3);
    let text = csv(&t.0);
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 3);
    assert!(
        rows[1].contains(",panicked,False,,injected failure in run 1,"),
        "{}",
        rows[1]
    );
    assert!(rows[0].contains(",completed,True,") && rows[2].contains(",completed,True,"));
}

#[test]
fn slices_of_different_sweeps_are_not_merged() {
    let t = TempDir::new("mismatch");
    let a = Sweep::prepare(def(&["servo.delay=0,0.005"], None)).unwrap();
    let b = Sweep::prepare(def(&["servo.delay=0,0.006"], None)).unwrap();
    assert_ne!(a.hash, b.hash);
    sweep::run(&a, &settings(&t.join("a"), Shard { index: 0, count: 2 }, 1)).unwrap();
    sweep::run(&b, &settings(&t.join("b"), Shard { index: 1, count: 2 }, 1)).unwrap();
    let e = sweep::merge(&[t.join("a"), t.join("b")], &t.join("m"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("a slice of a different sweep") && e.contains(&a.hash) && e.contains(&b.hash),
        "{e}"
    );
    assert!(!t.join("m").exists(), "nothing written");
    // nor is another sweep run into a directory that holds one
    let e = sweep::run(&b, &settings(&t.join("a"), Shard { index: 0, count: 2 }, 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("holds another sweep"), "{e}");
    // and a merge with a slice missing says which runs
    sweep::run(
        &a,
        &settings(&t.join("a2"), Shard { index: 0, count: 2 }, 1),
    )
    .unwrap();
    let e = sweep::merge(&[t.join("a"), t.join("a2")], &t.join("m"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("1 of 2 runs") && e.contains("runs 1"), "{e}");
}

#[test]
fn a_bad_vary_names_the_key() {
    let bad = |v: &str| -> String {
        match Param::parse(v) {
            Err(e) => e.to_string(),
            Ok(p) => {
                let table = SweepTable {
                    scenario: fig10(),
                    ..Default::default()
                };
                match SweepDef::new(table, &[p], &[]).map(Sweep::prepare) {
                    Err(e) => e.to_string(),
                    Ok(Err(e)) => e.to_string(),
                    Ok(Ok(_)) => panic!("{v} was accepted"),
                }
            }
        }
    };
    let e = bad("servo.rat=100,200");
    assert!(
        e.contains("--vary servo.rat=100") && e.contains("unknown field `rat`"),
        "{e}"
    );
    let e = bad("servo.rate=100,-200");
    assert!(
        e.contains("--vary servo.rate=-200") && e.contains("servo.rate: must be a positive"),
        "{e}"
    );
    let e = bad("servo.delay=0:0.01");
    assert!(
        e.contains("--vary servo.delay") && e.contains("a:b:n"),
        "{e}"
    );
    let e = bad("controller.filter.Tc_scale=normal(1,-1)");
    assert!(
        e.contains("--vary controller.filter.Tc_scale") && e.contains("deviation"),
        "{e}"
    );
    let e = bad("variant=q2 medium");
    assert!(e.contains("q2 medium") && e.contains("q2 fast"), "{e}");
}

/// Every study in `sweeps/` is a valid sweep of its scenario: its file parses, its scenario and every
/// parameter value are checked, its display labels name values it varies.
#[test]
fn the_studies_in_sweeps_are_valid() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../sweeps");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let f = e.unwrap().path();
        if f.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        n += 1;
        let table = tiptoe_sim::sweep::spec::read_sweep_file(&f).unwrap();
        let def = SweepDef::new(table, &[], &[]).unwrap();
        let s = Sweep::prepare(def).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(
            s.def.description.is_some(),
            "{}: no description",
            f.display()
        );
        for label in s.def.labels.keys() {
            let varied = s.def.vary.iter().any(|p| match &p.values {
                tiptoe_sim::sweep::Values::List { values } => {
                    values.iter().any(|v| v.as_str() == Some(label.as_str()))
                }
                _ => false,
            });
            assert!(
                varied,
                "{}: label for {label:?}, which is not varied",
                f.display()
            );
        }
    }
    assert!(n >= 3, "the three studies of the paper");
}

/// A scenario's own `[[metric]]` tables are columns of its sweep, measured on the runs of their
/// variants only and in their unit (`scale`), with the values a run of the scenario gives; so are its
/// `[[paper]]` claims, in their unit too.
#[test]
fn the_scenarios_own_metrics_are_columns() {
    let t = TempDir::new("own-metrics");
    std::fs::create_dir_all(&t.0).unwrap();
    let file = t.join("own.toml");
    std::fs::write(
        &file,
        own_scenario::scenario(
            r#"
[[metric]]
name = "peak_q2"
metric = { kind = "peak-abs", signal = "q2", from = 0.2, to = 1.5 }
unit = "rad"
[[metric]]
name = "settling_ms"
metric = { kind = "settle", signal = "q2", from = 0.2, target = 0.1, band = 0.002 }
scale = 1000
unit = "ms"
variants = ["slow"]
[[paper]]
quantity = "settling time of the slow gains"
paper = "not stated"
metric = { kind = "settle", signal = "q2", from = 0.2, target = 0.1, band = 0.002 }
variant = "slow"
scale = 1000
unit = "ms"
"#,
        ),
    )
    .unwrap();
    let table = SweepTable {
        scenario: file.clone(),
        samples: Some(1),
        ..Default::default()
    };
    let vary = [Param::parse(r#"variant="fast","slow""#).unwrap()];
    let s = Sweep::prepare(SweepDef::new(table, &vary, &[]).unwrap()).unwrap();
    let meta = sweep::Meta::of(&s);
    let column = |name: &str| {
        meta.metrics
            .iter()
            .position(|m| m.name == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    let (peak, settle) = (column("peak_q2"), column("settling_ms"));
    let claim = column("paper_settling_time_of_the_slow_gains");
    assert_eq!(meta.metrics[settle].unit, "ms");
    let rows = sweep::run_in_memory(&s, 1).unwrap();
    assert_eq!(rows.len(), 2);
    // the same numbers, bit for bit, from runs of the scenario's variants
    let set = tiptoe_sim::scenario::ScenarioSet::load(&file).unwrap();
    let runs: Vec<_> = set
        .variants
        .iter()
        .map(|v| tiptoe_sim::sim::run(v, |_| {}).unwrap())
        .collect();
    let measure = |variant: usize, name: &str| {
        let m = set.base.metric.iter().find(|m| m.name == name).unwrap();
        let r = &runs[variant];
        let info = tiptoe_sim::metrics::RunInfo {
            fell_at: r.outcome.end_time(),
            outcome: format!("{:?}", r.outcome),
        };
        tiptoe_sim::metrics::evaluate(&m.metric, &r.trajectory, &info).unwrap()
            * m.scale.unwrap_or(1.0)
    };
    assert_eq!(rows[0].metrics[peak], Some(measure(0, "peak_q2")));
    assert_eq!(rows[1].metrics[peak], Some(measure(1, "peak_q2")));
    assert_ne!(rows[0].metrics[peak], rows[1].metrics[peak]);
    // on "slow" only, in ms
    assert_eq!(rows[0].metrics[settle], None);
    let ms = rows[1].metrics[settle].unwrap();
    assert_eq!(ms, measure(1, "settling_ms"));
    assert!(ms > 10.0 && ms < 1500.0, "settling {ms} ms");
    assert_eq!(rows[0].metrics[claim], None);
    assert_eq!(rows[1].metrics[claim], Some(ms));
}
