//! The benchmark figures of the README, from measurements: `docs/bench/tick-over-n.{csv,png}` from the
//! criterion results of `cargo bench -p tiptoe-core --bench tick` (run that first: its group
//! `control_tick_path`, the paper's controller's whole control period on each torque path), and
//! `docs/bench/work-precision.{csv,png}` from Fig 5 runs at a range of tolerances with each integrator.
//!
//! Run: `cargo run --release -p tiptoe-sim --example bench_report -- tick` (or `work-precision`, or
//! both, and optionally `--out DIR`, default `docs/bench`).
//!
//! On a machine with bursts of outside load, criterion's mean of one run can be inflated by a burst.
//! Run the benchmarks several times, each into a folder of its own (`CRITERION_HOME=DIR cargo bench
//! ...`), and give each folder with `--criterion DIR` (repeatable; default `target/criterion`): every
//! figure is then the lowest of the runs' means, the run least disturbed. `lowest` prints that figure
//! for every benchmark the folders hold, with the runs' spread.

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tiptoe_sim::ode::Method;
use tiptoe_sim::scenario::{Scenario, ScenarioSet};
use tiptoe_sim::sim::{run, Outcome};

type Res<T> = Result<T, Box<dyn Error>>;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
/// The chain lengths of `tiptoe-core`'s `benches/tick.rs`.
const LINKS: [usize; 6] = [8, 16, 32, 64, 128, 256];
const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);

fn main() -> Res<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "cannot register the embedded font")?;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = match args.iter().position(|a| a == "--out") {
        Some(k) => PathBuf::from(args.get(k + 1).ok_or("--out needs a folder")?),
        None => Path::new(ROOT).join("docs/bench"),
    };
    let mut dirs: Vec<PathBuf> = args
        .iter()
        .enumerate()
        .filter(|(_, a)| *a == "--criterion")
        .map(|(k, _)| {
            args.get(k + 1)
                .map(PathBuf::from)
                .ok_or("--criterion needs a folder")
        })
        .collect::<Result<_, _>>()?;
    if dirs.is_empty() {
        dirs.push(Path::new(ROOT).join("target/criterion"));
    }
    CRITERION_DIRS
        .set(dirs)
        .map_err(|_| "criterion folders set twice")?;
    if args.iter().any(|a| a == "lowest") {
        return lowest();
    }
    std::fs::create_dir_all(&out)?;
    let all = !args.iter().any(|a| a == "tick" || a == "work-precision");
    if all || args.iter().any(|a| a == "tick") {
        tick_over_n(&out)?;
    }
    if all || args.iter().any(|a| a == "work-precision") {
        work_precision(&out)?;
    }
    Ok(())
}

/// A tick label on a log axis: `1e-6` for a power of ten, nothing between them (the grid shows them).
fn power_of_ten(x: f64) -> String {
    let e = x.log10().round();
    if (x.log10() - e).abs() < 1e-6 {
        format!("1e{e}")
    } else {
        String::new()
    }
}

