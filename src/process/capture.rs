//! capture loop: poll the source → pace → stamp → publish poses.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::{stage_err, PoseSource, Result, SourcePoll};
use crate::payload::{monotonic_ns, FrameHeader, PosePayload, FLAG_END_OF_STREAM, MAX_BODIES};
use crate::transport::{Publish, Transport, POSE};

pub use crate::capture::Pace;

#[derive(Debug, Clone)]
pub struct CaptureOptions {
    pub pace: Pace,
    /// Stop after this many frames (None = until the source ends).
    pub max_frames: Option<u64>,
    /// Wait for a subscriber (the sim) before the first frame, so nothing is lost at start.
    pub wait_for_subscriber: bool,
    /// Publish an end-of-stream message when the source ends (sim and render then exit).
    pub end_of_stream: bool,
}

impl Default for CaptureOptions {
    fn default() -> Self {
        Self {
            pace: Pace::Recorded { speed: 1.0 },
            max_frames: None,
            wait_for_subscriber: true,
            end_of_stream: true,
        }
    }
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct CaptureReport {
    pub frames_published: u64,
    /// Frames the source gave with more bodies than the payload carries (extras dropped).
    pub bodies_dropped: u64,
    pub stopped_by_signal: bool,
    pub wall_s: f64,
}

/// Runs the capture loop until the source ends, `max_frames`, or `stop`.
pub fn run_capture<T: Transport>(
    transport: &T,
    source: &mut dyn PoseSource,
    opts: &CaptureOptions,
    stop: &AtomicBool,
) -> Result<CaptureReport> {
    let mut publisher = transport.publisher(POSE, MAX_BODIES)?;
    let started = Instant::now();
    let mut report = CaptureReport::default();
    if opts.wait_for_subscriber {
        let mut said = false;
        while publisher.subscriber_count() == 0 && !stop.load(Ordering::Relaxed) {
            if !said {
                eprintln!(
                    "capture: waiting for the sim (session {})",
                    transport.session()
                );
                said = true;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    // (first recording time, wall instant) of the replay, for `Pace::Recorded`.
    let mut origin: Option<(u64, Instant)> = None;
    let mut sequence = 0u64;
    let mut last_time_ns = 0u64;
    while !stop.load(Ordering::Relaxed) {
        if opts
            .max_frames
            .is_some_and(|m| report.frames_published >= m)
        {
            break;
        }
        let polled_at = monotonic_ns();
        let frame = match source.poll().map_err(|e| stage_err("capture", e))? {
            SourcePoll::Frame(f) => f,
            SourcePoll::Pending => {
                std::thread::sleep(Duration::from_micros(200));
                continue;
            }
            SourcePoll::End => break,
        };
        // Reading + cleaning time, stamped after the pacing wait so the hop excludes it.
        let read_ns = monotonic_ns().saturating_sub(polled_at);
        if let Pace::Recorded { speed } = opts.pace {
            let (t0, w0) = *origin.get_or_insert((frame.time_ns, Instant::now()));
            let due = w0
                + Duration::from_secs_f64(
                    frame.time_ns.saturating_sub(t0) as f64 * 1e-9 / speed.max(1e-6),
                );
            while Instant::now() < due && !stop.load(Ordering::Relaxed) {
                let left = due - Instant::now();
                std::thread::sleep(left.min(Duration::from_millis(5)));
            }
        }
        let captured_ns = monotonic_ns().saturating_sub(read_ns);
        let bodies: &[PosePayload] = &frame.bodies[..frame.bodies.len().min(MAX_BODIES)];
        report.bodies_dropped += (frame.bodies.len() - bodies.len()) as u64;
        if bodies.is_empty() {
            continue; // nobody in view: nothing for the sim to follow
        }
        let mut h = FrameHeader {
            sequence,
            capture_time_ns: frame.time_ns,
            body_count: bodies.len() as u32,
            ..FrameHeader::default()
        };
        h.stamps.captured_ns = captured_ns;
        h.stamps.capture_published_ns = monotonic_ns();
        publisher.send(&h, &[bodies])?;
        last_time_ns = frame.time_ns;
        sequence += 1;
        report.frames_published += 1;
        if report.frames_published.is_multiple_of(300) {
            eprintln!("capture: {} frames published", report.frames_published);
        }
    }
    report.stopped_by_signal = stop.load(Ordering::Relaxed);
    if opts.end_of_stream && !report.stopped_by_signal {
        let h = FrameHeader {
            sequence,
            capture_time_ns: last_time_ns,
            flags: FLAG_END_OF_STREAM,
            ..FrameHeader::default()
        };
        publisher.send(&h, &[])?;
    }
    report.wall_s = started.elapsed().as_secs_f64();
    Ok(report)
}
