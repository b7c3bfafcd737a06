//! RESULTS.md: the paper's numbers beside ours, one markdown table grouped by figure.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// One line of the results table: a number the paper states and what our simulation gives.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// The figure or section, e.g. `Fig. 5`.
    pub figure: String,
    /// What is measured, in words.
    pub quantity: String,
    /// The paper's value as it states it, e.g. `≈ 50 ms`.
    pub paper: String,
    /// Our number, in `unit`; None if it could not be measured.
    pub ours: Option<f64>,
    /// Our number formatted with its unit ([`format_value`]), or the error text.
    pub ours_text: String,
    /// Unit of `ours`.
    pub unit: String,
    /// How it is measured, or why it differs.
    pub note: String,
    /// The scenario variant measured (empty for the base scenario).
    pub variant: String,
}

/// `v` to about 3 significant digits, followed by the unit: `0.0512 s`, `86.2 N m`, `1.23e-5 rad`.
/// NaN is `—` (no value); infinities are `∞` and `−∞`.
pub fn format_value(v: f64, unit: &str) -> String {
    let number = if v.is_nan() {
        return "—".to_string();
    } else if v.is_infinite() {
        if v > 0.0 { "∞" } else { "−∞" }.to_string()
    } else if v == 0.0 {
        "0".to_string()
    } else {
        let exponent = v.abs().log10().floor();
        if (-3.0..5.0).contains(&exponent) {
            // At most 5 decimals here, so the cast cannot overflow.
            let decimals = (2.0 - exponent).max(0.0) as usize;
            format!("{v:.decimals$}")
        } else {
            format!("{v:.2e}")
        }
    };
    if unit.is_empty() {
        number
    } else {
        format!("{number} {unit}")
    }
}

/// A markdown document: `# title`, the intro, a table `| Figure | Quantity | Paper | Ours | Note |`
/// with the rows grouped by figure (figures in order of first appearance, the figure named on the
/// first row of its group), then each extra section as `## heading` and its body.
pub fn results_markdown(
    title: &str,
    intro: &str,
    rows: &[ResultRow],
    extra_sections: &[(String, String)],
) -> String {
    let mut out = format!("# {title}\n\n");
    if !intro.trim().is_empty() {
        out.push_str(intro.trim_end());
        out.push_str("\n\n");
    }
    out.push_str("| Figure | Quantity | Paper | Ours | Note |\n");
    out.push_str("|---|---|---|---|---|\n");
    let mut figures: Vec<&str> = Vec::new();
    for row in rows {
        if !figures.contains(&row.figure.as_str()) {
            figures.push(&row.figure);
        }
    }
    for figure in figures {
        for (k, row) in rows.iter().filter(|r| r.figure == figure).enumerate() {
            let quantity = if row.variant.is_empty() {
                row.quantity.clone()
            } else {
                format!("{} ({})", row.quantity, row.variant)
            };
            // Writing to a String cannot fail.
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} |",
                if k == 0 { cell(figure) } else { String::new() },
                cell(&quantity),
                cell(&row.paper),
                cell(&row.ours_text),
                cell(&row.note),
            );
        }
    }
    for (heading, body) in extra_sections {
        let _ = write!(out, "\n## {heading}\n\n{}\n", body.trim_end());
    }
    out
}

/// Text made safe for one table cell: `|` escaped, line breaks turned into spaces.
fn cell(text: &str) -> String {
    text.trim().replace('|', "\\|").replace(['\r', '\n'], " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_formatted_to_three_digits() {
        assert_eq!(format_value(0.051234, "s"), "0.0512 s");
        assert_eq!(format_value(86.24, "N m"), "86.2 N m");
        assert_eq!(format_value(-0.0912, "rad"), "-0.0912 rad");
        assert_eq!(format_value(277.0, ""), "277");
        assert_eq!(format_value(1.234e-5, "rad"), "1.23e-5 rad");
        assert_eq!(format_value(0.0, "s"), "0 s");
        assert_eq!(format_value(f64::NAN, "s"), "—");
    }

    #[test]
    fn table_is_grouped_by_figure_and_escaped() {
        let row = |figure: &str, quantity: &str, variant: &str| ResultRow {
            figure: figure.into(),
            quantity: quantity.into(),
            paper: "≈ 50 ms".into(),
            ours: Some(0.0512),
            ours_text: format_value(0.0512, "s"),
            unit: "s".into(),
            note: "a | b".into(),
            variant: variant.into(),
        };
        let rows = [
            row("Fig. 5", "ramp delay", ""),
            row("Fig. 14", "step settle", ""),
            row("Fig. 5", "sine delay", "fast"),
        ];
        let md = results_markdown(
            "Results",
            "Paper vs ours.",
            &rows,
            &[("Notes".into(), "Text.".into())],
        );
        let expected = "# Results\n\nPaper vs ours.\n\n\
            | Figure | Quantity | Paper | Ours | Note |\n|---|---|---|---|---|\n\
            | Fig. 5 | ramp delay | ≈ 50 ms | 0.0512 s | a \\| b |\n\
            |  | sine delay (fast) | ≈ 50 ms | 0.0512 s | a \\| b |\n\
            | Fig. 14 | step settle | ≈ 50 ms | 0.0512 s | a \\| b |\n\
            \n## Notes\n\nText.\n";
        assert_eq!(md, expected);
    }
}
