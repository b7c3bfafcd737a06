//! Figures sized on paper: a width and height in inches at a resolution in dpi give the PNG its pixels
//! (rounded to the nearest) and a `pHYs` chunk, the SVG its size in inches; text, lines and margins
//! scale with the resolution, so a 300-dpi figure is the 100-dpi one, sharper; bad sizes are errors
//! that name the key, before any file is written; a figure not sized on paper is as before.

use std::path::{Path, PathBuf};
use tiptoe_sim::plot::{
    legend_placements, render, render_to, Color, Figure, LineStyle, Panel, PaperSize, PlotError,
    Series,
};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tiptoe-plot-size-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Two panels with a title, captions, a dashed and a highlighted curve and legends (no black
/// curve, so that black pixels are text, axes and boxes).
fn figure() -> Figure {
    let t: Vec<f64> = (0..=400).map(|i| f64::from(i) * 0.01).collect();
    let y: Vec<f64> = t.iter().map(|t| (2.0 * t).sin()).collect();
    let c: Vec<f64> = t.iter().map(|&t| if t < 1.0 { 0.0 } else { 0.8 }).collect();
    let tau: Vec<f64> = t.iter().map(|t| (3.0 * t).cos().clamp(-0.7, 0.7)).collect();
    let sat = tau.iter().map(|v| v.abs() >= 0.7).collect();
    Figure::new(
        "Response to a step in y2",
        vec![
            Panel::new("time (s)", "angle (rad)")
                .with_title("(a)")
                .with_series(Series::new("y2c", t.clone(), c).with_style(LineStyle::Dashed))
                .with_series(Series::new("y2", t.clone(), y)),
            Panel::new("time (s)", "torque (N m)")
                .with_title("(b)")
                .with_series(
                    Series::new("τ2", t, tau)
                        .with_color(Color::Rgb(44, 160, 44))
                        .with_highlight(sat),
                ),
        ],
    )
}

fn paper(width_in: Option<f64>, height_in: Option<f64>, dpi: Option<f64>) -> PaperSize {
    PaperSize {
        width_in,
        height_in,
        dpi,
    }
}

/// The chunks of a PNG file: (type, data), each CRC checked.
fn chunks(bytes: &[u8]) -> Vec<([u8; 4], Vec<u8>)> {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let crc = |b: &[u8]| {
        let mut c = 0xFFFF_FFFFu32;
        for &x in b {
            c ^= u32::from(x);
            for _ in 0..8 {
                c = if c & 1 == 1 {
                    (c >> 1) ^ 0xEDB8_8320
                } else {
                    c >> 1
                };
            }
        }
        !c
    };
    let mut out = Vec::new();
    let mut i = 8;
    while i < bytes.len() {
        let n = u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
        let kind: [u8; 4] = bytes[i + 4..i + 8].try_into().unwrap();
        let stored = u32::from_be_bytes(bytes[i + 8 + n..i + 12 + n].try_into().unwrap());
        assert_eq!(crc(&bytes[i + 4..i + 8 + n]), stored, "CRC of {kind:?}");
        out.push((kind, bytes[i + 8..i + 8 + n].to_vec()));
        i += 12 + n;
    }
    out
}

/// A decoded PNG: width, height, RGB bytes and its resolution (pixels per metre, unit), if recorded.
struct Image {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
    per_metre: Option<(u32, u32, png::Unit)>,
}

fn decode(path: &Path) -> Image {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut rgb = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut rgb).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let per_metre = reader.info().pixel_dims.map(|d| (d.xppu, d.yppu, d.unit));
    Image {
        w: info.width as usize,
        h: info.height as usize,
        rgb,
        per_metre,
    }
}

impl Image {
    /// Black or nearly (text, axes, boxes; no curve of the figure is).
    fn dark(&self, x: usize, y: usize) -> bool {
        let i = (y * self.w + x) * 3;
        self.rgb[i..i + 3].iter().all(|&v| v < 100)
    }

    /// Bounding box (left, top, right, bottom, inclusive) of the dark pixels in rows `rows`.
    fn ink(&self, rows: std::ops::Range<usize>) -> [usize; 4] {
        let mut b = [usize::MAX, usize::MAX, 0, 0];
        for y in rows {
            for x in 0..self.w {
                if self.dark(x, y) {
                    b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
                }
            }
        }
        b
    }

