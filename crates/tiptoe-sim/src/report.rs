//! RESULTS.md: the paper's numbers beside ours, one markdown table grouped by figure, with an agreement
//! verdict per row, what produced the results (version, commit, date, machine), the command sizes we
//! inferred, the runs and the figures.
//!
//! The verdict of a row ([`verdict`]): ✓ when ours lies in the claim's `agree` interval (the values that
//! round to the paper's number at the precision it states it, or that satisfy its statement), ≈ with a
//! [`Reason`] when it does not but the scenario says why it may differ, ✗ when it does not and nothing
//! explains it, "fit" when the paper's number was used to infer a command size (agreement by
//! construction), and — for comparisons of our own that have no paper number.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::provenance::Provenance;
use crate::runner::{ClaimResult, MetricResult, SetRun};
use crate::sim::Outcome;

/// Why our number may differ from the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reason {
    /// The paper does not give the whole input (a command's size or times); ours is a reconstruction.
    ReconstructedInput,
    /// A random input (sensor noise): one realisation, or a different one, of the same process.
    NoiseRealisation,
    /// The paper's quantity is not defined precisely enough (which interval, which event, which signal)
    /// for a unique measurement; ours is one reading of it.
    Definition,
}

impl Reason {
    /// The reason in words, as the table shows it.
    pub fn text(self) -> &'static str {
        match self {
            Reason::ReconstructedInput => "reconstructed input",
            Reason::NoiseRealisation => "noise realisation",
            Reason::Definition => "definition",
        }
    }
}

/// How our number compares with the paper's statement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "verdict", content = "reason", rename_all = "kebab-case")]
pub enum Agreement {
    /// Within the paper's stated precision (or satisfying its statement).
    Agrees,
    /// Outside it, for the reason given.
    Explained(Reason),
    /// Outside it, and nothing we know explains the difference.
    Unexplained,
    /// The paper's number was used to infer an unknown input: agreement by construction.
    Fitted,
    /// The row is a comparison of ours: the paper states no number to agree with.
    NoClaim,
    /// Our number could not be measured.
    NotMeasured,
}

impl Agreement {
    /// The cell of the Agreement column: `✓`, `≈ reconstructed input`, `✗`, `fit`, `—`.
    pub fn text(self) -> String {
        match self {
            Agreement::Agrees => "✓".into(),
            Agreement::Explained(r) => format!("≈ {}", r.text()),
            Agreement::Unexplained => "✗".into(),
            Agreement::Fitted => "fit".into(),
            Agreement::NoClaim => "—".into(),
            Agreement::NotMeasured => "✗ not measured".into(),
        }
    }
}

/// The verdict for our value `ours` against the interval `agree` ([lo, hi], in our unit). A difference
/// put down to the noise realisation is accepted as explained only if some realisation we ran reaches
/// the interval: with a `spread` over several seeds whose [min, max] misses it, the verdict is ✗.
pub fn verdict(
    ours: Option<f64>,
    agree: Option<[f64; 2]>,
    reason: Option<Reason>,
    fitted: bool,
    spread: Option<&Spread>,
) -> Agreement {
    let Some(x) = ours.filter(|x| !x.is_nan()) else {
        return match (agree, ours) {
            (None, Some(_)) => Agreement::NoClaim,
            _ => Agreement::NotMeasured,
        };
    };
    let Some([lo, hi]) = agree else {
        return Agreement::NoClaim;
    };
    if fitted {
        Agreement::Fitted
    } else if (lo..=hi).contains(&x) {
        Agreement::Agrees
    } else if let (Some(Reason::NoiseRealisation), Some(sp)) = (reason, spread) {
        if sp.n > 1 && sp.max >= lo && sp.min <= hi {
            Agreement::Explained(Reason::NoiseRealisation)
        } else {
            Agreement::Unexplained
        }
    } else if let Some(r) = reason {
        Agreement::Explained(r)
    } else {
        Agreement::Unexplained
    }
}

/// Mean, extremes and standard deviation of one number measured on several variants (noise seeds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// How many.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
    /// Sample standard deviation (n - 1 in the denominator; 0 for one value).
    pub sd: f64,
}

impl Spread {
    /// The spread of `values` (None if empty).
    pub fn of(values: &[f64]) -> Option<Spread> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
        Some(Spread {
            n,
            mean,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            sd: if n > 1 {
                (ss / (n - 1) as f64).sqrt()
            } else {
                0.0
            },
        })
    }
}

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
    /// The verdict ([`Agreement::text`]).
    pub agreement: String,
    /// How it is measured, or why it differs.
    pub note: String,
    /// The scenario variant(s) measured (empty for the base scenario).
    pub variant: String,
}

