//! The stages put together: each process of `tryon capture | sim | render` on a
//! shared-memory session, and the whole pipeline as `tryon demo` runs it, on threads of
//! one process ([`run_in_process`]) or as three processes ([`run_processes`]).
//!
//! The loops themselves are [`crate::process`]'s, generic over the transport and over the
//! stage traits; this module builds the real stages for them: the pose sources
//! ([`crate::process::source`]), the scene's sim ([`SceneSim`], wrapped in
//! [`RecordingStages`] for `--record-out`) and the render sink ([`RenderSink`]).

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::drive::{DriverOptions, SceneSim};
use crate::measurements::Measurements;
use crate::payload::PosePayload;
use crate::process::capture::{run_capture, CaptureOptions, CaptureReport};
use crate::process::latency::{LatencyCollector, WARMUP_FRAMES};
use crate::process::render::{run_render, RenderOptions};
use crate::process::sim::{run_sim, SimOptions, SimReport};
use crate::process::source::ReplaySource;
use crate::process::spec::{CaptureSpec, PipelineSpec, RenderSpec, SimSpec};
use crate::process::supervise::{supervise, ChildStage};
use crate::process::{
    realtime, stop_flag, FrameSink, GarmentLayout, PoseSource, SimStages, StepOutput,
};
use crate::recording::sim_output::{SimOutputLayout, SimOutputWriter, Step};
use crate::render::sink::{Mailbox, MailboxSource, RenderSink, SinkOptions, SinkSummary};
use crate::render::window::WindowOptions;
use crate::scene::Scene;
use crate::transport::shm::ShmTransport;

