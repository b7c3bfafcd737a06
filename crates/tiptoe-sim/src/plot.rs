//! Figures in the style of the paper's: a declarative [`Figure`] of vertically stacked
//! [`Panel`]s sharing the time axis, each with labelled curves and a legend, rendered to PNG and
//! SVG by [`render`].
//!
//! The paper's figures give times in s and angles in rad, label every curve, highlight the
//! saturated portions of a torque curve in pink (Fig 11) and stack panels (a)-(e) over one time
//! axis (Fig 14). A [`Series`] carries an optional per-point `highlight` mask for the pink
//! portions; a [`Panel`] an optional title such as `"(a)"`.
//!
//! ```no_run
//! use tiptoe_sim::plot::{render, Figure, Panel, Series};
//! let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
//! let q: Vec<f64> = t.iter().map(|t| t.sin()).collect();
//! let fig = Figure::new(
//!     "Tracking",
//!     vec![Panel::new("time (s)", "angle (rad)").with_series(Series::new("q1", t, q))],
//! );
//! render(&fig, "fig.png".as_ref(), "fig.svg".as_ref())?;
//! # Ok::<(), tiptoe_sim::plot::PlotError>(())
//! ```
//!
//! # Fonts
//!
//! Text is drawn by plotters' `ab_glyph` backend with DejaVu Sans, taken as bytes from the
//! [`dejavu`](https://crates.io/crates/dejavu) crate (crate code MIT/Apache-2.0; the font under
//! the Bitstream Vera / DejaVu licence, which allows use, embedding and redistribution). It is
//! registered once under the family name `"sans-serif"`; no system font is looked up and nothing
//! is downloaded at run time. SVG output names the family `sans-serif` and leaves the text as
//! text, so a viewer uses its own sans-serif face.
//!
//! # Size on paper
//!
//! The pixel sizes of this module (fonts, lines, margins) are given at [`BASE_DPI`] = 100 pixels
//! per inch: the default figure is 900 pixels wide, 9 in at 100 dpi, its lines 2 pixels (1.44 pt)
//! wide, its fonts sized as plotters sizes them, from ascent to descent: 14 pixels for tick labels
//! and legends, 15 for axis descriptions, 16 for captions and 20 for the title, which with DejaVu
//! Sans's em of 1/1.164 of that are 8.7, 9.3, 9.9 and 12.4 pt. A figure sized with
//! [`Figure::on_paper`] (width and height in inches, and a resolution in dpi) is drawn with every
//! one of them multiplied by `dpi / BASE_DPI`, so that it has the same look on paper at any
//! resolution: at 300 dpi the text is three times as many pixels tall and keeps its size in points.
//! Such a figure's PNG records its resolution (a `pHYs` chunk, in pixels per metre) and its SVG its
//! size in inches (`width="7in"`, with the `viewBox` in pixels); a figure not sized on paper is
//! written exactly as before, without either.
//!
//! # Robustness
//!
//! NaN and infinite values break a curve; empty series, constant data and degenerate ranges are
//! drawn without panicking. Points outside the panel's range are clipped, segment by segment.
//! Inconsistent input (x and y of different lengths, a mask of the wrong length, an unusable
//! figure size) is reported as a [`PlotError`] before any file is touched.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::{
    BitMapBackend, ChartBuilder, Circle, DashedLineSeries, DrawingArea, DrawingBackend,
    IntoDrawingArea, LineSeries, PathElement, RGBColor, Rectangle, SVGBackend, ShapeStyle, Text,
};
use plotters::style::{Color as _, FontStyle, TRANSPARENT, WHITE};
use serde::{Deserialize, Serialize};

use crate::output;

/// Family name under which the embedded font is registered (plotters' default family).
const FONT_FAMILY: &str = "sans-serif";
/// Largest accepted figure side in pixels (the PNG buffer is width × height × 3 bytes).
const MAX_SIDE: u32 = 16_384;
/// Smallest figure width, and smallest height per panel, that leaves room for axes and text.
const MIN_WIDTH: u32 = 200;
/// See [`MIN_WIDTH`].
const MIN_PANEL_HEIGHT: u32 = 90;
/// Space for the figure title.
const TITLE_HEIGHT: u32 = 34;
/// Fraction of the data's extent added above and below an automatic y range.
const Y_MARGIN: f64 = 0.06;

/// The resolution at which the pixel sizes of this module are given (pixels per inch): a figure at
/// `dpi` draws each of them `dpi / BASE_DPI` times as large.
pub const BASE_DPI: f64 = 100.0;
/// The least resolution a figure may have on paper (pixels per inch): at 50 dpi its tick labels are
/// 7 pixels tall and its lines one pixel wide.
pub const MIN_DPI: f64 = 50.0;

/// Sizes of the text, in pixels at [`BASE_DPI`].
const TITLE_FONT: u32 = 20;
const CAPTION_FONT: u32 = 16;
const TICK_FONT: u32 = 14;
const AXIS_FONT: u32 = 15;
const LEGEND_FONT: u32 = 14;

/// Most tick labels on the horizontal and the vertical axis of a panel.
const X_TICKS: usize = 10;
/// See [`X_TICKS`].
const Y_TICKS: usize = 6;

/// Line widths, in pixels at [`BASE_DPI`].
const LINE_WIDTH: u32 = 2;
const HIGHLIGHT_WIDTH: u32 = 9;

/// The pink of the paper's Fig 11 highlights.
const HIGHLIGHT_PINK: RGBColor = RGBColor(255, 170, 205);

/// Default curve colours, taken in order: blue, red, green, black, purple, orange, cyan, brown.
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(0, 0, 0),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
];

/// A figure: a title above vertically stacked panels that share the time axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// Title above the panels; empty for none.
    pub title: String,
    /// Panels from top to bottom.
    pub panels: Vec<Panel>,
    /// Width in pixels (PNG) or user units (SVG's `viewBox`).
    pub width: u32,
    /// Height in pixels, shared equally by the panels after the title.
    pub height: u32,
    /// Resolution on paper (pixels per inch), if the figure is sized on paper ([`Figure::on_paper`]):
    /// its text, lines and margins are drawn `dpi / BASE_DPI` times their size at [`BASE_DPI`], its
    /// PNG records the resolution and its SVG its size in inches. `None`: drawn at [`BASE_DPI`],
    /// with no physical size in the files.
    #[serde(default)]
    pub dpi: Option<f64>,
}

impl Figure {
    /// A figure 900 pixels wide with 260 pixels per panel (9 in by 0.34 in + 2.6 in per panel at
    /// [`BASE_DPI`]).
    pub fn new(title: impl Into<String>, panels: Vec<Panel>) -> Self {
        let rows = u32::try_from(panels.len().max(1)).unwrap_or(1).min(60);
        Self {
            title: title.into(),
            panels,
            width: 900,
            height: TITLE_HEIGHT + 260 * rows,
            dpi: None,
        }
    }

    /// The figure sized on paper: `paper`'s width and height (each by default the figure's own
    /// pixels at [`BASE_DPI`]) at its resolution (default [`BASE_DPI`]), in pixels rounded to the
    /// nearest. Nothing asked for (all `None`): the figure unchanged. An error names the key of
    /// [`PaperSize`] at fault: a resolution that is not a number of at least [`MIN_DPI`], a side
    /// that is not a positive number, too small for the axes (2 in across, 0.9 in of height per
    /// panel) or more than `MAX_SIDE` = 16384 pixels.
    pub fn on_paper(self, paper: &PaperSize) -> Result<Self, PlotError> {
        if *paper == PaperSize::default() {
            return Ok(self);
        }
        let bad = |key: &'static str, reason: String| PlotError::Paper { key, reason };
        let dpi = paper.dpi.unwrap_or(BASE_DPI);
        if !(dpi.is_finite() && dpi >= MIN_DPI) {
            return Err(bad(
                "dpi",
                format!("must be a resolution of at least {MIN_DPI} pixels per inch, got {dpi}"),
            ));
        }
        let rows = self.panels.len().max(1) as f64;
        let sides = [
            (
                "width_in",
                paper.width_in,
                self.width,
                f64::from(MIN_WIDTH) / BASE_DPI,
                "across (room for the axes and their labels)".to_string(),
            ),
            (
                "height_in",
                paper.height_in,
                self.height,
                rows * f64::from(MIN_PANEL_HEIGHT) / BASE_DPI,
                format!("for {rows} panel(s), 0.9 in each"),
            ),
        ];
        let mut px = [0u32; 2];
        for (k, (key, given, own, least, why)) in sides.into_iter().enumerate() {
            let inches = given.unwrap_or(f64::from(own) / BASE_DPI);
            if !(inches.is_finite() && inches > 0.0) {
                return Err(bad(
                    key,
                    format!("must be a positive length in inches, got {inches}"),
                ));
            }
            if inches < least - 1e-9 {
                return Err(bad(
                    key,
                    format!("{inches} in is too small: at least {least} in {why}"),
                ));
            }
            let pixels = (inches * dpi).round();
            if pixels > f64::from(MAX_SIDE) {
                let key = if given.is_some() { key } else { "dpi" };
                return Err(bad(
                    key,
                    format!(
                        "{inches} in at {dpi} dpi is {pixels} pixels; at most {MAX_SIDE} are allowed"
                    ),
                ));
            }
            px[k] = pixels as u32;
        }
        Ok(Self {
            width: px[0],
            height: px[1],
            dpi: Some(dpi),
            ..self
        })
    }
}

