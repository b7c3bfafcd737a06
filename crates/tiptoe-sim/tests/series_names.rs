//! One naming of series across all figures: a curve is named by its signal's display name
//! (`tiptoe_sim::columns::display_name`): `q2`, `y2c`, `y2f`, `τ2`, `q̇1`, never `q_c` or `tau2`.

use tiptoe_sim::columns::display_name;
use tiptoe_sim::scenario::ScenarioSet;

#[test]
fn display_names_write_the_papers_symbols_without_underscores() {
    for (column, name) in [
        ("q2", "q2"),
        ("y2c", "y2c"),
        ("y3c", "y3c"),
        ("qf", "y2f"),
        ("tau2", "τ2"),
        ("tau_cmd3", "τ3c"),
        ("qd1", "q\u{307}1"),
        ("Ld", "L\u{307}"),
        ("Ldd", "L\u{308}"),
        ("Gv", "Gv(y2)"),
        ("Gv_q2", "Gv(q2)"),
        ("q1_bias_estimate", "q1 bias estimate"),
        ("Tc", "Tc"),
        ("sat2", "sat2"),
        ("taux", "taux"),
    ] {
        assert_eq!(display_name(column), name, "{column}");
    }
}

#[test]
fn every_curve_of_the_papers_figures_is_named_by_its_signal() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 8);
    let mut curves = 0;
    for f in &files {
        let set = ScenarioSet::load(f).unwrap();
        for p in &set.base.plot {
            for panel in &p.panel {
                for s in &panel.series {
                    curves += 1;
                    // a label, where a file gives one, says no more and no less than the name
                    if let Some(l) = &s.label {
                        assert_eq!(
                            l,
                            &display_name(&s.signal),
                            "{}: plot {}: the curve of {}",
                            f.display(),
                            p.name,
                            s.signal
                        );
                    }
                    assert!(!display_name(&s.signal).contains('_'), "{}", s.signal);
                }
            }
        }
    }
    assert!(curves > 30, "{curves} curves");
}
