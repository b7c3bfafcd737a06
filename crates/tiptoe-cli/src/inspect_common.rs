//! What `tiptoe inspect` prints and draws for a tree (`inspect.rs`) and for a mechanism with
//! kinematic loops (`loops.rs`) alike: the balance model's lines of its text, and `--picture`.
#![allow(non_snake_case)]

use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use std::path::Path;
use std::process::ExitCode;
use tiptoe_core::fmt::{g, list};
use tiptoe_core::units::BalanceUnits;
use tiptoe_core::{Balance, Summary};
use tiptoe_sim::filmstrip::labelled_strip;
use tiptoe_sim::pose::Pose;

/// The whole-robot lines of `inspect`'s text: mass and CoM, the momenta, the energies.
pub fn print_whole_robot(sum: &Summary, b: &Balance) {
    println!(
        "mass m = {} kg, CoM (c_x, c_y) = ({}, {}) m from the support point",
        g(sum.mass),
        g(sum.com[0]),
        g(sum.com[1])
    );
    println!(
        "L = {} kg m²/s, L̇ = -m g c_x = {} N m, L̈ = {} N m/s",
        g(b.L),
        g(b.Ld),
        g(b.Ldd)
    );
    println!(
        "kinetic energy {} J, potential energy {} J",
        g(sum.kinetic_energy),
        g(sum.potential_energy)
    );
}

/// The balance model's lines of `inspect`'s text (D, then Y1, Y2, Y3, Tc, Gv and the angular
/// velocity gain, or why they do not exist).
pub fn print_balance(b: &Balance, units: &BalanceUnits, status: &tiptoe_core::Result<()>) {
    println!("D  = {}   (Eq 13)", g(b.D));
    match status {
        Ok(()) => {
            println!(
                "Y1 = {} {}   Y2 = {} {}   (Eq 12)",
                g(b.Y1),
                units.Y1,
                g(b.Y2),
                units.Y2
            );
            if !b.Y3.is_empty() {
                println!("Y3 = {}   (Eq 46)", list(&b.Y3));
            }
            println!("Tc = {} s   (Eq 17)", g(b.Tc));
            println!("Gv = {} {}   (Eq 24)", g(b.Gv), units.Gv);
            println!(
                "angular velocity gain = {}   (§5.5)",
                g(b.angular_velocity_gain)
            );
        }
        Err(e) => println!("{e}"),
    }
}

/// 0 where the balance model exists, 1 where it does not (the values printed as far as defined).
pub fn exit_code(status: &tiptoe_core::Result<()>) -> ExitCode {
    if status.is_ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// `--picture`: checks that `file` ends in `.png` or `.svg` (before anything is computed).
pub fn check_picture(file: Option<&Path>) -> Result<()> {
    if let Some(f) = file {
        if picture_kind(f).is_none() {
            bail!(
                "--picture {}: the file must end in .png or .svg",
                f.display()
            );
        }
    }
    Ok(())
}

fn picture_kind(f: &Path) -> Option<&'static str> {
    match f.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("png") => Some("png"),
        Some(e) if e.eq_ignore_ascii_case("svg") => Some("svg"),
        _ => None,
    }
}

/// `--picture`: the robot's `pose`, titled `title` and labelled `label` (its configuration), into
/// `file` (PNG or SVG by its extension), written whole or not at all.
pub fn draw(file: &Path, title: &str, label: String, pose: Pose) -> Result<()> {
    // its folder made as `--out` folders are
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| {
            format!(
                "--picture {}: cannot make {}",
                file.display(),
                dir.display()
            )
        })?;
    }
    let fig = labelled_strip(title, &[(label, pose)]);
    let (png, svg) = match picture_kind(file) {
        Some("png") => (Some(file), None),
        _ => (None, Some(file)),
    };
    tiptoe_sim::plot::render_to(&fig, png, svg)
        .with_context(|| format!("--picture {}", file.display()))
}

/// One entry of `inspect --json`'s `columns`.
pub fn column(name: &str, unit: &str, meaning: &str) -> Value {
    json!({"name": name, "unit": unit, "meaning": meaning})
}

/// The `columns` entries of the whole robot's keys, a tree's or a loop model's alike.
pub fn robot_columns() -> Vec<Value> {
    let c = column;
    vec![
        c("mass", "kg", "total mass m"),
        c(
            "com",
            "m",
            "centre of mass (cx, cy) relative to the support point",
        ),
        c("com_velocity", "m/s", "velocity of the centre of mass"),
        c(
            "L",
            "N·m·s",
            "angular momentum about the support point (Eq 4)",
        ),
        c("Ld", "N·m", "L̇ = -m g cx (Eq 5)"),
        c("Ldd", "N·m/s", "L̈"),
        c("linear_momentum", "kg·m/s", "linear momentum (x, y)"),
        c("kinetic_energy", "J", "kinetic energy"),
        c("potential_energy", "J", "potential energy"),
    ]
}

/// The `columns` entries of the balance model's keys and of the closing ones (`balanced_q1`,
/// `units`, `error`, `columns`), with the units `u` of this balance joint.
pub fn balance_columns(u: &BalanceUnits) -> Vec<Value> {
    let c = column;
    vec![
        c("D", "kg²·m²·(m or rad per y2)", "Eq 13"),
        c("Y1", &u.Y1, "plant gain (Eq 12)"),
        c("Y2", &u.Y2, "plant gain (Eq 12)"),
        c("E", "", "the coefficients E of the y3 coupling (Eq 46)"),
        c("Y3", "[y2]/[y3] per y3", "the y3 disturbance gains (Eq 46)"),
        c("Tc", "s", "toppling time constant (Eq 17)"),
        c("Gv", &u.Gv, "linear velocity gain (Eq 24)"),
        c("angular_velocity_gain", "rad/[y2]", "Δq̇1/Δẏ2 (§5.5)"),
        c("balanced_q1", "rad", "q1 chosen by --balanced"),
        c("units", "", "the units of this balance model"),
        c(
            "error",
            "",
            "why the balance model is undefined, when it is",
        ),
        c(
            "columns",
            "",
            "this description: name, unit and meaning of every key",
        ),
    ]
}
