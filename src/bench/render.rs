//! `tryon bench render`: the renderer's headless frame time (draw + read-back) on the
//! stand-in preview scene, and the CPU-side scene building alone.

use super::{BenchError, Result};
use crate::measurements::{Measurements, Preset};
use crate::render::sequence::median_ms;
use crate::render::{mesh, preview, RenderError, RenderFrame, Renderer};
use serde_json::{json, Value};
use std::time::Instant;

/// What `tryon bench render` draws.
#[derive(Debug, Clone, Copy)]
pub struct RenderBenchOptions {
    pub width: u32,
    pub height: u32,
    /// Timed frames (after 3 warm-up frames).
    pub frames: usize,
    /// Samples per pixel: 4 (multisampled, as rendered by default) or 1.
    pub samples: u32,
}

/// Median, min and max of draw + read-back over `frames` frames, and the median of the
/// CPU-side vertex building, as one JSON object.
pub fn run(o: &RenderBenchOptions) -> Result<Value> {
    if o.frames == 0 {
        return Err(BenchError::Invalid("--frames must be at least 1".into()));
    }
    let m = Measurements::preset(Preset::Standard);
    let mut r = Renderer::new_headless_with_samples(o.width, o.height, o.samples)?;
    eprintln!(
        "adapter: {} ({} samples per pixel)",
        r.adapter_name(),
        r.samples()
    );
    let frames: Vec<RenderFrame> = (0..8).map(|k| preview::frame(&m, k)).collect();
    let mut times = Vec::new();
    for k in 0..o.frames + 3 {
        let f = &frames[k % frames.len()];
        let t0 = Instant::now();
        r.update(f);
        r.render()?
            .ok_or_else(|| RenderError::Readback("off-screen render returned no image".into()))?;
        if k >= 3 {
            times.push(t0.elapsed());
        }
    }
    let mut cpu = Vec::new();
    for f in &frames {
        let t0 = Instant::now();
        let _ = mesh::scene_vertices(f, true, true, true)?;
        cpu.push(t0.elapsed());
    }
    let ms = |d: Option<&std::time::Duration>| d.copied().unwrap_or_default().as_secs_f64() * 1e3;
    let tris = frames[0].body.as_ref().map_or(0, |b| b.triangles.len())
        + frames[0].garment.as_ref().map_or(0, |g| g.triangles.len());
    Ok(json!({
        "bench": "render", "adapter": r.adapter_name(), "samples": r.samples(),
        "width": o.width, "height": o.height, "frames": o.frames, "triangles": tris,
        "median_frame_ms": median_ms(&times),
        "min_frame_ms": ms(times.iter().min()),
        "max_frame_ms": ms(times.iter().max()),
        "median_vertex_build_ms": median_ms(&cpu),
    }))
}
