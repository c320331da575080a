//! The canvas every plot is drawn on: `plotters`' bitmap backend into an RGB buffer, with
//! its text drawn by [`super::text`].
//!
//! The fonts are registered with plotters' `ab_glyph` support (it lays out multi-line text
//! and legends with them), but the glyphs themselves are placed here: plotters 0.3.7's
//! ab_glyph drawing leaves out each glyph's left side bearing (an "l" after a "c" reads as
//! a "d") and puts the baseline at half the font size. [`Canvas`] wraps the bitmap backend
//! and draws text with the side bearings, kerning and a baseline at the font's ascent.

use std::sync::OnceLock;

use plotters::backend::BitMapBackend;
use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, IntoDrawingArea};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontFamily,
};

use super::text::Face;
use super::Image;

/// Registers the fonts with plotters (once per process): "sans-serif" is Ubuntu Light,
/// "monospace" is Hack.
pub fn register_plot_fonts() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        use plotters::style::{register_font, FontStyle};
        for (name, bytes) in [
            ("sans-serif", epaint_default_fonts::UBUNTU_LIGHT),
            ("monospace", epaint_default_fonts::HACK_REGULAR),
        ] {
            if register_font(name, FontStyle::Normal, bytes).is_err() {
                panic!("the {name} font epaint_default_fonts ships does not parse");
            }
        }
    });
}

fn face(family: FontFamily) -> Face {
    match family {
        FontFamily::Monospace | FontFamily::Name("monospace") => Face::Mono,
        _ => Face::Sans,
    }
}

/// `plotters`' bitmap backend with text placed by [`super::text`] (see the module doc).
pub struct Canvas<'a> {
    inner: BitMapBackend<'a>,
}

type Error<'a> = DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>;

impl<'a> DrawingBackend for Canvas<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), Error<'a>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), Error<'a>> {
        self.inner.present()
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Result<(), Error<'a>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (iw, ih): (u32, u32),
        src: &[u8],
    ) -> Result<(), Error<'a>> {
        self.inner.blit_bitmap(pos, (iw, ih), src)
    }

    /// The box is the advance width by the font's size (ascender to descender).
    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), Error<'a>> {
        let px = style.size() as f32;
        Ok((
            face(style.family()).width(text, px).ceil() as u32,
            px.ceil() as u32,
        ))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), Error<'a>> {
        let color = style.color();
        if color.alpha == 0.0 || text.is_empty() {
            return Ok(());
        }
        let px = style.size() as f32;
        let (w, h, cov) = face(style.family()).coverage(&[text], px, 0);
        // Anchor on the text's box (advance × size), not on the coverage's padding.
        let (bw, bh) = self.estimate_text_size(text, style)?;
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0,
            HPos::Center => -(bw as i32) / 2,
            HPos::Right => -(bw as i32),
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0,
            VPos::Center => -(bh as i32) / 2,
            VPos::Bottom => -(bh as i32),
        };
        let turn = style.transform();
        for y in 0..h {
            for x in 0..w {
                let c = cov[(y * w + x) as usize];
                if c == 0 {
                    continue;
                }
                let (tx, ty) = turn.transform(x as i32 + dx, y as i32 + dy);
                self.inner.draw_pixel(
                    (pos.0 + tx, pos.1 + ty),
                    BackendColor {
                        alpha: color.alpha * c as f64 / 255.0,
                        rgb: color.rgb,
                    },
                )?;
            }
        }
        Ok(())
    }
}

/// Draws with `draw` on a white `width`×`height` canvas and returns the picture. A plot
/// that cannot be drawn still gives a picture (what was drawn up to the error) and says
/// why on stderr: the benchmark's figures are in its JSON either way.
pub fn plot(
    width: u32,
    height: u32,
    draw: impl FnOnce(&DrawingArea<Canvas, Shift>) -> Result<(), String>,
) -> Image {
    register_plot_fonts();
    let mut rgb = vec![255u8; (width * height * 3) as usize];
    {
        let canvas = Canvas {
            inner: BitMapBackend::with_buffer(&mut rgb, (width, height)),
        };
        let root = canvas.into_drawing_area();
        if let Err(e) = draw(&root).and_then(|_| root.present().map_err(|e| e.to_string())) {
            crate::progress::log(format!("plot: {e}"));
        }
    }
    Image {
        width,
        height,
        rgba: rgb
            .chunks(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;
    use plotters::style::text_anchor;

    /// Columns holding ink in a row band of `img`.
    fn ink_columns(img: &Image, y0: u32, y1: u32) -> Vec<u32> {
        (0..img.width)
            .filter(|&x| (y0..y1).any(|y| img.pixel(x, y)[0] < 200))
            .collect()
    }

    #[test]
    fn letters_keep_their_side_bearings_so_cl_is_not_d() {
        // "cl" must show a gap between its two letters (the bearing), like "c l" squeezed.
        let img = plot(60, 30, |root| {
            root.draw(&Text::new("cl", (5, 5), ("sans-serif", 24).into_font()))
                .map_err(|e| e.to_string())
        });
        let cols = ink_columns(&img, 0, 30);
        let gaps = cols.windows(2).filter(|w| w[1] > w[0] + 1).count();
        assert!(gaps >= 1, "no gap between c and l: columns {cols:?}");
    }

    #[test]
    fn centred_text_is_centred_on_its_anchor_and_rotated_text_is_upright_in_a_column() {
        let style: TextStyle = ("sans-serif", 20).into_font().into();
        let img = plot(200, 200, |root| {
            let centre = style.pos(text_anchor::Pos::new(HPos::Center, VPos::Center));
            root.draw(&Text::new("centred", (100, 50), centre.clone()))
                .map_err(|e| e.to_string())?;
            root.draw(&Text::new(
                "rotated",
                (20, 150),
                centre.transform(FontTransform::Rotate270),
            ))
            .map_err(|e| e.to_string())
        });
        let cols = ink_columns(&img, 30, 70);
        let mid = (cols[0] + cols[cols.len() - 1]) as f64 / 2.0;
        assert!((mid - 100.0).abs() <= 3.0, "centred at x {mid}");
        let rows: Vec<u32> = (100..200)
            .filter(|&y| (0..40).any(|x| img.pixel(x, y)[0] < 200))
            .collect();
        let (top, bottom) = (rows[0], rows[rows.len() - 1]);
        assert!(bottom - top > 40, "rotated text spans rows {top}..{bottom}");
        assert!(((top + bottom) as f64 / 2.0 - 150.0).abs() <= 3.0);
    }
}
