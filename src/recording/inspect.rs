//! `tryon inspect`: what a pose recording holds (frames, rate, gaps, tracking states,
//! what the cleaner would drop).

use crate::clean::{CleanConfig, CleanStats, Cleaner};
use crate::pose::{PoseFrame, TrackingState};
use crate::skeleton::JOINT_COUNT;
use std::path::Path;

/// What `tryon inspect` reports.
#[derive(Debug, serde::Serialize)]
pub struct Inspection {
    pub file: String,
    pub source: String,
    pub frames: usize,
    pub duration_s: f64,
    pub rate_hz: f64,
    pub joints: usize,
    pub has_orientations: bool,
    pub frames_with_orientations: usize,
    pub tracked: u64,
    pub inferred: u64,
    pub not_tracked: u64,
    pub non_finite_values: u64,
    /// The lowest z (distance in front of the sensor, m) of any finite joint over the
    /// recording: below 0.5 m a Kinect would not see it, below 0 it is behind the camera.
    pub min_z: Option<f64>,
    /// Intervals longer than 1.5 × the median frame interval.
    pub gaps: usize,
    pub longest_gap_s: f64,
    /// Frames the cleaner would drop (duplicate/out-of-order timestamps, too few joints).
    pub rejected_frames: u64,
    pub clean: CleanStats,
}

/// Opens `path`, decompresses and CRC-checks every chunk (pose or not), reads every pose
/// and summarises them: what `tryon inspect` prints.
pub fn inspect_file(path: &Path) -> crate::recording::Result<Inspection> {
    let r = crate::recording::PoseReader::open(path)?;
    r.verify_chunks()?;
    let frames = r.read_all()?;
    Ok(inspect_frames(path, &r.meta().source, &frames))
}

pub fn inspect_frames(file: &Path, source: &str, frames: &[PoseFrame]) -> Inspection {
    let mut dts: Vec<u64> = frames
        .windows(2)
        .map(|w| w[1].timestamp_ns.saturating_sub(w[0].timestamp_ns))
        .collect();
    let duration_ns = match (frames.first(), frames.last()) {
        (Some(a), Some(b)) => b.timestamp_ns.saturating_sub(a.timestamp_ns),
        _ => 0,
    };
    let mut sorted = dts.clone();
    sorted.sort_unstable();
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0);
    let rate_hz = if median > 0 { 1e9 / median as f64 } else { 0.0 };
    dts.retain(|&d| median > 0 && d as f64 > 1.5 * median as f64);
    let (mut tracked, mut inferred, mut not_tracked, mut nonfinite) = (0, 0, 0, 0);
    for f in frames {
        for s in &f.joints {
            match s.state {
                TrackingState::Tracked => tracked += 1,
                TrackingState::Inferred => inferred += 1,
                TrackingState::NotTracked => not_tracked += 1,
            }
            if !s.position.is_finite() {
                nonfinite += 1;
            }
        }
    }
    let min_z = frames
        .iter()
        .flat_map(|f| f.joints.iter())
        .filter(|s| s.position.is_finite())
        .map(|s| s.position.z as f64)
        .reduce(f64::min);
    let mut c = Cleaner::new(CleanConfig::default());
    for f in frames {
        c.clean(*f);
    }
    let with_o = frames.iter().filter(|f| f.has_orientations()).count();
    Inspection {
        file: file.display().to_string(),
        source: source.to_string(),
        frames: frames.len(),
        duration_s: duration_ns as f64 * 1e-9,
        rate_hz,
        joints: JOINT_COUNT,
        has_orientations: with_o > 0,
        frames_with_orientations: with_o,
        tracked,
        inferred,
        not_tracked,
        non_finite_values: nonfinite,
        min_z,
        gaps: dts.len(),
        longest_gap_s: dts.iter().max().copied().unwrap_or(0) as f64 * 1e-9,
        rejected_frames: c.stats.dropped(),
        clean: c.stats,
    }
}