/// A figure's size on paper, as a scenario's `[[plot]]` asks for it: each key optional (see
/// [`Figure::on_paper`]). A two-column paper's text is about 7 in wide, one column about 3.4 in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PaperSize {
    /// Width (in); default the figure's pixels at [`BASE_DPI`] (9 in for [`Figure::new`]).
    pub width_in: Option<f64>,
    /// Height of the whole figure, title included (in); default the figure's pixels at
    /// [`BASE_DPI`] (0.34 in + 2.6 in per panel for [`Figure::new`]).
    pub height_in: Option<f64>,
    /// Resolution (pixels per inch); default [`BASE_DPI`].
    pub dpi: Option<f64>,
}

/// Which files a figure is written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formats {
    /// `NAME.png`.
    pub png: bool,
    /// `NAME.svg`.
    pub svg: bool,
}

impl Default for Formats {
    /// Both.
    fn default() -> Self {
        Self {
            png: true,
            svg: true,
        }
    }
}

impl Formats {
    /// The names a `formats` list may hold.
    pub const NAMES: [&'static str; 2] = ["png", "svg"];

    /// The formats of a list such as `["png", "svg"]` (`None`: both). An error (the key
    /// `formats`) for an unknown name or an empty list.
    pub fn parse(list: Option<&[String]>) -> Result<Self, PlotError> {
        let Some(list) = list else {
            return Ok(Self::default());
        };
        let bad = |reason: String| PlotError::Paper {
            key: "formats",
            reason,
        };
        if let Some(f) = list.iter().find(|f| !Self::NAMES.contains(&f.as_str())) {
            return Err(bad(format!(
                "unknown format {f:?}: use \"png\" and/or \"svg\" (no PDF: convert the SVG, e.g. \
                 `rsvg-convert -f pdf -o NAME.pdf NAME.svg`)"
            )));
        }
        if list.is_empty() {
            return Err(bad(
                "is empty, so the figure would not be written: give \"png\", \"svg\" or both"
                    .into(),
            ));
        }
        Ok(Self {
            png: list.iter().any(|f| f == "png"),
            svg: list.iter().any(|f| f == "svg"),
        })
    }
}

/// One panel: axes, labelled curves and a legend.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Panel {
    /// Caption above the panel, e.g. `"(a)"`.
    pub title: Option<String>,
    /// Description of the horizontal axis, e.g. `"time (s)"`. Drawn under the lowest of a run of
    /// panels sharing the same axis.
    pub x_label: String,
    /// Description of the vertical axis, e.g. `"angle (rad)"`.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Horizontal range; `None` takes the extent of the data of all panels without one, so that
    /// stacked panels share the time axis.
    pub x_range: Option<(f64, f64)>,
    /// Vertical range; `None` takes the extent of the visible data plus a small margin.
    pub y_range: Option<(f64, f64)>,
    /// Text placed at points of the data (time stamps under the frames of a film strip).
    #[serde(default)]
    pub notes: Vec<Note>,
    /// A drawing to scale instead of a graph (see [`ScaleBar`]).
    #[serde(default)]
    pub drawing: Option<ScaleBar>,
}

/// Text at a point of a panel's data: centred on `x`, its top at `y` (data units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Note {
    /// Horizontal position of the text's centre (data units).
    pub x: f64,
    /// Vertical position of the text's top (data units).
    pub y: f64,
    /// The text.
    pub text: String,
}

/// A panel drawn as a picture to scale, as a film strip of the robot: no ticks, grid or box (ticks in
/// metres across a row of frames would read as travel); one data unit as long across as up (the
/// ranges are widened to make it so); and this bar, `length` data units long from (`x`, `y`), with
/// `label` to its right. A drawing panel has no caption: the figure's title names it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScaleBar {
    /// Left end of the bar (data units).
    pub x: f64,
    /// Height of the bar (data units).
    pub y: f64,
    /// Length (data units, e.g. m).
    pub length: f64,
    /// What the length is, e.g. `"0.5 m"`.
    pub label: String,
}

impl Panel {
    /// An empty panel with automatic ranges.
    pub fn new(x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            title: None,
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            x_range: None,
            y_range: None,
            notes: Vec::new(),
            drawing: None,
        }
    }

    /// Adds a note (text centred on `x`, its top at `y`).
    pub fn with_note(mut self, x: f64, y: f64, text: impl Into<String>) -> Self {
        self.notes.push(Note {
            x,
            y,
            text: text.into(),
        });
        self
    }

    /// Makes the panel a drawing to scale with this scale bar (see [`ScaleBar`]).
    pub fn as_drawing(mut self, bar: ScaleBar) -> Self {
        self.drawing = Some(bar);
        self
    }

    /// Sets the caption, e.g. `"(a)"`.
    pub fn with_title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }

    /// Adds a curve.
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Fixes the horizontal range.
    pub fn with_x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fixes the vertical range.
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
}

/// How a curve is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LineStyle {
    /// A continuous line.
    #[default]
    Solid,
    /// Dashes, as for commands and filtered signals.
    Dashed,
    /// Dots.
    Dotted,
}

/// A curve's colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Color {
    /// Entry of the default palette (blue, red, green, black, purple, orange, cyan, brown),
    /// taken modulo its length.
    Index(usize),
    /// Red, green and blue components.
    Rgb(u8, u8, u8),
}

/// A labelled curve y(x).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Legend text; empty for no legend entry.
    pub label: String,
    /// Abscissae, usually time in s.
    pub x: Vec<f64>,
    /// Ordinates, one per abscissa. A NaN (or infinite) value breaks the line.
    pub y: Vec<f64>,
    /// Stroke pattern.
    pub style: LineStyle,
    /// Colour; `None` takes the palette entry of the series' position in its panel.
    pub color: Option<Color>,
    /// Per-point flags, one per point: the stretches between consecutive flagged points are drawn
    /// over a thick pink line, as the saturated torque in the paper's Fig 11.
    pub highlight: Option<Vec<bool>>,
    /// Whether each point also gets a dot (for curves through a few measured points).
    #[serde(default)]
    pub markers: bool,
}

impl Series {
    /// A solid curve in the default colour.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            style: LineStyle::Solid,
            color: None,
            highlight: None,
            markers: false,
        }
    }

    /// Marks each point with a dot.
    pub fn with_markers(mut self) -> Self {
        self.markers = true;
        self
    }

    /// Sets the stroke pattern.
    pub fn with_style(mut self, style: LineStyle) -> Self {
        self.style = style;
        self
    }

    /// Sets the colour.
    pub fn with_color(mut self, color: Color) -> Self {
        self.color = Some(color);
        self
    }

    /// Highlights the points whose flag is set (one flag per point).
    pub fn with_highlight(mut self, highlight: Vec<bool>) -> Self {
        self.highlight = Some(highlight);
        self
    }
}

/// Why a figure could not be rendered.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The figure is too small for its panels, or too large to allocate.
    #[error(
        "figure size {width}x{height} does not fit {panels} panel(s): need width {MIN_WIDTH}..={MAX_SIDE} and at least {MIN_PANEL_HEIGHT} pixels of height per panel, at most {MAX_SIDE}"
    )]
    Size {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Number of panels.
        panels: usize,
    },
    /// A series' x and y have different lengths.
    #[error("panel {panel}, series `{series}`: x has {x_len} values but y has {y_len}")]
    Length {
        /// Panel index from the top, from 0.
        panel: usize,
        /// The series' label.
        series: String,
        /// Length of x.
        x_len: usize,
        /// Length of y.
        y_len: usize,
    },
    /// A series' highlight mask does not have one flag per point.
    #[error("panel {panel}, series `{series}`: highlight has {flags} flags for {points} points")]
    Highlight {
        /// Panel index from the top, from 0.
        panel: usize,
        /// The series' label.
        series: String,
        /// Length of the mask.
        flags: usize,
        /// Number of points.
        points: usize,
    },
    /// A size on paper or a list of formats that cannot be drawn; `key` is the [`PaperSize`] field
    /// (`width_in`, `height_in`, `dpi`) or `formats`.
    #[error("`{key}`: {reason}")]
    Paper {
        /// The key at fault.
        key: &'static str,
        /// Why, with the value.
        reason: String,
    },
    /// The embedded font could not be loaded.
    #[error("the embedded DejaVu Sans font could not be registered")]
    Font,
    /// Drawing failed inside plotters.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// Writing an output file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file being written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Registers the embedded font with plotters under the family `"sans-serif"`, once per process.
