//! `tryon demo`, `tryon sim`, `tryon bench latency`, `tryon bench ipc`: the process
//! orchestration over iceoryx2 (or threads with `--in-process`).
//!
//! Plug-in points for the real stages (the only functions that change when they land):
//! [`build_pose_source`], [`build_sim_stages`], [`build_frame_sink`]. `tryon capture` and
//! `tryon render` (in `cli::pose` / `cli::render`) flatten [`ProcessArgs`] into their flags
//! and call [`run_capture_process`] / [`run_render_process`].

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Parser;

use crate::payload::{garment_slice_len, monotonic_ns, FrameHeader, FLAG_END_OF_STREAM};
use crate::process::capture::{run_capture, CaptureOptions, Pace};
use crate::process::latency::{percentiles, LatencyCollector, LatencyReport};
use crate::process::render::{run_render, RenderOptions};
use crate::process::sim::{run_sim, SimOptions};
use crate::process::{stop_flag, FrameSink, PoseFrameData, PoseSource, SimStages, SourcePoll};
use crate::transport::shm::ShmTransport;
use crate::transport::wait::Poller;
use crate::transport::{Publish, Subscribe, Topic, Transport};

// ---------------------------------------------------------------------------------------
// Plug-in points: the real stages.

/// The capture stage: replay of `recording` (default: the synthetic walk in
/// `recordings/`), cleaned. Used by `tryon demo --in-process`; `tryon capture` builds its
/// own ([`ReplaySource`] or [`UdpSource`]).
pub fn build_pose_source(recording: Option<&Path>) -> anyhow::Result<Box<dyn PoseSource + Send>> {
    let path = recording
        .map(Path::to_path_buf)
        .unwrap_or_else(crate::drive::default_recording);
    Ok(Box::new(ReplaySource::open(&path, false)?))
}

/// A scene by name or file; `tshirt` / `default` are the built-in `tshirt-walk`.
pub fn resolve_scene(scene: &str) -> anyhow::Result<crate::scene::Scene> {
    let name = match scene {
        "tshirt" | "default" => "tshirt-walk",
        other => other,
    };
    Ok(crate::scene::Scene::resolve(name)?)
}

/// `--measurements`: a preset name (slim, standard, strong, child) or a comma list of
/// `key=value` in metres over the standard preset (`height=1.8,chest=0.95`).
pub fn parse_measurements(text: &str) -> anyhow::Result<crate::measurements::Measurements> {
    use crate::measurements::{Measurements, Preset};
    use clap::ValueEnum;
    if let Ok(p) = Preset::from_str(text.trim(), true) {
        return Ok(Measurements::preset(p));
    }
    let mut v = serde_json::to_value(Measurements::preset(Preset::Standard))?;
    for kv in text.split(',').filter(|s| !s.trim().is_empty()) {
        let (k, val) = kv
            .split_once('=')
            .with_context(|| format!("--measurements: `{kv}` is not key=value or a preset"))?;
        let k = k.trim();
        let x: f64 = val
            .trim()
            .parse()
            .with_context(|| format!("--measurements: {k} = `{val}` is not a number"))?;
        match v.get_mut(k) {
            Some(slot) if slot.is_number() => *slot = serde_json::json!(x),
            _ => bail!("--measurements: unknown measurement `{k}`"),
        }
    }
    let m: Measurements = serde_json::from_value(v)?;
    m.validate().context("--measurements")?;
    Ok(m)
}

/// The sim stages for a scene (name or TOML file) and body measurements: the avatar
/// driven by the received poses and the scene's garment, settled on the rest pose.
pub fn build_sim_stages(
    scene: &str,
    measurements: Option<&str>,
) -> anyhow::Result<Box<dyn SimStages + Send>> {
    Ok(Box::new(build_scene_sim(scene, measurements)?))
}

/// [`build_sim_stages`] with its concrete type (timers, recording).
pub fn build_scene_sim(
    scene: &str,
    measurements: Option<&str>,
) -> anyhow::Result<crate::drive::SceneSim> {
    let sc = resolve_scene(scene)?;
    let m = measurements.map(parse_measurements).transpose()?;
    let sim = crate::drive::SceneSim::new(&sc, m, crate::drive::DriverOptions::default())
        .with_context(|| format!("building the sim stages of scene `{scene}`"))?;
    eprintln!(
        "sim: scene {} ({}, {} vertices, {} triangles), avatar {} vertices",
        sc.name,
        sim.garment_name,
        sim.cloth.x.len(),
        sim.cloth.tris.len(),
        sim.driver.skinner.vertex_count()
    );
    Ok(sim)
}