/// Why a process of the pipeline could not be set up or finish.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Process(#[from] crate::process::ProcessError),
    #[error(transparent)]
    Transport(#[from] crate::transport::TransportError),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error("building the sim stages of scene `{scene}`")]
    Sim {
        scene: String,
        #[source]
        source: crate::drive::DriveError,
    },
    #[error(transparent)]
    Measurements(#[from] crate::measurements::MeasurementError),
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    #[error(transparent)]
    Record(#[from] crate::recording::sim_output::SimOutputError),
    #[error("{0}")]
    Invalid(String),
    #[error("the demo drew no frame ({why}); its report is in {report}")]
    NothingDrawn { why: String, report: PathBuf },
    #[error("{path}: cannot {op}")]
    Io {
        path: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {what}")]
    Json { path: PathBuf, what: String },
}

pub type Result<T> = std::result::Result<T, PipelineError>;

/// Writes `v` as pretty JSON (its folder made first).
pub fn write_json(path: &Path, v: &serde_json::Value) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PipelineError::Io {
            path: dir.to_path_buf(),
            op: "create",
            source,
        })?;
    }
    let text = serde_json::to_string_pretty(v).map_err(|e| PipelineError::Json {
        path: path.to_path_buf(),
        what: e.to_string(),
    })?;
    std::fs::write(path, text).map_err(|source| PipelineError::Io {
        path: path.to_path_buf(),
        op: "write",
        source,
    })
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> Result<serde_json::Value> {
    let text = std::fs::read_to_string(path).map_err(|source| PipelineError::Io {
        path: path.to_path_buf(),
        op: "read",
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| PipelineError::Json {
        path: path.to_path_buf(),
        what: e.to_string(),
    })
}

fn to_json<T: serde::Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// The sim stages for a scene (name or TOML file) and body measurements (a preset name
/// or key=value list): the avatar driven by the received poses and the scene's garment,
/// settled on the rest pose.
pub fn build_scene_sim(scene: &str, measurements: Option<&str>) -> Result<SceneSim> {
    build_scene_sim_with(scene, measurements, None)
}

/// [`build_scene_sim`] with the scene's garment replaced by a garment file (`--garment`:
/// Berkeley OBJ, `.mhclo`, any OBJ; a relative path not found from here is looked up
/// under the assets folder).
pub fn build_scene_sim_with(
    scene: &str,
    measurements: Option<&str>,
    garment: Option<&Path>,
) -> Result<SceneSim> {
    let mut sc = Scene::resolve(scene)?;
    if let Some(g) = garment {
        sc.garment.file = Some(if g.exists() {
            g.to_path_buf()
        } else {
            crate::assets::resolve_relative(g, None)
        });
    }
    let m = measurements.map(Measurements::parse).transpose()?;
    let sim =
        SceneSim::new(&sc, m, DriverOptions::default()).map_err(|source| PipelineError::Sim {
            scene: scene.into(),
            source,
        })?;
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

/// The stream time and sequence number of each step a wrapper of the sim stages sees:
/// time advances by each step's `dt` from 0 at the first.
#[derive(Default)]
struct StepClock {
    clock_ns: u64,
    seq: u64,
}

impl StepClock {
    /// (time ns, sequence) of the step about to run.
    fn tick(&mut self, dt: f32) -> (u64, u64) {
        if self.seq > 0 {
            self.clock_ns += (dt.max(0.0) as f64 * 1e9) as u64;
        }
        self.seq += 1;
        (self.clock_ns, self.seq - 1)
    }
}

/// Sim stages that also record every step they produce (`--record-out FILE.mcap`).
pub struct RecordingStages<S: SimStages> {
    pub inner: S,
    writer: SimOutputWriter,
    clock: StepClock,
}

impl<S: SimStages> RecordingStages<S> {
    pub fn create(inner: S, path: &Path) -> Result<Self> {
        let l = inner.layout();
        let writer = SimOutputWriter::create(
            path,
            SimOutputLayout {
                vertex_count: l.vertex_count,
                triangles: l.triangles,
                avatar: l.avatar,
            },
        )?;
        Ok(Self {
            inner,
            writer,
            clock: StepClock::default(),
        })
    }

    /// Steps the recording thread could not keep up with (not recorded).
    pub fn dropped(&self) -> u64 {
        self.writer.dropped
    }
}

impl<S: SimStages> SimStages for RecordingStages<S> {
    fn layout(&self) -> GarmentLayout {
        self.inner.layout()
    }

    fn stage_ms(&self) -> Vec<(String, f64)> {
        self.inner.stage_ms()
    }

    fn nan_rollbacks(&self) -> u64 {
        self.inner.nan_rollbacks()
    }

    fn step(&mut self, pose: &PosePayload, dt: f32) -> StepOutput<'_> {
        self.step_poses(std::slice::from_ref(pose), dt)
    }

    fn step_poses(&mut self, poses: &[PosePayload], dt: f32) -> StepOutput<'_> {
        let (time_ns, seq) = self.clock.tick(dt);
        let out = self.inner.step_poses(poses, dt);
        self.writer.push(Step::of(time_ns, seq, poses, &out));
        out
    }
}

/// Sim stages that also serve every step live to the Foxglove app (`--foxglove-ws`).
#[cfg(feature = "foxglove-ws")]
pub struct LiveStages<S: SimStages> {
    pub inner: S,
    server: crate::recording::live::LiveServer,
    encoder: crate::recording::sim_output::StepEncoder,
    view: crate::recording::live_view::LiveView,
    /// Channels of the recorded layout: the live view's come after them.
    recorded: usize,
    clock: StepClock,
}

#[cfg(feature = "foxglove-ws")]
impl<S: SimStages> LiveStages<S> {
    pub fn create(inner: S, addr: &str) -> Result<Self> {
        use crate::recording::live::{parse_addr, LiveChannel, LiveServer};
        let a = parse_addr(addr).map_err(PipelineError::Invalid)?;
        // The recorded channels first (their indices are the encoder's), then the live
        // view's own.
        let channels = crate::recording::sim_output::channels()
            .into_iter()
            .chain(crate::recording::live_view::channels())
            .map(|(topic, name, schema)| LiveChannel {
                topic: topic.into(),
                schema_name: name.into(),
                schema,
            })
            .collect();
        let server = LiveServer::start(a, channels).map_err(|e| {
            PipelineError::Invalid(format!("--foxglove-ws {addr}: cannot listen: {e}"))
        })?;
        eprintln!(
            "sim: Foxglove WebSocket on ws://{} (Foxglove: Open connection)",
            server.addr
        );
        let l = inner.layout();
        let encoder = crate::recording::sim_output::StepEncoder::new(&SimOutputLayout {
            vertex_count: l.vertex_count,
            triangles: l.triangles,
            avatar: l.avatar,
        });
        Ok(Self {
            view: crate::recording::live_view::LiveView::new(l.avatar),
            recorded: crate::recording::sim_output::channels().len(),
            inner,
            server,
            encoder,
            clock: StepClock::default(),
        })
    }
}

#[cfg(feature = "foxglove-ws")]
impl<S: SimStages> SimStages for LiveStages<S> {
    fn layout(&self) -> GarmentLayout {
        self.inner.layout()
    }

    fn stage_ms(&self) -> Vec<(String, f64)> {
        self.inner.stage_ms()
    }

    fn nan_rollbacks(&self) -> u64 {
        self.inner.nan_rollbacks()
    }

    fn step(&mut self, pose: &PosePayload, dt: f32) -> StepOutput<'_> {
        self.step_poses(std::slice::from_ref(pose), dt)
    }

    fn step_poses(&mut self, poses: &[PosePayload], dt: f32) -> StepOutput<'_> {
        let (time_ns, seq) = self.clock.tick(dt);
        let t0 = std::time::Instant::now();
        let out = self.inner.step_poses(poses, dt);
        let step_ms = t0.elapsed().as_secs_f64() * 1e3;
        self.view.add_step(step_ms);
        // Nobody watching: one atomic load, nothing encoded.
        if self.server.wanted() {
            let (n, wanted) = (self.recorded, self.server.subscribed());
            if wanted & (1 << n) != 0 {
                if let Some(m) = self.view.body_json(&out.body, time_ns) {
                    self.server.publish(n, time_ns, &m);
                }
            }
            if wanted & (1 << (n + 1)) != 0 {
                let m = self.view.latency_json(seq, step_ms, poses.len());
                self.server.publish(n + 1, time_ns, &m);
            }
            if wanted & ((1 << n) - 1) != 0 {
                let step = Step::of(time_ns, seq, poses, &out);
                for (i, m) in self.encoder.encode(&step).iter().enumerate() {
                    self.server.publish(i, time_ns, m);
                }
            }
        }
        out
    }
}

