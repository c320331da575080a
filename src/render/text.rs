//! Text in a real font, laid out and rasterised on the CPU with `ab_glyph`. The fonts are
//! the two the `epaint_default_fonts` crate ships as bytes (the ones egui uses): Hack
//! Regular ([`Face::Mono`]) for on-screen text and Ubuntu Light ([`Face::Sans`]) for plots.
//!
//! One rasterisation ([`TextBitmap`]: anti-aliased glyph coverage plus a dark shadow) feeds
//! both [`stamp_text`] (composited onto an [`Image`]: contact-sheet labels) and the GPU text
//! layer (`gpu_text`: the on-screen line and the acknowledgment), so a PNG and the window
//! show the same glyphs. Sizes are in pixels: `px` is the font's height from descender
//! to ascender (ab_glyph's `PxScale`, and what `plotters` calls a font's size).

use std::sync::OnceLock;

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};

use super::Image;

/// A typeface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// Hack Regular: monospaced and drawn for small sizes (its authors give 8-14 px as its
    /// sweet spot), so changing digits (fps, latency) keep their place on the line. All
    /// on-screen text.
    Mono,
    /// Ubuntu Light: proportional, for plot titles and labels.
    Sans,
}

impl Face {
    /// The parsed font.
    pub fn font(self) -> &'static FontRef<'static> {
        static MONO: OnceLock<FontRef<'static>> = OnceLock::new();
        static SANS: OnceLock<FontRef<'static>> = OnceLock::new();
        let (cell, bytes) = match self {
            Face::Mono => (&MONO, epaint_default_fonts::HACK_REGULAR),
            Face::Sans => (&SANS, epaint_default_fonts::UBUNTU_LIGHT),
        };
        cell.get_or_init(|| {
            FontRef::try_from_slice(bytes).expect("the fonts epaint_default_fonts ships parse")
        })
    }

    /// Distance between the baselines of two lines of `px` text (whole pixels, so every
    /// line sits on the pixel grid the same way).
    pub fn line_height(self, px: f32) -> u32 {
        let f = self.font().as_scaled(PxScale::from(px));
        (f.height() + f.line_gap()).ceil().max(1.0) as u32
    }

    /// Advance width of `text` at `px`, kerning included (pixels, fractional).
    pub fn width(self, text: &str, px: f32) -> f32 {
        let f = self.font().as_scaled(PxScale::from(px));
        let mut x = 0.0;
        let mut prev = None;
        for c in text.chars() {
            let id = f.glyph_id(c);
            if let Some(p) = prev {
                x += f.kern(p, id);
            }
            x += f.h_advance(id);
            prev = Some(id);
        }
        x
    }

    /// Glyph coverage (0..255) of `lines` at `px`, one [`Face::line_height`] apart, each
    /// starting at the left edge, in a box `extra` pixels wider and taller than the text.
    /// Returns (width, height, coverage), rows top to bottom; the first baseline is at the
    /// font's ascent (rounded).
    pub fn coverage(self, lines: &[&str], px: f32, extra: u32) -> (u32, u32, Vec<u8>) {
        let scale = PxScale::from(px);
        let f = self.font().as_scaled(scale);
        let lh = self.line_height(px);
        let widest = lines.iter().map(|l| self.width(l, px)).fold(0.0, f32::max);
        let width = (widest.ceil() as u32 + 1 + extra).max(1);
        let height = (lh * lines.len() as u32 + extra).max(1);
        let mut cov = vec![0u8; (width * height) as usize];
        let ascent = f.ascent().round();
        for (row, line) in lines.iter().enumerate() {
            // Baselines on whole pixels: crisper stems than a fractional baseline.
            let baseline = ascent + (row as u32 * lh) as f32;
            let mut x = 0.0;
            let mut prev = None;
            for c in line.chars() {
                let id = f.glyph_id(c);
                if let Some(p) = prev {
                    x += f.kern(p, id);
                }
                prev = Some(id);
                let g = id.with_scale_and_position(scale, point(x, baseline));
                x += f.h_advance(id);
                let Some(outline) = self.font().outline_glyph(g) else {
                    continue; // a space
                };
                // The outline's pixel box already holds the side bearing.
                let b = outline.px_bounds();
                outline.draw(|gx, gy, c| {
                    let (px_x, px_y) = (b.min.x as i32 + gx as i32, b.min.y as i32 + gy as i32);
                    if px_x < 0 || px_y < 0 || px_x >= width as i32 || px_y >= height as i32 {
                        return;
                    }
                    let i = (px_y as u32 * width + px_x as u32) as usize;
                    cov[i] = cov[i].max((c.clamp(0.0, 1.0) * 255.0).round() as u8);
                });
            }
        }
        (width, height, cov)
    }
}

