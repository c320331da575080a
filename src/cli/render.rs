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

/// Frame `k` of a scene (built-in name or TOML file): its garment simulated for `k`
/// frames (after settling on the rest pose) on the avatar moved by the scene's motion
/// (`walk`: the checked-in walk recording through retargeting and skinning; `static`:
/// the rest pose), drawn with its stress map.
pub fn scene_frame(scene: &str, body: Option<Preset>, k: usize) -> anyhow::Result<RenderFrame> {
    use crate::drive::{DriverOptions, PoseTrack, SceneSim};
    let sc = crate::cli::demo::resolve_scene(scene)?;
    let mut sim = SceneSim::new(
        &sc,
        body.map(Measurements::preset),
        DriverOptions::default(),
    )?;
    let walk = sc.body.motion == "walk";
    let track = if walk {
        Some(PoseTrack::load(
            &crate::drive::default_recording(),
            sim.driver.rest,
            sim.driver.options.blend_in_s,
        )?)
    } else {
        None
    };
    let dt = sim.cloth.settings.dt;
    for i in 0..k {
        if let Some(t) = &track {
            let p = t.pose_at((i + 1) as f32 * dt);
            sim.driver.set_pose(&p);
        }
        sim.step_cloth(dt);
    }
    let strain: Vec<[f32; 2]> = sim.strain().iter().map(|e| e.to_array()).collect();
    let garment = render::GarmentData {
        positions: sim.positions().to_vec(),
        triangles: sim.cloth.tris.clone(),
        shading: render::GarmentShading::Strain {
            eta: strain,
            limit: sim.strain_limit,
        },
    };
    let skeleton = sim.driver.pose.world_positions;
    let (p, n, t) = sim.driver.skin_all();
    Ok(RenderFrame {
        body: Some(render::MeshData {
            positions: p.to_vec(),
            normals: n.to_vec(),
            triangles: t.to_vec(),
        }),
        garment: Some(garment),
        skeleton: Some(skeleton),
        overlay: String::new(),
        acknowledgment: sc
            .garment
            .file
            .as_deref()
            .and_then(render::acknowledgment_for),
        captured_unix_ns: None,
    })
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

pub fn snapshot(argv: Vec<String>) -> anyhow::Result<()> {
    let a: SnapshotArgs = super::parse(argv)?;
    let mut frame = match a.scene.as_deref() {
        Some("preview") => {
            let mut src = scene_source(Some("preview"), a.body.unwrap_or(Preset::Standard), None)?;
            src.next = a.frame;
            src.next_frame()?.context("the scene has no frames")?
        }
        name => scene_frame(name.unwrap_or("tshirt"), a.body, a.frame)?,
    };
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
    #[command(flatten)]
    flags: crate::cli::demo::RenderFlags,
    /// Open a borderless full-screen window.
    #[arg(long, conflicts_with = "headless")]
    fullscreen: bool,
    /// Render a file written by `--record-out` (sim or demo) instead of the live stream.
    #[arg(long)]
    replay: Option<PathBuf>,
    /// Draw the stand-in preview sequence (no sim needed).
    #[arg(long)]
    preview: bool,
    /// Scene whose avatar the received joint transforms skin (its measurements).
    #[arg(long, default_value = "tshirt")]
    scene: String,
    /// Body measurements (a preset name or key=value list), overriding the scene's.
    #[arg(long)]
    measurements: Option<String>,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Headless: write every n-th drawn frame as PNG (0 = only the contact sheet).
    #[arg(long, default_value_t = 1)]
    png_every: u64,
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

/// `tryon render`: the render process (frames of `--session`), or `--replay FILE.mcap`,
/// or `--preview`.
pub fn render(argv: Vec<String>) -> anyhow::Result<()> {
    let a: RenderArgs = super::parse(argv)?;
    let m = match &a.measurements {
        Some(t) => crate::cli::demo::parse_measurements(t)?,
        None => crate::cli::demo::resolve_scene(&a.scene)?.measurements()?,
    };
    let headless = a.flags.headless() && !a.fullscreen;
    let window_opts = render::window::WindowOptions {
        width: a.width,
        height: a.height,
        fullscreen: a.fullscreen,
        stress_map: !a.no_stress,
        skeleton: a.skeleton,
        seconds: a.seconds,
    };
    let mut sink_opts = SinkOptions::new(&a.flags.out);
    sink_opts.width = a.width;
    sink_opts.height = a.height;
    sink_opts.measurements = m;
    sink_opts.png_every = a.png_every;
    sink_opts.stress_map = !a.no_stress;
    sink_opts.skeleton = a.skeleton;
    if a.preview || a.replay.is_some() {
        let mut src: Box<dyn FrameSource> = match &a.replay {
            Some(path) => Box::new(crate::cli::record::ReplayFrames::open(path, &m)?),
            None => Box::new(PreviewSource {
                measurements: m,
                next: 0,
                frames: a.flags.process.frames.map(|n| n as usize).or(Some(12)),
            }),
        };
        if !headless {
            return render::window::run_window(window_opts, src);
        }
        std::fs::create_dir_all(&a.flags.out)
            .with_context(|| format!("creating {}", a.flags.out.display()))?;
        let mut r = Renderer::new_headless(a.width, a.height)?;
        eprintln!("adapter: {}", r.adapter_name());
        r.options.stress_map = !a.no_stress;
        r.options.skeleton = a.skeleton;
        r.hold_framing = true;
        let summary = render_sequence(&mut r, src.as_mut(), &a.flags.out)?;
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
        let mut sink = RenderSink::start(sink_opts)?;
        crate::cli::demo::run_render_process(&a.flags, &mut sink)?;
        let s = sink.finish()?;
        eprintln!(
            "render: {} frames drawn ({} PNGs) into {}, draw + read-back p50 {:.1} ms",
            s.frames_drawn,
            s.pngs_written,
            s.out.display(),
            s.frame_ms.map_or(0.0, |p| p.p50_us / 1e3)
        );
        if let Some(path) = &a.flags.process.report_out {
            // The render process's report gets the draw thread's figures beside the latency.
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let mut v: serde_json::Value = serde_json::from_str(&text)?;
            v["draw"] = serde_json::to_value(&s)?;
            std::fs::write(path, serde_json::to_string_pretty(&v)?)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        if a.json {
            println!("{}", serde_json::to_string(&s)?);
        }
        return Ok(());
    }
    // Window: the transport loop runs on a thread (own node), the window on this one.
    let mailbox = Arc::new(Mailbox::default());
    let mb = mailbox.clone();
    let flags = a.flags.clone();
    let t = std::thread::spawn(move || {
        let mut sink = RenderSink::mailbox_only(mb.clone());
        let r = crate::cli::demo::run_render_process(&flags, &mut sink);
        mb.done.store(true, Ordering::SeqCst);
        r
    });
    let avatar = crate::avatar::body::build_parametric(&m, crate::measurements::RestPose::A, 6000)?;
    let skinner = crate::avatar::lbs::Skinner::new(&avatar)?;
    let src = MailboxSource { mailbox, skinner };
    let r = render::window::run_window(window_opts, Box::new(src));
    crate::process::stop_flag().store(true, Ordering::SeqCst);
    let t = t
        .join()
        .map_err(|_| anyhow::anyhow!("the render loop panicked"))?;
    r.and(t)
}

/// The window's frame source when frames come from the transport thread.
struct MailboxSource {
    mailbox: Arc<Mailbox>,
    skinner: crate::avatar::lbs::Skinner,
}

impl FrameSource for MailboxSource {
    fn next_frame(&mut self) -> anyhow::Result<Option<RenderFrame>> {
        let f = {
            let mut g = self.mailbox.slot.lock().unwrap_or_else(|p| p.into_inner());
            g.0.take()
        };
        Ok(f.map(|f| build_frame(&f, &mut self.skinner, None)))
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

// ---------------------------------------------------------------------------------------
// The render stage of the pipeline: frames from the transport drawn on a thread of its own.

use crate::payload::{BodyPayload, FrameHeader};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};

/// How the render stage draws.
#[derive(Debug, Clone)]
pub struct SinkOptions {
    /// Folder for `frame_NNNN.png` and `contact_sheet.png`.
    pub out: PathBuf,
    pub headless: bool,
    pub width: u32,
    pub height: u32,
    /// Body measurements of the avatar the received joint transforms skin.
    pub measurements: Measurements,
    /// Write every n-th drawn frame as PNG (0 = none; the contact sheet is still written).
    pub png_every: u64,
    pub stress_map: bool,
    pub skeleton: bool,
}

impl SinkOptions {
    pub fn new(out: &Path) -> Self {
        Self {
            out: out.to_path_buf(),
            headless: true,
            width: 1280,
            height: 720,
            measurements: Measurements::preset(Preset::Standard),
            png_every: 1,
            stress_map: true,
            skeleton: false,
        }
    }
}

/// One received frame, owned (the transport's sample is released before drawing).
#[derive(Debug, Clone, Default)]
struct OwnedFrame {
    header: FrameHeader,
    body: Option<BodyPayload>,
    positions: Vec<glam::Vec3>,
    strain: Vec<[f32; 2]>,
    triangles: Arc<Vec<[u32; 3]>>,
}

#[derive(Default)]
struct Mailbox {
    /// The newest frame not drawn yet (an older undrawn one is replaced: render shows the newest).
    slot: Mutex<(Option<OwnedFrame>, Vec<OwnedFrame>)>,
    cv: Condvar,
    done: AtomicBool,
    /// Set by the draw thread when it stopped (error or window closed).
    closed: AtomicBool,
}

/// What the draw thread did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SinkSummary {
    pub adapter: String,
    pub frames_received: u64,
    /// Frames replaced by a newer one before they could be drawn.
    pub frames_superseded: u64,
    pub frames_drawn: u64,
    pub pngs_written: u64,
    pub out: PathBuf,
    pub contact_sheet: Option<PathBuf>,
    /// Draw + read-back time per frame (the renderer's own frame time), ms.
    pub frame_ms: Option<crate::process::latency::Percentiles>,
    pub width: u32,
    pub height: u32,
}

/// The pipeline's [`crate::process::FrameSink`]: `show` copies the frame into a mailbox
/// and returns at once; a draw thread skins the avatar from the received joint transforms,
/// draws body + garment (stress map) with the one [`Renderer`], writes PNG frames and at
/// the end a contact sheet. So the render loop keeps taking frames off the transport (and
/// stamping their arrival) while a frame is being drawn, as a kiosk's vsync-driven draw
/// loop would.
pub struct RenderSink {
    mailbox: Arc<Mailbox>,
    thread: Option<std::thread::JoinHandle<anyhow::Result<SinkSummary>>>,
    triangles: Arc<Vec<[u32; 3]>>,
    received: u64,
    superseded: u64,
}

impl RenderSink {
    /// Starts the draw thread (it opens the adapter and builds the avatar first).
    pub fn start(opts: SinkOptions) -> anyhow::Result<Self> {
        std::fs::create_dir_all(&opts.out)
            .with_context(|| format!("creating {}", opts.out.display()))?;
        let mailbox = Arc::new(Mailbox::default());
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<anyhow::Result<String>>();
        let mb = mailbox.clone();
        let thread = std::thread::Builder::new()
            .name("draw".into())
            .spawn(move || {
                // Below the latency-critical loops; the rasteriser's workers inherit it.
                crate::process::realtime::set_thread_nice(
                    crate::process::realtime::BACKGROUND_NICE,
                );
                crate::process::realtime::pin(crate::process::realtime::Cores::Others);
                let r = draw_loop(&opts, &mb, &ready_tx);
                mb.closed.store(true, Ordering::SeqCst);
                if let Err(e) = &r {
                    let _ = ready_tx.send(Err(anyhow::anyhow!("{e:#}")));
                }
                r
            })?;
        match ready_rx.recv() {
            Ok(Ok(adapter)) => eprintln!("render: adapter {adapter}"),
            other => {
                let e = match other {
                    Ok(Err(e)) => e,
                    _ => anyhow::anyhow!("the draw thread ended before it was ready"),
                };
                let _ = thread.join();
                return Err(e);
            }
        }
        Ok(Self {
            mailbox,
            thread: Some(thread),
            triangles: Arc::new(Vec::new()),
            received: 0,
            superseded: 0,
        })
    }

    /// A sink that only fills `mailbox` (the window's draw loop takes from it).
    fn mailbox_only(mailbox: Arc<Mailbox>) -> Self {
        Self {
            mailbox,
            thread: None,
            triangles: Arc::new(Vec::new()),
            received: 0,
            superseded: 0,
        }
    }

    /// Draws what is left, writes the contact sheet and returns what was done.
    pub fn finish(mut self) -> anyhow::Result<SinkSummary> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> anyhow::Result<SinkSummary> {
        self.mailbox.done.store(true, Ordering::SeqCst);
        self.mailbox.cv.notify_all();
        let Some(t) = self.thread.take() else {
            anyhow::bail!("the render sink was already finished");
        };
        let mut s = t
            .join()
            .map_err(|_| anyhow::anyhow!("the draw thread panicked"))??;
        s.frames_received = self.received;
        s.frames_superseded = self.superseded;
        Ok(s)
    }
}

impl Drop for RenderSink {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.finish_inner();
        }
    }
}

impl crate::process::FrameSink for RenderSink {
    fn show(
        &mut self,
        frame: &crate::process::RenderFrame<'_>,
    ) -> std::result::Result<bool, crate::process::StageError> {
        if self.mailbox.closed.load(Ordering::SeqCst) {
            return Ok(false);
        }
        if self.triangles.as_slice() != frame.triangles {
            self.triangles = Arc::new(frame.triangles.to_vec());
        }
        self.received += 1;
        let mut g = self.mailbox.slot.lock().unwrap_or_else(|p| p.into_inner());
        let mut f = g.1.pop().unwrap_or_default();
        f.header = *frame.header;
        f.body = frame.body.copied();
        f.positions.clear();
        f.positions.extend(
            frame
                .garment
                .positions
                .iter()
                .map(|p| glam::Vec3::from_array(*p)),
        );
        f.strain.clear();
        f.strain.extend_from_slice(frame.garment.strain);
        f.triangles = self.triangles.clone();
        if let Some(old) = g.0.replace(f) {
            self.superseded += 1;
            g.1.push(old);
        }
        drop(g);
        self.mailbox.cv.notify_one();
        Ok(true)
    }
}

/// The draw thread: newest frame → skin → draw → PNG; contact sheet at the end.
fn draw_loop(
    opts: &SinkOptions,
    mb: &Mailbox,
    ready: &std::sync::mpsc::Sender<anyhow::Result<String>>,
) -> anyhow::Result<SinkSummary> {
    let mut r = Renderer::new_headless(opts.width, opts.height)?;
    r.options.stress_map = opts.stress_map;
    r.options.skeleton = opts.skeleton;
    let avatar = crate::avatar::body::build_parametric(
        &opts.measurements,
        crate::measurements::RestPose::A,
        6000,
    )?;
    let mut skinner = crate::avatar::lbs::Skinner::new(&avatar)?;
    let _ = ready.send(Ok(r.adapter_name()));
    let mut thumbs: Vec<(u64, render::Image)> = Vec::new();
    let mut times = Vec::new();
    let mut summary = SinkSummary {
        adapter: r.adapter_name(),
        out: opts.out.clone(),
        width: opts.width,
        height: opts.height,
        ..SinkSummary::default()
    };
    let mut last_draw: Option<Instant> = None;
    loop {
        let f = {
            let mut g = mb.slot.lock().unwrap_or_else(|p| p.into_inner());
            loop {
                if let Some(f) = g.0.take() {
                    break Some(f);
                }
                if mb.done.load(Ordering::SeqCst) {
                    break None;
                }
                g = mb
                    .cv
                    .wait_timeout(g, Duration::from_millis(50))
                    .unwrap_or_else(|p| p.into_inner())
                    .0;
            }
        };
        let Some(f) = f else { break };
        let t0 = Instant::now();
        let fps = last_draw.map(|l| 1.0 / l.elapsed().as_secs_f64().max(1e-6));
        last_draw = Some(Instant::now());
        let frame = build_frame(&f, &mut skinner, fps);
        r.update(&frame);
        let img = r.render()?.context("off-screen render returned no image")?;
        times.push(t0.elapsed().as_nanos() as u64);
        let k = summary.frames_drawn;
        if opts.png_every > 0 && k.is_multiple_of(opts.png_every) {
            let path = opts.out.join(format!("frame_{k:04}.png"));
            render::write_png(&path, &img)?;
            summary.pngs_written += 1;
        }
        thumbs.push((k, img.downscale(320)));
        summary.frames_drawn += 1;
        if summary.frames_drawn.is_multiple_of(30) {
            eprintln!("render: {} frames drawn", summary.frames_drawn);
        }
        let mut g = mb.slot.lock().unwrap_or_else(|p| p.into_inner());
        if g.1.len() < 4 {
            g.1.push(f);
        }
    }
    if !thumbs.is_empty() {
        // At most 16 frames, evenly spread over the run.
        let n = thumbs.len();
        let pick: Vec<render::Image> = (0..n.min(16))
            .map(|i| thumbs[i * n / n.min(16)].1.clone())
            .collect();
        let sheet = render::contact_sheet(&pick)?;
        let path = opts.out.join("contact_sheet.png");
        render::write_png(&path, &sheet)?;
        summary.contact_sheet = Some(path);
    }
    summary.frame_ms = Some(crate::process::latency::percentiles(&times));
    Ok(summary)
}

/// A received frame as the renderer draws it: the avatar skinned from the joint
/// transforms, the garment with its strain, the on-screen line.
fn build_frame(
    f: &OwnedFrame,
    skinner: &mut crate::avatar::lbs::Skinner,
    fps: Option<f64>,
) -> RenderFrame {
    let body = f.body.map(|b| {
        let pose = crate::drive::joint_pose_from_body(&b);
        skinner.skin_kinect(&pose);
        render::MeshData {
            positions: skinner.positions.clone(),
            normals: skinner.normals.clone(),
            triangles: skinner.triangles().to_vec(),
        }
    });
    let fps = fps
        .map(|v| format!("{v:.1} FPS"))
        .unwrap_or_else(|| "- FPS".into());
    let s = &f.header.stamps;
    let latency = if s.render_received_ns >= s.capture_published_ns && s.capture_published_ns > 0 {
        format!(
            "{:.1} MS",
            (s.render_received_ns - s.capture_published_ns) as f64 / 1e6
        )
    } else {
        "-".into()
    };
    RenderFrame {
        body,
        garment: Some(render::GarmentData {
            positions: f.positions.clone(),
            triangles: f.triangles.as_ref().clone(),
            shading: render::GarmentShading::Strain {
                eta: f.strain.clone(),
                limit: 0.1,
            },
        }),
        skeleton: f.body.map(|b| std::array::from_fn(|j| b.position(j))),
        overlay: format!("FRAME {}  {fps}  LATENCY {latency}", f.header.sequence),
        acknowledgment: None,
        captured_unix_ns: None,
    }
}
