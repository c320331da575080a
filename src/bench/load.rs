//! `tryon bench load` and `tryon bench soak`: the pipeline in one process for a long run
//! (capture, sim and render on threads), its memory read every second.
//!
//! - **load**: the recording looped at ten times its pace for 60 s, into a sim that cannot
//!   keep up. Latest wins: the sim takes the newest pose and moves the body through the
//!   ones it skipped, so nothing queues, memory stays flat and latency does not grow.
//! - **soak**: the recorded pace for ten minutes.
//!
//! Each reports the process's RSS over time and its growth after start-up (the first 15 s,
//! or quarter of a shorter run), the end-to-end latency (overall and per window of 100
//! frames), the
//! garment's drift on the body, the solver's NaN rollbacks, and how the run did against
//! the criteria.

use super::{BenchError, Result};
use crate::capture::Pace;
use crate::pipeline::{run_in_process_from, write_json};
use crate::process::source::ReplaySource;
use crate::process::spec::PipelineSpec;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What one run does.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// `load` or `soak` (names the run and its criteria).
    pub name: &'static str,
    /// Replay speed: 10 for load, 1 for soak.
    pub speed: f64,
    pub seconds: f64,
    pub scene: String,
    pub out: PathBuf,
}

/// The criteria of issue "every input boundary" for these runs.
pub const RSS_GROWTH_MAX_MB: f64 = 5.0;
pub const DRIFT_MAX_M: f64 = 0.10;
/// A soak shows no frame older than this (end to end, ms).
pub const SOAK_AGE_MAX_MS: f64 = 100.0;
/// No growing latency: the last window's median at most this times the first's.
pub const WINDOW_GROWTH_MAX: f64 = 1.5;