/// The on-screen font ([`Face::Mono`]).
pub fn font() -> &'static FontRef<'static> {
    Face::Mono.font()
}

/// [`Face::line_height`] of the on-screen font.
pub fn line_height(px: f32) -> u32 {
    Face::Mono.line_height(px)
}

/// [`Face::width`] of the on-screen font.
pub fn text_width(text: &str, px: f32) -> f32 {
    Face::Mono.width(text, px)
}

/// Splits `text` at spaces into lines at most `max_width` pixels wide at `px` (a word
/// wider than that is cut between characters).
pub fn wrap(text: &str, max_width: f32, px: f32) -> Vec<String> {
    let fits = |s: &str| text_width(s, px) <= max_width;
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let joined = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if fits(&joined) {
            line = joined;
            continue;
        }
        if !line.is_empty() {
            lines.push(std::mem::take(&mut line));
        }
        // The word alone: cut it where it stops fitting (at least one character a line).
        for c in word.chars() {
            let mut longer = line.clone();
            longer.push(c);
            if !line.is_empty() && !fits(&longer) {
                lines.push(std::mem::replace(&mut line, c.to_string()));
            } else {
                line = longer;
            }
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// How far the shadow is offset (down and right) at `px`: one pixel for small text.
pub fn shadow_offset(px: f32) -> u32 {
    (px / 14.0).round().max(1.0) as u32
}

/// Rasterised lines of text: per pixel the glyph coverage and the shadow's coverage
/// (0..255), rows top to bottom. The shadow is the glyphs moved by [`shadow_offset`].
#[derive(Clone, Debug, PartialEq)]
pub struct TextBitmap {
    pub width: u32,
    pub height: u32,
    pub glyph: Vec<u8>,
    pub shadow: Vec<u8>,
}

impl TextBitmap {
    /// `lines` at `px`, one [`line_height`] apart, each starting at the left edge. The box
    /// is as wide as the widest line plus the shadow, and as tall as the lines.
    pub fn new(lines: &[&str], px: f32) -> TextBitmap {
        let s = shadow_offset(px);
        let (width, height, glyph) = Face::Mono.coverage(lines, px, s);
        let mut shadow = vec![0u8; glyph.len()];
        for y in s..height {
            for x in s..width {
                shadow[(y * width + x) as usize] = glyph[((y - s) * width + x - s) as usize];
            }
        }
        TextBitmap {
            width,
            height,
            glyph,
            shadow,
        }
    }
}

/// Draws `text` at `px` onto an image (sRGB bytes) with its top-left corner at (x, y),
/// clipped to the image, over a dark shadow so it stays readable on any background.
/// Blended in sRGB bytes, as image viewers do.
pub fn stamp_text(img: &mut Image, text: &str, x: i32, y: i32, px: f32, rgb: [u8; 3]) {
    stamp(img, &TextBitmap::new(&[text], px), x, y, rgb);
}

/// Composites a rasterised [`TextBitmap`] onto `img` at (x, y): the shadow (black), then
/// the glyphs in `rgb`.
pub fn stamp(img: &mut Image, t: &TextBitmap, x: i32, y: i32, rgb: [u8; 3]) {
    for ty in 0..t.height as i32 {
        for tx in 0..t.width as i32 {
            let (ix, iy) = (x + tx, y + ty);
            if ix < 0 || iy < 0 || ix >= img.width as i32 || iy >= img.height as i32 {
                continue;
            }
            let k = (ty as u32 * t.width + tx as u32) as usize;
            let (g, s) = (t.glyph[k] as f32 / 255.0, t.shadow[k] as f32 / 255.0);
            if g == 0.0 && s == 0.0 {
                continue;
            }
            let i = (iy as usize * img.width as usize + ix as usize) * 4;
            for (dst, &src) in img.rgba[i..i + 3].iter_mut().zip(&rgb) {
                let under = *dst as f32 * (1.0 - s);
                *dst = (src as f32 * g + under * (1.0 - g)).round() as u8;
            }
            let a = img.rgba[i + 3] as f32 / 255.0;
            let a = 1.0 - (1.0 - a) * (1.0 - s) * (1.0 - g);
            img.rgba[i + 3] = (a * 255.0).round() as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lower_case_upper_case_and_digits_all_have_their_own_glyphs() {
        let f = font();
        for c in ('a'..='z')
            .chain('A'..='Z')
            .chain('0'..='9')
            .chain("µ->.,:%()".chars())
        {
            assert_ne!(f.glyph_id(c).0, 0, "{c:?} has no glyph");
        }
        let a = TextBitmap::new(&["a"], 16.0);
        let upper = TextBitmap::new(&["A"], 16.0);
        assert_ne!(a.glyph, upper.glyph, "lower case is drawn as its own glyph");
    }

    #[test]
    fn wrapped_lines_fit_the_width_and_keep_every_word() {
        let text = "Clothing models obtained from the UC Berkeley Garment Library";
        let l = wrap(text, 200.0, 12.0);
        assert!(l.len() >= 2, "{l:?}");
        assert!(l.iter().all(|s| text_width(s, 12.0) <= 200.0), "{l:?}");
        assert_eq!(l.join(" "), text);
        let cut = wrap("abcdefgh", text_width("abc", 12.0) + 0.1, 12.0);
        assert_eq!(cut, ["abc", "def", "gh"]);
        assert_eq!(wrap("", 100.0, 12.0), Vec::<String>::new());
    }

    #[test]
    fn a_wider_text_is_wider_and_a_bigger_size_is_taller() {
        assert!(text_width("fps 30", 12.0) > text_width("fps", 12.0));
        assert!(text_width("fps", 24.0) > 1.9 * text_width("fps", 12.0));
        assert!(line_height(24.0) > line_height(12.0));
        let two = TextBitmap::new(&["one", "two"], 12.0);
        assert_eq!(two.height, 2 * line_height(12.0) + shadow_offset(12.0));
    }

    #[test]
    fn stamped_text_is_anti_aliased_and_stays_inside_its_box() {
        let mut img = Image::filled(80, 24, [10, 10, 10, 255]);
        stamp_text(&mut img, "Fps 30", 2, 2, 14.0, [255, 255, 255]);
        let t = TextBitmap::new(&["Fps 30"], 14.0);
        let lit = img.rgba.chunks(4).filter(|p| p[0] > 200).count();
        let grey = img
            .rgba
            .chunks(4)
            .filter(|p| p[0] > 40 && p[0] < 200)
            .count();
        assert!(lit > 20 && grey > 10, "{lit} lit, {grey} edge pixels");
        for y in 0..img.height {
            for x in 0..img.width {
                let inside = x >= 2 && y >= 2 && x < 2 + t.width && y < 2 + t.height;
                if !inside {
                    assert_eq!(img.pixel(x, y), [10, 10, 10, 255], "({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn text_off_the_image_is_clipped_not_a_panic() {
        let mut img = Image::filled(16, 16, [0, 0, 0, 255]);
        stamp_text(&mut img, "clipped text", -20, -5, 20.0, [255, 0, 0]);
        stamp_text(&mut img, "clipped text", 10, 10, 20.0, [255, 0, 0]);
        assert!(img.rgba.chunks(4).any(|p| p[0] > 0));
    }
}
