//! The trade-off study of Fig 12 (scenarios/tradeoff/fig12-speed.toml): its race and its sweep.

mod legend_check;

use std::path::PathBuf;
use tiptoe_sim::tradeoff::Tradeoff;

fn study() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/tradeoff/fig12-speed.toml"
    ))
}

#[test]
fn the_race_measures_every_controller_and_the_filter_removes_the_wrong_way_dip() {
    let t = Tradeoff::load(study()).unwrap();
    let rows = t.race().unwrap();
    assert_eq!(rows.len(), t.spec.curve.len());
    let new = &rows[0];
    assert!(new.curve.starts_with("new controller"));
    // the paper's numbers (0.1 s, 0.25 s, 0.044 rad) to their stated digits
    assert!((new.reach.unwrap() - 0.1).abs() < 0.005, "{new:?}");
    assert!((new.settle.unwrap() - 0.25).abs() < 0.01, "{new:?}");
    assert!((new.overshoot.unwrap() - 0.044).abs() < 0.001, "{new:?}");
    // with the filter q2 hardly moves the wrong way (it creeps forward before the step; the largest
    // backward movement, at the very start of the preview, is 0.3 mrad)
    assert!(new.wrong_way.unwrap() < 1e-3, "{new:?}");
    let md = t.race_markdown(&rows);
    assert!(md.contains("Berkemeier & Fearing 1999") && md.contains("not run"));
}

#[test]
fn the_sweep_without_the_filter_trades_speed_for_wrong_way_excursion() {
    let t = Tradeoff::load(study()).unwrap();
    let points = t.run().unwrap();
    let unfiltered: Vec<_> = points
        .iter()
        .filter(|p| p.curve == "same, without the filter" && p.settle.is_some())
        .collect();
    assert!(unfiltered.len() >= 4);
    // faster poles: shorter settling, bigger wrong-way excursion (§5.2's compromise)
    for w in unfiltered.windows(2) {
        assert!(w[1].speed > w[0].speed);
        assert!(w[1].settle < w[0].settle, "{w:?}");
        assert!(w[1].wrong_way > w[0].wrong_way, "{w:?}");
    }
    // the plot's legends (they covered the LQR curves) cover no point and no line between points
    legend_check::assert_legends_clear("fig12-tradeoff", &t.figure(&points));
    let csv = Tradeoff::csv(&points);
    assert_eq!(csv.lines().count(), points.len() + 1);
}

#[test]
fn a_curve_naming_no_variant_is_an_error_naming_it() {
    let dir = std::env::temp_dir().join(format!("tiptoe-tradeoff-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(study())
        .unwrap()
        .replace(
            "scenario = \"../fig12-step-comparison.toml\"",
            &format!(
                "scenario = {:?}",
                study()
                    .parent()
                    .unwrap()
                    .join("../fig12-step-comparison.toml")
                    .display()
                    .to_string()
            ),
        )
        .replacen("variant = \"new controller\"", "variant = \"no such\"", 1);
    let f = dir.join("bad.toml");
    std::fs::write(&f, text).unwrap();
    let e = Tradeoff::load(&f).unwrap_err().to_string();
    assert!(e.contains("no such"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