pub fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Renders `fig` to a PNG file and an SVG file, each written whole or not at all (to a temporary
/// name in the same directory, then renamed into place).
pub fn render(fig: &Figure, png: &Path, svg: &Path) -> Result<(), PlotError> {
    render_to(fig, Some(png), Some(svg))
}

/// Renders `fig` to the files given (a PNG, an SVG, or both), each written whole or not at all;
/// the figure is checked before either is touched.
pub fn render_to(fig: &Figure, png: Option<&Path>, svg: Option<&Path>) -> Result<(), PlotError> {
    let layout = Layout::new(fig)?;
    let text = svg.map(|_| svg_string_with(fig, &layout)).transpose()?;
    if let Some(png) = png {
        png_with(fig, &layout, png)?;
    }
    if let (Some(svg), Some(text)) = (svg, text) {
        output::write_atomic(svg, text.as_bytes()).map_err(|source| PlotError::Io {
            path: svg.to_path_buf(),
            source,
        })?;
    }
    Ok(())
}

/// Renders `fig` to a PNG file, written whole or not at all.
pub fn render_png(fig: &Figure, png: &Path) -> Result<(), PlotError> {
    let layout = Layout::new(fig)?;
    png_with(fig, &layout, png)
}

/// Renders `fig` as SVG text.
pub fn render_svg_string(fig: &Figure) -> Result<String, PlotError> {
    let layout = Layout::new(fig)?;
    svg_string_with(fig, &layout)
}

fn svg_string_with(fig: &Figure, layout: &Layout) -> Result<String, PlotError> {
    register_font()?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (fig.width, fig.height)).into_drawing_area();
        draw_figure(&root, fig, layout)?;
        root.present().map_err(draw_err)?;
    }
    match fig.dpi {
        Some(dpi) => svg_in_inches(&text, fig.width, fig.height, dpi),
        None => Ok(text),
    }
}

/// A length of `pixels` at `dpi` in inches, as an SVG length: `7in`, `2.9467in` (to 1/10000 in,
/// a thirtieth of a pixel at 300 dpi).
fn inches(pixels: u32, dpi: f64) -> String {
    let s = format!("{:.4}", f64::from(pixels) / dpi);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s}in")
}

/// The SVG text with its outer width and height in inches; the `viewBox` stays in pixels, so the
/// drawing's coordinates are the PNG's.
fn svg_in_inches(text: &str, width: u32, height: u32, dpi: f64) -> Result<String, PlotError> {
    let pixels = format!("<svg width=\"{width}\" height=\"{height}\" ");
    if !text.starts_with(&pixels) {
        return Err(PlotError::Draw(format!(
            "the SVG does not start with {pixels:?}, so its size cannot be given in inches"
        )));
    }
    let physical = format!(
        "<svg width=\"{}\" height=\"{}\" ",
        inches(width, dpi),
        inches(height, dpi)
    );
    Ok(format!("{physical}{}", &text[pixels.len()..]))
}

/// CRC-32 of PNG chunks (ISO 3309, polynomial 0xEDB88320, reflected), over `bytes`.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// The PNG `png` with a `pHYs` chunk (the resolution: `dpi / 0.0254` pixels per metre, rounded,
/// the same across and up, unit 1 = the metre) after its `IHDR` chunk, where the PNG specification
/// puts it (before the image data).
fn png_with_resolution(png: &[u8], dpi: f64) -> Result<Vec<u8>, PlotError> {
    // signature (8 bytes), then IHDR: length 13, type, 13 bytes of data, CRC
    const IHDR_END: usize = 8 + 4 + 4 + 13 + 4;
    if png.len() < IHDR_END || &png[12..16] != b"IHDR" {
        return Err(PlotError::Draw(
            "the encoded PNG does not start with its IHDR chunk".into(),
        ));
    }
    let per_metre = (dpi / 0.0254).round() as u32;
    let mut chunk = Vec::with_capacity(21);
    chunk.extend_from_slice(&9u32.to_be_bytes());
    chunk.extend_from_slice(b"pHYs");
    chunk.extend_from_slice(&per_metre.to_be_bytes());
    chunk.extend_from_slice(&per_metre.to_be_bytes());
    chunk.push(1);
    let crc = crc32(&chunk[4..]);
    chunk.extend_from_slice(&crc.to_be_bytes());
    let mut out = Vec::with_capacity(png.len() + chunk.len());
    out.extend_from_slice(&png[..IHDR_END]);
    out.extend_from_slice(&chunk);
    out.extend_from_slice(&png[IHDR_END..]);
    Ok(out)
}

