//! `tryon bench latency`: the three processes at the recorded pace, then as fast as
//! possible, each hop's latency from the frames' own stamps.

use super::{BenchError, Result};
use crate::pipeline::{run_processes, write_json};
use crate::process::latency::LatencyReport;
use crate::process::spec::PipelineSpec;
use serde_json::{json, Value};
use std::path::PathBuf;

/// What `tryon bench latency` runs.
#[derive(Debug, Clone)]
pub struct LatencyBenchOptions {
    /// Pose recording (default: the 10 s walk, which loops without a seam).
    pub recording: Option<PathBuf>,
    pub scene: String,
    pub measurements: Option<String>,
    /// Frames per run.
    pub frames: u64,
    /// Output folder for the JSON and histograms.
    pub out: PathBuf,
    /// `--realtime` for the sim (SCHED_FIFO on its own core, where permitted).
    pub realtime: bool,
}

/// Runs both paces; returns the report (also written to `out/latency.json`) and the
/// recorded-pace latency for printing.
pub fn run(o: &LatencyBenchOptions) -> Result<(Value, LatencyReport)> {
    let recording = o
        .recording
        .clone()
        .unwrap_or_else(crate::recording::seamless_walk);
    let mut runs = serde_json::Map::new();
    for (name, fast) in [("recorded_pace", false), ("as_fast_as_possible", true)] {
        let session = format!("bench-{}-{name}", std::process::id());
        eprintln!("bench latency: {name}, {} frames", o.frames);
        let mut spec = PipelineSpec::new(&session, &o.out.join(name));
        spec.recording = Some(recording.clone());
        spec.scene = o.scene.clone();
        spec.measurements = o.measurements.clone();
        spec.frames = Some(o.frames);
        spec.fast = fast;
        spec.realtime = o.realtime;
        // The renderer draws every frame it gets but writes only every 30th PNG, at
        // 640x360: its draw time is reported beside the hops, not inside them.
        spec.render.png_every = 30;
        spec.render.width = 640;
        spec.render.height = 360;
        let r = run_processes(&spec)?;
        runs.insert(name.into(), r["render"].clone());
    }
    let rec = &runs["recorded_pace"];
    let lat: LatencyReport =
        serde_json::from_value(rec["latency"].clone()).map_err(|error| BenchError::Json {
            what: "the render report's latency".into(),
            error,
        })?;
    let out = json!({
        "hops": lat.hops,
        "end_to_end": lat.end_to_end,
        "frames": lat.frames,
        "render_frame_time": lat.hops.get("render"),
        "warmup_frames": lat.warmup_frames,
        "sim_realtime_requested": o.realtime,
        "recording": recording.display().to_string(),
        "note": "hops and end_to_end: recorded pace (30 Hz input); render time on this machine's \
                 renderer, which says little about a kiosk GPU",
        "runs": runs,
    });
    write_json(&o.out.join("latency.json"), &out)?;
    Ok((out, lat))
}
