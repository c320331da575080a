//! `tryon render`, `tryon snapshot` and `tryon bench render`.
//!
//! Frames come from a [`FrameSource`]; until the transport lands the only source is the
//! stand-in sequence of [`render::preview`] (rest-skeleton body, strained tube top). The
//! iceoryx2 subscriber plugs in as another `FrameSource`.

use crate::measurements::{Measurements, Preset};
use crate::render::{self, preview, RenderFrame, Renderer};
use anyhow::Context;
use clap::Parser;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

pub use crate::render::FrameSource;

fn unix_ns() -> u64 {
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
    fn next_frame(&mut self) -> anyhow::Result<Option<RenderFrame>> {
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
fn scene_source(
    scene: Option<&str>,
    preset: Preset,
    frames: Option<usize>,
) -> anyhow::Result<PreviewSource> {
    match scene {
        None | Some("default") | Some("preview") => Ok(PreviewSource {
            measurements: Measurements::preset(preset),
            next: 0,
            frames,
        }),
        Some(other) => anyhow::bail!(
            "scene `{other}`: only the built-in `default` scene (stand-in body and tube top) can be \
             drawn by this build; scene files and named garments need the scene module"
        ),
    }
}

#[derive(Parser, Debug)]
#[command(about = "render one frame of a scene to PNG without starting processes")]
struct SnapshotArgs {
    /// Scene name or FILE.toml (default: the built-in scene).
    #[arg(long)]
    scene: Option<String>,
    /// Which frame of the scene's motion.
    #[arg(long, default_value_t = 0)]
    frame: usize,
    /// Output PNG.
    #[arg(long, default_value = "snapshot.png")]
    out: PathBuf,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Body measurements preset.
    #[arg(long, value_enum, default_value_t = Preset::Standard)]
    body: Preset,
    /// Plain fabric shading instead of the stress map.
    #[arg(long)]
    no_stress: bool,
    /// Draw the skeleton overlay.
    #[arg(long)]
    skeleton: bool,
    /// Print one JSON object with what was written.
    #[arg(long)]
    json: bool,
}

pub fn snapshot(argv: Vec<String>) -> anyhow::Result<()> {
    let a: SnapshotArgs = super::parse(argv)?;
    let mut src = scene_source(a.scene.as_deref(), a.body, None)?;
    src.next = a.frame;
    let mut frame = src.next_frame()?.context("the scene has no frames")?;
    frame.overlay = format!("TRYON SNAPSHOT  FRAME {}", a.frame);
    let mut r = Renderer::new_headless(a.width, a.height)?;
    eprintln!("adapter: {}", r.adapter_name());
    r.options.stress_map = !a.no_stress;
    r.options.skeleton = a.skeleton;
    r.update(&frame);
    let img = r.render()?.context("off-screen render returned no image")?;
    let stats = render::check_picture(&img)?;
    render::write_png(&a.out, &img)?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "out": a.out, "width": img.width, "height": img.height,
                "adapter": r.adapter_name(), "distinct_colours": stats.distinct_colours,
                "foreground_share": stats.foreground_share,
            })
        );
    } else {
        eprintln!("wrote {} ({}x{})", a.out.display(), img.width, img.height);
    }
    Ok(())
}

#[derive(Parser, Debug)]
#[command(about = "draw body and garment frames in a window or headless to PNG")]
struct RenderArgs {
    /// Render off-screen to PNG frames in --out.
    #[arg(long, conflicts_with_all = ["window", "fullscreen"])]
    headless: bool,
    /// Open a window (the kiosk view).
    #[arg(long)]
    window: bool,
    /// Open a borderless full-screen window.
    #[arg(long)]
    fullscreen: bool,
    /// Output folder for --headless.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Scene name or FILE.toml (default: the built-in scene).
    #[arg(long)]
    scene: Option<String>,
    /// Frames to render headless (the window runs until closed).
    #[arg(long, default_value_t = 12)]
    frames: usize,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    #[arg(long, value_enum, default_value_t = Preset::Standard)]
    body: Preset,
    #[arg(long)]
    no_stress: bool,
    #[arg(long)]
    skeleton: bool,
    /// Window only: quit after this many seconds (for scripted screenshots).
    #[arg(long)]
    seconds: Option<f32>,
    #[arg(long)]
    json: bool,
}