fn png_with(fig: &Figure, layout: &Layout, png: &Path) -> Result<(), PlotError> {
    register_font()?;
    let io_err = |source| PlotError::Io {
        path: png.to_path_buf(),
        source,
    };
    // The encoder picks the format from the extension, so the temporary name ends in `.png`.
    let tmp = output::temp_sibling(png, ".png").map_err(io_err)?;
    let drawn = {
        let backend = crate::marks::MarkBackend(BitMapBackend::new(&tmp, (fig.width, fig.height)));
        let root = backend.into_drawing_area();
        draw_figure(&root, fig, layout).and_then(|()| root.present().map_err(draw_err))
    };
    // a figure on paper records its resolution: the encoded file again, with a pHYs chunk
    let drawn = drawn.and_then(|()| match fig.dpi {
        None => Ok(()),
        Some(dpi) => {
            let bytes = std::fs::read(&tmp).map_err(io_err)?;
            let bytes = png_with_resolution(&bytes, dpi)?;
            std::fs::write(&tmp, bytes).map_err(io_err)
        }
    });
    match drawn {
        Ok(()) => output::persist(&tmp, png).map_err(io_err),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// The spacing of the ticks plotters puts on `range` when asked for at most `max_ticks` labels.
pub fn tick_step(range: (f64, f64), max_ticks: usize) -> f64 {
    use plotters::coord::ranged1d::Ranged as _;
    use plotters::coord::types::RangedCoordf64;
    let (lo, hi) = (range.0.min(range.1), range.0.max(range.1));
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return 1.0;
    }
    let points = RangedCoordf64::from(lo..hi).key_points(max_ticks.max(2));
    match points.as_slice() {
        [a, b, ..] if b > a => b - a,
        _ => hi - lo,
    }
}

/// Decimals needed to write multiples of `step` exactly: 0 for 1, 2 or 5; 1 for 0.5; 2 for 0.25.
fn decimals(step: f64) -> usize {
    let step = step.abs();
    if !(step.is_finite() && step > 0.0) {
        return 0;
    }
    (0..=9)
        .find(|&d| {
            let x = step * 10f64.powi(d as i32);
            (x - x.round()).abs() <= 1e-6 * x.max(1.0)
        })
        .unwrap_or(9)
}

/// A tick label for `v` on an axis whose ticks are `step` apart: as many decimals as the step needs and
/// no more (`1`, `1.5`, `0.25`, never `1.0` on an axis of whole numbers), and never `-0`.
pub fn tick_label(v: f64, step: f64) -> String {
    let d = decimals(step);
    // a tick within rounding of zero is zero, whatever its sign
    let v = if v.abs() < 1e-9 * step.abs() { 0.0 } else { v };
    let s = format!("{v:.d$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// The factor from this module's pixel sizes (at [`BASE_DPI`]) to a figure's pixels:
/// `dpi / BASE_DPI`, 1 for a figure not sized on paper.
#[derive(Debug, Clone, Copy)]
struct Scale(f64);

impl Scale {
    fn of(fig: &Figure) -> Self {
        Scale(fig.dpi.map_or(1.0, |dpi| dpi / BASE_DPI))
    }

    /// `base` pixels at [`BASE_DPI`] in the figure's pixels, rounded, and at least 1 if `base` is.
    fn px(self, base: u32) -> u32 {
        if base == 0 {
            0
        } else {
            ((f64::from(base) * self.0).round() as u32).max(1)
        }
    }

    /// `base` pixels at [`BASE_DPI`] in the figure's pixels, unrounded.
    fn len(self, base: f64) -> f64 {
        base * self.0
    }

    /// A font of `base` pixels at [`BASE_DPI`], in the figure's pixels.
    fn font(self, base: u32) -> (&'static str, f64) {
        (FONT_FAMILY, f64::from(base) * self.0)
    }
}

/// The validated figure: its scale, each panel's ranges and whether it shows its x description.
struct Layout {
    s: Scale,
    panels: Vec<PanelLayout>,
}

struct PanelLayout {
    x: (f64, f64),
    y: (f64, f64),
    show_x_label: bool,
}

impl Layout {
    fn new(fig: &Figure) -> Result<Self, PlotError> {
        let n = fig.panels.len();
        let rows = u32::try_from(n.max(1)).unwrap_or(u32::MAX);
        if let Some(dpi) = fig.dpi {
            if !(dpi.is_finite() && dpi >= MIN_DPI) {
                return Err(PlotError::Paper {
                    key: "dpi",
                    reason: format!(
                        "must be a resolution of at least {MIN_DPI} pixels per inch, got {dpi}"
                    ),
                });
            }
        }
        let s = Scale::of(fig);
        // the least sizes are at BASE_DPI, so in the figure's pixels they scale with it
        let needed = s.px(MIN_PANEL_HEIGHT).saturating_mul(rows);
        if fig.width < s.px(MIN_WIDTH)
            || fig.width > MAX_SIDE
            || fig.height > MAX_SIDE
            || fig.height < needed
        {
            return Err(PlotError::Size {
                width: fig.width,
                height: fig.height,
                panels: n,
            });
        }
        for (p, panel) in fig.panels.iter().enumerate() {
            for s in &panel.series {
                if s.x.len() != s.y.len() {
                    return Err(PlotError::Length {
                        panel: p,
                        series: s.label.clone(),
                        x_len: s.x.len(),
                        y_len: s.y.len(),
                    });
                }
                if let Some(h) = &s.highlight {
                    if h.len() != s.x.len() {
                        return Err(PlotError::Highlight {
                            panel: p,
                            series: s.label.clone(),
                            flags: h.len(),
                            points: s.x.len(),
                        });
                    }
                }
            }
        }

        // The shared time axis: the extent of x over the panels without a range of their own.
        let shared_x = extent(
            fig.panels
                .iter()
                .filter(|p| usable(p.x_range).is_none())
                .flat_map(|p| p.series.iter())
                .flat_map(|s| finite_points(s).map(|(x, _)| x)),
        );
        let panels: Vec<PanelLayout> = fig
            .panels
            .iter()
            .map(|p| {
                let x = usable(p.x_range)
                    .or(shared_x)
                    .map_or((0.0, 1.0), |(lo, hi)| widen(lo, hi, 0.0));
                let y = usable(p.y_range).map_or_else(
                    || {
                        let visible = p.series.iter().flat_map(|s| {
                            finite_points(s)
                                .filter(move |&(px, _)| px >= x.0 && px <= x.1)
                                .map(|(_, y)| y)
                        });
                        extent(visible).map_or((0.0, 1.0), |(lo, hi)| widen(lo, hi, Y_MARGIN))
                    },
                    |(lo, hi)| widen(lo, hi, 0.0),
                );
                PanelLayout {
                    x,
                    y,
                    show_x_label: true,
                }
            })
            .collect();
        let mut layout = Layout { s, panels };
        // Only the lowest of a run of panels sharing one axis carries its description.
        for i in 0..n.saturating_sub(1) {
            let same = fig.panels[i].x_label == fig.panels[i + 1].x_label
                && layout.panels[i].x == layout.panels[i + 1].x;
            layout.panels[i].show_x_label = !same;
        }
        Ok(layout)
    }
}

/// A range given by the caller, if it is usable (finite), ordered low to high.
fn usable(range: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let (a, b) = range?;
    (a.is_finite() && b.is_finite()).then(|| (a.min(b), a.max(b)))
}

/// The finite points of a series.
fn finite_points(s: &Series) -> impl Iterator<Item = (f64, f64)> + '_ {
    s.x.iter()
        .zip(&s.y)
        .map(|(&x, &y)| (x, y))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
}

/// Smallest and largest of the values, if any.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Pads `[lo, hi]` by `margin` of its width and makes it a usable axis range: finite, and wide
/// enough that tick computation is well conditioned (constant data gets ±10 % of its value, or
/// ±1 about zero).
fn widen(lo: f64, hi: f64, margin: f64) -> (f64, f64) {
    let scale = lo.abs().max(hi.abs());
    let min_width = (scale * 1e-9).max(1e-12);
    let (lo, hi) = if hi - lo < min_width {
        let mid = 0.5 * (lo + hi);
        let half = if scale > 1e-12 { 0.1 * scale } else { 1.0 };
        (mid - half, mid + half)
    } else {
        let pad = margin * (hi - lo);
        (lo - pad, hi + pad)
    };
    if lo.is_finite() && hi.is_finite() && lo < hi {
        (lo, hi)
    } else {
        (-1.0, 1.0)
    }
}

fn rgb(color: Option<Color>, index: usize) -> RGBColor {
    match color {
        Some(Color::Rgb(r, g, b)) => RGBColor(r, g, b),
        Some(Color::Index(i)) => PALETTE[i % PALETTE.len()],
        None => PALETTE[index % PALETTE.len()],
    }
}

/// Clips the segment from `a` to `b` to the box (Liang–Barsky); returns the visible part.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    for (p, q) in [
        (-dx, a.0 - x.0),
        (dx, x.1 - a.0),
        (-dy, a.1 - y.0),
        (dy, y.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// Splits the points selected by `keep` into polylines clipped to the box: a non-finite or
/// unselected point, or a stretch outside the box, ends one polyline and starts the next. A lone
/// visible point gives a one-point polyline.
fn polylines(
    s: &Series,
    keep: impl Fn(usize) -> bool,
    x: (f64, f64),
    y: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: (f64, f64)| p.0 >= x.0 && p.0 <= x.1 && p.1 >= y.0 && p.1 <= y.1;
    let mut lines = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for (i, (&px, &py)) in s.x.iter().zip(&s.y).enumerate() {
        let p = (px, py);
        if !(px.is_finite() && py.is_finite() && keep(i)) {
            prev = None;
            if !current.is_empty() {
                lines.push(std::mem::take(&mut current));
            }
            continue;
        }
        match prev {
            None => {
                if inside(p) {
                    current.push(p);
                }
            }
            Some(a) => match clip_segment(a, p, x, y) {
                Some((c0, c1)) => {
                    if current.last() != Some(&c0) {
                        if !current.is_empty() {
                            lines.push(std::mem::take(&mut current));
                        }
                        current.push(c0);
                    }
                    current.push(c1);
                }
                None => {
                    if !current.is_empty() {
                        lines.push(std::mem::take(&mut current));
                    }
                }
            },
        }
        prev = Some(p);
    }
    if !current.is_empty() {
        lines.push(current);
    }
    // A line of zero length (constant data at one abscissa) is shown as a point.
    for line in &mut lines {
        if line.iter().all(|p| *p == line[0]) {
            line.truncate(1);
        }
    }
    lines
}

/// A drawing backend that draws nothing: the layout pass measures the figure on it (plot areas, text
/// sizes) before anything is drawn.
struct Measure(u32, u32);

impl DrawingBackend for Measure {
    type ErrorType = std::convert::Infallible;
    fn get_size(&self) -> (u32, u32) {
        (self.0, self.1)
    }
    fn ensure_prepared(
        &mut self,
    ) -> Result<(), plotters_backend::DrawingErrorKind<Self::ErrorType>> {
        Ok(())
    }
    fn present(&mut self) -> Result<(), plotters_backend::DrawingErrorKind<Self::ErrorType>> {
        Ok(())
    }
    fn draw_pixel(
        &mut self,
        _: plotters_backend::BackendCoord,
        _: plotters_backend::BackendColor,
    ) -> Result<(), plotters_backend::DrawingErrorKind<Self::ErrorType>> {
        Ok(())
    }
}

/// Where a panel's legend went, in pixels of the figure (x right, y down).
#[derive(Debug, Clone, PartialEq)]
pub struct LegendPlacement {
    /// The legend's box: left, top, right, bottom.
    pub legend: [f64; 4],
    /// The plot area: left, top, right, bottom (the pixel centres of its edges).
    pub plot: [f64; 4],
    /// The plot area's x range (data units), left to right.
    pub x: (f64, f64),
    /// Its y range, bottom to top.
    pub y: (f64, f64),
    /// Whether the legend sits outside the plot area, to its right.
    pub outside: bool,
}

impl LegendPlacement {
    /// The pixel of a data point (x right, y down).
    pub fn pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let [l, t, r, b] = self.plot;
        (
            l + (x - self.x.0) / (self.x.1 - self.x.0) * (r - l),
            b - (y - self.y.0) / (self.y.1 - self.y.0) * (b - t),
        )
    }
}

/// Legend geometry (pixels): inner padding, height of a row, length of the sample line, and the gap
/// between the sample and the text, and between the legend and the plot's edges.
const LEGEND_PAD: f64 = 6.0;
const LEGEND_ROW: f64 = 20.0;
const LEGEND_SAMPLE: f64 = 24.0;
const LEGEND_GAP: f64 = 8.0;

/// The labelled series of a panel, with their index in it (which picks their palette colour).
fn labelled(panel: &Panel) -> impl Iterator<Item = (usize, &Series)> {
    panel
        .series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.label.is_empty())
}

/// Width and height of a panel's legend (pixels), `None` if no series has a label.
fn legend_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    sc: Scale,
) -> Option<(f64, f64)> {
    use plotters::style::IntoTextStyle as _;
    let font = sc.font(LEGEND_FONT);
    let style = font.into_text_style(area);
    let (mut n, mut text_w) = (0usize, 0f64);
    for (_, s) in labelled(panel) {
        n += 1;
        let w = area
            .estimate_text_size(&s.label, &style)
            .map_or(s.label.chars().count() as f64 * 0.6 * font.1, |(w, _)| {
                f64::from(w)
            });
        text_w = text_w.max(w);
    }
    (n > 0).then_some((
        sc.len(2.0 * LEGEND_PAD + LEGEND_SAMPLE + LEGEND_GAP) + text_w,
        sc.len(2.0 * LEGEND_PAD + n as f64 * LEGEND_ROW),
    ))
}