impl ResultRow {
    /// The row of a measured claim under the heading `figure`.
    pub fn from_claim(figure: &str, c: &ClaimResult) -> ResultRow {
        let ours_text = match (c.ours, &c.error, &c.spread) {
            (Some(x), _, Some(s)) if s.n > 1 => format!(
                "{} (mean of {} seeds; {}–{}, sd {})",
                format_value(x, &c.unit),
                s.n,
                format_value(s.min, ""),
                format_value(s.max, ""),
                format_value(s.sd, "")
            ),
            (Some(x), _, _) => format_value(x, &c.unit),
            (None, Some(e), _) => format!("not measured ({e})"),
            (None, None, _) => "—".into(),
        };
        ResultRow {
            figure: figure.to_string(),
            quantity: c.quantity.clone(),
            paper: c.paper.clone(),
            ours: c.ours,
            ours_text,
            unit: c.unit.clone(),
            agreement: c.agreement.text(),
            note: c.note.clone(),
            variant: c.variant.clone(),
        }
    }
}

/// `v` to about 3 significant digits, followed by the unit: `0.0512 s`, `86.2 N m`, `1.23e-5 rad`.
/// NaN is `—` (no value); infinities are `∞` and `−∞`. A unit starting with `°` is written without the
/// space (`0.86°/s`).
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
    } else if unit.starts_with('°') {
        format!("{number}{unit}")
    } else {
        format!("{number} {unit}")
    }
}

/// How a run ended, for people: `completed`, `fell at 0.027 s (body "link2" reached the ground)`.
pub fn outcome_text(o: &Outcome) -> String {
    match o {
        Outcome::Completed => "completed".into(),
        Outcome::Fell { t, reason } => format!("fell at {} ({reason})", format_value(*t, "s")),
        Outcome::ControllerFailed { t, reason } => {
            format!(
                "the controller failed at {} ({reason})",
                format_value(*t, "s")
            )
        }
        Outcome::Diverged { t, reason, .. } => {
            format!(
                "the simulation diverged at {} ({reason})",
                format_value(*t, "s")
            )
        }
    }
}

/// A `[[metric]]`'s value and the user's bound: `0.0312 rad`, `0.0312 rad (bound [0, 0.05] rad: pass)`,
/// `not measured (...)`.
pub fn metric_text(m: &MetricResult) -> String {
    let value = match (m.value, &m.error) {
        (Some(x), _) => format_value(x, &m.unit),
        (None, Some(e)) => format!("not measured ({e})"),
        (None, None) => "—".into(),
    };
    match (m.bound, m.check) {
        (Some(b), Some(c)) => format!("{value} ({}: {})", bound_text(b, &m.unit), c.text()),
        _ => value,
    }
}

/// `bound [0, 0.05] rad`, `bound ≤ 0.05 rad`, `bound ≥ 2 s`: the user's numbers as `%g` writes them.
fn bound_text([lo, hi]: [f64; 2], unit: &str) -> String {
    let g = tiptoe_core::fmt::g;
    let with_unit = |x: String| {
        if unit.is_empty() {
            x
        } else if unit.starts_with('°') {
            format!("{x}{unit}")
        } else {
            format!("{x} {unit}")
        }
    };
    match (lo == f64::NEG_INFINITY, hi == f64::INFINITY) {
        (true, true) => "no bound".to_string(),
        (true, false) => format!("bound ≤ {}", with_unit(g(hi))),
        (false, true) => format!("bound ≥ {}", with_unit(g(lo))),
        (false, false) => format!("bound {}", with_unit(format!("[{}, {}]", g(lo), g(hi)))),
    }
}

/// The scenarios' own metrics (`[[metric]]`) as a markdown table, `None` if no scenario has any.
pub fn own_metrics_markdown(runs: &[SetRun]) -> Option<String> {
    let mut out = String::from(
        "Numbers of the scenarios' own (`[[metric]]`), not the paper's: each against the bound its \
         scenario gives, if any.\n\n\
         | Scenario | Metric | Variant | Value | Bound | Check | Measures |\n|---|---|---|---|---|---|---|\n",
    );
    let mut any = false;
    for run in runs {
        for m in &run.metrics {
            any = true;
            let value = match (m.value, &m.error) {
                (Some(x), _) => format_value(x, &m.unit),
                (None, Some(e)) => format!("not measured ({e})"),
                (None, None) => "—".into(),
            };
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} |",
                cell(&run.set.base.name),
                cell(&m.name),
                cell(&m.variant),
                cell(&value),
                m.bound
                    .map_or("—".into(), |b| cell(&bound_text(b, &m.unit))),
                m.check.map_or("—", |c| c.text()),
                cell(&m.description),
            );
        }
    }
    any.then_some(out)
}