    /// Grey levels averaged over `k` × `k` blocks (the image seen at 1/k of its resolution).
    fn shrunk(&self, k: usize) -> Vec<f64> {
        let (w, h) = (self.w / k, self.h / k);
        let mut out = vec![0.0; w * h];
        for y in 0..h * k {
            for x in 0..w * k {
                let i = (y * self.w + x) * 3;
                let grey = self.rgb[i..i + 3]
                    .iter()
                    .map(|&v| f64::from(v))
                    .sum::<f64>()
                    / 3.0;
                out[(y / k) * w + x / k] += grey / (k * k) as f64;
            }
        }
        out
    }

    fn grey(&self) -> Vec<f64> {
        self.shrunk(1)
    }
}

/// Mean absolute difference of two grey images of one size.
fn mean_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>() / a.len() as f64
}

#[test]
fn a_figure_on_paper_has_its_pixels_and_records_its_resolution() {
    let dir = scratch("pixels");
    let fig = figure()
        .on_paper(&paper(Some(7.0), Some(4.5), Some(300.0)))
        .unwrap();
    // 7 in × 300 dpi and 4.5 in × 300 dpi
    assert_eq!((fig.width, fig.height), (2100, 1350));
    let (png, svg) = (dir.join("f.png"), dir.join("f.svg"));
    render(&fig, &png, &svg).unwrap();
    let img = decode(&png);
    assert_eq!((img.w, img.h), (2100, 1350));
    // 300 / 0.0254 = 11811.02 pixels per metre, the unit the metre
    assert_eq!(img.per_metre, Some((11811, 11811, png::Unit::Meter)));
    // the chunk by hand: right after IHDR (before the image data, as the PNG specification
    // requires), nine bytes, its CRC right
    let c = chunks(&std::fs::read(&png).unwrap());
    let kinds: Vec<&[u8; 4]> = c.iter().map(|(k, _)| k).collect();
    assert_eq!(kinds[..2], [b"IHDR", b"pHYs"]);
    assert_eq!(kinds.iter().filter(|k| **k == b"pHYs").count(), 1);
    let mut data = 11811u32.to_be_bytes().to_vec();
    data.extend(11811u32.to_be_bytes());
    data.push(1);
    assert_eq!(c[1].1, data);
    // the SVG in inches, its viewBox in the PNG's pixels
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with(r#"<svg width="7in" height="4.5in" viewBox="0 0 2100 1350""#),
        "{}",
        &text[..100]
    );

    // rounded to the nearest pixel; the SVG's inches are those pixels' (1/10000 in)
    for (w_in, dpi, px, svg_w) in [
        (3.4, 300.0, 1020, "3.4in"),
        (7.001, 150.0, 1050, "7in"),
        (3.3317, 300.0, 1000, "3.3333in"),
        (2.0, 72.0, 144, "2in"),
    ] {
        let f = figure()
            .on_paper(&paper(Some(w_in), None, Some(dpi)))
            .unwrap();
        assert_eq!(f.width, px, "{w_in} in at {dpi} dpi");
        // the height by default: 0.34 in + 2.6 in per panel
        assert_eq!(f.height, ((0.34 + 2.0 * 2.6) * dpi).round() as u32);
        let svg = tiptoe_sim::plot::render_svg_string(&f).unwrap();
        assert!(
            svg.starts_with(&format!("<svg width=\"{svg_w}\"")),
            "{}",
            &svg[..60]
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_figure_not_on_paper_is_as_before() {
    let dir = scratch("default");
    let fig = figure().on_paper(&PaperSize::default()).unwrap();
    assert_eq!(fig, figure());
    assert_eq!((fig.width, fig.height, fig.dpi), (900, 34 + 2 * 260, None));
    let (png, svg) = (dir.join("f.png"), dir.join("f.svg"));
    render(&fig, &png, &svg).unwrap();
    let c = chunks(&std::fs::read(&png).unwrap());
    assert!(c.iter().all(|(k, _)| k != b"pHYs"));
    assert_eq!(decode(&png).per_metre, None);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with(r#"<svg width="900" height="554" viewBox="0 0 900 554""#));
    // 100 dpi asked for is the same drawing, with its resolution recorded
    let at100 = figure().on_paper(&paper(None, None, Some(100.0))).unwrap();
    render(&at100, &dir.join("g.png"), &dir.join("g.svg")).unwrap();
    let (a, b) = (decode(&png), decode(&dir.join("g.png")));
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(b.per_metre, Some((3937, 3937, png::Unit::Meter)));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn text_and_lines_keep_their_size_on_paper() {
    let dir = scratch("scale");
    let at = |dpi: f64| {
        let fig = figure().on_paper(&paper(None, None, Some(dpi))).unwrap();
        let png = dir.join(format!("f{dpi}.png"));
        render_to(&fig, Some(&png), None).unwrap();
        (fig, decode(&png))
    };
    let (f100, i100) = at(100.0);
    let (f300, i300) = at(300.0);
    assert_eq!((i300.w, i300.h), (3 * i100.w, 3 * i100.h));

    // The title's ink, in the band above the first panel (34 pixels at 100 dpi): three times as
    // tall and as wide in pixels (207 × 16 pixels at 100 dpi, 626 × 50 at 300). Each edge of the
    // box is found to within a pixel at either resolution, so its height at 300 dpi is 3 × the
    // height at 100 dpi within 3 + 2 pixels; its width adds up the advances of 24 glyphs, each
    // placed on a whole pixel at each size, so it is held to 2 % (a quarter pixel per glyph at
    // 100 dpi, on glyphs about 9 pixels wide).
    let t100 = i100.ink(0..34);
    let t300 = i300.ink(0..3 * 34);
    let side = |b: [usize; 4]| (b[2] - b[0] + 1, b[3] - b[1] + 1);
    let ((w1, h1), (w3, h3)) = (side(t100), side(t300));
    assert!(h1 >= 10, "the title is {h1} pixels tall at 100 dpi");
    assert!(
        h3.abs_diff(3 * h1) <= 5,
        "title height {h3} at 300 dpi vs {h1} at 100"
    );
    let ratio = w3 as f64 / (3 * w1) as f64;
    assert!(
        (ratio - 1.0).abs() <= 0.02,
        "title width {w3} at 300 dpi vs {w1} at 100"
    );
    // and in the same place: centred (its left edge moves by half the width's difference), as far
    // from the top
    assert!(t300[0].abs_diff(3 * t100[0]) <= 3 + w3.abs_diff(3 * w1).div_ceil(2) + 2);
    assert!(t300[1].abs_diff(3 * t100[1]) <= 5);

    // The plot areas and legends sit where the 100-dpi figure has them, in three times the pixels
    // (each edge within 3 pixels: one pixel of rounding at 100 dpi, scaled).
    let (p100, p300) = (
        legend_placements(&f100).unwrap(),
        legend_placements(&f300).unwrap(),
    );
    for (a, b) in p100.iter().zip(&p300) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        assert_eq!(a.outside, b.outside);
        for k in 0..4 {
            assert!(
                (b.plot[k] - 3.0 * a.plot[k]).abs() <= 3.0,
                "plot edge {k}: {} vs 3 × {}",
                b.plot[k],
                a.plot[k]
            );
            assert!((b.legend[k] - 3.0 * a.legend[k]).abs() <= 3.0);
        }
    }

    // Seen at 100 dpi (3 × 3 blocks averaged), the 300-dpi figure is the 100-dpi one up to
    // anti-aliasing; a 2700-pixel figure drawn with the 100-dpi sizes (a poster of tiny text and
    // hairlines) is far from it (mean grey difference 2.3 against 10.0 of 255). The bound is a
    // third of the poster's difference.
    let mut poster = figure();
    (poster.width, poster.height) = (f300.width, f300.height);
    let png = dir.join("poster.png");
    render_to(&poster, Some(&png), None).unwrap();
    let poster = decode(&png);
    let (near, far) = (
        mean_difference(&i300.shrunk(3), &i100.grey()),
        mean_difference(&poster.shrunk(3), &i100.grey()),
    );
    assert!(
        near < far / 3.0,
        "300 dpi seen at 100: {near}; the poster: {far}"
    );

    // lines: the top of the first plot's box is 1 pixel thick at 100 dpi and 3 at 300, which
    // plotters rasterises as 4 rows (a line wider than one pixel is a polygon filled from
    // y - w/2 to y + w/2, both rows included). Counted: the dark pixels within 3 pixels of the edge
    // at 100 dpi, 9 at 300, a third of the way across, clear of the centred title and caption, of a
    // legend in a corner, and of the curves, which have a margin.
    let a = p100[0].as_ref().unwrap();
    let (x, edge) = (
        (a.plot[0] + 0.3 * (a.plot[2] - a.plot[0])) as usize,
        a.plot[1] as usize,
    );
    let thickness = |img: &Image, k: usize| {
        (k * edge - 3 * k..=k * edge + 3 * k)
            .filter(|&y| img.dark(k * x, y))
            .count()
    };
    assert_eq!(thickness(&i100, 1), 1);
    assert_eq!(thickness(&i300, 3), 3 + 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_sizes_name_their_key() {
    let cases: [(PaperSize, &str, &str); 9] = [
        (paper(None, None, Some(0.0)), "dpi", "at least 50"),
        (paper(None, None, Some(-300.0)), "dpi", "at least 50"),
        (paper(None, None, Some(f64::NAN)), "dpi", "NaN"),
        (paper(None, None, Some(f64::INFINITY)), "dpi", "inf"),
        (paper(Some(0.0), None, None), "width_in", "positive"),
        (paper(Some(f64::NAN), None, None), "width_in", "positive"),
        (paper(Some(1.0), None, None), "width_in", "at least 2 in"),
        (paper(None, Some(1.5), None), "height_in", "for 2 panel(s)"),
        (
            paper(Some(60.0), None, Some(300.0)),
            "width_in",
            "18000 pixels",
        ),
    ];
    for (p, key, needle) in cases {
        match figure().on_paper(&p) {
            Err(e @ PlotError::Paper { key: k, .. }) => {
                assert_eq!(k, key, "{p:?}: {e}");
                let text = e.to_string();
                assert!(
                    text.contains(&format!("`{key}`")) && text.contains(needle),
                    "{p:?}: {text}"
                );
            }
            other => panic!("{p:?}: {other:?}"),
        }
    }
    // a resolution that makes the default 9 in too many pixels blames the resolution
    let e = figure()
        .on_paper(&paper(None, None, Some(2000.0)))
        .unwrap_err();
    assert!(matches!(e, PlotError::Paper { key: "dpi", .. }), "{e}");
    // a figure given a bad resolution directly is refused before any file is touched
    let dir = scratch("bad");
    let mut fig = figure();
    fig.dpi = Some(0.0);
    let (png, svg) = (dir.join("f.png"), dir.join("f.svg"));
    assert!(matches!(
        render(&fig, &png, &svg),
        Err(PlotError::Paper { key: "dpi", .. })
    ));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A short run of the flywheel with the given `[[plot]]` and `[[snapshots]]` tables.
fn scenario(dir: &Path, tables: &str) -> PathBuf {
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/flywheel.toml");
    let file = dir.join("sized.toml");
    std::fs::write(
        &file,
        format!(
            r#"name = "sized"
model = {model:?}
[time]
start = -0.5
end = 1.0
[controller]
poles = "-1/Tc,-20,-20,-20"
zeros = "-20,-20"
[[command]]
coordinate = "y2"
segments = [{{ type = "step", at = 0.2, to = 0.5 }}]
{tables}
"#
        ),
    )
    .unwrap();
    file
}

const PANEL: &str = r#"[[plot.panel]]
y_label = "angle (rad)"
series = [{ signal = "y2c", style = "dashed" }, { signal = "q2" }]
"#;

#[test]
fn a_scenario_sizes_its_plots_and_strips_on_paper() {
    use tiptoe_sim::runner::{run_set, write_results};
    use tiptoe_sim::scenario::ScenarioSet;
    let dir = scratch("scenario");
    let tables = format!(
        r#"[[plot]]
name = "column"
title = "one column"
width_in = 3.4
height_in = 2.5
dpi = 300
formats = ["svg"]
{PANEL}
[[plot]]
name = "sharp"
dpi = 200
{PANEL}
[[plot]]
name = "plain"
{PANEL}
[[snapshots]]
name = "strip"
times = [0.0, 0.5]
dpi = 200
formats = ["png"]
"#
    );
    let set = ScenarioSet::load(scenario(&dir, &tables)).unwrap();
    let run = run_set(&set, false).unwrap();
    let out = write_results(&run, &dir.join("out")).unwrap();
    let exists = |f: &str| out.join(f).exists();
    // formats: the one-column figure as SVG only, the strip as PNG only
    assert!(exists("column.svg") && !exists("column.png"));
    assert!(exists("strip.png") && !exists("strip.svg"));
    assert!(
        exists("sharp.png") && exists("sharp.svg") && exists("plain.png") && exists("plain.svg")
    );
    let svg = std::fs::read_to_string(out.join("column.svg")).unwrap();
    assert!(svg.starts_with(r#"<svg width="3.4in" height="2.5in" viewBox="0 0 1020 750""#));
    // 9 in at 200 dpi, recorded as 7874 pixels per metre
    let sharp = decode(&out.join("sharp.png"));
    assert_eq!((sharp.w, sharp.h), (1800, 2 * 294));
    assert_eq!(sharp.per_metre, Some((7874, 7874, png::Unit::Meter)));
    assert!(std::fs::read_to_string(out.join("sharp.svg"))
        .unwrap()
        .starts_with(r#"<svg width="9in" height="2.94in""#));
    let plain = decode(&out.join("plain.png"));
    assert_eq!((plain.w, plain.h, plain.per_metre), (900, 294, None));
    // the strip: twice its pixels at 100 dpi (each side rounded), its resolution recorded
    let strip = decode(&out.join("strip.png"));
    let base = tiptoe_sim::runner::snapshot_figures(&run).unwrap();
    let base = &base.iter().find(|p| p.name == "strip").unwrap().figure;
    assert_eq!(
        (strip.w, strip.h),
        (base.width as usize, base.height as usize)
    );
    assert_eq!(base.dpi, Some(200.0));
    assert!(strip.w >= 1800, "{}", strip.w);
    assert_eq!(strip.per_metre, Some((7874, 7874, png::Unit::Meter)));
    // the resolved scenario keeps the keys, so the figures are redrawn alike from it
    let resolved = std::fs::read_to_string(out.join("scenario.resolved.toml")).unwrap();
    for key in [
        "width_in = 3.4",
        "height_in = 2.5",
        "dpi = 300.0",
        "formats = [\"svg\"]",
    ] {
        assert!(resolved.contains(key), "the resolved scenario lacks {key}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_sizes_in_a_scenario_are_errors_naming_the_plot_and_key() {
    use tiptoe_sim::scenario::ScenarioSet;
    let dir = scratch("scenario-bad");
    let plot = |keys: &str| format!("[[plot]]\nname = \"p\"\n{keys}\n{PANEL}");
    let strip = |keys: &str| format!("[[snapshots]]\nname = \"s\"\ntimes = [0.0]\n{keys}\n");
    let cases = [
        (plot("dpi = 0"), "plot[0] (\"p\").dpi", "at least 50"),
        (plot("dpi = -300"), "plot[0] (\"p\").dpi", "got -300"),
        (plot("dpi = nan"), "plot[0] (\"p\").dpi", "NaN"),
        (
            plot("width_in = 200.0"),
            "plot[0] (\"p\").width_in",
            "20000 pixels",
        ),
        (
            plot("width_in = 10.0\ndpi = 2400"),
            "plot[0] (\"p\").width_in",
            "24000 pixels",
        ),
        (plot("dpi = 2400"), "plot[0] (\"p\").dpi", "21600 pixels"),
        (
            plot("height_in = 0.5"),
            "plot[0] (\"p\").height_in",
            "for 1 panel(s)",
        ),
        (
            plot("width_in = -7"),
            "plot[0] (\"p\").width_in",
            "positive",
        ),
        (
            plot("formats = [\"pdf\"]"),
            "plot[0] (\"p\").formats",
            "rsvg-convert",
        ),
        (plot("formats = []"), "plot[0] (\"p\").formats", "is empty"),
        (strip("dpi = 0"), "snapshots[0] (\"s\").dpi", "at least 50"),
        (strip("dpi = 2000"), "snapshots[0] (\"s\").dpi", "pixels"),
        (
            strip("formats = [\"gif\"]"),
            "snapshots[0] (\"s\").formats",
            "unknown format",
        ),
        (
            plot("width_mm = 170"),
            "unknown field `width_mm`",
            "width_in",
        ),
    ];
    for (tables, key, needle) in cases {
        let file = scenario(&dir, &tables);
        let e = ScenarioSet::load(&file).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(needle), "{tables}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