/// How many pieces of the panel's drawing (segments of curves, highlights, markers, lone points) a
/// box (left, top, right, bottom; pixels) touches, with the plot mapped as `at` maps it.
fn drawing_under(panel: &Panel, at: &LegendPlacement, rect: [f64; 4], sc: Scale) -> usize {
    let mut hits = 0;
    let touches = |a: (f64, f64), b: (f64, f64), slack: f64| {
        let (pa, pb) = (at.pixel(a.0, a.1), at.pixel(b.0, b.1));
        clip_segment(
            pa,
            pb,
            (rect[0] - slack, rect[2] + slack),
            (rect[1] - slack, rect[3] + slack),
        )
        .is_some()
    };
    let line_slack = sc.len(f64::from(LINE_WIDTH) + 2.0);
    for s in &panel.series {
        for line in polylines(s, |_| true, at.x, at.y) {
            if line.len() == 1 {
                hits += usize::from(touches(line[0], line[0], line_slack + sc.len(1.0)));
            }
            hits += line
                .windows(2)
                .filter(|w| touches(w[0], w[1], line_slack))
                .count();
        }
        if let Some(mask) = &s.highlight {
            let flagged = |i: usize| mask.get(i).copied().unwrap_or(false);
            let slack = sc.len(f64::from(HIGHLIGHT_WIDTH) / 2.0 + 1.0);
            for line in polylines(s, flagged, at.x, at.y) {
                hits += line
                    .windows(2)
                    .filter(|w| touches(w[0], w[1], slack))
                    .count()
                    + usize::from(line.len() == 1 && touches(line[0], line[0], slack));
            }
        }
        if s.markers {
            let r = sc.len(f64::from(LINE_WIDTH) + 3.0);
            hits += finite_points(s).filter(|&p| touches(p, p, r)).count();
        }
    }
    hits
}

/// The panel areas of a figure: the root less the title, split evenly.
fn panel_areas<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    sc: Scale,
) -> Vec<DrawingArea<DB, Shift>> {
    let body = if fig.title.is_empty() {
        root.clone()
    } else {
        root.split_vertically(sc.px(TITLE_HEIGHT)).1
    };
    if fig.panels.is_empty() {
        return Vec::new();
    }
    body.split_evenly((fig.panels.len(), 1))
}

/// Where each panel's legend goes (`None`: no labelled series, or a drawing panel), and the width of
/// the column kept right of the plots for legends outside them (0 if all are inside).
///
/// The rule: a legend sits inside its plot in the first of the corners (upper right, upper left, lower
/// right, lower left), the middles of the top and bottom edges and of the right and left edges, where
/// it covers no piece of any curve, highlight or marker (with a few pixels' slack). If any panel of the
/// figure has no such place, every legend of the figure goes outside, into a column to the right of
/// the plots, so that stacked panels keep one width and their time axes stay aligned.
fn place_legends(
    fig: &Figure,
    layout: &Layout,
) -> Result<(Vec<Option<LegendPlacement>>, u32), PlotError> {
    register_font()?;
    let sc = layout.s;
    // per panel: the plot's mapping and the legend's size (pixels)
    type Measured = Vec<Option<(LegendPlacement, (f64, f64))>>;
    let measure = |right: u32| -> Result<Measured, PlotError> {
        let root = Measure(fig.width, fig.height).into_drawing_area();
        let areas = panel_areas(&root, fig, sc);
        let mut out = Vec::new();
        for ((panel, pl), area) in fig.panels.iter().zip(&layout.panels).zip(&areas) {
            let size = match (&panel.drawing, legend_size(area, panel, sc)) {
                (None, Some(size)) => size,
                _ => {
                    out.push(None);
                    continue;
                }
            };
            let chart = build_chart(area, panel, pl, right, sc)?;
            let (xr, yr) = chart.plotting_area().get_pixel_range();
            let plot = [
                f64::from(xr.start),
                f64::from(yr.start),
                f64::from(xr.end - 1),
                f64::from(yr.end - 1),
            ];
            let at = LegendPlacement {
                legend: [0.0; 4],
                plot,
                x: pl.x,
                y: pl.y,
                outside: false,
            };
            out.push(Some((at, size)));
        }
        Ok(out)
    };
    let inside = measure(0)?;
    let mut placements = Vec::new();
    let mut all_inside = true;
    for (panel, m) in fig.panels.iter().zip(&inside) {
        let Some((at, (w, h))) = m else {
            placements.push(None);
            continue;
        };
        let [l, t, r, b] = at.plot;
        let g = sc.len(LEGEND_GAP);
        let (xl, xr, xm) = (l + g, r - g - w, 0.5 * (l + r - w));
        let (yt, yb, ym) = (t + g, b - g - h, 0.5 * (t + b - h));
        let fits = w + 2.0 * g <= r - l && h + 2.0 * g <= b - t;
        let corners = [
            (xr, yt),
            (xl, yt),
            (xr, yb),
            (xl, yb),
            (xm, yt),
            (xm, yb),
            (xr, ym),
            (xl, ym),
        ];
        let free = corners
            .iter()
            .map(|&(x, y)| [x, y, x + w, y + h])
            .find(|&rect| fits && drawing_under(panel, at, rect, sc) == 0);
        match free {
            Some(rect) => placements.push(Some(LegendPlacement {
                legend: rect,
                ..at.clone()
            })),
            None => {
                all_inside = false;
                placements.push(None);
            }
        }
    }
    if all_inside {
        return Ok((placements, 0));
    }
    let widest = inside
        .iter()
        .flatten()
        .map(|(_, (w, _))| *w)
        .fold(0.0, f64::max);
    let column = (widest + sc.len(2.0 * LEGEND_GAP)).ceil() as u32;
    let outside = measure(column)?;
    let placements = outside
        .into_iter()
        .map(|m| {
            m.map(|(at, (w, h))| {
                let (x, y) = (at.plot[2] + sc.len(LEGEND_GAP), at.plot[1]);
                LegendPlacement {
                    legend: [x, y, x + w, y + h],
                    outside: true,
                    ..at
                }
            })
        })
        .collect();
    Ok((placements, column))
}

/// Where the legends of `fig` go when it is rendered: one entry per panel (`None` for a panel without
/// labelled series or a drawing panel), in pixels of the figure. See [`render`] for the rule.
pub fn legend_placements(fig: &Figure) -> Result<Vec<Option<LegendPlacement>>, PlotError> {
    let layout = Layout::new(fig)?;
    Ok(place_legends(fig, &layout)?.0)
}

