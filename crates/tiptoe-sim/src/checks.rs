//! Checks of a scenario set that no single key can make, done before anything runs: names that become
//! file names, names that would collide on disk, and references (plot series, snapshots) to signals,
//! styles or variants that do not exist, and the `[[metric]]` tables' references and numbers.
//!
//! A run writes `trajectory-<slug>.csv`, `robot-<slug>.toml`, `scenario-<slug>.resolved.toml` per
//! variant, `<plot>.png`/`.svg` per plot and per film strip, and sits in the folder `<name>`: each
//! of these must be a safe single path component, and no two of them may be the same file.

use crate::scenario::{ScenarioError, ScenarioSet};
use std::collections::HashMap;

/// The longest name accepted for a file or folder made from a scenario's names (bytes).
pub const MAX_NAME_LEN: usize = 100;

/// Names that `tiptoe reproduce` writes beside the scenarios' folders.
pub const RESERVED_NAMES: &[&str] = &["RESULTS.md", crate::output::MARKER];

/// Checks that `name` is a safe single path component for an output file or folder: 1 to
/// [`MAX_NAME_LEN`] characters from `A-Z a-z 0-9 - _ .`, starting with a letter, a digit or `_`
/// (so not `.`, `..`, a hidden name, an absolute path or one with `/`), and not one of
/// [`RESERVED_NAMES`]. The error says why, in words.
pub fn check_file_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err(
            "is empty; it names the output folder or file, so it needs one letter at least".into(),
        );
    }
    if name.len() > MAX_NAME_LEN {
        return Err(format!(
            "is {} characters long; at most {MAX_NAME_LEN} are allowed",
            name.len()
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')))
    {
        return Err(format!(
            "{name:?} has the character {c:?}: it becomes a file name, so only letters, digits, \
             `-`, `_` and `.` are allowed (no `/`, so it cannot point outside the output folder)"
        ));
    }
    if !name.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_') {
        return Err(format!(
            "{name:?} must start with a letter, a digit or `_` (a name such as `.`, `..` or `.x` \
             would be the output folder itself, its parent or a hidden file)"
        ));
    }
    if let Some(r) = RESERVED_NAMES.iter().find(|r| r.eq_ignore_ascii_case(name)) {
        return Err(format!(
            "{name:?} is the name of a file that tiptoe writes itself ({r}); choose another"
        ));
    }
    Ok(())
}

/// The slug of a variant label used in file names: lower-case ASCII letters and digits, every other
/// run of characters one `-` (`Tc x1.0` → `tc-x1-0`).
pub fn slug(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').to_string()
}

/// The line styles a plot series may ask for.
pub const STYLES: &[&str] = &["solid", "dashed", "dotted"];

/// Every check of this module on a loaded set; the first failure is an error naming the file, the
/// key(s) and, for a collision, both names.
pub fn check_set(set: &ScenarioSet) -> Result<(), ScenarioError> {
    let err = |key: String, reason: String| ScenarioError {
        file: set.file.display().to_string(),
        key: format!("{key}: "),
        reason,
    };
    let base = &set.base;
    check_file_name(&base.name).map_err(|r| err("name".into(), r))?;

    // variants: one file per variant, named by the slug of its label
    let labels: Vec<&str> = set.variants.iter().map(|v| v.label.as_str()).collect();
    if labels.len() > 1 {
        let mut seen: HashMap<String, (usize, &str)> = HashMap::new();
        for (k, l) in labels.iter().enumerate() {
            let s = slug(l);
            if s.is_empty() {
                return Err(err(
                    format!("variant[{k}].label"),
                    format!(
                        "{l:?} has no letter or digit, and the variant's files are named after them \
                         (trajectory-<label>.csv)"
                    ),
                ));
            }
            if let Some((j, other)) = seen.insert(s.clone(), (k, l)) {
                return Err(err(
                    format!("variant[{k}].label"),
                    format!(
                        "{l:?} and variant[{j}].label {other:?} would both write trajectory-{s}.csv: \
                         give them labels that differ in a letter or digit"
                    ),
                ));
            }
        }
    }

    // plots and film strips: one PNG and one SVG each, in one folder
    let mut files: HashMap<&str, String> = HashMap::new();
    let names = base
        .plot
        .iter()
        .enumerate()
        .map(|(k, p)| (format!("plot[{k}].name"), p.name.as_str()))
        .chain(
            base.snapshots
                .iter()
                .enumerate()
                .map(|(k, s)| (format!("snapshots[{k}].name"), s.name.as_str())),
        );
    for (key, name) in names {
        check_file_name(name).map_err(|r| err(key.clone(), r))?;
        if let Some(other) = files.insert(name, key.clone()) {
            return Err(err(
                key,
                format!("{name:?} is also the name of {other}: both would write {name}.png and {name}.svg"),
            ));
        }
    }

    // sizes on paper and formats, before anything is drawn: the figure each would be, on paper
    for (k, p) in base.plot.iter().enumerate() {
        let key = |field: &str| format!("plot[{k}] ({:?}).{field}", p.name);
        let panels = vec![crate::plot::Panel::new("", ""); p.panel.len()];
        crate::plot::Figure::new("", panels)
            .on_paper(&p.paper())
            .and_then(|_| crate::plot::Formats::parse(p.formats.as_deref()))
            .map_err(|e| paper_err(e, &key))
            .map_err(|(key, reason)| err(key, reason))?;
    }
    for (k, sp) in base.snapshots.iter().enumerate() {
        let key = |field: &str| format!("snapshots[{k}] ({:?}).{field}", sp.name);
        // the largest strip of this many frames
        let (width, height) = crate::filmstrip::largest_size(sp.times.len());
        let mut strip = crate::plot::Figure::new("", vec![crate::plot::Panel::new("", "")]);
        (strip.width, strip.height) = (width, height);
        strip
            .on_paper(&sp.paper())
            .and_then(|_| crate::plot::Formats::parse(sp.formats.as_deref()))
            .map_err(|e| paper_err(e, &key))
            .map_err(|(key, reason)| err(key, reason))?;
    }

    // animations: NAME.gif and NAME.html each (no other output has those extensions), and NAME.svg if
    // asked, which a plot or film strip of that name may also write
    let mut anims: HashMap<&str, usize> = HashMap::new();
    for (k, a) in base.animation.iter().enumerate() {
        let key = format!("animation[{k}].name");
        check_file_name(&a.name).map_err(|r| err(key.clone(), r))?;
        if crate::runner::animation_formats(a).contains(&"svg") {
            if let Some(other) = files.get(a.name.as_str()) {
                return Err(err(
                    key,
                    format!(
                        "{:?} is also the name of {other}: an animation written as SVG needs a name of its own ({0}.svg)",
                        a.name
                    ),
                ));
            }
        }
        if let Some(j) = anims.insert(a.name.as_str(), k) {
            return Err(err(
                key,
                format!(
                    "{:?} is also the name of animation[{j}]: both would write {0}.gif and {0}.html",
                    a.name
                ),
            ));
        }
    }

    // references: every series' signal, highlight, style and variant, and every strip's variant
    // the columns the first variant's plant and law write (a law that cannot be built is reported by
    // the run itself, with its own cause)
    let columns = set
        .variants
        .first()
        .and_then(|v| crate::sim::scenario_columns(v).ok())
        .unwrap_or_default();
    let has_column = |c: &str| columns.is_empty() || columns.iter().any(|x| x == c);
    let label_list = || {
        labels
            .iter()
            .map(|l| format!("{l:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let known_variant = |v: &str| labels.contains(&v);
    for (i, p) in base.plot.iter().enumerate() {
        for (j, panel) in p.panel.iter().enumerate() {
            for (k, s) in panel.series.iter().enumerate() {
                let key = format!("plot[{i}] ({:?}).panel[{j}].series[{k}]", p.name);
                if !has_column(&s.signal) {
                    return Err(err(
                        format!("{key}.signal"),
                        format!(
                            "the trajectory has no signal {:?}; it has {}",
                            s.signal,
                            columns.join(", ")
                        ),
                    ));
                }
                if let Some(h) = &s.highlight {
                    if !has_column(h) {
                        return Err(err(
                            format!("{key}.highlight"),
                            format!(
                                "the trajectory has no signal {h:?}; it has {}",
                                columns.join(", ")
                            ),
                        ));
                    }
                }
                if let Some(st) = &s.style {
                    if !STYLES.contains(&st.as_str()) {
                        return Err(err(
                            format!("{key}.style"),
                            format!("unknown style {st:?}; the styles are {}", STYLES.join(", ")),
                        ));
                    }
                }
                if let Some(v) = &s.variant {
                    if !(v == "all" || v == "first" || known_variant(v)) {
                        return Err(err(
                            format!("{key}.variant"),
                            format!(
                                "no variant is labelled {v:?}; use \"all\", \"first\" or one of {}",
                                label_list()
                            ),
                        ));
                    }
                }
            }
        }
    }
    for (k, sp) in base.snapshots.iter().enumerate() {
        if let Some(v) = &sp.variant {
            if !known_variant(v) {
                return Err(err(
                    format!("snapshots[{k}].variant"),
                    format!(
                        "no variant is labelled {v:?}; the labels are {}",
                        label_list()
                    ),
                ));
            }
        }
        if let Some(t) = sp.times.iter().find(|t| !t.is_finite()) {
            return Err(err(
                format!("snapshots[{k}].times"),
                format!("must be finite times (s), got {t}"),
            ));
        }
    }
    check_user_metrics(set, &columns, &labels).map_err(|(key, reason)| err(key, reason))
}

/// A figure's size or formats error as (key, reason), the key under the figure's (`key(field)`).
fn paper_err(e: crate::plot::PlotError, key: &dyn Fn(&str) -> String) -> (String, String) {
    match e {
        crate::plot::PlotError::Paper { key: field, reason } => (key(field), reason),
        other => (key("panel"), other.to_string()),
    }
}

/// The `[[metric]]` tables: unique non-empty names, known variants and columns, a window in order, a
/// usable scale and a bound that is an interval. An error is (key, reason).
fn check_user_metrics(
    set: &ScenarioSet,
    columns: &[String],
    labels: &[&str],
) -> Result<(), (String, String)> {
    let mut names: HashMap<&str, usize> = HashMap::new();
    for (k, m) in set.base.metric.iter().enumerate() {
        let key = format!("metric[{k}] ({:?})", m.name);
        if m.name.trim().is_empty() {
            return Err((
                format!("metric[{k}].name"),
                "is empty; it names the value in metrics.json".into(),
            ));
        }
        if let Some(j) = names.insert(m.name.as_str(), k) {
            return Err((
                format!("{key}.name"),
                format!(
                    "{:?} is also the name of metric[{j}]: give each its own",
                    m.name
                ),
            ));
        }
        for v in &m.variants {
            if !labels.contains(&v.as_str()) {
                return Err((
                    format!("{key}.variants"),
                    format!("no variant is labelled {v:?}; the labels are {labels:?}"),
                ));
            }
        }
        for c in m.metric.columns() {
            if !columns.is_empty() && !columns.iter().any(|x| x == c) {
                return Err((
                    format!("{key}.metric"),
                    format!(
                        "the trajectory has no signal {c:?}; it has {}",
                        columns.join(", ")
                    ),
                ));
            }
        }
        if let Some((from, to)) = m.metric.window() {
            let to_ok = to.is_none_or(|to| to.is_finite() && to >= from);
            if !from.is_finite() || !to_ok {
                return Err((
                    format!("{key}.metric"),
                    format!(
                        "the window must be finite times (s) in order, got from {from} to {}",
                        to.map_or("the end of the run".to_string(), |t| t.to_string())
                    ),
                ));
            }
        }
        if m.scale.is_some_and(|x| !x.is_finite() || x == 0.0) {
            return Err((format!("{key}.scale"), "must be finite and non-zero".into()));
        }
        if let Some([lo, hi]) = m.bound {
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err((
                    format!("{key}.bound"),
                    format!("[{lo}, {hi}] is not an interval (need low <= high)"),
                ));
            }
        }
    }
    Ok(())
}

/// Checks that no two scenario sets of one `tiptoe reproduce` write into the same folder.
pub fn check_distinct_names(sets: &[ScenarioSet]) -> Result<(), ScenarioError> {
    let mut seen: HashMap<String, &ScenarioSet> = HashMap::new();
    for s in sets {
        // folders on case-insensitive file systems collide by case too
        if let Some(other) = seen.insert(s.base.name.to_ascii_lowercase(), s) {
            return Err(ScenarioError {
                file: s.file.display().to_string(),
                key: "name: ".into(),
                reason: format!(
                    "{:?} is also the name of {} ({:?}): both would write the folder {}",
                    s.base.name,
                    other.file.display(),
                    other.base.name,
                    s.base.name
                ),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names() {
        for ok in ["fig05-tracking", "fig05", "a.b", "_x", "A1"] {
            assert!(check_file_name(ok).is_ok(), "{ok}");
        }
        for (bad, needle) in [
            ("", "empty"),
            (".", "start with"),
            ("..", "start with"),
            ("../../x", "'/'"),
            ("/some/dir", "'/'"),
            ("a b", "' '"),
            (".hidden", "start with"),
            ("RESULTS.md", "tiptoe writes itself"),
            ("results.MD", "tiptoe writes itself"),
            ("a\u{0}b", "'\\0'"),
        ] {
            let e = check_file_name(bad).unwrap_err();
            assert!(e.contains(needle), "{bad:?}: {e}");
        }
        assert!(check_file_name(&"x".repeat(MAX_NAME_LEN + 1)).is_err());
    }

    #[test]
    fn slugs() {
        assert_eq!(slug("Tc x1.0"), "tc-x1-0");
        assert_eq!(slug("Tc x1-0"), "tc-x1-0");
        assert_eq!(slug("  r = 0.53 "), "r-0-53");
        assert_eq!(slug("!!!"), "");
    }
}