pub fn render(argv: Vec<String>) -> anyhow::Result<()> {
    let a: RenderArgs = super::parse(argv)?;
    if a.window || a.fullscreen {
        let src = scene_source(a.scene.as_deref(), a.body, None)?;
        return render::window::run_window(
            render::window::WindowOptions {
                width: a.width,
                height: a.height,
                fullscreen: a.fullscreen,
                stress_map: !a.no_stress,
                skeleton: a.skeleton,
                seconds: a.seconds,
            },
            Box::new(src),
        );
    }
    if !a.headless {
        anyhow::bail!("say where to draw: --window, --fullscreen, or --headless --out DIR");
    }
    let out = a.out.context("--headless needs --out DIR")?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut src = scene_source(a.scene.as_deref(), a.body, Some(a.frames))?;
    let mut r = Renderer::new_headless(a.width, a.height)?;
    eprintln!("adapter: {}", r.adapter_name());
    r.options.stress_map = !a.no_stress;
    r.options.skeleton = a.skeleton;
    r.hold_framing = true;
    let summary = render_sequence(&mut r, &mut src, &out)?;
    if a.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        eprintln!(
            "wrote {} frames and {} (median {:.1} ms per frame)",
            summary.frames,
            summary.contact_sheet.display(),
            summary.median_frame_ms
        );
    }
    Ok(())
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
) -> anyhow::Result<SequenceSummary> {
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
            .map(|t| format!("{:.1} MS", unix_ns().saturating_sub(t) as f64 / 1e6))
            .unwrap_or_else(|| "-".into());
        if frame.overlay.is_empty() {
            frame.overlay = format!("FRAME {k}  {fps} FPS  LATENCY {latency}");
        }
        let t0 = Instant::now();
        r.update(&frame);
        let img = r.render()?.context("off-screen render returned no image")?;
        times.push(t0.elapsed());
        let path = out.join(format!("frame_{k:04}.png"));
        render::write_png(&path, &img)?;
        eprintln!(
            "frame {k}: {} ms -> {}",
            t0.elapsed().as_millis(),
            path.display()
        );
        images.push(img);
    }
    anyhow::ensure!(!images.is_empty(), "the frame source gave no frames");
    let sheet = render::contact_sheet(&images)?;
    let sheet_path = out.join("contact_sheet.png");
    render::write_png(&sheet_path, &sheet)?;
    let (width, height) = r.size();
    Ok(SequenceSummary {
        adapter: r.adapter_name(),
        frames: images.len(),
        out: out.to_path_buf(),
        contact_sheet: sheet_path,
        width,
        height,
        median_frame_ms: median_ms(&mut times),
    })
}

fn median_ms(times: &mut [Duration]) -> f64 {
    times.sort();
    times
        .get(times.len() / 2)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(f64::NAN)
}

#[derive(Parser, Debug)]
#[command(about = "headless frame time of the renderer (draw + read-back) on the default scene")]
struct BenchArgs {
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Timed frames (after 3 warm-up frames).
    #[arg(long, default_value_t = 15)]
    frames: usize,
    /// Samples per pixel: 4 (multisampled, as rendered by default) or 1.
    #[arg(long, default_value_t = 4)]
    samples: u32,
    #[arg(long)]
    json: bool,
}

/// `tryon bench render`: median, min and max of draw + read-back, and of the CPU-side
/// scene building alone, on the default scene.
pub fn bench_render(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchArgs = super::parse(argv)?;
    anyhow::ensure!(a.frames > 0, "--frames must be at least 1");
    let m = Measurements::preset(Preset::Standard);
    let mut r = Renderer::new_headless_with_samples(a.width, a.height, a.samples)?;
    eprintln!(
        "adapter: {} ({} samples per pixel)",
        r.adapter_name(),
        r.samples()
    );
    let frames: Vec<RenderFrame> = (0..8).map(|k| preview::frame(&m, k)).collect();
    let mut times = Vec::new();
    for k in 0..a.frames + 3 {
        let f = &frames[k % frames.len()];
        let t0 = Instant::now();
        r.update(f);
        r.render()?.context("off-screen render returned no image")?;
        if k >= 3 {
            times.push(t0.elapsed());
        }
    }
    let mut cpu = Vec::new();
    for f in &frames {
        let t0 = Instant::now();
        let _ = render::mesh::scene_vertices(f, true, true, true)?;
        cpu.push(t0.elapsed());
    }
    let min = times
        .iter()
        .min()
        .copied()
        .unwrap_or_default()
        .as_secs_f64()
        * 1e3;
    let max = times
        .iter()
        .max()
        .copied()
        .unwrap_or_default()
        .as_secs_f64()
        * 1e3;
    let median = median_ms(&mut times);
    let tris = frames[0].body.as_ref().map_or(0, |b| b.triangles.len())
        + frames[0].garment.as_ref().map_or(0, |g| g.triangles.len());
    let report = serde_json::json!({
        "bench": "render", "adapter": r.adapter_name(), "samples": r.samples(),
        "width": a.width, "height": a.height, "frames": a.frames, "triangles": tris,
        "median_frame_ms": median, "min_frame_ms": min, "max_frame_ms": max,
        "median_vertex_build_ms": median_ms(&mut cpu),
    });
    if a.json {
        println!("{report}");
    } else {
        eprintln!(
            "render {}x{} on {}: median {median:.1} ms per frame (min {min:.1}, max {max:.1}) over {} frames, {tris} triangles",
            a.width,
            a.height,
            r.adapter_name(),
            a.frames
        );
    }
    Ok(())
}