/// `inner`, served live when `spec` asks for `--foxglove-ws`.
fn live_stages<S: SimStages + Send + 'static>(
    spec: &SimSpec,
    inner: S,
) -> Result<Box<dyn SimStages + Send>> {
    match &spec.foxglove_ws {
        #[cfg(feature = "foxglove-ws")]
        Some(a) => Ok(Box::new(LiveStages::create(inner, a)?)),
        #[cfg(not(feature = "foxglove-ws"))]
        Some(_) => Err(PipelineError::Invalid(
            "--foxglove-ws: this tryon was built without the `foxglove-ws` feature".into(),
        )),
        None => Ok(Box::new(inner)),
    }
}

/// The sim stages of `spec`: the scene's, recording and served live when asked.
fn sim_stages(spec: &SimSpec) -> Result<Box<dyn SimStages + Send>> {
    let mut sim = build_scene_sim_with(
        &spec.scene,
        spec.measurements.as_deref(),
        spec.garment.as_deref(),
    )?;
    if spec.no_twist {
        sim.driver.set_twist(false);
        eprintln!("sim: --no-twist: retargeting by swing alone");
    }
    match &spec.record_out {
        Some(f) => live_stages(spec, RecordingStages::create(sim, f)?),
        None => live_stages(spec, sim),
    }
}