/// The render stage: PNG frames into `out` (+ contact sheet), drawn on a thread of its
/// own so the render loop keeps receiving while a frame is drawn.
pub fn build_frame_sink(
    headless: bool,
    out: &Path,
) -> anyhow::Result<crate::cli::render::RenderSink> {
    let mut opts = crate::cli::render::SinkOptions::new(out);
    if !headless {
        bail!("a window needs the main thread: use `tryon render --window` (or --headless)");
    }
    opts.headless = true;
    crate::cli::render::RenderSink::start(opts)
}

/// Capture from a recording: every frame cleaned, as fast as the capture loop asks (the
/// loop paces it); `looping` starts over at the end with a monotonic clock.
pub struct ReplaySource {
    replay: crate::capture::Replay,
    cleaner: crate::clean::Cleaner,
    pub path: PathBuf,
    pub frames_in: u64,
    deadline: Option<Instant>,
}

impl ReplaySource {
    pub fn open(path: &Path, looping: bool) -> anyhow::Result<Self> {
        let frames = crate::recording::PoseReader::open(path)?.read_all()?;
        if frames.is_empty() {
            bail!("{}: no pose frames to replay", path.display());
        }
        let replay =
            crate::capture::Replay::new(frames, crate::capture::Pace::AsFastAsPossible, looping)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        Ok(Self {
            replay,
            cleaner: crate::clean::Cleaner::new(crate::clean::CleanConfig::default()),
            path: path.to_path_buf(),
            frames_in: 0,
            deadline: None,
        })
    }

    /// Ends the stream after `seconds` of wall time.
    pub fn stop_after(&mut self, seconds: f64) {
        self.deadline = Some(Instant::now() + Duration::from_secs_f64(seconds));
    }

    pub fn clean_stats(&self) -> crate::clean::CleanStats {
        self.cleaner.stats
    }
}

/// A cleaned pose frame as the `pose` topic carries it.
pub fn pose_payload(f: &crate::pose::PoseFrame) -> crate::payload::PosePayload {
    let pos = f.joints.map(|s| s.position);
    let ori = f.joints.map(|s| s.orientation);
    let tracking = f.joints.map(|s| s.state as u8);
    crate::payload::PosePayload::from_joints(f.body_id, &pos, Some(&ori), &tracking)
}

impl PoseSource for ReplaySource {
    fn poll(&mut self) -> Result<SourcePoll, crate::process::StageError> {
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Ok(SourcePoll::End);
        }
        for f in self.replay.by_ref() {
            self.frames_in += 1;
            if let Some(c) = self.cleaner.clean(f) {
                return Ok(SourcePoll::Frame(PoseFrameData {
                    time_ns: c.timestamp_ns,
                    bodies: vec![pose_payload(&c)],
                }));
            }
        }
        Ok(SourcePoll::End)
    }
}

/// Live capture: JSON pose datagrams (`recording`'s `/pose` format) from a sensor bridge,
/// cleaned. Bad datagrams are counted by the listener.
pub struct UdpSource {
    pub listener: crate::capture::UdpListener,
    cleaner: crate::clean::Cleaner,
    deadline: Option<Instant>,
}

impl UdpSource {
    pub fn bind(addr: &str) -> anyhow::Result<Self> {
        let listener = crate::capture::UdpListener::bind(addr)
            .with_context(|| format!("cannot listen on {addr}"))?;
        Ok(Self {
            listener,
            cleaner: crate::clean::Cleaner::new(crate::clean::CleanConfig::default()),
            deadline: None,
        })
    }

    pub fn stop_after(&mut self, seconds: f64) {
        self.deadline = Some(Instant::now() + Duration::from_secs_f64(seconds));
    }

    pub fn clean_stats(&self) -> crate::clean::CleanStats {
        self.cleaner.stats
    }
}

impl PoseSource for UdpSource {
    fn poll(&mut self) -> Result<SourcePoll, crate::process::StageError> {
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Ok(SourcePoll::End);
        }
        match self.listener.recv(Duration::from_millis(2))? {
            None => Ok(SourcePoll::Pending),
            Some(f) => Ok(match self.cleaner.clean(f) {
                Some(c) => SourcePoll::Frame(PoseFrameData {
                    time_ns: c.timestamp_ns,
                    bodies: vec![pose_payload(&c)],
                }),
                None => SourcePoll::Pending,
            }),
        }
    }
}

// ---------------------------------------------------------------------------------------

/// Flags every process of the pipeline takes (flattened into capture / sim / render).
#[derive(clap::Args, Debug, Clone)]
pub struct ProcessArgs {
    /// Session name, part of every shared-memory service name: two demos with different
    /// sessions on one machine do not see each other.
    #[arg(long, default_value = "tryon")]
    pub session: String,
    /// Write this process's report as JSON to this file when it ends.
    #[arg(long)]
    pub report_out: Option<PathBuf>,
    /// Stop after this many frames.
    #[arg(long)]
    pub frames: Option<u64>,
}