/// Resident set size of this process (KB), from `/proc/self/status`.
pub fn rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Runs the pipeline for `o.seconds` and reports (also written to `out/NAME.json`).
pub fn run(o: &LoadOptions) -> Result<Value> {
    if !(o.seconds.is_finite() && (1.0..=86_400.0).contains(&o.seconds)) {
        return Err(BenchError::Invalid(format!(
            "--seconds {} is outside 1..86400",
            o.seconds
        )));
    }
    if !(o.speed.is_finite() && (0.1..=1000.0).contains(&o.speed)) {
        return Err(BenchError::Invalid(format!(
            "--speed {} is outside 0.1..1000",
            o.speed
        )));
    }
    let session = format!("bench-{}-{}", o.name, std::process::id());
    let mut spec = PipelineSpec::new(&session, &o.out);
    spec.scene = o.scene.clone();
    spec.render.headless = true;
    spec.render.width = 320;
    spec.render.height = 180;
    spec.render.png_every = 0;
    let recording = crate::recording::seamless_walk();
    let mut source = ReplaySource::open(&recording, true)
        .map_err(|e| BenchError::Invalid(format!("{}: {e}", recording.display())))?;
    source.stop_after(o.seconds);
    eprintln!(
        "bench {}: {} s of {} looped at {}x its pace",
        o.name,
        o.seconds,
        recording.display(),
        o.speed
    );
    // RSS every second, on a thread of its own while the pipeline runs.
    let stop = Arc::new(AtomicBool::new(false));
    let sampler = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let t0 = Instant::now();
            let mut samples: Vec<(f64, u64)> = Vec::new();
            while !stop.load(Ordering::Relaxed) {
                if let Some(kb) = rss_kb() {
                    samples.push((t0.elapsed().as_secs_f64(), kb));
                }
                let next = Duration::from_secs(samples.len() as u64);
                while t0.elapsed() < next && !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
            samples
        })
    };
    let started = Instant::now();
    let result = run_in_process_from(&spec, Box::new(source), Pace::Recorded { speed: o.speed });
    stop.store(true, Ordering::Relaxed);
    let rss = sampler.join().unwrap_or_default();
    let stages = result?;
    let wall = started.elapsed().as_secs_f64();
    let mb = |kb: u64| kb as f64 / 1024.0;
    // Growth from the end of start-up to the end: the renderer's and solver's buffers
    // fill in the first 15 s (measured: 128 MB at 2 s, 142 MB at 15 s, 142.9 MB at 60 s).
    let after = rss
        .iter()
        .find(|(t, _)| *t >= (0.25 * o.seconds).min(15.0))
        .or(rss.first())
        .map(|s| s.1);
    let growth = match (after, rss.last()) {
        (Some(a), Some(b)) => mb(b.1) - mb(a),
        _ => f64::NAN,
    };
    let sim = &stages["sim"];
    let lat = &stages["render"]["latency"];
    let windows: Vec<f64> = lat["end_to_end_window_p50_us"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
        .unwrap_or_default();
    // The last quarter of the windows against the first (the first window left out: it
    // starts before the garment settles), each by its median: one slow window on a
    // shared machine is not a trend.
    let window_growth = {
        let w = windows.get(1..).unwrap_or(&[]);
        let q = (w.len() / 4).max(1);
        let median = |v: &[f64]| {
            let mut v = v.to_vec();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(0.0)
        };
        let (a, b) = (
            median(&w[..q.min(w.len())]),
            median(&w[w.len().saturating_sub(q)..]),
        );
        if a > 0.0 {
            b / a
        } else {
            1.0
        }
    };
    let drift = sim["garment_drift_max_m"].as_f64().unwrap_or(f64::NAN);
    let rollbacks = sim["nan_rollbacks"].as_u64().unwrap_or(0);
    let oldest_ms = lat["end_to_end"]["max_us"].as_f64().unwrap_or(f64::NAN) / 1e3;
    let mut misses = Vec::new();
    // NaN (no samples) counts as a miss.
    if growth.is_nan() || growth > RSS_GROWTH_MAX_MB {
        misses.push(format!(
            "RSS grew {growth:.1} MB (at most {RSS_GROWTH_MAX_MB} asked)"
        ));
    }
    if drift.is_nan() || drift > DRIFT_MAX_M {
        misses.push(format!(
            "the garment drifted {drift:.3} m on the body (at most {DRIFT_MAX_M})"
        ));
    }
    if window_growth > WINDOW_GROWTH_MAX {
        misses.push(format!(
            "the median latency grew {window_growth:.2}x from the first quarter of the run to the last"
        ));
    }
    if rollbacks > 0 {
        misses.push(format!("{rollbacks} NaN rollbacks"));
    }
    if o.name == "soak" && (oldest_ms.is_nan() || oldest_ms > SOAK_AGE_MAX_MS) {
        misses.push(format!(
            "a frame {oldest_ms:.1} ms old was shown (at most {SOAK_AGE_MAX_MS} asked)"
        ));
    }
    let out = json!({
        "run": o.name,
        "speed": o.speed,
        "seconds": o.seconds,
        "wall_s": wall,
        "scene": o.scene,
        "rss_mb": rss.iter().map(|(t, kb)| json!([(t * 10.0).round() / 10.0, mb(*kb)])).collect::<Vec<_>>(),
        "rss_growth_mb": growth,
        "rss_max_mb": rss.iter().map(|s| mb(s.1)).fold(0.0, f64::max),
        "poses_published": stages["capture"]["frames_published"],
        "poses_received": sim["poses_received"],
        "poses_drained_unread": sim["poses_drained_unread"],
        "frames_stepped": sim["frames_published"],
        "step_ms_mean": sim["step_ms_mean"],
        "garment_drift_max_m": drift,
        "nan_rollbacks": rollbacks,
        "end_to_end": lat["end_to_end"],
        "end_to_end_window_p50_us": windows,
        "window_growth": window_growth,
        "oldest_frame_ms": oldest_ms,
        "passed": misses.is_empty(),
        "misses": misses,
    });
    write_json(&o.out.join(format!("{}.json", o.name)), &out)?;
    Ok(out)
}
