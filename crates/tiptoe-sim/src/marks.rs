//! Combining dots in bitmap text: q̇, L̇, q̈, L̈ as written.
//!
//! plotters' `ab_glyph` text drawing places each glyph at the running advance and ignores its side
//! bearing, so a combining mark (zero advance, outline over the previous glyph) lands beside its base
//! letter, between it and the next, where it reads as a stray speck or not at all: Fig 10's title lost
//! the dot of q̇2. [`MarkBackend`] wraps a bitmap backend: text without combining marks goes through
//! unchanged; text with a combining dot above (U+0307) or diaeresis (U+0308) is drawn without the marks,
//! by plotters' own layout, and the dots are drawn above the base glyph's ink, through the same
//! alignment and rotation (a rotated axis description keeps its dots too). SVG needs none of this: its
//! text stays text and a viewer composes the marks itself.

use plotters::prelude::DrawingBackend;
use plotters_backend::{
    text_anchor::{HPos, VPos},
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};
use std::sync::OnceLock;

/// The combining dot above.
const DOT_ABOVE: char = '\u{0307}';
/// The combining diaeresis (two dots above).
const DIAERESIS: char = '\u{0308}';
/// The combining three dots above (a third derivative, L⃛).
const THREE_DOTS: char = '\u{20DB}';

fn is_mark(c: char) -> bool {
    c == DOT_ABOVE || c == DIAERESIS || c == THREE_DOTS
}

/// The embedded font, for measuring glyphs as plotters draws them.
fn font() -> Option<&'static ab_glyph::FontRef<'static>> {
    static FONT: OnceLock<Option<ab_glyph::FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| ab_glyph::FontRef::try_from_slice(dejavu::sans::regular()).ok())
        .as_ref()
}

/// A dot to draw: centre and radius, in the text's own pixel coordinates (x along the text from its
/// start, y down from the line's top, as plotters' glyph drawing counts them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dot {
    /// Centre (pixels).
    pub centre: (f64, f64),
    /// Radius (pixels).
    pub radius: f64,
}

/// The text without its combining marks, and the dots the marks stand for, laid out as plotters lays
/// out the text at `size` pixels.
pub fn split_marks(text: &str, size: f64) -> (String, Vec<Dot>) {
    use ab_glyph::{Font as _, ScaleFont as _};
    let base: String = text.chars().filter(|&c| !is_mark(c)).collect();
    let Some(font) = font() else {
        return (base, vec![]);
    };
    let font = font.as_scaled(size as f32);
    let mut dots = Vec::new();
    let mut x_shift = 0f32;
    let mut prev: Option<char> = None;
    // the last base glyph's ink: left edge, width and top (y down, plotters' coordinates)
    let mut last: Option<(f32, f32, f32)> = None;
    for c in text.chars() {
        if is_mark(c) {
            let Some((left, width, top)) = last else {
                continue;
            };
            let r = (0.075 * size).max(1.0);
            let y = f64::from(top) - 0.12 * size - r;
            let cx = f64::from(left) + f64::from(width) / 2.0;
            // centres of the dots about the glyph's middle, in dot radii
            let offsets: &[f64] = match c {
                DOT_ABOVE => &[0.0],
                DIAERESIS => &[-1.4, 1.4],
                _ => &[-2.6, 0.0, 2.6],
            };
            for o in offsets {
                dots.push(Dot {
                    centre: (cx + o * r, y),
                    radius: r,
                });
            }
            continue;
        }
        if let Some(pc) = prev {
            x_shift += font.kern(font.glyph_id(pc), font.glyph_id(c));
        }
        prev = Some(c);
        let glyph = font.scaled_glyph(c);
        last = match font.outline_glyph(glyph) {
            Some(g) => {
                let b = g.px_bounds();
                // plotters draws the ink from the truncated advance, at y = size/2 + its top
                Some((
                    f32::from(x_shift as i16),
                    b.max.x - b.min.x,
                    (size as f32) / 2.0 + b.min.y,
                ))
            }
            None => None,
        };
        x_shift += font.h_advance(font.glyph_id(c));
    }
    (base, dots)
}

/// A drawing backend that draws combining dots in text (see the module docs); everything else goes to
/// the backend it wraps.
pub struct MarkBackend<DB>(pub DB);

impl<DB: DrawingBackend> DrawingBackend for MarkBackend<DB> {
    type ErrorType = DB::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (iw, ih): (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, (iw, ih), src)
    }
    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let base: String = text.chars().filter(|&c| !is_mark(c)).collect();
        self.0.estimate_text_size(&base, style)
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if !text.chars().any(is_mark) {
            return self.0.draw_text(text, style, pos);
        }
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let (base, dots) = split_marks(text, style.size());
        // plotters' own placement of the text (plotters-backend's default draw_text)
        let ((min_x, min_y), (max_x, max_y)) = style
            .layout_box(&base)
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = (max_x - min_x, max_y - min_y);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let trans = style.transform();
        let (w, h) = self.get_size();
        let inside = |x: i32, y: i32| x >= 0 && x < w as i32 && y >= 0 && y < h as i32;
        let drawn = style.draw(&base, (0, 0), |x, y, c| {
            let (x, y) = trans.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if inside(x, y) {
                self.0.draw_pixel((x, y), c)
            } else {
                Ok(())
            }
        });
        match drawn {
            Ok(r) => r?,
            Err(e) => return Err(DrawingErrorKind::FontError(Box::new(e))),
        }
        // the dots: antialiased discs, through the same transform
        for d in dots {
            let (cx, cy) = d.centre;
            let reach = (d.radius + 1.0).ceil() as i32;
            let (x0, y0) = (cx.floor() as i32, cy.floor() as i32);
            for y in y0 - reach..=y0 + reach {
                for x in x0 - reach..=x0 + reach {
                    let dist = (f64::from(x) + 0.5 - cx).hypot(f64::from(y) + 0.5 - cy);
                    let cover = (d.radius + 0.5 - dist).clamp(0.0, 1.0);
                    if cover <= 0.0 {
                        continue;
                    }
                    let (tx, ty) = trans.transform(x + dx - min_x, y + dy - min_y);
                    let (tx, ty) = (pos.0 + tx, pos.1 + ty);
                    if inside(tx, ty) {
                        let c = BackendColor {
                            alpha: color.alpha * cover,
                            rgb: color.rgb,
                        };
                        self.0.draw_pixel((tx, ty), c)?;
                    }
                }
            }
        }
        Ok(())
    }
}