/// A markdown document: `# title`, the intro, a table
/// `| Figure | Quantity | Variant | Paper | Ours | Agreement | Note |` with the rows grouped by figure
/// (figures in order of first appearance, the figure named on the first row of its group), then each
/// extra section as `## heading` and its body.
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
    out.push_str("| Figure | Quantity | Variant | Paper | Ours | Agreement | Note |\n");
    out.push_str("|---|---|---|---|---|---|---|\n");
    let mut figures: Vec<&str> = Vec::new();
    for row in rows {
        if !figures.contains(&row.figure.as_str()) {
            figures.push(&row.figure);
        }
    }
    for figure in figures {
        for (k, row) in rows.iter().filter(|r| r.figure == figure).enumerate() {
            // Writing to a String cannot fail.
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} |",
                if k == 0 { cell(figure) } else { String::new() },
                cell(&row.quantity),
                cell(&row.variant),
                cell(&row.paper),
                cell(&row.ours_text),
                cell(&row.agreement),
                cell(&row.note),
            );
        }
    }
    for (heading, body) in extra_sections {
        let _ = write!(out, "\n## {heading}\n\n{}\n", body.trim_end());
    }
    out
}

/// What the Agreement column means, for the top of RESULTS.md.
pub const AGREEMENT_LEGEND: &str = "Agreement: ✓ ours is within the paper's stated precision (or satisfies its \
statement); ≈ it is not, for the reason given: *reconstructed input* (the paper does not give the command's \
size or times, ours is a reconstruction or an inference), *noise realisation* (a different draw of the same \
random process), *definition* (the paper's quantity admits more than one measurement; ours is one reading); \
✗ it is not, and we cannot explain why; fit: the paper's number was used to infer an unknown command size, so \
it agrees by construction (the other rows of that figure are the test); —: a comparison of ours, with no \
number of the paper's to agree with.";

