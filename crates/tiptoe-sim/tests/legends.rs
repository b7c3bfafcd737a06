//! Legends never cover data: in the figures where they used to (Fig 8's legend over its curves, Fig 12's
//! over the LQR curves), no plotted point of any series, nor any point along the lines between them,
//! lies in a legend's box.

mod legend_check;
use legend_check::assert_legends_clear;
use tiptoe_sim::runner::{figures, run_set};
use tiptoe_sim::scenario::ScenarioSet;

fn scenario(name: &str) -> ScenarioSet {
    let path = format!("{}/../../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
    ScenarioSet::load(&path).unwrap()
}

#[test]
fn the_legends_of_fig08_and_fig12_cover_no_data() {
    for file in ["fig08-imu-bias.toml", "fig12-step-comparison.toml"] {
        let run = run_set(&scenario(file), false).unwrap();
        let figs = figures(&run).unwrap();
        assert!(!figs.is_empty());
        for plot in &figs {
            assert_legends_clear(&plot.name, &plot.figure);
        }
    }
}
