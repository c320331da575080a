//! `tryon render`, `tryon snapshot` and `tryon bench render`: flags in, the render
//! library ([`crate::render`], [`crate::pipeline`], [`crate::simulate::snapshot`]) called,
//! results printed.

use crate::measurements::{Measurements, Preset};
use crate::process::spec::RenderSpec;
use crate::render::replay::ReplayFrames;
use crate::render::sequence::{render_sequence, PreviewSource};
use crate::render::{window, FrameSource, Renderer};
use anyhow::Context;
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(about = "render one frame of a scene to PNG without starting processes")]
struct SnapshotArgs {
    /// Scene name or FILE.toml (default: the built-in scene); `preview` for the stand-in.
    #[arg(long)]
    scene: Option<String>,
    /// Which frame of the scene's motion.
    #[arg(long, default_value_t = 0, value_parser = super::count::<usize, 0, {crate::simulate::MAX_SNAPSHOT_FRAME as u64}>)]
    frame: usize,
    /// Output PNG.
    #[arg(long, default_value = "snapshot.png")]
    out: PathBuf,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Body measurements preset (default: the scene's).
    #[arg(long, value_enum)]
    body: Option<Preset>,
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

/// `tryon snapshot`
pub fn snapshot(argv: Vec<String>) -> anyhow::Result<()> {
    let a: SnapshotArgs = super::parse(argv)?;
    let s = crate::simulate::snapshot(&crate::simulate::SnapshotOptions {
        scene: a.scene,
        frame: a.frame,
        out: a.out,
        width: a.width,
        height: a.height,
        body: a.body,
        stress_map: !a.no_stress,
        skeleton: a.skeleton,
    })?;
    if a.json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        eprintln!("wrote {} ({}x{})", s.out.display(), s.width, s.height);
    }
    Ok(())
}

#[derive(Parser, Debug)]
#[command(about = "draw body and garment frames in a window or headless to PNG")]
struct RenderArgs {
    #[command(flatten)]
    spec: RenderSpec,
    /// Open a borderless full-screen window.
    #[arg(long, conflicts_with = "headless")]
    fullscreen: bool,
    /// Render a file written by `--record-out` (sim or demo) instead of the live stream.
    #[arg(long)]
    replay: Option<PathBuf>,
    /// Draw the stand-in preview sequence (no sim needed).
    #[arg(long)]
    preview: bool,
    /// The body of `--preview`, and of a `--replay` file that names none (a preset name
    /// or key=value list). The live stream's body comes with the garment from the sim.
    #[arg(long)]
    measurements: Option<String>,
    /// Window only: quit after this many seconds (for scripted screenshots).
    #[arg(long)]
    seconds: Option<f32>,
    #[arg(long)]
    json: bool,
}

/// `tryon render`: the render process (frames of `--session`), or `--replay FILE.mcap`,
/// or `--preview`.
pub fn render(argv: Vec<String>) -> anyhow::Result<()> {
    let a: RenderArgs = super::parse(argv)?;
    let m = a
        .measurements
        .as_deref()
        .map(Measurements::parse)
        .transpose()
        .context("--measurements")?;
    let headless = a.spec.is_headless() && !a.fullscreen;
    let window_opts = window::WindowOptions {
        width: a.spec.width,
        height: a.spec.height,
        fullscreen: a.fullscreen,
        stress_map: !a.spec.no_stress,
        skeleton: a.spec.skeleton,
        seconds: a.seconds,
    };
    if a.preview || a.replay.is_some() {
        let mut src: Box<dyn FrameSource> = match &a.replay {
            Some(path) => {
                let fallback = m.map(|m| {
                    let d = crate::payload::AvatarDescriptor::default();
                    crate::payload::AvatarDescriptor::new(
                        &m,
                        d.body_vertices as usize,
                        d.rest_pose(),
                        d.strain_limit,
                    )
                });
                Box::new(ReplayFrames::open(path, fallback.as_ref())?)
            }
            None => Box::new(PreviewSource {
                measurements: m.unwrap_or(Measurements::preset(Preset::Standard)),
                next: 0,
                frames: a.spec.process.frames.map(|n| n as usize).or(Some(12)),
            }),
        };
        if !headless {
            return Ok(window::run_window(window_opts, src)?);
        }
        std::fs::create_dir_all(&a.spec.out)
            .with_context(|| format!("creating {}", a.spec.out.display()))?;
        let mut r = Renderer::new_headless(a.spec.width, a.spec.height)?;
        eprintln!("adapter: {}", r.adapter_name());
        r.options.stress_map = !a.spec.no_stress;
        r.options.skeleton = a.spec.skeleton;
        r.hold_framing = true;
        let summary = render_sequence(&mut r, src.as_mut(), &a.spec.out)?;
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
        return Ok(());
    }
    if headless {
        let s = crate::pipeline::render_process_headless(&a.spec)?;
        if a.json {
            println!("{}", serde_json::to_string(&s)?);
        }
        return Ok(());
    }
    Ok(crate::pipeline::render_process_window(
        &a.spec,
        window_opts,
    )?)
}

#[derive(Parser, Debug)]
#[command(about = "headless frame time of the renderer (draw + read-back) on the default scene")]
struct BenchArgs {
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Timed frames (after 3 warm-up frames).
    #[arg(long, default_value_t = 15, value_parser = super::count::<usize, 1, 10000>)]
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
    let report = crate::bench::render::run(&crate::bench::render::RenderBenchOptions {
        width: a.width,
        height: a.height,
        frames: a.frames,
        samples: a.samples,
    })?;
    if a.json {
        println!("{report}");
    } else {
        eprintln!(
            "render {}x{} on {}: median {:.1} ms per frame (min {:.1}, max {:.1}) over {} frames, {} triangles",
            a.width,
            a.height,
            report["adapter"].as_str().unwrap_or("?"),
            report["median_frame_ms"].as_f64().unwrap_or(f64::NAN),
            report["min_frame_ms"].as_f64().unwrap_or(f64::NAN),
            report["max_frame_ms"].as_f64().unwrap_or(f64::NAN),
            a.frames,
            report["triangles"]
        );
    }
    Ok(())
}