/// A tick label for a positive axis value: as few digits as the value needs (1, 2, 5, 10, 20, 0.5).
fn round_label(y: f64) -> String {
    let digits = if y >= 10.0 {
        0
    } else if y >= 1.0 {
        1
    } else {
        2
    };
    let s = format!("{y:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The folders of criterion results to read (`--criterion`, or `target/criterion`).
static CRITERION_DIRS: std::sync::OnceLock<Vec<PathBuf>> = std::sync::OnceLock::new();

/// Criterion's mean estimate (ns) of one benchmark in one folder of results, from
/// `DIR/<id>/new/estimates.json`; `None` if the folder has no result for it.
fn mean_in(dir: &Path, id: &str) -> Res<Option<f64>> {
    let path = dir.join(id).join("new/estimates.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("{}: {e}", path.display()).into()),
    };
    let v: serde_json::Value = serde_json::from_str(&text)?;
    v["mean"]["point_estimate"]
        .as_f64()
        .map(Some)
        .ok_or_else(|| format!("{}: no mean", path.display()).into())
}

/// The lowest of criterion's mean estimates (ns) of one benchmark over the folders of results.
fn criterion_mean_ns(id: &str) -> Res<f64> {
    let dirs = CRITERION_DIRS.get().ok_or("no criterion folders")?;
    let mut lowest: Option<f64> = None;
    for d in dirs {
        if let Some(m) = mean_in(d, id)? {
            lowest = Some(lowest.map_or(m, |l| l.min(m)));
        }
    }
    lowest.ok_or_else(|| {
        format!(
            "{id}: no result in {} (run `cargo bench -p tiptoe-core --bench tick` first)",
            dirs.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
        .into()
    })
}

/// Prints, for every benchmark with a result in the folders, the lowest mean, the highest and the
/// number of runs.
fn lowest() -> Res<()> {
    let dirs = CRITERION_DIRS.get().ok_or("no criterion folders")?;
    let mut ids = std::collections::BTreeSet::new();
    for d in dirs {
        collect_ids(d, d, &mut ids)?;
    }
    println!("benchmark,lowest mean (ns),highest mean (ns),runs");
    for id in ids {
        let means: Vec<f64> = dirs
            .iter()
            .filter_map(|d| mean_in(d, &id).transpose())
            .collect::<Res<_>>()?;
        let lo = means.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = means.iter().copied().fold(0.0, f64::max);
        println!("{id},{lo:.2},{hi:.2},{}", means.len());
    }
    Ok(())
}

/// The benchmark ids under `dir` (the folders that hold `new/estimates.json`), relative to `root`.
fn collect_ids(root: &Path, dir: &Path, ids: &mut std::collections::BTreeSet<String>) -> Res<()> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(format!("{}: {e}", dir.display()).into()),
    };
    for entry in entries {
        let path = entry?.path();
        if !path.is_dir() {
            continue;
        }
        if path.join("new/estimates.json").is_file() {
            let id = path
                .strip_prefix(root)?
                .to_string_lossy()
                .replace('\\', "/");
            ids.insert(id);
        } else if path
            .file_name()
            .is_some_and(|n| n != "report" && n != "new" && n != "base")
        {
            collect_ids(root, &path, ids)?;
        }
    }
    Ok(())
}

/// Write a file whole or not at all (a temporary name beside it, then a rename).
fn write_whole(path: &Path, bytes: &[u8]) -> Res<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// Draw into a PNG at `path` through a temporary file, so the PNG is whole or absent.
fn png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Res<()>,
) -> Res<()> {
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    std::fs::rename(&tmp, path)?;
    Ok(())
}

