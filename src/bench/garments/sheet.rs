//! The contact sheets of `tryon bench garments`: every run's last frame (the body's
//! collision mesh and the garment coloured by its strain), drawn headless, in pages of
//! [`PER_SHEET`] thumbnails. A page that shows a Berkeley garment carries the library's
//! acknowledgment (on each such picture and once more under the page).

use super::{Done, RunCase};
use crate::bench::body_measure::RunMetrics;
use crate::bench::{BenchError, Result};
use crate::render::{Image, RenderFrame, Renderer};
use crate::simulate::Prepared;
use std::path::Path;

/// Thumbnails per contact sheet (6 × 5).
pub const PER_SHEET: usize = 30;

/// Pixels of each picture (square) before it is shrunk onto the sheet.
const PICTURE: u32 = 360;

/// The last frame of a run as the renderer draws it, with a line saying how it went.
pub(super) fn frame_of(p: &Prepared, case: &RunCase, m: &RunMetrics) -> RenderFrame {
    RenderFrame {
        overlay: format!(
            "{} {} · {} · {:.0}% · {:.2}",
            case.garment.name,
            case.motion.name,
            if m.stayed_on { "on" } else { "OFF" },
            100.0 * m.within_limits_fraction,
            m.max_strain
        ),
        acknowledgment: (case.garment.source == "berkeley")
            .then(|| crate::render::BERKELEY_ACKNOWLEDGMENT.to_string()),
        ..p.render_frame(String::new())
    }
}

/// `image` with a strip below it holding `line`.
fn with_footer(image: &Image, line: &str) -> Image {
    let px = 15.0;
    let strip = crate::render::text::line_height(px) + 8;
    let mut out = Image::filled(image.width, image.height + strip, [24, 24, 28, 255]);
    out.rgba[..image.rgba.len()].copy_from_slice(&image.rgba);
    crate::render::text::stamp_text(
        &mut out,
        line,
        6,
        image.height as i32 + 4,
        px,
        [235, 235, 235],
    );
    out
}

/// Draws every run's last frame into `dir/contact-sheet-NN.png`; returns the files and,
/// per run, its sheet and thumbnail index.
#[allow(clippy::type_complexity)]
pub(super) fn write_sheets(
    dir: &Path,
    done: &[Done],
) -> Result<(Vec<String>, Vec<Option<(String, usize)>>)> {
    std::fs::create_dir_all(dir).map_err(|source| BenchError::Io {
        path: dir.to_path_buf(),
        op: "create",
        source,
    })?;
    let mut r = Renderer::new_headless(PICTURE, PICTURE)?;
    let mut files = Vec::new();
    let mut at = vec![None; done.len()];
    for (page, chunk) in done.chunks(PER_SHEET).enumerate() {
        let mut images = Vec::with_capacity(chunk.len());
        let mut berkeley = false;
        for (k, d) in chunk.iter().enumerate() {
            let Some(frame) = &d.picture else { continue };
            berkeley |= frame.acknowledgment.is_some();
            r.reset_camera();
            r.update(frame);
            let img = r
                .render()?
                .ok_or_else(|| crate::render::RenderError::Readback("no image".into()))?;
            images.push(img);
            at[page * PER_SHEET + k] = Some((format!("contact-sheet-{:02}.png", page + 1), k));
        }
        if images.is_empty() {
            continue;
        }
        let mut sheet = crate::render::contact_sheet(&images)?;
        if berkeley {
            sheet = with_footer(&sheet, crate::render::BERKELEY_ACKNOWLEDGMENT);
        }
        let name = format!("contact-sheet-{:02}.png", page + 1);
        let path = dir.join(&name);
        crate::render::write_png(&path, &sheet)?;
        files.push(path.display().to_string());
    }
    Ok((files, at))
}