/// RESULTS.md for the runs of `reproduce`: provenance, the table, the inferred command sizes, the runs
/// and the figures.
pub fn reproduction_markdown(runs: &[SetRun], provenance: &Provenance) -> String {
    let mut rows = Vec::new();
    let mut inferred = String::new();
    let mut figures = String::new();
    let mut runs_md = String::from(
        "| Scenario | Variant | Outcome | Steps | Rejected | Function evaluations | Wall time |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for run in runs {
        let set = &run.set;
        let title = set
            .base
            .title
            .clone()
            .unwrap_or_else(|| set.base.name.clone());
        rows.extend(run.claims.iter().map(|c| ResultRow::from_claim(&title, c)));
        for i in &set.base.inferred {
            let _ = writeln!(
                inferred,
                "| {} | {} | {} | {} | {} |",
                cell(&set.base.name),
                cell(&i.quantity),
                cell(&i.value),
                cell(&i.fitted_to),
                cell(&i.note)
            );
        }
        for v in &run.variants {
            let r = &v.result;
            let _ = writeln!(
                runs_md,
                "| {} | {} | {} | {} | {} | {} | {:.0} ms |",
                set.base.name,
                cell(&v.label),
                cell(&outcome_text(&r.outcome)),
                r.stats.steps,
                r.stats.rejected,
                r.stats.evaluations,
                v.wall_seconds * 1e3
            );
        }
        for p in &set.base.plot {
            let _ = write!(
                figures,
                "### {}\n\n![{}]({}/{}.png)\n\n",
                if p.title.is_empty() { &title } else { &p.title },
                p.name,
                set.base.name,
                p.name
            );
        }
    }
    let intro = format!(
        "Generated by {}.\n\nEach number the paper states beside ours, measured on our runs of the scenarios \
         in `scenarios/` (regenerate with `cargo run --release -p tiptoe-cli -- reproduce --out docs/results`). \
         Each row's note says how ours is measured. Where the paper gives a command's shape but not its size, \
         the size is inferred from one of the figure's stated numbers (marked fit) and the figure's other numbers \
         test that choice; the inferred values are listed below the table.\n\n{AGREEMENT_LEGEND}",
        provenance.line()
    );
    let mut sections = Vec::new();
    if !inferred.is_empty() {
        sections.push((
            "The paper's unknown command sizes, inferred".to_string(),
            format!(
                "| Scenario | Unknown | Inferred value | Fitted to | How, and what it predicts |\n\
                 |---|---|---|---|---|\n{inferred}"
            ),
        ));
    }
    if let Some(own) = own_metrics_markdown(runs) {
        sections.push(("The scenarios' own metrics".to_string(), own));
    }
    sections.push(("Runs".to_string(), runs_md));
    sections.push(("Figures".to_string(), figures));
    results_markdown(
        "Reproduction of Featherstone (IJRR 2017)",
        &intro,
        &rows,
        &sections,
    )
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
        assert_eq!(format_value(50.1234, "ms"), "50.1 ms");
        assert_eq!(format_value(86.24, "N m"), "86.2 N m");
        assert_eq!(format_value(-0.0912, "rad"), "-0.0912 rad");
        assert_eq!(format_value(277.0, ""), "277");
        assert_eq!(format_value(1.234e-5, "rad"), "1.23e-5 rad");
        assert_eq!(format_value(0.0, "s"), "0 s");
        assert_eq!(format_value(f64::NAN, "s"), "—");
        assert_eq!(format_value(0.8612, "°/s"), "0.861°/s");
    }

    #[test]
    fn verdicts() {
        let r = Some(Reason::ReconstructedInput);
        let a = Some([0.085, 0.095]);
        assert_eq!(verdict(Some(0.09), a, None, false, None), Agreement::Agrees);
        assert_eq!(
            verdict(Some(0.095), a, None, false, None),
            Agreement::Agrees
        );
        assert_eq!(
            verdict(Some(0.08), a, None, false, None),
            Agreement::Unexplained
        );
        assert_eq!(
            verdict(Some(0.08), a, r, false, None),
            Agreement::Explained(Reason::ReconstructedInput)
        );
        assert_eq!(verdict(Some(0.09), a, r, true, None), Agreement::Fitted);
        assert_eq!(
            verdict(Some(0.09), None, None, false, None),
            Agreement::NoClaim
        );
        assert_eq!(verdict(None, a, None, false, None), Agreement::NotMeasured);
        assert_eq!(
            verdict(Some(f64::NAN), a, None, false, None),
            Agreement::NotMeasured
        );
        assert_eq!(
            verdict(
                Some(-3.0),
                Some([f64::NEG_INFINITY, 0.0]),
                None,
                false,
                None
            ),
            Agreement::Agrees
        );
        assert_eq!(
            Agreement::Explained(Reason::NoiseRealisation).text(),
            "≈ noise realisation"
        );
        // noise explains a difference only if one of the seeds reaches the paper's interval
        let n = Some(Reason::NoiseRealisation);
        let reach = Spread::of(&[0.080, 0.088, 0.093]).unwrap();
        let miss = Spread::of(&[0.070, 0.075, 0.080]).unwrap();
        assert_eq!(
            verdict(Some(0.087), a, n, false, Some(&reach)),
            Agreement::Agrees
        );
        assert_eq!(
            verdict(Some(0.082), a, n, false, Some(&reach)),
            Agreement::Explained(Reason::NoiseRealisation)
        );
        assert_eq!(
            verdict(Some(0.075), a, n, false, Some(&miss)),
            Agreement::Unexplained
        );
        assert_eq!(
            verdict(Some(0.075), a, n, false, None),
            Agreement::Explained(Reason::NoiseRealisation)
        );
    }

    #[test]
    fn spread_of_seeds() {
        let s = Spread::of(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!((s.n, s.mean, s.min, s.max, s.sd), (3, 2.0, 1.0, 3.0, 1.0));
        assert_eq!(Spread::of(&[4.0]).unwrap().sd, 0.0);
        assert!(Spread::of(&[]).is_none());
    }

    #[test]
    fn outcomes_are_written_for_people() {
        let o = Outcome::Fell {
            t: 0.0272096823040925,
            reason: "body \"link2\" reached the ground".into(),
        };
        assert_eq!(
            outcome_text(&o),
            "fell at 0.0272 s (body \"link2\" reached the ground)"
        );
        assert_eq!(outcome_text(&Outcome::Completed), "completed");
    }

    #[test]
    fn table_is_grouped_by_figure_and_escaped() {
        let row = |figure: &str, quantity: &str, variant: &str| ResultRow {
            figure: figure.into(),
            quantity: quantity.into(),
            paper: "≈ 50 ms".into(),
            ours: Some(51.2),
            ours_text: format_value(51.2, "ms"),
            unit: "ms".into(),
            agreement: "✓".into(),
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
            | Figure | Quantity | Variant | Paper | Ours | Agreement | Note |\n|---|---|---|---|---|---|---|\n\
            | Fig. 5 | ramp delay |  | ≈ 50 ms | 51.2 ms | ✓ | a \\| b |\n\
            |  | sine delay | fast | ≈ 50 ms | 51.2 ms | ✓ | a \\| b |\n\
            | Fig. 14 | step settle |  | ≈ 50 ms | 51.2 ms | ✓ | a \\| b |\n\
            \n## Notes\n\nText.\n";
        assert_eq!(md, expected);
    }
}