/// Draws a panel's legend at its place: a white box with a grey border, a sample of each labelled
/// curve's line and its label.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    at: &LegendPlacement,
    sc: Scale,
) -> Result<(), PlotError> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    use plotters::style::IntoFont as _;
    let (bx, by) = area.get_base_pixel();
    let px = |x: f64, y: f64| ((x.round() as i32) - bx, (y.round() as i32) - by);
    let [l, t, r, b] = at.legend;
    area.draw(&Rectangle::new(
        [px(l, t), px(r, b)],
        WHITE.mix(0.88).filled(),
    ))
    .map_err(draw_err)?;
    area.draw(&Rectangle::new(
        [px(l, t), px(r, b)],
        ShapeStyle::from(RGBColor(150, 150, 150)).stroke_width(sc.px(1)),
    ))
    .map_err(draw_err)?;
    let text = sc
        .font(LEGEND_FONT)
        .into_font()
        .color(&RGBColor(0, 0, 0))
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (row, (index, s)) in labelled(panel).enumerate() {
        let y = t + sc.len(LEGEND_PAD + (row as f64 + 0.5) * LEGEND_ROW);
        let x = l + sc.len(LEGEND_PAD);
        let style = ShapeStyle::from(rgb(s.color, index)).stroke_width(sc.px(LINE_WIDTH));
        for (a, c) in legend_pieces(s.style) {
            area.draw(&PathElement::new(
                vec![
                    px(x + sc.len(f64::from(a)), y),
                    px(x + sc.len(f64::from(c)), y),
                ],
                style,
            ))
            .map_err(draw_err)?;
        }
        if s.markers {
            area.draw(&Circle::new(
                px(x + sc.len(0.5 * LEGEND_SAMPLE), y),
                sc.px(LINE_WIDTH + 2),
                style.color.filled(),
            ))
            .map_err(draw_err)?;
        }
        area.draw(&Text::new(
            s.label.clone(),
            px(x + sc.len(LEGEND_SAMPLE + LEGEND_GAP), y),
            text.clone(),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}

/// The three pieces of a legend sample line, in pixels at [`BASE_DPI`] from its left end.
fn legend_pieces(style: LineStyle) -> [(i32, i32); 3] {
    match style {
        LineStyle::Solid => [(0, 24); 3],
        LineStyle::Dashed => [(0, 6), (9, 15), (18, 24)],
        LineStyle::Dotted => [(0, 2), (11, 13), (22, 24)],
    }
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    layout: &Layout,
) -> Result<(), PlotError> {
    let (legends, column) = place_legends(fig, layout)?;
    let sc = layout.s;
    root.fill(&WHITE).map_err(draw_err)?;
    if !fig.title.is_empty() {
        let (top, _) = root.split_vertically(sc.px(TITLE_HEIGHT));
        titled(&top, &fig.title, TITLE_FONT, sc)?;
    }
    let areas = panel_areas(root, fig, sc);
    for (((panel, pl), area), legend) in fig
        .panels
        .iter()
        .zip(&layout.panels)
        .zip(&areas)
        .zip(&legends)
    {
        draw_panel(area, panel, pl, column, legend.as_ref(), sc)?;
    }
    Ok(())
}

/// Draws `text` centred at the top of `area` in a font of `font` pixels (at [`BASE_DPI`]) and
/// returns the area below it: plotters' `DrawingArea::titled`, with its padding above the text
/// (half the text's height, at most 5 pixels) scaled with the figure. A text wider than the area
/// (a long title over a one-column figure) is drawn in a smaller font, to fit.
fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: u32,
    sc: Scale,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    use plotters::style::IntoTextStyle as _;
    let (family, mut size) = sc.font(font);
    let (w, _) = area.dim_in_pixel();
    let (text_w, _) = area
        .estimate_text_size(text, &(family, size).into_text_style(area))
        .map_err(draw_err)?;
    if text_w > w {
        // a little under the ratio, as glyph widths do not scale exactly with the size
        size *= 0.97 * f64::from(w) / f64::from(text_w);
    }
    let style = (family, size).into_text_style(area);
    let (_, text_h) = area.estimate_text_size(text, &style).map_err(draw_err)?;
    let pad = (text_h / 2).min(sc.px(5));
    area.draw_text(
        text,
        &style.pos(Pos::new(HPos::Center, VPos::Top)),
        ((w / 2) as i32, pad as i32),
    )
    .map_err(draw_err)?;
    Ok(area.split_vertically(pad * 2 + text_h).1)
}

/// The chart of a graph panel: its margins, caption and label areas, `right` more pixels on the right
/// for a column of legends. (The margins and caption are laid out here rather than by plotters'
/// `ChartBuilder`, whose caption padding is a fixed 5 pixels, so that they scale with the figure.)
fn build_chart<'a, DB: DrawingBackend + 'a>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    pl: &PanelLayout,
    right: u32,
    sc: Scale,
) -> Result<Chart<'a, DB>, PlotError> {
    let x_area = sc.px(if pl.show_x_label { 50 } else { 28 });
    let margin = |base: u32| sc.px(base) as i32;
    let inner = area.margin(margin(10), margin(4), margin(6), margin(24) + right as i32);
    let inner = match &panel.title {
        Some(title) => titled(&inner, title, CAPTION_FONT, sc)?,
        None => inner,
    };
    ChartBuilder::on(&inner)
        .x_label_area_size(x_area)
        .y_label_area_size(sc.px(78))
        .build_cartesian_2d(pl.x.0..pl.x.1, pl.y.0..pl.y.1)
        .map_err(draw_err)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    pl: &PanelLayout,
    column: u32,
    legend: Option<&LegendPlacement>,
    sc: Scale,
) -> Result<(), PlotError> {
    if panel.drawing.is_some() {
        return draw_drawing(area, panel, pl, sc);
    }
    let mut chart = build_chart(area, panel, pl, column, sc)?;

    let (x_step, y_step) = (tick_step(pl.x, X_TICKS), tick_step(pl.y, Y_TICKS));
    let x_fmt = move |v: &f64| tick_label(*v, x_step);
    let y_fmt = move |v: &f64| tick_label(*v, y_step);
    // plotters' tick marks: 5 % of the plot's smaller side, at most 5 pixels (at BASE_DPI)
    let tick = {
        let (w, h) = chart.plotting_area().dim_in_pixel();
        ((0.05 * f64::from(w.min(h))).round() as i32).min(sc.px(5) as i32)
    };
    let mut mesh = chart.configure_mesh();
    mesh.label_style(sc.font(TICK_FONT))
        .axis_desc_style(sc.font(AXIS_FONT))
        .axis_style(ShapeStyle::from(RGBColor(0, 0, 0)).stroke_width(sc.px(1)))
        .set_all_tick_mark_size(tick)
        .bold_line_style(ShapeStyle::from(RGBColor(225, 225, 225)).stroke_width(sc.px(1)))
        .light_line_style(TRANSPARENT)
        .x_labels(X_TICKS)
        .y_labels(Y_TICKS)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .y_desc(panel.y_label.as_str());
    if pl.show_x_label {
        mesh.x_desc(panel.x_label.as_str());
    }
    mesh.draw().map_err(draw_err)?;

    draw_curves(&mut chart, panel, pl, sc)?;
    draw_notes(&mut chart, panel, sc)?;

    // A box around the plot, as in the paper's figures.
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(pl.x.0, pl.y.0), (pl.x.1, pl.y.1)],
            ShapeStyle::from(RGBColor(0, 0, 0)).stroke_width(sc.px(1)),
        )))
        .map_err(draw_err)?;

    if let Some(at) = legend {
        draw_legend(area, panel, at, sc)?;
    }
    Ok(())
}

type Chart<'a, DB> = plotters::chart::ChartContext<
    'a,
    DB,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// The curves of a panel, their pink highlights under them, and their (empty) legend entries.
fn draw_curves<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    panel: &Panel,
    pl: &PanelLayout,
    sc: Scale,
) -> Result<(), PlotError> {
    // Pink highlights first, under every curve of the panel.
    let pink = ShapeStyle::from(HIGHLIGHT_PINK).stroke_width(sc.px(HIGHLIGHT_WIDTH));
    for s in &panel.series {
        let Some(mask) = &s.highlight else { continue };
        let flagged = |i: usize| mask.get(i).copied().unwrap_or(false);
        for line in polylines(s, flagged, pl.x, pl.y) {
            if line.len() == 1 {
                chart
                    .draw_series(line.iter().map(|&p| {
                        Circle::new(p, sc.px(HIGHLIGHT_WIDTH / 2), HIGHLIGHT_PINK.filled())
                    }))
                    .map_err(draw_err)?;
            } else {
                chart
                    .draw_series(LineSeries::new(line, pink))
                    .map_err(draw_err)?;
            }
        }
    }

    for (index, s) in panel.series.iter().enumerate() {
        let color = rgb(s.color, index);
        let style = ShapeStyle::from(color).stroke_width(sc.px(LINE_WIDTH));
        if s.markers {
            chart
                .draw_series(
                    finite_points(s)
                        .filter(|&(x, y)| x >= pl.x.0 && x <= pl.x.1 && y >= pl.y.0 && y <= pl.y.1)
                        .map(|p| Circle::new(p, sc.px(LINE_WIDTH + 2), color.filled())),
                )
                .map_err(draw_err)?;
        }
        for line in polylines(s, |_| true, pl.x, pl.y) {
            if line.len() == 1 {
                chart
                    .draw_series(
                        line.iter()
                            .map(|&p| Circle::new(p, sc.px(LINE_WIDTH + 1), color.filled())),
                    )
                    .map_err(draw_err)?;
                continue;
            }
            match s.style {
                LineStyle::Solid => chart.draw_series(LineSeries::new(line, style)),
                LineStyle::Dashed => {
                    chart.draw_series(DashedLineSeries::new(line, sc.px(9), sc.px(5), style))
                }
                LineStyle::Dotted => {
                    chart.draw_series(DashedLineSeries::new(line, sc.px(2), sc.px(4), style))
                }
            }
            .map_err(draw_err)?;
        }
    }

    Ok(())
}

