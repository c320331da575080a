//! `tryon bench pose`: the pose stream's speed: MCAP read frames per second, and clean +
//! retarget time per frame, in thread CPU time (honest per-core figures on a shared
//! machine) with wall time alongside.

use super::{BenchError, Result};
use crate::clean::{CleanConfig, Cleaner};
use crate::recording::{write_recording, PoseReader, RecordingMeta};
use crate::skeleton::retarget::{RestSkeleton, RetargetOptions, Retargeter};
use crate::stats::median;
use crate::synth::{synthesize, Motion, SynthOptions};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;

/// CPU time of the calling thread, seconds (excludes time other processes held the core).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Runs `f` (which returns how many frames it did), returns (wall, cpu) seconds per frame.
fn timed(mut f: impl FnMut() -> Result<usize>) -> Result<(f64, f64)> {
    let (t, c) = (Instant::now(), thread_cpu_s());
    let n = f()?.max(1) as f64;
    Ok((t.elapsed().as_secs_f64() / n, (thread_cpu_s() - c) / n))
}

/// MCAP read speed (frames/s) and clean + retarget time (µs per frame), each the median
/// of `runs` runs over `seconds` of noisy synthetic arm-swing at 30 Hz.
pub fn run(runs: usize, seconds: f32) -> Result<Value> {
    if runs == 0 || runs > 1000 {
        return Err(BenchError::Invalid(format!(
            "--runs {runs} is outside 1..=1000"
        )));
    }
    let frames = synthesize(
        Motion::ArmSwing,
        seconds,
        30.0,
        &SynthOptions {
            noise: 0.005,
            dropouts: 0.01,
            seed: 1,
        },
    );
    let dir = tempfile_dir()?;
    let path = dir.join("bench.mcap");
    write_recording(&path, &frames, &RecordingMeta::default())?;
    let bytes = std::fs::read(&path).map_err(|source| BenchError::Io {
        path: path.clone(),
        op: "read",
        source,
    })?;
    let (mut read_wall, mut read_cpu) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        let (w, c) = timed(|| {
            let r = PoseReader::from_bytes(path.clone(), bytes.clone())?;
            let n = r.frames().try_fold(0usize, |n, f| f.map(|_| n + 1))?;
            Ok(n)
        })?;
        read_wall.push(1.0 / w);
        read_cpu.push(1.0 / c);
    }
    let rest = RestSkeleton::new(crate::synth::rest_skeleton());
    let (mut cr_wall, mut cr_cpu) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        let mut c = Cleaner::new(CleanConfig::default());
        let mut r = Retargeter::new(rest.clone(), RetargetOptions::default());
        let (w, cpu) = timed(|| {
            let mut acc = 0.0f32;
            for f in &frames {
                if let Some(cf) = c.clean(*f) {
                    acc += r.retarget(&cf).world_positions[7].x;
                }
            }
            std::hint::black_box(acc);
            Ok(frames.len())
        })?;
        cr_wall.push(w * 1e6);
        cr_cpu.push(cpu * 1e6);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let (fps_wall, fps_cpu) = (median(&read_wall), median(&read_cpu));
    let (us_wall, us_cpu) = (median(&cr_wall), median(&cr_cpu));
    Ok(json!({
                "frames": frames.len(), "runs": runs,
                "mcap_read_frames_per_s": fps_cpu, "mcap_read_frames_per_wall_s": fps_wall,
                "mcap_read_target": 100000,
                "clean_retarget_us_per_frame": us_cpu, "clean_retarget_wall_us_per_frame": us_wall,
                "clean_retarget_target_us": 20,
                "timing": "median of runs; per frame of thread CPU time (wall time alongside)",
    }))
}

fn tempfile_dir() -> Result<PathBuf> {
    let d = std::env::temp_dir().join(format!("tryon-bench-pose-{}", std::process::id()));
    std::fs::create_dir_all(&d).map_err(|source| BenchError::Io {
        path: d.clone(),
        op: "create",
        source,
    })?;
    Ok(d)
}