fn write_json(path: &Path, v: &serde_json::Value) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let text = serde_json::to_string_pretty(v)?;
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// `--pace` of `tryon capture`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaceArg {
    /// At the recording's timestamps (× `--speed`).
    Recorded,
    /// As fast as frames can be read.
    Fast,
}

/// The flags `tryon capture` takes from this layer (flatten into its own Args).
#[derive(clap::Args, Debug, Clone)]
pub struct CaptureFlags {
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Replay pace.
    #[arg(long, value_enum, default_value = "recorded")]
    pub pace: PaceArg,
    /// Replay speed factor for `--pace recorded`.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Publish without waiting for a sim to subscribe (frames may be lost at the start).
    #[arg(long)]
    pub no_wait_for_sim: bool,
}

impl CaptureFlags {
    pub fn pace(&self) -> Pace {
        match self.pace {
            PaceArg::Recorded => Pace::Recorded { speed: self.speed },
            PaceArg::Fast => Pace::AsFastAsPossible,
        }
    }
}

/// The flags `tryon render` takes from this layer (flatten into its own Args).
#[derive(clap::Args, Debug, Clone)]
pub struct RenderFlags {
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Render in a window (default when a display is present).
    #[arg(long, conflicts_with = "headless")]
    pub window: bool,
    /// Render off-screen, writing PNG frames to `--out`.
    #[arg(long)]
    pub headless: bool,
    /// Folder for headless frames.
    #[arg(long, default_value = "frames")]
    pub out: PathBuf,
    /// Show every frame in order instead of the newest (frame dumps, tests).
    #[arg(long)]
    pub every_frame: bool,
}

impl RenderFlags {
    /// Headless when asked, or when no display is present and no window was asked for.
    pub fn headless(&self) -> bool {
        self.headless || (!self.window && !display_present())
    }
}

/// `tryon capture` body: publish `source` on the session until it ends or Ctrl-C.
pub fn run_capture_process(
    f: &CaptureFlags,
    source: &mut dyn PoseSource,
) -> anyhow::Result<crate::process::capture::CaptureReport> {
    let p = &f.process;
    let transport = ShmTransport::new(&p.session, &format!("capture-{}", std::process::id()))?;
    let opts = CaptureOptions {
        pace: f.pace(),
        max_frames: p.frames,
        wait_for_subscriber: !f.no_wait_for_sim,
        ..CaptureOptions::default()
    };
    crate::process::realtime::latency_critical("capture");
    let report = run_capture(&transport, source, &opts, &stop_flag())?;
    eprintln!("capture: {} frames published", report.frames_published);
    if let Some(path) = &p.report_out {
        write_json(path, &serde_json::to_value(&report)?)?;
    }
    Ok(report)
}

/// `tryon render` body: show frames of the session until end of stream or Ctrl-C; the
/// report (with the latency of every hop) goes to `--report-out`, its histogram beside it.
pub fn run_render_process(f: &RenderFlags, sink: &mut dyn FrameSink) -> anyhow::Result<()> {
    let p = &f.process;
    let transport = ShmTransport::new(&p.session, &format!("render-{}", std::process::id()))?;
    let opts = RenderOptions {
        every_frame: f.every_frame,
        max_frames: p.frames,
    };
    let mut latency = LatencyCollector::with_warmup(crate::process::latency::WARMUP_FRAMES);
    crate::process::realtime::latency_critical("render");
    let report = run_render(&transport, sink, &opts, &stop_flag(), &mut latency)?;
    eprintln!("render: {} frames shown", report.frames_shown);
    if let Some(path) = &p.report_out {
        let lat = latency.report();
        let png = path.with_extension("png");
        crate::process::plot::write_histogram(&latency, &png)
            .with_context(|| format!("writing {}", png.display()))?;
        let v = serde_json::json!({
            "render": report,
            "latency": lat,
            "histogram": png,
            "cleaned_dead_nodes": transport.cleaned_dead_nodes,
        });
        write_json(path, &v)?;
    }
    Ok(())
}

#[derive(Parser, Debug)]
#[command(about = "retarget, skin, step the cloth, publish body and garment frames")]
struct SimArgs {
    #[command(flatten)]
    p: ProcessArgs,
    /// Scene: a built-in name or a TOML file.
    #[arg(long, default_value = "tshirt")]
    scene: String,
    /// Body measurements (a preset name or key=value list).
    #[arg(long)]
    measurements: Option<String>,
    /// Step every pose in order (deterministic replay) instead of always the newest.
    #[arg(long)]
    every_pose: bool,
    /// Run the sim at this fixed rate, interpolating between the last two poses.
    #[arg(long)]
    rate: Option<f64>,
    /// Start stepping without waiting for a renderer.
    #[arg(long)]
    no_wait_for_render: bool,
    /// Write the poses used, joint transforms and garment to this MCAP file.
    #[arg(long)]
    record_out: Option<PathBuf>,
    /// Real-time scheduling (SCHED_FIFO) for the sim's loop on its own core, where the
    /// OS permits it and the machine has a core to spare (a kiosk; `bench latency`).
    #[arg(long)]
    realtime: bool,
}