/// `tryon capture`: publishes `source` on the session until it ends or Ctrl-C.
pub fn capture_process(spec: &CaptureSpec, source: &mut dyn PoseSource) -> Result<CaptureReport> {
    let p = &spec.process;
    crate::transport::check_session(&p.session)?;
    let transport = ShmTransport::new(&p.session, &format!("capture-{}", std::process::id()))?;
    let opts = CaptureOptions {
        pace: spec.pace().map_err(PipelineError::Invalid)?,
        max_frames: p.frames,
        wait_for_subscriber: !spec.no_wait_for_sim,
        ..CaptureOptions::default()
    };
    realtime::latency_critical("capture");
    let report = run_capture(&transport, source, &opts, &stop_flag())?;
    eprintln!("capture: {} frames published", report.frames_published);
    if let Some(path) = &p.report_out {
        write_json(path, &to_json(&report))?;
    }
    Ok(report)
}

/// `tryon sim`: retargets, skins and steps the cloth for each pose of the session, and
/// publishes body and garment, until the capture's end of stream or Ctrl-C.
pub fn sim_process(spec: &SimSpec) -> Result<SimReport> {
    crate::transport::check_session(&spec.process.session)?;
    let mut stages = sim_stages(spec)?;
    let transport = ShmTransport::new(
        &spec.process.session,
        &format!("sim-{}", std::process::id()),
    )?;
    let mut opts = SimOptions {
        wait_for_render: !spec.no_wait_for_render,
        every_pose: spec.every_pose,
        rate_hz: spec.rate,
        max_frames: spec.process.frames,
        ..SimOptions::default()
    };
    let pinned = realtime::latency_critical("sim");
    if spec.realtime {
        if !pinned {
            eprintln!("sim: --realtime needs a core of its own (one core here): normal scheduling");
        } else {
            opts.spin_wait = true;
            // Probe once: permitted here?
            opts.fifo_steps = realtime::fifo() && realtime::normal();
            if opts.fifo_steps {
                eprintln!(
                    "sim: its own core, busy-waiting for poses, each step in SCHED_FIFO {}",
                    realtime::FIFO_PRIORITY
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
    if let Some(f) = &spec.record_out {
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
    if let Some(path) = &spec.process.report_out {
        write_json(path, &to_json(&report))?;
    }
    Ok(report)
}

/// The render loop on the session into `sink`, until end of stream or Ctrl-C; the report
/// (with the latency of every hop) goes to `--report-out`, its histogram beside it.
fn render_loop(spec: &RenderSpec, sink: &mut dyn FrameSink) -> Result<()> {
    let p = &spec.process;
    let transport = ShmTransport::new(&p.session, &format!("render-{}", std::process::id()))?;
    let opts = RenderOptions {
        every_frame: spec.every_frame,
        max_frames: p.frames,
    };
    let mut latency = LatencyCollector::with_warmup(WARMUP_FRAMES);
    realtime::latency_critical("render");
    let report = run_render(&transport, sink, &opts, &stop_flag(), &mut latency)?;
    eprintln!("render: {} frames shown", report.frames_shown);
    if let Some(path) = &p.report_out {
        let png = path.with_extension("png");
        crate::process::plot::write_histogram(&latency, &png).map_err(|source| {
            PipelineError::Io {
                path: png.clone(),
                op: "write",
                source,
            }
        })?;
        let v = serde_json::json!({
            "render": report,
            "latency": latency.report(),
            "histogram": png,
            "cleaned_dead_nodes": transport.cleaned_dead_nodes,
        });
        write_json(path, &v)?;
    }
    Ok(())
}

/// How a headless render sink of `spec` draws.
pub fn sink_options(spec: &RenderSpec) -> SinkOptions {
    let mut o = SinkOptions::new(&spec.out);
    o.width = spec.width;
    o.height = spec.height;
    o.png_every = spec.png_every;
    o.stress_map = !spec.no_stress;
    o.skeleton = spec.skeleton;
    o.acknowledgment.clone_from(&spec.acknowledgment);
    o
}

/// `tryon render --headless`: the session's frames drawn off-screen into `spec.out`.
/// The render process's report gets the draw thread's figures beside the latency.
pub fn render_process_headless(spec: &RenderSpec) -> Result<SinkSummary> {
    crate::transport::check_session(&spec.process.session)?;
    let mut sink = RenderSink::start(sink_options(spec))?;
    render_loop(spec, &mut sink)?;
    let s = sink.finish()?;
    eprintln!(
        "render: {} frames drawn ({} PNGs) into {}, draw + read-back p50 {:.1} ms",
        s.frames_drawn,
        s.pngs_written,
        s.out.display(),
        s.frame_ms.map_or(0.0, |p| p.p50_us / 1e3)
    );
    if let Some(path) = &spec.process.report_out {
        let mut v = read_json(path)?;
        v["draw"] = to_json(&s);
        write_json(path, &v)?;
    }
    Ok(s)
}

/// `tryon render --window`: the transport loop on a thread (its own node), the window on
/// this one (a window's event loop must stay on the main thread).
pub fn render_process_window(spec: &RenderSpec, window: WindowOptions) -> Result<()> {
    crate::transport::check_session(&spec.process.session)?;
    let mailbox = Arc::new(Mailbox::default());
    let mb = mailbox.clone();
    let s = spec.clone();
    let t = std::thread::spawn(move || {
        let mut sink = RenderSink::mailbox_only(mb.clone());
        let r = render_loop(&s, &mut sink);
        mb.close();
        r
    });
    let source = MailboxSource::new(mailbox).with_acknowledgment(spec.acknowledgment.clone());
    let r = crate::render::window::run_window(window, Box::new(source));
    stop_flag().store(true, Ordering::SeqCst);
    let t = t
        .join()
        .map_err(|_| PipelineError::Invalid("the render loop panicked".into()))?;
    r?;
    t
}

/// `tryon demo --in-process`: capture and sim on threads, the headless render sink on
/// this one, through one in-process transport; returns `{capture, sim, render}`.
pub fn run_in_process(spec: &PipelineSpec) -> Result<serde_json::Value> {
    let source = ReplaySource::open_default(spec.recording.as_deref())?;
    run_in_process_from(
        spec,
        Box::new(source),
        crate::capture::Pace::Recorded { speed: 1.0 },
    )
}

/// [`run_in_process`] from `source`, replayed at `pace` (the load and soak benchmarks:
/// a looping replay, ten times the recorded pace).
pub fn run_in_process_from(
    spec: &PipelineSpec,
    mut source: Box<dyn PoseSource + Send>,
    pace: crate::capture::Pace,
) -> Result<serde_json::Value> {
    let mut stages = sim_stages(&spec.sim())?;
    let mut sink = RenderSink::start(sink_options(&spec.render()))?;
    let mut opts = crate::process::PipelineOptions::default();
    opts.capture.pace = pace;
    opts.capture.max_frames = spec.frames;
    opts.sim.max_frames = spec.frames;
    opts.sim.every_pose = spec.every_pose;
    opts.sim.wait_for_render = true;
    let r = crate::process::run_pipeline_in_process(
        &spec.session,
        source.as_mut(),
        stages.as_mut(),
        &mut sink,
        &opts,
        &stop_flag(),
    )?;
    drop(stages); // closes the --record-out file
    let drawn = sink.finish()?;
    Ok(serde_json::json!({
        "capture": r.capture, "sim": r.sim,
        "render": {"render": r.render, "latency": r.latency.report(), "draw": drawn},
    }))
}

/// Starts capture, sim and render as processes of this executable on `spec.session`,
/// waits for them, and returns their reports `{capture, sim, render}` (render's holds the
/// latency).
pub fn run_processes(spec: &PipelineSpec) -> Result<serde_json::Value> {
    std::fs::create_dir_all(&spec.out).map_err(|source| PipelineError::Io {
        path: spec.out.clone(),
        op: "create",
        source,
    })?;
    // Render first, capture last: any order works, this one just prints fewer "waiting" lines.
    let mut stages = vec![
        ChildStage::spawn("capture", &spec.capture().to_args())?,
        ChildStage::spawn("sim", &spec.sim().to_args())?,
        ChildStage::spawn("render", &spec.render().to_args())?,
    ];
    supervise(&mut stages, Duration::from_secs(3600))?;
    let mut v = serde_json::Map::new();
    for name in ["capture", "sim", "render"] {
        v.insert(name.into(), read_json(&spec.report_path(name))?);
    }
    Ok(serde_json::Value::Object(v))
}

/// `tryon demo`: the pipeline in one process or three; writes and returns `report.json`.
pub fn run_demo(spec: &PipelineSpec, in_process: bool) -> Result<serde_json::Value> {
    crate::transport::check_session(&spec.session)?;
    if in_process && !spec.render.is_headless() {
        return Err(PipelineError::Invalid(
            "--in-process draws headless only (the window needs the main thread): add --headless"
                .into(),
        ));
    }
    let started = Instant::now();
    eprintln!(
        "demo: session {}, {} render, output in {}",
        spec.session,
        if spec.render.is_headless() {
            "headless"
        } else {
            "window"
        },
        spec.out.display()
    );
    let stages = if in_process {
        run_in_process(spec)?
    } else {
        run_processes(spec)?
    };
    let report = serde_json::json!({
        "session": spec.session,
        "mode": if in_process { "in-process" } else { "processes" },
        "headless": spec.render.is_headless(),
        "wall_s": started.elapsed().as_secs_f64(),
        "stages": stages,
    });
    let path = spec.out.join("report.json");
    write_json(&path, &report)?;
    eprintln!("demo: wrote {}", path.display());
    // A run that showed nothing is a failure, whatever each stage thinks of itself.
    if spec.render.is_headless() {
        if let Some(why) = nothing_drawn(&report) {
            return Err(PipelineError::NothingDrawn { why, report: path });
        }
    }
    Ok(report)
}

/// Why a headless demo's report shows no frame drawn ("capture published N frames, sim
/// M"), or None where the renderer drew one.
fn nothing_drawn(report: &serde_json::Value) -> Option<String> {
    let drawn = report["stages"]["render"]["draw"]["frames_drawn"].as_u64();
    if drawn != Some(0) {
        return None;
    }
    // In-process the stage reports are flat; a process's report nests its own.
    let published = |stage: &str| {
        let r = &report["stages"][stage];
        r["frames_published"]
            .as_u64()
            .or(r[stage]["frames_published"].as_u64())
            .map_or("?".to_string(), |n| n.to_string())
    };
    Some(format!(
        "capture published {} frames, sim {}",
        published("capture"),
        published("sim")
    ))
}

#[cfg(test)]
mod tests {
    use super::nothing_drawn;
    use serde_json::json;

    #[test]
    fn a_report_with_no_frame_drawn_says_what_each_stage_published_in_both_layouts() {
        let flat = json!({"stages": {"capture": {"frames_published": 3},
            "sim": {"frames_published": 0}, "render": {"draw": {"frames_drawn": 0}}}});
        assert_eq!(
            nothing_drawn(&flat).as_deref(),
            Some("capture published 3 frames, sim 0")
        );
        let nested = json!({"stages": {"capture": {"capture": {"frames_published": 2}},
            "sim": {"sim": {"frames_published": 1}}, "render": {"draw": {"frames_drawn": 0}}}});
        assert_eq!(
            nothing_drawn(&nested).as_deref(),
            Some("capture published 2 frames, sim 1")
        );
        let drew = json!({"stages": {"render": {"draw": {"frames_drawn": 1}}}});
        assert_eq!(nothing_drawn(&drew), None);
    }
}
