//! The check that a figure's legends cover no data, shared by the tests of figures.

use tiptoe_sim::plot::{legend_placements, Figure};

/// Every legend of `fig` is clear of every series: no sample, and no point on the straight line between
/// two consecutive samples (checked at 8 points per segment), inside the legend's box; and the box lies
/// in the figure.
pub fn assert_legends_clear(name: &str, fig: &Figure) {
    let placements = legend_placements(fig).unwrap();
    assert_eq!(placements.len(), fig.panels.len());
    let mut placed = 0;
    for (k, (panel, at)) in fig.panels.iter().zip(&placements).enumerate() {
        let Some(at) = at else { continue };
        placed += 1;
        let [l, t, r, b] = at.legend;
        assert!(l >= 0.0 && t >= 0.0 && r <= f64::from(fig.width) && b <= f64::from(fig.height));
        let inside = |x: f64, y: f64| {
            // only what is drawn: points in the panel's ranges
            if !(x >= at.x.0 && x <= at.x.1 && y >= at.y.0 && y <= at.y.1) {
                return false;
            }
            let (px, py) = at.pixel(x, y);
            px >= l && px <= r && py >= t && py <= b
        };
        for s in &panel.series {
            let pts: Vec<(f64, f64)> = s.x.iter().copied().zip(s.y.iter().copied()).collect();
            for (i, &(x, y)) in pts.iter().enumerate() {
                if !(x.is_finite() && y.is_finite()) {
                    continue;
                }
                assert!(
                    !inside(x, y),
                    "{name}, panel {k}: `{}` at ({x}, {y}) is under the legend",
                    s.label
                );
                if let Some(&(x1, y1)) = pts.get(i + 1) {
                    if x1.is_finite() && y1.is_finite() {
                        for j in 1..8 {
                            let a = f64::from(j) / 8.0;
                            let (xa, ya) = (x + a * (x1 - x), y + a * (y1 - y));
                            assert!(
                                !inside(xa, ya),
                                "{name}, panel {k}: the line of `{}` through ({xa}, {ya}) is under the legend",
                                s.label
                            );
                        }
                    }
                }
            }
        }
    }
    assert!(placed > 0, "{name}: no legend at all");
}