/// `tryon sim`
pub fn sim(argv: Vec<String>) -> anyhow::Result<()> {
    let a: SimArgs = crate::cli::parse(argv)?;
    crate::transport::check_session(&a.p.session)?;
    let sim = build_scene_sim(&a.scene, a.measurements.as_deref())?;
    let limit = sim.strain_limit;
    let mut stages: Box<dyn SimStages> = match &a.record_out {
        Some(f) => Box::new(crate::cli::record::RecordingStages::create(sim, f, limit)?),
        None => Box::new(sim),
    };
    let transport = ShmTransport::new(&a.p.session, &format!("sim-{}", std::process::id()))?;
    let mut opts = SimOptions {
        wait_for_render: !a.no_wait_for_render,
        every_pose: a.every_pose,
        rate_hz: a.rate,
        max_frames: a.p.frames,
        ..SimOptions::default()
    };
    let pinned = crate::process::realtime::latency_critical("sim");
    if a.realtime {
        if !pinned {
            eprintln!("sim: --realtime needs a core of its own (one core here): normal scheduling");
        } else {
            opts.spin_wait = true;
            // Probe once: permitted here?
            opts.fifo_steps =
                crate::process::realtime::fifo() && crate::process::realtime::normal();
            if opts.fifo_steps {
                eprintln!(
                    "sim: its own core, busy-waiting for poses, each step in SCHED_FIFO {}",
                    crate::process::realtime::FIFO_PRIORITY
                );
            } else {
                eprintln!(
                    "sim: its own core, busy-waiting for poses (SCHED_FIFO is not permitted here)"
                );
            }
        }
    }
    let report = run_sim(&transport, stages.as_mut(), &opts, &stop_flag())?;
    drop(stages); // closes the --record-out file
    if let Some(f) = &a.record_out {
        eprintln!("sim: wrote {}", f.display());
    }
    eprintln!(
        "sim: {} frames, step mean {:.2} ms, {} poses rejected",
        report.frames_published, report.step_ms_mean, report.rejected.count
    );
    let stages: Vec<String> = (report.stage_ms.iter())
        .map(|(n, ms)| format!("{n} {ms:.2}"))
        .collect();
    eprintln!("sim: ms per step by stage: {}", stages.join(", "));
    if let Some(path) = &a.p.report_out {
        write_json(path, &serde_json::to_value(&report)?)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Child processes

/// A child `tryon` process whose stderr is forwarded with a `[name]` prefix.
struct Stage {
    name: &'static str,
    child: Child,
    tail: Arc<Mutex<Vec<String>>>,
}

impl Stage {
    fn spawn(name: &'static str, args: &[String]) -> anyhow::Result<Stage> {
        let exe = std::env::current_exe().context("locating the tryon executable")?;
        let mut child = Command::new(&exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("starting `tryon {}`", args.join(" ")))?;
        let tail = Arc::new(Mutex::new(Vec::new()));
        let (t, err) = (tail.clone(), child.stderr.take().expect("piped"));
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(|l| l.ok()) {
                eprintln!("[{name}] {line}");
                let mut t = t.lock().unwrap_or_else(|p| p.into_inner());
                t.push(line);
                if t.len() > 20 {
                    t.remove(0);
                }
            }
        });
        Ok(Stage { name, child, tail })
    }

    fn last_line(&self) -> String {
        let t = self.tail.lock().unwrap_or_else(|p| p.into_inner());
        t.iter()
            .rev()
            .find(|l| !l.trim().is_empty())
            .cloned()
            .unwrap_or_default()
    }

    fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on the pid of a child we started and have not reaped yet.
        unsafe { libc::kill(self.child.id() as i32, sig) };
    }
}

