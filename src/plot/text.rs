//! Text for the PNG plots, rasterised here instead of by plotters.
//!
//! plotters' `ttf` text path rasterises each glyph with font-kit into a canvas whose origin is
//! the glyph's origin, and font-kit's canvas blit (0.14) clips a glyph bitmap that starts left
//! of the canvas by shortening its rows without skipping their first pixels: the glyph is cut
//! on its right instead of its left. DejaVu Sans, the usual `sans-serif`, draws `J`, `j`, `T`,
//! `Y` and `_` with a negative left side bearing, so at 12 px a legend's `Jxx` lost the stem of
//! its `J` and read `,xx`. [`GlyphText`] wraps a backend and draws text with the same fonts,
//! sizes and layout as plotters, but rasterises every glyph into a canvas with a margin on all
//! sides, so no glyph is ever clipped. Everything else goes straight to the wrapped backend.

use std::cell::RefCell;
use std::collections::HashMap;

use font_kit::canvas::{Canvas, Format, RasterizationOptions};
use font_kit::family_name::FamilyName;
use font_kit::font::Font;
use font_kit::hinting::HintingOptions;
use font_kit::properties::{Properties, Style, Weight};
use font_kit::source::SystemSource;
use pathfinder_geometry::transform2d::Transform2F;
use pathfinder_geometry::vector::{Vector2F, Vector2I};
use plotters::prelude::DrawingBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind, FontFamily, FontStyle,
};

/// A backend whose text is rasterised by [`draw_glyphs`]; see the module documentation.
pub struct GlyphText<B>(pub B);

/// Why a text could not be drawn: no font for its family, or a glyph font-kit cannot render.
#[derive(Debug, thiserror::Error)]
#[error("text `{text}`: {reason}")]
pub struct GlyphError {
    text: String,
    reason: String,
}

thread_local! {
    /// Fonts already loaded, by family and style.
    static FONTS: RefCell<HashMap<(String, String), Option<Font>>> = RefCell::new(HashMap::new());
}

/// The system font plotters picks for `family` in `style` (the best match, else sans-serif).
fn load(family: &str, style: FontStyle) -> Option<Font> {
    let mut properties = Properties::new();
    match style {
        FontStyle::Normal => properties.style(Style::Normal),
        FontStyle::Italic => properties.style(Style::Italic),
        FontStyle::Oblique => properties.style(Style::Oblique),
        FontStyle::Bold => properties.weight(Weight::BOLD),
    };
    let name = match family {
        "serif" => FamilyName::Serif,
        "sans-serif" => FamilyName::SansSerif,
        "monospace" => FamilyName::Monospace,
        other => FamilyName::Title(other.to_owned()),
    };
    SystemSource::new().select_best_match(&[name, FamilyName::SansSerif], &properties).ok()?.load().ok()
}

/// Calls `put(x, y, coverage)` for every pixel of `text` set in `family` at `size` pixels,
/// relative to the text's origin as plotters places it (the em box is `size / 1.24`, the
/// baseline at 0.76 em below the top); pixels with no coverage are skipped.
pub fn draw_glyphs(
    family: FontFamily,
    style: FontStyle,
    size: f64,
    text: &str,
    mut put: impl FnMut(i32, i32, f32),
) -> Result<(), GlyphError> {
    let error = |reason: String| GlyphError { text: text.to_owned(), reason };
    FONTS.with(|fonts| {
        let mut fonts = fonts.borrow_mut();
        let font = fonts
            .entry((family.as_str().to_owned(), style.as_str().to_owned()))
            .or_insert_with(|| load(family.as_str(), style))
            .as_ref()
            .ok_or_else(|| error(format!("no font for `{}`", family.as_str())))?;
        let em = (size / 1.24) as f32;
        let units = font.metrics().units_per_em as f32;
        // As much room as a glyph may overhang its advance box on every side.
        let pad = size.ceil() as i32;
        let side = size.ceil() as i32 + 2 * pad;
        let base_y = -((0.24 * em) as i32);
        let placeholder = font.glyph_for_char('�');
        let mut x = 0f32;
        for c in text.chars() {
            let Some(glyph) = font.glyph_for_char(c).or(placeholder) else { continue };
            let mut canvas = Canvas::new(Vector2I::splat(side), Format::A8);
            font.rasterize_glyph(
                &mut canvas,
                glyph,
                em,
                Transform2F::from_translation(Vector2F::new(pad as f32, em + pad as f32)),
                HintingOptions::None,
                RasterizationOptions::GrayscaleAa,
            )
            .map_err(|e| error(e.to_string()))?;
            let origin = x as i32;
            for dy in 0..side {
                for dx in 0..side {
                    let a = canvas.pixels[(dy as usize) * canvas.stride + dx as usize];
                    if a > 0 {
                        put(origin + dx - pad, base_y + dy - pad, f32::from(a) / 255.0);
                    }
                }
            }
            x += font.advance(glyph).map_or(0.0, |v| v.x()) * em / units;
        }
        Ok(())
    })
}

impl<B: DrawingBackend> DrawingBackend for GlyphText<B> {
    type ErrorType = B::ErrorType;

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
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }

    /// plotters' default `draw_text` (anchor, layout box, rotation), with the glyphs drawn by
    /// [`draw_glyphs`].
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let ((min_x, min_y), (max_x, max_y)) =
            style.layout_box(text).map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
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
        let mut result = Ok(());
        draw_glyphs(style.family(), style.style(), style.size(), text, |x, y, a| {
            let (x, y) = trans.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if result.is_ok() && x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                result = self.0.draw_pixel((x, y), BackendColor { alpha: color.alpha * f64::from(a), rgb: color.rgb });
            }
        })
        .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        result
    }
}

#[cfg(test)]
mod tests {
    use super::draw_glyphs;
    use plotters_backend::{FontFamily, FontStyle};

    /// Columns of `text` at `size` px that hold any ink.
    fn inked_columns(text: &str, size: f64) -> std::collections::BTreeSet<i32> {
        let mut columns = std::collections::BTreeSet::new();
        draw_glyphs(FontFamily::SansSerif, FontStyle::Normal, size, text, |x, _, a| {
            if a > 0.5 {
                columns.insert(x);
            }
        })
        .unwrap();
        columns
    }

    #[test]
    fn a_j_keeps_its_stem_at_legend_size() {
        // The stem of a `J` is a column of ink at least half the em high; plotters' own path
        // drew only the hook below the baseline at 12 px.
        let mut rows = std::collections::BTreeMap::<i32, u32>::new();
        draw_glyphs(FontFamily::SansSerif, FontStyle::Normal, 12.0, "J", |x, _, a| {
            if a > 0.5 {
                *rows.entry(x).or_default() += 1;
            }
        })
        .unwrap();
        assert!(rows.values().any(|&n| n >= 6), "no stem in the J: {rows:?}");
        assert!(inked_columns("Jxx", 12.0).len() > inked_columns("xx", 12.0).len());
    }
}
