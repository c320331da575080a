//! The three process loops — capture, sim, render — generic over the transport and over
//! the stage traits below, which the real modules implement:
//!
//! * [`PoseSource`] (capture): the next cleaned pose frame of a recording or live sensor.
//! * [`SimStages`] (sim): retarget + skin + cloth step + strain for one pose.
//! * [`FrameSink`] (render): draw (or write) one body + garment frame.
//!
//! A loop = receive → check → stage → stamp → publish. Each stage's time is stamped into
//! the `FrameHeader`, so `latency` can report every hop from the frames themselves.
//!
//! # Rates
//! The sim never builds a backlog: by default it takes the newest pose (`receive_latest`
//! drains older ones), runs one step for it and publishes at once — the lowest latency.
//! `dt` comes from the capture timestamps of consecutive poses it stepped (clamped to
//! `[1/240, 1/10]` s), so a skipped pose makes a longer step, not a slower cloth; the
//! cloth stage splits a step into its own substeps. With `SimOptions::rate_hz` the sim
//! runs at a fixed rate instead (e.g. a 60 Hz display over a 30 Hz sensor) and feeds the
//! cloth a pose interpolated between the last two received poses (`rate::PoseInterpolator`),
//! which is smooth but one sensor period (33 ms) behind the newest pose.
//! `SimOptions::every_pose` makes the sim step every pose in order (deep queue, nothing
//! skipped) for deterministic replays and tests. Render always shows the newest frame.

pub mod capture;
pub mod latency;
pub mod plot;
pub mod rate;
pub mod realtime;
pub mod render;
pub mod sim;
pub mod source;
pub mod spec;
pub mod supervise;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use crate::payload::{
    AvatarDescriptor, BodyPayload, FrameHeader, GarmentView, PayloadError, PosePayload,
};
use crate::transport::TransportError;

/// What a stage implementation returns when it cannot go on.
pub type StageError = Box<dyn std::error::Error + Send + Sync>;

/// Why a process loop, a source or a child process could not go on.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("{stage} stage")]
    Stage {
        stage: &'static str,
        #[source]
        source: StageError,
    },
    #[error("{0}")]
    Setup(String),
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    #[error("{path}: cannot {op}")]
    Io {
        path: std::path::PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("`tryon {name}` exited with {status}: {last_line}")]
    Child {
        name: &'static str,
        status: String,
        last_line: String,
    },
}

pub type Result<T> = std::result::Result<T, ProcessError>;

pub(crate) fn stage_err(stage: &'static str, source: StageError) -> ProcessError {
    ProcessError::Stage { stage, source }
}

/// One cleaned pose frame as a source yields it.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseFrameData {
    /// Timestamp on the recording / sensor timeline, nanoseconds.
    pub time_ns: u64,
    /// Tracked bodies (1..=6); the sim follows the one with most tracked joints.
    pub bodies: Vec<PosePayload>,
}

/// What `PoseSource::poll` found.
#[derive(Debug, Clone, PartialEq)]
pub enum SourcePoll {
    Frame(PoseFrameData),
    /// No frame yet (a live source); the loop checks Ctrl-C and polls again.
    Pending,
    /// The recording is over.
    End,
}

/// The capture stage: a recording replay or a live sensor, with cleaning applied.
/// Every joint must carry finite values (cleaning holds the last good value of a joint
/// that dropped out and marks it `TRACKING_INFERRED`/`NOT_TRACKED`): the sim rejects a
/// pose with a NaN anywhere. Quaternions x y z w, unit length where marked valid.
pub trait PoseSource {
    fn poll(&mut self) -> std::result::Result<SourcePoll, StageError>;
}

/// The garment's fixed topology, known at start-up (it sizes the shared-memory slices),
/// and the avatar whose joint transforms go with it.
#[derive(Debug, Clone, PartialEq)]
pub struct GarmentLayout {
    pub vertex_count: usize,
    pub triangles: Vec<[u32; 3]>,
    pub avatar: AvatarDescriptor,
}

/// What one sim step produced, borrowed from the stages' own state.
#[derive(Debug, Clone, Copy)]
pub struct StepOutput<'a> {
    /// The retargeted avatar's joint transforms.
    pub body: BodyPayload,
    /// Garment vertex positions (`GarmentLayout::vertex_count` of them).
    pub positions: &'a [glam::Vec3],
    /// Per-triangle principal strains (η1, η2), one per `GarmentLayout::triangles`.
    pub strain: &'a [glam::Vec2],
}

/// The sim stages: retarget → skin the collision body → cloth step → strain.
pub trait SimStages {
    /// The garment's topology (called once at start-up).
    fn layout(&self) -> GarmentLayout;
    /// Advances the simulation by `dt` seconds towards `pose` (already checked: finite,
    /// unit quaternions). Never fails: a stage guards its inputs and counts what it clamped.
    fn step(&mut self, pose: &PosePayload, dt: f32) -> StepOutput<'_>;
    /// Like [`SimStages::step`] over several poses at once (`dt` in all): the ones a busy
    /// sim could not step (oldest first), then the newest. The default steps the newest
    /// alone; the scene's stages move the body through all of them.
    fn step_poses(&mut self, poses: &[PosePayload], dt: f32) -> StepOutput<'_> {
        match poses.last() {
            Some(p) => {
                let p = *p;
                self.step(&p, dt)
            }
            None => self.step(&PosePayload::default(), dt),
        }
    }
    /// Mean milliseconds per step of each stage that ran, in pipeline order (the sim's
    /// report lists them, so a slow frame can be traced to its stage).
    fn stage_ms(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
    /// Steps undone for a NaN or a blow-up so far (0 for stages that cannot blow up).
    fn nan_rollbacks(&self) -> u64 {
        0
    }
}