/// Runs the stages until they all exit. Ctrl-C, a failed stage, or `deadline` stops the
/// others (SIGINT, then SIGKILL after 3 s). The first failure is the error.
fn supervise(stages: &mut [Stage], deadline: Duration) -> anyhow::Result<()> {
    let stop = stop_flag();
    let start = Instant::now();
    let mut done = vec![None; stages.len()];
    let mut stopping: Option<Instant> = None;
    let mut failure: Option<String> = None;
    let mut capture_done_since: Option<Instant> = None;
    loop {
        for (i, s) in stages.iter_mut().enumerate() {
            if done[i].is_none() {
                if let Some(st) = s.child.try_wait()? {
                    done[i] = Some(st);
                    if !st.success() && failure.is_none() && stopping.is_none() {
                        failure = Some(format!(
                            "`tryon {}` exited with {st}: {}",
                            s.name,
                            s.last_line()
                        ));
                    }
                }
            }
        }
        if done.iter().all(|d| d.is_some()) {
            break;
        }
        // Capture ended: sim and render end on its end-of-stream message; if that was
        // lost (a stage restarted at the wrong moment) they are stopped after 15 s.
        let capture_done = matches!(done[0], Some(st) if st.success());
        let capture_done_at = *capture_done_since.get_or_insert_with(Instant::now);
        if !capture_done {
            capture_done_since = None;
        }
        let overdue = capture_done && capture_done_at.elapsed() > Duration::from_secs(15);
        let should_stop = stop.load(Ordering::Relaxed)
            || failure.is_some()
            || start.elapsed() > deadline
            || overdue;
        match stopping {
            None if should_stop => {
                for (s, d) in stages.iter().zip(&done) {
                    if d.is_none() {
                        s.signal(libc::SIGINT);
                    }
                }
                stopping = Some(Instant::now());
            }
            Some(t) if t.elapsed() > Duration::from_secs(3) => {
                for (s, d) in stages.iter_mut().zip(&done) {
                    if d.is_none() {
                        let _ = s.child.kill();
                    }
                }
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if let Some(f) = failure {
        bail!(f);
    }
    if start.elapsed() > deadline {
        bail!(
            "the pipeline did not finish within {} s",
            deadline.as_secs()
        );
    }
    Ok(())
}

fn read_json(path: &Path) -> anyhow::Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// Inputs of one pipeline run.
#[derive(clap::Args, Debug, Clone)]
struct Inputs {
    /// Pose recording to replay (default: the synthetic walk in recordings/; for
    /// `bench latency` its 10 s version, which loops without a seam).
    #[arg(long)]
    recording: Option<PathBuf>,
    /// Scene: a built-in name or a TOML file.
    #[arg(long, default_value = "tshirt")]
    scene: String,
    /// Body measurements (a preset name or key=value list).
    #[arg(long)]
    measurements: Option<String>,
}

/// Starts capture, sim and render as processes of this executable on `session`, waits for
/// them, and returns their reports `{capture, sim, render}` (render's holds the latency).
#[allow(clippy::too_many_arguments)]
fn run_three_processes(
    session: &str,
    inputs: &Inputs,
    out: &Path,
    fast: bool,
    headless: bool,
    frames: Option<u64>,
    extra_sim: &[String],
    extra_render: &[String],
) -> anyhow::Result<serde_json::Value> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let common = |name: &str| {
        let mut v = vec![
            name.to_string(),
            "--session".into(),
            session.to_string(),
            "--report-out".into(),
            out.join(format!("{name}.json")).display().to_string(),
        ];
        // As fast as possible: capture loops the recording for as long as `frames` take at
        // 30 Hz, and the sim takes the newest pose each step, back to back.
        if let Some(n) = frames.filter(|_| !fast) {
            v.extend(["--frames".into(), n.to_string()]);
        }
        v
    };
    let mut capture = common("capture");
    if let Some(r) = &inputs.recording {
        capture.extend(["--recording".into(), r.display().to_string()]);
    }
    if fast {
        capture.extend(["--pace".into(), "fast".into()]);
        if let Some(n) = frames {
            capture.extend([
                "--loop".into(),
                "--seconds".into(),
                format!("{}", n as f64 / 30.0),
            ]);
        }
    } else if frames.is_some() {
        // At the recorded pace too: `frames` frames, the recording looped where it is
        // shorter (the built-in walk is 120 frames; a p99 of 115 is the second worst).
        capture.push("--loop".into());
    }
    let mut sim = common("sim");
    sim.extend(["--scene".into(), inputs.scene.clone()]);
    if let Some(m) = &inputs.measurements {
        sim.extend(["--measurements".into(), m.clone()]);
    }
    sim.extend(extra_sim.iter().cloned());
    let mut render = common("render");
    render.extend(["--scene".into(), inputs.scene.clone()]);
    if let Some(m) = &inputs.measurements {
        render.extend(["--measurements".into(), m.clone()]);
    }
    render.extend(extra_render.iter().cloned());
    render.push(if headless { "--headless" } else { "--window" }.into());
    render.extend(["--out".into(), out.join("frames").display().to_string()]);
    // Render first, capture last: any order works, this one just prints fewer "waiting" lines.
    let mut stages = vec![
        Stage::spawn("capture", &capture)?,
        Stage::spawn("sim", &sim)?,
        Stage::spawn("render", &render)?,
    ];
    supervise(&mut stages, Duration::from_secs(3600))?;
    let mut v = serde_json::Map::new();
    for name in ["capture", "sim", "render"] {
        v.insert(name.into(), read_json(&out.join(format!("{name}.json")))?);
    }
    Ok(serde_json::Value::Object(v))
}

fn display_present() -> bool {
    std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some()
}

#[derive(Parser, Debug)]
#[command(about = "capture + sim + render on built-in defaults, writes frames and report.json")]
struct DemoArgs {
    #[command(flatten)]
    inputs: Inputs,
    /// Output folder (frames/, report.json).
    #[arg(long, default_value = "demo-out")]
    out: PathBuf,
    /// Render in a window (default when a display is present).
    #[arg(long, conflicts_with = "headless")]
    window: bool,
    /// Render off-screen to PNG frames (default without a display).
    #[arg(long)]
    headless: bool,
    /// Run the three stages on threads of this process instead of three processes.
    #[arg(long)]
    in_process: bool,
    /// Session name (default: demo-<pid>, so two demos never mix).
    #[arg(long)]
    session: Option<String>,
    /// Stop after this many frames.
    #[arg(long)]
    frames: Option<u64>,
    /// Write what the sim produced to this MCAP file.
    #[arg(long)]
    record_out: Option<PathBuf>,
    /// The sim steps every pose in order (deterministic: same garment in both modes).
    #[arg(long)]
    every_pose: bool,
    /// Real-time scheduling for the sim process (see `tryon sim --realtime`).
    #[arg(long)]
    realtime: bool,
    /// Size of the rendered frames.
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Write every n-th drawn frame as PNG (0 = only the contact sheet).
    #[arg(long, default_value_t = 1)]
    png_every: u64,
}

/// `tryon demo`
pub fn demo(argv: Vec<String>) -> anyhow::Result<()> {
    let a: DemoArgs = crate::cli::parse(argv)?;
    let session = a
        .session
        .clone()
        .unwrap_or_else(|| format!("demo-{}", std::process::id()));
    crate::transport::check_session(&session)?;
    let headless = a.headless || (!a.window && !display_present());
    let started = Instant::now();
    eprintln!(
        "demo: session {session}, {} render, output in {}",
        if headless { "headless" } else { "window" },
        a.out.display()
    );
    let stages = if a.in_process {
        let mut source = build_pose_source(a.inputs.recording.as_deref())?;
        let sim = build_scene_sim(&a.inputs.scene, a.inputs.measurements.as_deref())?;
        let limit = sim.strain_limit;
        let mut stages: Box<dyn SimStages + Send> = match &a.record_out {
            Some(f) => Box::new(crate::cli::record::RecordingStages::create(sim, f, limit)?),
            None => Box::new(sim),
        };
        if !headless {
            bail!("--in-process draws headless only (the window needs the main thread): add --headless");
        }
        let mut so = crate::cli::render::SinkOptions::new(&a.out.join("frames"));
        (so.width, so.height, so.png_every) = (a.width, a.height, a.png_every);
        so.measurements = match &a.inputs.measurements {
            Some(t) => parse_measurements(t)?,
            None => resolve_scene(&a.inputs.scene)?.measurements()?,
        };
        let mut sink = crate::cli::render::RenderSink::start(so)?;
        let mut opts = crate::process::PipelineOptions::default();
        opts.capture.max_frames = a.frames;
        opts.sim.max_frames = a.frames;
        opts.sim.every_pose = a.every_pose;
        opts.sim.wait_for_render = true;
        let r = crate::process::run_pipeline_in_process(
            &session,
            source.as_mut(),
            stages.as_mut(),
            &mut sink,
            &opts,
            &stop_flag(),
        )?;
        drop(stages); // closes the --record-out file
        let drawn = sink.finish()?;
        serde_json::json!({
            "capture": r.capture, "sim": r.sim,
            "render": {"render": r.render, "latency": r.latency.report(), "draw": drawn},
        })
    } else {
        let mut extra = Vec::new();
        if let Some(f) = &a.record_out {
            extra.extend(["--record-out".into(), f.display().to_string()]);
        }
        if a.every_pose {
            extra.push("--every-pose".into());
        }
        if a.realtime {
            extra.push("--realtime".into());
        }
        let extra_render: Vec<String> = [
            "--width".to_string(),
            a.width.to_string(),
            "--height".into(),
            a.height.to_string(),
            "--png-every".into(),
            a.png_every.to_string(),
        ]
        .into();

        run_three_processes(
            &session,
            &a.inputs,
            &a.out,
            false,
            headless,
            a.frames,
            &extra,
            &extra_render,
        )?
    };
    let report = serde_json::json!({
        "session": session,
        "mode": if a.in_process { "in-process" } else { "processes" },
        "headless": headless,
        "wall_s": started.elapsed().as_secs_f64(),
        "stages": stages,
    });
    let path = a.out.join("report.json");
    write_json(&path, &report)?;
    eprintln!("demo: wrote {}", path.display());
    Ok(())
}

#[derive(Parser, Debug)]
#[command(about = "per-hop latency of the three processes")]
struct BenchLatencyArgs {
    #[command(flatten)]
    inputs: Inputs,
    /// Frames per run.
    #[arg(long, default_value_t = 300)]
    frames: u64,
    /// Output folder for the JSON and histograms.
    #[arg(long, default_value = "bench-out/latency")]
    out: PathBuf,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Run the sim at normal priority instead of `--realtime` (SCHED_FIFO on its own
    /// core, where permitted), to see what real-time scheduling buys.
    #[arg(long)]
    no_realtime: bool,
}

/// `tryon bench latency`: the three processes at the recorded pace, then as fast as possible.
pub fn bench_latency(argv: Vec<String>) -> anyhow::Result<()> {
    let mut a: BenchLatencyArgs = crate::cli::parse(argv)?;
    let recording = a
        .inputs
        .recording
        .get_or_insert_with(crate::drive::seamless_walk)
        .clone();
    let mut runs = serde_json::Map::new();
    // The renderer draws every frame it gets but writes only every 30th PNG, at 640x360:
    // its draw time is reported beside the hops, not inside them.
    let bench_render: Vec<String> = ["--png-every", "30", "--width", "640", "--height", "360"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for (name, fast) in [("recorded_pace", false), ("as_fast_as_possible", true)] {
        let session = format!("bench-{}-{name}", std::process::id());
        eprintln!("bench latency: {name}, {} frames", a.frames);
        let dir = a.out.join(name);
        let realtime: Vec<String> = if a.no_realtime {
            vec![]
        } else {
            vec!["--realtime".into()]
        };

        let r = run_three_processes(
            &session,
            &a.inputs,
            &dir,
            fast,
            true,
            Some(a.frames),
            &realtime,
            &bench_render,
        )?;
        runs.insert(name.into(), r["render"].clone());
    }
    let rec = &runs["recorded_pace"];
    let lat: LatencyReport =
        serde_json::from_value(rec["latency"].clone()).context("render report without latency")?;
    let out = serde_json::json!({
        "hops": lat.hops,
        "end_to_end": lat.end_to_end,
        "frames": lat.frames,
        "render_frame_time": lat.hops.get("render"),
        "warmup_frames": lat.warmup_frames,
        "sim_realtime_requested": !a.no_realtime,
        "recording": recording.display().to_string(),
        "note": "hops and end_to_end: recorded pace (30 Hz input); render time on this machine's \
                 renderer, which says little about a kiosk GPU",
        "runs": runs,
    });
    write_json(&a.out.join("latency.json"), &out)?;
    if a.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        print_hops(&lat);
    }
    Ok(())
}

fn print_hops(r: &LatencyReport) {
    println!(
        "{:<16} {:>10} {:>10} {:>10} {:>10}",
        "hop", "p50 us", "p95 us", "p99 us", "max us"
    );
    let rows = r.hops.iter().map(|(k, v)| (k.as_str(), v));
    for (k, v) in rows.chain(std::iter::once(("end to end", &r.end_to_end))) {
        println!(
            "{k:<16} {:>10.1} {:>10.1} {:>10.1} {:>10.1}",
            v.p50_us, v.p95_us, v.p99_us, v.max_us
        );
    }
}

// ---------------------------------------------------------------------------------------
// `tryon bench ipc`

/// A garment-sized topic of its own, so a benchmark never disturbs a running demo.
const BENCH_GARMENT: Topic<f32> = Topic::new("bench-garment", 0, 16);

#[derive(Parser, Debug)]
#[command(about = "IPC hop of a garment frame between two processes (iceoryx2)")]
struct BenchIpcArgs {
    /// Garment vertices per frame.
    #[arg(long, default_value_t = 2000)]
    vertices: usize,
    /// Triangles per frame (strain values); default ≈ 1.9 × vertices, as a grid has.
    #[arg(long)]
    triangles: Option<usize>,
    /// Frames to send.
    #[arg(long, default_value_t = 2000)]
    frames: u64,
    /// Send rate (frames per second).
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Subscriber busy-polls instead of the sim's adaptive wait.
    #[arg(long)]
    spin: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    #[arg(long, hide = true)]
    role: Option<String>,
    #[arg(long, hide = true)]
    session: Option<String>,
}

/// `tryon bench ipc`: this process publishes garment frames, a second `tryon` process
/// receives them; the hop is published → received, from the header stamps.
pub fn bench_ipc(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchIpcArgs = crate::cli::parse(argv)?;
    let tris = a.triangles.unwrap_or(a.vertices * 19 / 10);
    let len = garment_slice_len(a.vertices, tris);
    if a.role.as_deref() == Some("subscriber") {
        let session = a.session.clone().context("--session is required")?;
        return bench_ipc_subscriber(&session, len, a.spin);
    }
    let session = format!("bench-ipc-{}", std::process::id());
    let transport = ShmTransport::new(&session, "bench-pub")?;
    let mut publisher = transport.publisher(BENCH_GARMENT, len)?;
    let exe = std::env::current_exe()?;
    let mut cmd = Command::new(exe);
    cmd.args([
        "bench",
        "ipc",
        "--role",
        "subscriber",
        "--session",
        &session,
    ]);
    cmd.args([
        "--vertices",
        &a.vertices.to_string(),
        "--triangles",
        &tris.to_string(),
    ]);
    if a.spin {
        cmd.arg("--spin");
    }
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()?;
    let t0 = Instant::now();
    while publisher.subscriber_count() == 0 {
        if t0.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            bail!("the subscriber process did not connect within 20 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    eprintln!(
        "bench ipc: {} frames of {} floats ({} KB) at {} Hz",
        a.frames,
        len,
        len * 4 / 1024,
        a.rate
    );
    let data: Vec<f32> = (0..len).map(|i| i as f32 * 1e-3).collect();
    let period = Duration::from_secs_f64(1.0 / a.rate.max(1.0));
    let mut next = Instant::now();
    let stop = stop_flag();
    let mut send_ns = Vec::with_capacity(a.frames as usize);
    for seq in 0..a.frames {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        while Instant::now() < next {
            std::thread::sleep((next - Instant::now()).min(Duration::from_micros(200)));
        }
        next += period;
        let mut h = FrameHeader {
            sequence: seq,
            ..FrameHeader::default()
        };
        h.stamps.sim_published_ns = monotonic_ns();
        publisher.send(&h, &[&data])?;
        send_ns.push(monotonic_ns() - h.stamps.sim_published_ns);
    }
    std::thread::sleep(Duration::from_millis(20));
    let eos = FrameHeader {
        flags: FLAG_END_OF_STREAM,
        ..FrameHeader::default()
    };
    publisher.send(&eos, &[])?;
    let mut text = String::new();
    child
        .stdout
        .take()
        .expect("piped")
        .read_to_string(&mut text)?;
    let st = child.wait()?;
    if !st.success() {
        bail!("the subscriber process failed ({st})");
    }
    let sub: serde_json::Value = serde_json::from_str(text.trim()).context("subscriber output")?;
    let out = serde_json::json!({
        "hops": {"sim->render": sub["hop"]},
        // Publisher side alone: loan + copy of the frame into shared memory + send.
        "publisher_send": percentiles(&send_ns),
        "received": sub["received"],
        "sent": a.frames,
        "bytes": len * 4,
        "vertices": a.vertices,
        "triangles": tris,
        "rate_hz": a.rate,
        "subscriber_wait": if a.spin { "spin" } else { "adaptive" },
    });
    if a.json {
        println!("{out}");
    } else {
        let p = &sub["hop"];
        println!(
            "ipc hop, {} KB garment frame: p50 {} us, p95 {} us, p99 {} us, max {} us ({} of {} received)",
            len * 4 / 1024,
            p["p50_us"], p["p95_us"], p["p99_us"], p["max_us"], sub["received"], a.frames
        );
    }
    Ok(())
}

fn bench_ipc_subscriber(session: &str, len: usize, spin: bool) -> anyhow::Result<()> {
    let transport = ShmTransport::new(session, "bench-sub")?;
    let mut sub = transport.subscriber(BENCH_GARMENT, false)?;
    let mut poller = if spin {
        Poller::spinning()
    } else {
        Poller::default()
    };
    let mut hops = Vec::new();
    let stop = stop_flag();
    let t0 = Instant::now();
    let mut checksum = 0.0f32;
    while !stop.load(Ordering::Relaxed) && t0.elapsed() < Duration::from_secs(600) {
        let got = sub.receive_latest(|h, d| {
            let now = monotonic_ns();
            // touch the data as a renderer would (upload): read every element
            let s: f32 = d.iter().sum();
            (
                now.saturating_sub(h.stamps.sim_published_ns),
                h.is_end_of_stream(),
                d.len(),
                s,
            )
        })?;
        match got {
            None => poller.idle(),
            Some(l) => {
                poller.arrived();
                let (hop, eos, n, s) = l.value;
                if eos {
                    break;
                }
                if n != len {
                    bail!("bench ipc: frame of {n} floats, expected {len}");
                }
                checksum += s;
                hops.push(hop);
            }
        }
    }
    let _ = checksum;
    let p = percentiles(&hops);
    println!("{}", serde_json::json!({"hop": p, "received": hops.len()}));
    Ok(())
}
