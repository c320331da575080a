//! Frames drawn one after another off-screen: the stand-in preview sequence
//! ([`PreviewSource`]: the parametric body swinging its arms, a strained tube top) and
//! [`render_sequence`], which writes every frame of any [`FrameSource`] as PNG with a
//! contact sheet.

use super::{preview, FrameSource, RenderError, RenderFrame, Renderer, Result};
use crate::measurements::{Measurements, Preset};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Unix time in ns (the preview's capture stamps, for its latency read-out).
pub fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// The stand-in sequence: the parametric body swinging its arms, `frames` frames long
/// (`None` = endless).
pub struct PreviewSource {
    pub measurements: Measurements,
    pub next: usize,
    pub frames: Option<usize>,
}

impl FrameSource for PreviewSource {
    fn next_frame(&mut self) -> Result<Option<RenderFrame>> {
        if self.frames.is_some_and(|n| self.next >= n) {
            return Ok(None);
        }
        let mut f = preview::frame(&self.measurements, self.next);
        f.captured_unix_ns = Some(unix_ns());
        self.next += 1;
        Ok(Some(f))
    }
    fn rewind(&mut self) {
        self.next = 0;
    }
}

/// A scene as `--scene` names it: a built-in name or a TOML file.
pub fn preview_source(
    scene: Option<&str>,
    preset: Preset,
    frames: Option<usize>,
) -> std::result::Result<PreviewSource, String> {
    match scene {
        None | Some("default") | Some("preview") => Ok(PreviewSource {
            measurements: Measurements::preset(preset),
            next: 0,
            frames,
        }),
        Some(other) => Err(format!(
            "scene `{other}` is not the stand-in preview (default or preview)"
        )),
    }
}

/// What a headless sequence wrote.
#[derive(Debug, serde::Serialize)]
pub struct SequenceSummary {
    pub adapter: String,
    pub frames: usize,
    pub out: PathBuf,
    pub contact_sheet: PathBuf,
    pub width: u32,
    pub height: u32,
    /// Median draw + read-back time.
    pub median_frame_ms: f64,
}

/// Renders every frame of `src` to `out/frame_NNNN.png` plus `out/contact_sheet.png`.
pub fn render_sequence(
    r: &mut Renderer,
    src: &mut dyn FrameSource,
    out: &Path,
) -> Result<SequenceSummary> {
    let mut images = Vec::new();
    let mut times = Vec::new();
    let mut last = Instant::now();
    while let Some(mut frame) = src.next_frame()? {
        let k = images.len();
        let fps = if k == 0 {
            "-".to_string()
        } else {
            format!("{:.1}", 1.0 / last.elapsed().as_secs_f64().max(1e-6))
        };
        last = Instant::now();
        let latency = frame
            .captured_unix_ns
            .map(|t| format!("{:.1} ms", unix_ns().saturating_sub(t) as f64 / 1e6))
            .unwrap_or_else(|| "-".into());
        if frame.overlay.is_empty() {
            frame.overlay = format!("Frame {k}  {fps} fps  latency {latency}");
        }
        let t0 = Instant::now();
        r.update(&frame);
        let img = r
            .render()?
            .ok_or_else(|| RenderError::Readback("off-screen render returned no image".into()))?;
        times.push(t0.elapsed());
        let path = out.join(format!("frame_{k:04}.png"));
        super::write_png(&path, &img)?;
        eprintln!(
            "frame {k}: {} ms -> {}",
            t0.elapsed().as_millis(),
            path.display()
        );
        images.push(img);
    }
    if images.is_empty() {
        return Err(RenderError::Blank("the frame source gave no frames".into()));
    }
    let sheet = super::contact_sheet(&images)?;
    let sheet_path = out.join("contact_sheet.png");
    super::write_png(&sheet_path, &sheet)?;
    let (width, height) = r.size();
    Ok(SequenceSummary {
        adapter: r.adapter_name(),
        frames: images.len(),
        out: out.to_path_buf(),
        contact_sheet: sheet_path,
        width,
        height,
        median_frame_ms: median_ms(&times),
    })
}

/// The median of frame times, in ms (NaN when there are none).
pub fn median_ms(times: &[Duration]) -> f64 {
    if times.is_empty() {
        return f64::NAN;
    }
    let ms: Vec<f64> = times.iter().map(|d| d.as_secs_f64() * 1e3).collect();
    crate::stats::median(&ms)
}
