//! `tiptoe atlas`: the balance model over a grid of balanced configurations (see `tiptoe_sim::atlas`).

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use tiptoe_core::BalanceMotion;
use tiptoe_sim::atlas::{curves, render_heat_maps, Atlas, AtlasAxis, AtlasPath, AtlasSettings};
use tiptoe_sim::output::OutputDir;
use tiptoe_sim::plot::render;

/// What `tiptoe atlas` was asked.
pub struct AtlasArgs<'a> {
    /// The robot model file.
    pub model: &'a Path,
    /// `q2` or `q2,q3`.
    pub over: &'a str,
    /// `LO:HI[:N]` per joint, comma separated.
    pub range: Option<&'a str>,
    /// The balance motion W.
    pub y2: Option<Vec<f64>>,
    /// The joints not varied.
    pub q: Option<Vec<f64>>,
    /// |Gv| threshold (m/rad).
    pub gv_min: Option<f64>,
    /// A run whose path to draw (a results directory or a scenario file).
    pub path: Option<PathBuf>,
    /// Output directory.
    pub out: PathBuf,
}

/// Default range of a varied joint (rad), and points: 1 joint 201, 2 joints 81 × 81.
const DEFAULT_RANGE: (f64, f64) = (-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);

fn parse_over(over: &str, n: usize) -> Result<Vec<usize>> {
    let joints = over
        .split(',')
        .map(|s| {
            let s = s.trim();
            s.strip_prefix('q')
                .and_then(|k| k.parse::<usize>().ok())
                .filter(|&k| (2..=n).contains(&k))
                .with_context(|| {
                    format!("--over: {s:?} is not an actuated joint of this robot (q2..q{n})")
                })
        })
        .collect::<Result<Vec<_>>>()?;
    if joints.is_empty() || joints.len() > 2 {
        bail!("--over: give one or two joints, e.g. q2 or q2,q3");
    }
    Ok(joints)
}

fn parse_range(range: Option<&str>, joints: &[usize]) -> Result<Vec<AtlasAxis>> {
    let default_count = if joints.len() == 1 { 201 } else { 81 };
    let parts: Vec<&str> = match range {
        None => vec![],
        Some(r) => r.split(',').map(str::trim).collect(),
    };
    if !parts.is_empty() && parts.len() != joints.len() {
        bail!(
            "--range: {} ranges for {} joints (give LO:HI[:N] for each, comma separated)",
            parts.len(),
            joints.len()
        );
    }
    joints
        .iter()
        .enumerate()
        .map(|(k, &joint)| {
            let Some(p) = parts.get(k) else {
                return Ok(AtlasAxis {
                    joint,
                    lo: DEFAULT_RANGE.0,
                    hi: DEFAULT_RANGE.1,
                    count: default_count,
                });
            };
            let f: Vec<&str> = p.split(':').collect();
            let num = |s: &str| {
                s.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .with_context(|| {
                        format!("--range of q{joint}: {s:?} is not a number (LO:HI[:N])")
                    })
            };
            let (lo, hi, count) = match f.as_slice() {
                [lo, hi] => (num(lo)?, num(hi)?, default_count),
                [lo, hi, n] => (
                    num(lo)?,
                    num(hi)?,
                    n.trim().parse::<usize>().with_context(|| {
                        format!("--range of q{joint}: {n:?} is not a number of points")
                    })?,
                ),
                _ => bail!("--range of q{joint}: {p:?} is not LO:HI or LO:HI:N"),
            };
            Ok(AtlasAxis {
                joint,
                lo,
                hi,
                count,
            })
        })
        .collect()
}

pub fn run(a: &AtlasArgs) -> Result<()> {
    let model = tiptoe_sim::bundled::load_model(a.model)?;
    let n = model.dof();
    let joints = parse_over(a.over, n)?;
    let axes = parse_range(a.range, &joints)?;
    let motion = match &a.y2 {
        Some(w) => BalanceMotion::new(&model, w)?,
        None => BalanceMotion::default_for(&model)?,
    };
    let base_q = a.q.clone().unwrap_or_else(|| vec![0.0; n]);
    let settings = AtlasSettings {
        axes,
        base_q,
        motion,
        gv_min: a.gv_min,
    };
    let atlas = Atlas::compute(&model, &settings)?;
    let path = match &a.path {
        None => None,
        Some(p) => Some(run_path(p, &atlas)?),
    };
    let w: Vec<String> = atlas.W.iter().map(|w| format!("{w}")).collect();
    let title = format!(
        "Balance atlas of the {} (y2 along W = ({}))",
        model.name,
        w.join(", ")
    );
    let staging =
        OutputDir::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    staging.write("atlas.csv", atlas.csv().as_bytes())?;
    let (png, svg) = (staging.file("atlas.png")?, staging.file("atlas.svg")?);
    if atlas.axes.len() == 1 {
        render(&curves(&atlas, &title), &png, &svg)?;
    } else {
        render_heat_maps(&atlas, &title, path.as_ref(), &png, &svg)?;
    }
    let written = staging.commit()?;
    let counts = |s| atlas.cells.iter().filter(|c| c.status == s).count();
    use tiptoe_sim::atlas::CellStatus::*;
    println!(
        "{} grid points: {} balance, {} impossible (|Gv| < {:.4} m/rad), {} ill-posed (c_y ≤ 0)",
        atlas.cells.len(),
        counts(Balanceable),
        counts(Impossible),
        atlas.gv_min,
        counts(IllPosed)
    );
    println!(
        "atlas in {} (atlas.csv, atlas.png, atlas.svg)",
        written.display()
    );
    Ok(())
}

/// The varied joints along a run.
fn run_path(p: &Path, atlas: &Atlas) -> Result<AtlasPath> {
    let src = crate::animate::load_run(p, None)?;
    let col = |j: usize| {
        src.trajectory
            .col(&format!("q{j}"))
            .map(<[f64]>::to_vec)
            .with_context(|| format!("--path: the run has no column q{j}"))
    };
    let x = col(atlas.axes[0].joint)?;
    let y = match atlas.axes.get(1) {
        Some(a) => col(a.joint)?,
        None => vec![],
    };
    Ok(AtlasPath {
        label: format!(
            "{}'s path",
            src.title.split(':').next().unwrap_or("the run")
        ),
        x,
        y,
    })
}