/// The panel's notes, each centred on its point with its top there.
fn draw_notes<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    panel: &Panel,
    sc: Scale,
) -> Result<(), PlotError> {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    use plotters::style::IntoFont as _;
    let style = sc
        .font(LEGEND_FONT)
        .into_font()
        .color(&RGBColor(40, 40, 40))
        .pos(Pos::new(HPos::Center, VPos::Top));
    for n in &panel.notes {
        if n.x.is_finite() && n.y.is_finite() {
            chart
                .draw_series(std::iter::once(plotters::element::Text::new(
                    n.text.clone(),
                    (n.x, n.y),
                    style.clone(),
                )))
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

/// Widens one of the ranges so that a unit is as long across as up in an area of `px` pixels.
pub fn equal_aspect(x: (f64, f64), y: (f64, f64), px: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let (w, h) = (f64::from(px.0.max(1)), f64::from(px.1.max(1)));
    let (sx, sy) = ((x.1 - x.0) / w, (y.1 - y.0) / h);
    if sx > sy {
        let grow = (sx * h - (y.1 - y.0)) / 2.0;
        (x, (y.0 - grow, y.1 + grow))
    } else {
        let grow = (sy * w - (x.1 - x.0)) / 2.0;
        ((x.0 - grow, x.1 + grow), y)
    }
}

/// Margins of a drawing panel (pixels at [`BASE_DPI`]): top, right, bottom, left.
const DRAWING_MARGIN: [u32; 4] = [4, 14, 4, 14];

/// A panel drawn to scale (see [`ScaleBar`]): curves, notes and the scale bar, no axes.
fn draw_drawing<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    pl: &PanelLayout,
    sc: Scale,
) -> Result<(), PlotError> {
    let [top, right, bottom, left] = DRAWING_MARGIN.map(|m| sc.px(m));
    let (w, h) = area.dim_in_pixel();
    let px = (
        w.saturating_sub(left + right).max(1),
        h.saturating_sub(top + bottom).max(1),
    );
    let (x, y) = equal_aspect(pl.x, pl.y, px);
    let pl = PanelLayout {
        x,
        y,
        show_x_label: false,
    };
    let mut chart = ChartBuilder::on(area)
        .margin_top(top)
        .margin_right(right)
        .margin_bottom(bottom)
        .margin_left(left)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(draw_err)?;
    draw_curves(&mut chart, panel, &pl, sc)?;
    draw_notes(&mut chart, panel, sc)?;
    if let Some(bar) = &panel.drawing {
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        use plotters::style::IntoFont as _;
        let ink = ShapeStyle::from(RGBColor(0, 0, 0)).stroke_width(sc.px(LINE_WIDTH));
        let (x0, x1, yb) = (bar.x, bar.x + bar.length, bar.y);
        // end ticks a few pixels high
        let tick = sc.len(4.0) * (y.1 - y.0) / f64::from(px.1);
        chart
            .draw_series([
                PathElement::new(vec![(x0, yb), (x1, yb)], ink),
                PathElement::new(vec![(x0, yb - tick), (x0, yb + tick)], ink),
                PathElement::new(vec![(x1, yb - tick), (x1, yb + tick)], ink),
            ])
            .map_err(draw_err)?;
        let gap = sc.len(6.0) * (x.1 - x.0) / f64::from(px.0);
        let style = sc
            .font(LEGEND_FONT)
            .into_font()
            .color(&RGBColor(0, 0, 0))
            .pos(Pos::new(HPos::Left, VPos::Center));
        chart
            .draw_series(std::iter::once(plotters::element::Text::new(
                bar.label.clone(),
                (x1 + gap, yb),
                style,
            )))
            .map_err(draw_err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("tiptoe-plot-test-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Two panels in the style of Figs 11 and 14: commands and responses, and a torque whose
    /// saturated stretches are highlighted.
    fn two_panel_figure() -> Figure {
        let t: Vec<f64> = (0..=1000).map(|i| f64::from(i) * 0.004).collect();
        let cmd: Vec<f64> = t.iter().map(|&t| if t < 1.0 { 0.0 } else { 0.5 }).collect();
        let resp: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 1.0 {
                    0.0
                } else {
                    0.5 * (1.0 - (-(t - 1.0) * 6.0).exp() * (1.0 + 6.0 * (t - 1.0)))
                }
            })
            .collect();
        let mut filtered = resp.clone();
        // A gap in a signal (say a dropped sensor sample) breaks the line.
        for v in &mut filtered[600..620] {
            *v = f64::NAN;
        }
        let tau: Vec<f64> = t
            .iter()
            .map(|&t| (16.0 * (t * 3.0).sin() * (-(t - 1.0).abs()).exp()).clamp(-8.0, 8.0))
            .collect();
        let saturated: Vec<bool> = tau.iter().map(|v| v.abs() >= 8.0).collect();
        Figure::new(
            "Response to a step in y2",
            vec![
                Panel::new("time (s)", "angle (rad)")
                    .with_title("(a)")
                    .with_series(Series::new("y2c", t.clone(), cmd).with_style(LineStyle::Dashed))
                    .with_series(Series::new("y2", t.clone(), resp))
                    .with_series(
                        Series::new("y2f", t.clone(), filtered)
                            .with_style(LineStyle::Dotted)
                            .with_color(Color::Rgb(0, 0, 0)),
                    ),
                Panel::new("time (s)", "torque (N m)")
                    .with_title("(b)")
                    .with_series(Series::new("tau1", t, tau).with_highlight(saturated)),
            ],
        )
    }

    #[test]
    fn renders_png_and_svg() {
        let dir = scratch("render");
        let (png, svg) = (dir.join("fig.png"), dir.join("fig.svg"));
        render(&two_panel_figure(), &png, &svg).unwrap();
        let bytes = fs::read(&png).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
        let text = fs::read_to_string(&svg).unwrap();
        assert!(text.starts_with("<svg"));
        for label in [
            "Response to a step in y2",
            "(a)",
            "(b)",
            "time (s)",
            "angle (rad)",
            "torque (N m)",
            "y2c",
            "y2f",
            "tau1",
        ] {
            assert!(text.contains(label), "SVG lacks {label}");
        }
        // The shared time axis is described once, under the lowest panel.
        assert_eq!(text.matches("time (s)").count(), 1);
        // Only the two results: the temporary files are gone.
        let mut names: Vec<String> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["fig.png", "fig.svg"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let empty = Series::new("empty", vec![], vec![]);
        let constant = Series::new("constant", vec![1.0; 5], vec![2.0; 5]);
        let all_nan = Series::new("nan", vec![f64::NAN; 3], vec![f64::NAN; 3]);
        let single = Series::new("single", vec![0.5], vec![-3.0]).with_highlight(vec![true]);
        let infinite = Series::new(
            "inf",
            vec![0.0, 1.0, 2.0, 3.0],
            vec![f64::INFINITY, 1.0, f64::NEG_INFINITY, 2.0],
        );
        let tiny = Series::new("tiny", vec![0.0, 1e-300], vec![1e-300, 2e-300]);
        let huge = Series::new("huge", vec![0.0, 1.0], vec![-1e300, 1e300]);
        let zeros = Series::new("", vec![0.0; 4], vec![0.0; 4]);
        let figures = [
            Figure::new("", vec![]),
            Figure::new("no series", vec![Panel::new("t", "y")]),
            Figure::new(
                "odd data",
                vec![
                    Panel::new("t", "y").with_series(empty.clone()),
                    Panel::new("t", "y").with_series(constant),
                    Panel::new("t", "y").with_series(all_nan),
                    Panel::new("t", "y").with_series(single),
                    Panel::new("t", "y").with_series(infinite),
                ],
            ),
            Figure::new(
                "odd ranges",
                vec![
                    Panel::new("t", "y")
                        .with_series(tiny)
                        .with_x_range(1.0, 1.0)
                        .with_y_range(f64::NAN, 3.0),
                    Panel::new("t", "y")
                        .with_series(huge)
                        .with_x_range(2.0, -2.0)
                        .with_y_range(5.0, 5.0),
                    Panel::new("t", "y").with_series(zeros).with_series(empty),
                ],
            ),
        ];
        for fig in &figures {
            render_svg_string(fig).unwrap();
        }
        let dir = scratch("degenerate");
        render_png(&figures[2], &dir.join("odd.png")).unwrap();
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_input_is_an_error() {
        let mismatch = Figure::new(
            "",
            vec![Panel::new("t", "y").with_series(Series::new("s", vec![1.0, 2.0], vec![1.0]))],
        );
        assert!(matches!(
            render_svg_string(&mismatch),
            Err(PlotError::Length { .. })
        ));
        let mask = Figure::new(
            "",
            vec![Panel::new("t", "y")
                .with_series(Series::new("s", vec![1.0], vec![1.0]).with_highlight(vec![]))],
        );
        assert!(matches!(
            render_svg_string(&mask),
            Err(PlotError::Highlight { .. })
        ));
        let mut small = Figure::new("", vec![Panel::new("t", "y")]);
        small.height = 10;
        assert!(matches!(
            render_svg_string(&small),
            Err(PlotError::Size { .. })
        ));
        small.height = 300;
        small.width = u32::MAX;
        assert!(matches!(
            render_svg_string(&small),
            Err(PlotError::Size { .. })
        ));
        // A PNG into a missing directory is an I/O error, and no file is left behind.
        let fig = Figure::new("", vec![Panel::new("t", "y")]);
        let missing = std::env::temp_dir().join("tiptoe-plot-no-such-dir/x/fig.png");
        assert!(render_png(&fig, &missing).is_err());
    }

    /// Dark pixels of `text` drawn at 40 px, per row, in columns `cols`, through the backend figures use.
    fn ink_rows(text: &str, cols: std::ops::Range<usize>) -> Vec<usize> {
        use plotters::prelude::Text;
        register_font().unwrap();
        let (w, h) = (160usize, 80usize);
        let mut buf = vec![255u8; w * h * 3];
        {
            let backend = crate::marks::MarkBackend(BitMapBackend::with_buffer(
                &mut buf,
                (w as u32, h as u32),
            ));
            let root = backend.into_drawing_area();
            root.draw(&Text::new(text, (10, 10), (FONT_FAMILY, 40)))
                .unwrap();
            root.present().unwrap();
        }
        (0..h)
            .map(|y| cols.clone().filter(|&x| buf[(y * w + x) * 3] < 128).count())
            .collect()
    }

    #[test]
    fn a_combining_dot_is_drawn_above_its_letter() {
        // the columns of the q: its ink without the dot
        let plain = ink_rows("q", 0..160);
        let top = plain.iter().position(|&c| c > 0).unwrap();
        let cols_of_q = {
            use plotters::prelude::Text;
            let (w, h) = (160usize, 80usize);
            let mut buf = vec![255u8; w * h * 3];
            {
                let root =
                    BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
                root.draw(&Text::new("q", (10, 10), (FONT_FAMILY, 40)))
                    .unwrap();
            }
            let xs: Vec<usize> = (0..w)
                .filter(|&x| (0..h).any(|y| buf[(y * w + x) * 3] < 128))
                .collect();
            xs[0]..xs[xs.len() - 1] + 1
        };
        // above the q's ink, over its columns: nothing without the dot, the dot with it
        let with_dot = ink_rows("q\u{307}", cols_of_q.clone());
        let without = ink_rows("q", cols_of_q.clone());
        let above = |rows: &[usize]| rows[..top].iter().sum::<usize>();
        assert_eq!(above(&without), 0);
        assert!(
            above(&with_dot) >= 4,
            "the dot: {} dark pixels",
            above(&with_dot)
        );
        // the letter itself is unchanged, and nothing of the mark lands beside it
        assert_eq!(with_dot[top..], without[top..]);
        let right = cols_of_q.end..160;
        assert_eq!(ink_rows("q\u{307}", right.clone()), ink_rows("q", right));
        // a diaeresis is two dots: twice the ink
        let two = ink_rows("q\u{308}", cols_of_q.clone());
        // three dots above (L⃛): more ink again
        let three = ink_rows("q\u{20db}", cols_of_q);
        assert!(above(&three) > above(&two));
        assert!(
            above(&two) > above(&with_dot),
            "{} vs {}",
            above(&two),
            above(&with_dot)
        );
    }

    #[test]
    fn tick_labels_have_the_decimals_the_step_needs_and_no_minus_zero() {
        assert_eq!(tick_label(1.0, 1.0), "1");
        assert_eq!(tick_label(-0.0, 0.5), "0.0");
        assert_eq!(tick_label(-1e-17, 0.5), "0.0");
        assert_eq!(tick_label(1.5, 0.5), "1.5");
        assert_eq!(tick_label(0.25, 0.05), "0.25");
        assert_eq!(tick_label(-2.0, 2.0), "-2");
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
        assert_eq!(tick_label(-0.0001, 0.5), "0.0");
        // the steps plotters picks
        assert!((tick_step((-1.0, 7.0), 10) - 1.0).abs() < 1e-12);
        assert!((tick_step((-0.1, 0.25), 6) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn the_png_crc_is_the_standard_one() {
        // the check value of CRC-32 (ISO 3309, as zlib's crc32): "123456789" → CBF43926
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        // the IEND chunk every PNG ends with: type only, CRC AE426082
        assert_eq!(crc32(b"IEND"), 0xAE42_6082);
        // bytes that are not a PNG get no pHYs chunk, but an error
        assert!(png_with_resolution(b"GIF89a not a png at all, long enough", 300.0).is_err());
    }

    #[test]
    fn clipping_breaks_lines_at_the_box() {
        let s = Series::new(
            "",
            vec![0.0, 1.0, 2.0, 3.0, 4.0],
            vec![0.0, 10.0, 0.0, f64::NAN, 0.5],
        );
        let lines = polylines(&s, |_| true, (0.0, 4.0), (-1.0, 1.0));
        // Up and out of the box, back in, then a NaN gap and a lone point.
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0].len(), 2);
        assert_eq!(lines[1].len(), 2);
        assert_eq!(lines[2], vec![(4.0, 0.5)]);
        for line in &lines {
            for &(x, y) in line {
                assert!((0.0..=4.0).contains(&x) && (-1.0..=1.0).contains(&y));
            }
        }
        let constant = Series::new("", vec![1.0; 3], vec![2.0; 3]);
        let lines = polylines(&constant, |_| true, (0.0, 4.0), (0.0, 4.0));
        assert_eq!(lines, vec![vec![(1.0, 2.0)]]);
    }

    #[test]
    fn legend_avoids_the_data() {
        // A curve that fills the top right: the legend goes to the upper left, inside.
        let t: Vec<f64> = (0..=100).map(|i| f64::from(i) * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|&t| if t > 0.5 { 1.0 } else { 0.0 }).collect();
        let panel = Panel::new("t", "y").with_series(Series::new("step", t.clone(), y));
        let fig = Figure::new("", vec![panel]);
        let at = legend_placements(&fig).unwrap()[0].clone().unwrap();
        assert!(!at.outside);
        let [l, _, r, _] = at.plot;
        assert!(at.legend[0] < 0.5 * (l + r) && at.legend[1] < at.plot[1] + 20.0);
        // Noise over the whole plot: no place inside is free, the legend goes to the right of it,
        // and the second panel's legend with it so that both plots keep one width.
        let noise: Vec<f64> = (0..=100).map(|i| f64::from((i * 37) % 11)).collect();
        let quiet = vec![0.0; t.len()];
        let fig = Figure::new(
            "",
            vec![
                Panel::new("t", "y").with_series(Series::new("noise", t.clone(), noise)),
                Panel::new("t", "y").with_series(Series::new("quiet", t, quiet)),
            ],
        );
        let p = legend_placements(&fig).unwrap();
        let (a, b) = (p[0].clone().unwrap(), p[1].clone().unwrap());
        assert!(a.outside && b.outside);
        assert!(a.legend[0] > a.plot[2] && f64::from(fig.width) >= a.legend[2]);
        assert_eq!(a.plot[2], b.plot[2]);
        // the SVG draws each label once
        let svg = render_svg_string(&fig).unwrap();
        assert_eq!(
            svg.matches(">\nnoise\n<").count() + svg.matches(">noise<").count(),
            1
        );
    }
}