fn tick_over_n(out: &Path) -> Res<()> {
    // one control period of the paper's controller (output and update) on each torque path
    // (tiptoe-core's benches/tick.rs)
    let series = [
        ("O(n) path", "control_tick_path/Recursive", BLUE),
        ("whole-H path", "control_tick_path/FullH", RED),
    ];
    let mut csv = String::from("n");
    for (label, _, _) in &series {
        write!(csv, ",{}", label.replace(',', ";"))?;
    }
    csv.push('\n');
    let mut data: Vec<Vec<(f64, f64)>> = vec![Vec::new(); series.len()];
    for n in LINKS {
        write!(csv, "{n}")?;
        for (k, (_, id, _)) in series.iter().enumerate() {
            let ns = criterion_mean_ns(&format!("{id}/chain-{n}"))?;
            data[k].push((n as f64, ns / 1e3));
            write!(csv, ",{:.4}", ns / 1e3)?;
        }
        csv.push('\n');
    }
    write_whole(&out.join("tick-over-n.csv"), csv.as_bytes())?;
    png(&out.join("tick-over-n.png"), (1100, 460), |root| {
        let (left, right) = root.split_horizontally(550);
        // (a) linear axes, O(n) path: a straight line
        let ymax = data[0].iter().map(|p| p.1).fold(0.0, f64::max) * 1.1;
        let mut c = ChartBuilder::on(&left)
            .caption("(a) O(n) path, linear axes", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0f64..270f64, 0f64..ymax)?;
        c.configure_mesh()
            .x_desc("links n of a planar chain")
            .y_desc("time (µs)")
            .x_label_formatter(&|x| round_label(*x))
            .y_label_formatter(&|y| round_label(*y))
            .light_line_style(WHITE)
            .label_style(("sans-serif", 14))
            .draw()?;
        {
            let (label, _, color) = series[0];
            c.draw_series(LineSeries::new(data[0].clone(), color.stroke_width(2)))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            c.draw_series(data[0].iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
        // (b) log-log, both paths, with slopes 1 and 2 for reference
        let all: Vec<f64> = data.iter().flatten().map(|p| p.1).collect();
        let (lo, hi) = (
            all.iter().cloned().fold(f64::INFINITY, f64::min) / 1.5,
            all.iter().cloned().fold(0.0, f64::max) * 1.5,
        );
        let mut c = ChartBuilder::on(&right)
            .caption("(b) both paths, log-log", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d((6f64..340f64).log_scale(), (lo..hi).log_scale())?;
        c.configure_mesh()
            .x_desc("links n")
            .y_desc("time (µs)")
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|x| round_label(*x))
            .y_label_formatter(&|y| round_label(*y))
            .light_line_style(WHITE)
            .label_style(("sans-serif", 14))
            .draw()?;
        for (k, (label, _, color)) in series.iter().enumerate().take(2) {
            let color = *color;
            c.draw_series(LineSeries::new(data[k].clone(), color.stroke_width(2)))?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            c.draw_series(data[k].iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
        let (x0, y0) = data[0][0];
        for (slope, label) in [(1.0, "∝ n"), (2.0, "∝ n²")] {
            let line: Vec<(f64, f64)> = [8.0, 256.0]
                .iter()
                .map(|&x: &f64| (x, y0 * (x / x0).powf(slope)))
                .collect();
            c.draw_series(LineSeries::new(line, BLACK.mix(0.4).stroke_width(1)))?
                .label(label)
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
        Ok(())
    })?;
    println!("wrote {}/tick-over-n.{{csv,png}}", out.display());
    Ok(())
}

/// One Fig 5 run at a method and tolerance: the trajectory's q columns, the work, the best time of
/// `repeats` runs.
struct Point {
    method: Method,
    rel_tol: f64,
    evaluations: usize,
    steps: usize,
    seconds: f64,
    q: Vec<Vec<f64>>,
}

fn fig05_at(base: &Scenario, method: Method, rel_tol: f64, repeats: usize) -> Res<Point> {
    let mut s = base.clone();
    s.spec.integrator.method = method;
    s.spec.integrator.rel_tol = rel_tol;
    s.spec.integrator.abs_tol = rel_tol;
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let r = run(&s, |_| {})?;
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    let r = last.ok_or("no run")?;
    if r.outcome != Outcome::Completed {
        return Err(format!(
            "fig05 with {} at rel_tol {rel_tol:e}: {:?}",
            method.name(),
            r.outcome
        )
        .into());
    }
    let n = s.robot.dof();
    let q = (1..=n)
        .map(|i| {
            let k = r
                .trajectory
                .columns
                .iter()
                .position(|c| c == &format!("q{i}"))
                .ok_or("no q column")?;
            Ok(r.trajectory.data[k].clone())
        })
        .collect::<Res<Vec<_>>>()?;
    Ok(Point {
        method,
        rel_tol,
        evaluations: r.stats.evaluations,
        steps: r.stats.steps,
        seconds: best,
        q,
    })
}

/// One point of the work-precision data: (largest error in q (rad), evaluations, seconds).
type Measured = (f64, f64, f64);

fn largest_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max)
}

fn work_precision(out: &Path) -> Res<()> {
    let set = ScenarioSet::load(Path::new(ROOT).join("scenarios/fig05-tracking.toml"))?;
    let base = &set.variants[0];
    let reference = fig05_at(base, Method::Dop853, 1e-12, 1)?;
    let check = fig05_at(base, Method::Dopri5, 1e-12, 1)?;
    let ref_err = largest_difference(&reference.q, &check.q);
    let today = fig05_at(base, Method::Dopri5, base.spec.integrator.rel_tol, 5)?;
    // today's scenario (rel_tol 1e-6, abs_tol as set there)
    let mut today_s = base.clone();
    today_s.spec.integrator.method = Method::Dopri5;
    let mut csv =
        String::from("method,rel_tol,abs_tol,evaluations,steps,seconds,largest_q_error_rad\n");
    let mut points: Vec<(Method, Vec<Measured>)> = Vec::new();
    for method in [Method::Dopri5, Method::Dop853] {
        let mut pts = Vec::new();
        for e in [3, 4, 5, 6, 7, 8, 9, 10, 11] {
            let tol = 10f64.powi(-e);
            let p = fig05_at(base, method, tol, 5)?;
            let err = largest_difference(&p.q, &reference.q);
            writeln!(
                csv,
                "{},{tol:e},{tol:e},{},{},{:.6e},{err:.3e}",
                p.method.name(),
                p.evaluations,
                p.steps,
                p.seconds
            )?;
            pts.push((err, p.evaluations as f64, p.seconds));
            let _ = p.rel_tol;
        }
        points.push((method, pts));
    }
    let today_err = largest_difference(&today.q, &reference.q);
    writeln!(
        csv,
        "dopri5 (fig05-tracking.toml as it is),{:e},{:e},{},{},{:.6e},{today_err:.3e}",
        base.spec.integrator.rel_tol,
        base.spec.integrator.abs_tol,
        today.evaluations,
        today.steps,
        today.seconds
    )?;
    write_whole(&out.join("work-precision.csv"), csv.as_bytes())?;
    println!("reference: dop853 at rel_tol = abs_tol = 1e-12; dopri5 at 1e-12 differs from it by {ref_err:.1e} rad");
    println!("today's Fig 5 (dopri5, rel_tol {:e}, abs_tol {:e}): error {today_err:.2e} rad, {} evaluations, {:.2} ms", base.spec.integrator.rel_tol, base.spec.integrator.abs_tol, today.evaluations, today.seconds * 1e3);
    print!("{csv}");
    png(&out.join("work-precision.png"), (1100, 460), |root| {
        let (left, right) = root.split_horizontally(550);
        let errs: Vec<f64> = points
            .iter()
            .flat_map(|(_, p)| p.iter().map(|x| x.0))
            .chain([today_err])
            .collect();
        let (elo, ehi) = (
            errs.iter().cloned().fold(f64::INFINITY, f64::min) / 2.0,
            errs.iter().cloned().fold(0.0, f64::max) * 2.0,
        );
        for (area, k, ylabel, caption) in [
            (&left, 1, "right-hand-side evaluations", "(a) work"),
            (&right, 2, "time of the run (ms)", "(b) time"),
        ] {
            let scale = if k == 2 { 1e3 } else { 1.0 };
            let ys: Vec<f64> = points
                .iter()
                .flat_map(|(_, p)| p.iter().map(|x| if k == 1 { x.1 } else { x.2 * scale }))
                .collect();
            let (ylo, yhi) = (
                ys.iter().cloned().fold(f64::INFINITY, f64::min) / 1.5,
                ys.iter().cloned().fold(0.0, f64::max) * 1.5,
            );
            let mut c = ChartBuilder::on(area)
                .caption(
                    format!("{caption} against accuracy, Fig 5"),
                    ("sans-serif", 18),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d((elo..ehi).log_scale(), (ylo..yhi).log_scale())?;
            c.configure_mesh()
                .x_desc("largest error in q against the 1e-12 run (rad)")
                .y_desc(ylabel)
                .x_labels(10)
                .y_labels(8)
                .x_label_formatter(&|x| power_of_ten(*x))
                .y_label_formatter(&|y| round_label(*y))
                .light_line_style(WHITE)
                .label_style(("sans-serif", 14))
                .draw()?;
            for ((method, pts), color) in points.iter().zip([BLUE, RED]) {
                let line: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|x| (x.0, if k == 1 { x.1 } else { x.2 * scale }))
                    .collect();
                c.draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))?
                    .label(method.name())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                c.draw_series(line.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
            }
            let y = if k == 1 {
                today.evaluations as f64
            } else {
                today.seconds * scale
            };
            c.draw_series([Cross::new((today_err, y), 7, BLACK.stroke_width(2))])?
                .label("the Fig 5 scenario as it is")
                .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
            c.configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()?;
        }
        Ok(())
    })?;
    println!("wrote {}/work-precision.{{csv,png}}", out.display());
    Ok(())
}