/// One frame handed to the renderer.
#[derive(Debug, Clone, Copy)]
pub struct RenderFrame<'a> {
    pub header: &'a FrameHeader,
    /// The avatar of the same sim step (`None` until the first body message arrived).
    pub body: Option<&'a BodyPayload>,
    pub garment: GarmentView<'a>,
    pub triangles: &'a [[u32; 3]],
    /// The avatar the body's joint transforms skin (from the topology message).
    pub avatar: &'a AvatarDescriptor,
}

/// The render stage: a window or a headless frame writer.
pub trait FrameSink {
    /// Draws one frame; `Ok(false)` ends the loop (window closed).
    fn show(&mut self, frame: &RenderFrame<'_>) -> std::result::Result<bool, StageError>;
}

/// A flag set by Ctrl-C / SIGTERM. Installs the handler once per process; later calls
/// return the same flag.
pub fn stop_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        if let Err(e) = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst)) {
            eprintln!("warning: could not install the Ctrl-C handler: {e}");
        }
        flag
    })
    .clone()
}

/// Counts rejected messages and prints the first few (then every 100th), so a flood of bad
/// input is visible but cannot fill the terminal.
#[derive(Debug, Default, Clone, serde::Serialize)]
pub struct Rejections {
    pub count: u64,
    /// The first messages, verbatim.
    pub first: Vec<String>,
}

impl Rejections {
    pub fn reject(&mut self, who: &str, e: &PayloadError) {
        self.count += 1;
        let msg = e.to_string();
        if self.count <= 5 || self.count.is_multiple_of(100) {
            eprintln!("{who}: rejected message ({} so far): {msg}", self.count);
        }
        if self.first.len() < 5 {
            self.first.push(msg);
        }
    }
}

/// Counts frames lost between two stages from gaps in the sequence numbers.
#[derive(Debug, Default, Clone, Copy, serde::Serialize)]
pub struct SequenceGaps {
    last: Option<u64>,
    /// Frames that never reached this stage (skipped as stale or overwritten).
    pub skipped: u64,
    /// Times the sequence went backwards (an upstream process restarted).
    pub restarts: u64,
    /// Frames with the sequence of the one before (a fixed-rate sim stepping between poses).
    pub repeats: u64,
}

impl SequenceGaps {
    pub fn see(&mut self, seq: u64) {
        match self.last {
            Some(l) if seq > l => self.skipped += seq - l - 1,
            Some(l) if seq == l => self.repeats += 1,
            Some(_) => self.restarts += 1,
            _ => {}
        }
        self.last = Some(seq);
    }
}

/// The body the sim follows: the one with most tracked joints (first on ties).
pub fn primary_body(bodies: &[PosePayload]) -> Option<&PosePayload> {
    let tracked = |b: &PosePayload| b.tracking.iter().filter(|&&t| t > 0).count();
    bodies
        .iter()
        .enumerate()
        .max_by_key(|(i, b)| (tracked(b), usize::MAX - i))
        .map(|(_, b)| b)
}

/// Options of the whole pipeline run on threads (`tryon demo --in-process`, tests).
#[derive(Debug, Clone, Default)]
pub struct PipelineOptions {
    pub capture: capture::CaptureOptions,
    pub sim: sim::SimOptions,
    pub render: render::RenderOptions,
}

/// What each stage reported, plus the latency samples render collected.
#[derive(Debug, Clone)]
pub struct PipelineReport {
    pub capture: capture::CaptureReport,
    pub sim: sim::SimReport,
    pub render: render::RenderReport,
    pub latency: latency::LatencyCollector,
}

/// Runs capture and sim on threads and render on the calling thread (a window's event loop
/// must stay on the main thread), all through one `InProcessTransport` — the same loops
/// and topics as the three processes. Ends at end of stream, on `stop`, when the sink
/// closes, or when a stage fails (the others are stopped, the first error is returned).
pub fn run_pipeline_in_process(
    session: &str,
    source: &mut (dyn PoseSource + Send),
    stages: &mut (dyn SimStages + Send),
    sink: &mut dyn FrameSink,
    opts: &PipelineOptions,
    stop: &AtomicBool,
) -> Result<PipelineReport> {
    let transport = crate::transport::inproc::InProcessTransport::new(session)?;
    let local = AtomicBool::new(false);
    let mut latency = latency::LatencyCollector::with_warmup(latency::WARMUP_FRAMES);
    std::thread::scope(|s| {
        let (t, l) = (&transport, &local);
        // The render loop is the one that must be waiting when the sim publishes its first
        // frame; subscribe order does not matter for the sim because capture waits for it.
        let sim = s.spawn(move || {
            let r = sim::run_sim(t, stages, &opts.sim, l);
            if r.is_err() {
                l.store(true, Ordering::SeqCst);
            }
            r
        });
        let capture = s.spawn(move || {
            let r = capture::run_capture(t, source, &opts.capture, l);
            if r.is_err() {
                l.store(true, Ordering::SeqCst);
            }
            r
        });
        s.spawn(move || {
            while !l.load(Ordering::Relaxed) {
                if stop.load(Ordering::Relaxed) {
                    l.store(true, Ordering::SeqCst);
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
        });
        let render = render::run_render(t, sink, &opts.render, l, &mut latency);
        local.store(true, Ordering::SeqCst);
        let capture = capture.join().expect("capture thread panicked")?;
        let sim = sim.join().expect("sim thread panicked")?;
        let render = render?;
        Ok(PipelineReport {
            capture,
            sim,
            render,
            latency: latency.clone(),
        })
    })
}
