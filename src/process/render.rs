//! render loop: newest garment frame (+ its body) → check → draw → latency sample.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::latency::LatencyCollector;
use super::{stage_err, FrameSink, Rejections, RenderFrame, Result, SequenceGaps};
use crate::payload::{
    monotonic_ns, validate_body, validate_garment, validate_topology, AvatarDescriptor,
    BodyPayload, FrameHeader, GarmentView,
};
use crate::transport::wait::Poller;
use crate::transport::{Subscribe, Transport, BODY, GARMENT, STEP_STARTED, TOPOLOGY};

#[derive(Debug, Clone, Default)]
pub struct RenderOptions {
    /// Show every garment frame in order instead of the newest (tests, frame dumps).
    pub every_frame: bool,
    pub max_frames: Option<u64>,
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RenderReport {
    pub frames_shown: u64,
    pub gaps: SequenceGaps,
    pub rejected: Rejections,
    /// Garment frames that came before any triangle list (cannot be checked or drawn).
    pub frames_before_topology: u64,
    /// Frames drawn with a body from another sim step (or none).
    pub body_mismatches: u64,
    pub end_of_stream: bool,
    pub stopped_by_signal: bool,
    pub sink_closed: bool,
}

struct Topology {
    header: FrameHeader,
    triangles: Vec<[u32; 3]>,
    avatar: AvatarDescriptor,
}

/// Runs the render loop until end of stream, `max_frames`, the sink closes, or `stop`.
/// Every frame shown is added to `latency`.
pub fn run_render<T: Transport>(
    transport: &T,
    sink: &mut dyn FrameSink,
    opts: &RenderOptions,
    stop: &AtomicBool,
    latency: &mut LatencyCollector,
) -> Result<RenderReport> {
    let mut topo_sub = transport.subscriber(TOPOLOGY, false)?;
    let mut body_sub = transport.subscriber(BODY, opts.every_frame)?;
    let mut garment_sub = transport.subscriber(GARMENT, opts.every_frame)?;
    let mut started_sub = transport.subscriber(STEP_STARTED, false)?;
    // The sim's step in progress (its sequence, when we heard of it): until its frame
    // comes the loop spins, so the frame is taken the moment it is published.
    let mut stepping: Option<(u64, Instant)> = None;
    // Only where this loop has two cores or more (this thread's affinity, after `pin`):
    // on one it would take the core from the sim's step, and pinned beside capture and
    // the rasteriser on a 2-core machine it made the sim→render p99 worse (measured,
    // 4 runs: 114-4374 µs spinning, 45-205 µs in 8 runs without).
    let spin_on_steps = std::thread::available_parallelism().map_or(1, |n| n.get()) >= 2;
    let mut report = RenderReport::default();
    let mut topology: Option<Topology> = None;
    let mut body: Option<(u64, BodyPayload)> = None;
    let mut poller = Poller::default();
    let mut waiting_said = false;
    // The end of the stream, taken together with a frame still to draw.
    let mut end_after: Option<FrameHeader> = None;
    let mut frame_data: Vec<f32> = Vec::new();

    while !stop.load(Ordering::Relaxed) {
        if opts.max_frames.is_some_and(|m| report.frames_shown >= m) {
            break;
        }
        if let Some(l) = topo_sub.receive_latest(|h, d| {
            validate_topology(h, d).map(|(avatar, t)| Topology {
                header: *h,
                triangles: t.to_vec(),
                avatar,
            })
        })? {
            match l.value {
                Ok(t) => topology = Some(t),
                Err(e) => report.rejected.reject("render", &e),
            }
        }
        // Bodies: keep the newest good one with its sequence number. The sim sends a
        // step's body before its garment, so reading the body first pairs them.
        let check = |h: &FrameHeader, b: &[BodyPayload]| {
            validate_body(h, b).map(|()| (*h, b.first().copied()))
        };
        let got = if opts.every_frame {
            body_sub.receive_next(check)?
        } else {
            body_sub.receive_latest(check)?.map(|l| l.value)
        };
        match got {
            None => {}
            Some(Err(e)) => report.rejected.reject("render", &e),
            Some(Ok((h, Some(b)))) => body = Some((h.sequence, b)),
            Some(Ok((_, None))) => {}
        }

        // The garment frame: copy out under the check, then draw outside the borrow so a
        // slow renderer never holds a shared-memory sample.
        let received = {
            let topo = topology.as_ref();
            let take = |h: &FrameHeader, d: &[f32]| {
                let mut h = *h;
                h.stamps.render_received_ns = monotonic_ns();
                let Some(t) = topo else {
                    return Ok((h, false));
                };
                if h.is_end_of_stream() {
                    // No data: the frame before it stays in `frame_data`.
                    return Ok((h, true));
                }
                let (nv, nt) = (t.header.vertex_count as usize, t.triangles.len());
                validate_garment(&h, d, nv, nt, t.header.topology_id)?;
                frame_data.clear();
                frame_data.extend_from_slice(d);
                Ok((h, true))
            };
            if opts.every_frame {
                garment_sub.receive_next(take)?
            } else {
                // The newest frame, but never the end of the stream in its place: a frame
                // that arrived with the end (a short run) is still drawn, then the loop ends.
                let mut newest = None;
                for r in garment_sub.receive_all(take)? {
                    match r {
                        Err(e) => report.rejected.reject("render", &e),
                        Ok((h, _)) if h.is_end_of_stream() => {
                            end_after = Some(h);
                            break;
                        }
                        Ok(v) => newest = Some(Ok(v)),
                    }
                }
                newest.or_else(|| end_after.take().map(|h| Ok((h, true))))
            }
        };
        let (mut h, have_topology) = match received {
            None => {
                if garment_sub.publisher_count() == 0 && !waiting_said {
                    eprintln!(
                        "render: waiting for the sim (session {})",
                        transport.session()
                    );
                    waiting_said = true;
                }
                let announced = |h: &FrameHeader, d: &[u32]| {
                    crate::payload::validate_step_started(h, d).map(|()| h.sequence)
                };
                match started_sub.receive_latest(announced)?.map(|l| l.value) {
                    Some(Ok(seq)) => stepping = Some((seq, Instant::now())),
                    Some(Err(e)) => report.rejected.reject("render", &e),
                    None => {}
                }
                // A step never takes this long: the sim died or stalled, stop spinning.
                if spin_on_steps
                    && stepping.is_some_and(|(_, at)| at.elapsed() < Duration::from_millis(200))
                {
                    std::hint::spin_loop();
                } else {
                    poller.idle_with(|d| {
                        garment_sub.wait(d);
                    });
                }
                continue;
            }
            Some(Err(e)) => {
                report.rejected.reject("render", &e);
                continue;
            }
            Some(Ok(v)) => v,
        };
        poller.arrived();
        if stepping.is_some_and(|(s, _)| h.sequence >= s) {
            stepping = None;
        }
        if h.is_end_of_stream() {
            report.end_of_stream = true;
            break;
        }
        if !have_topology {
            if end_after.is_some() {
                report.end_of_stream = true;
                break;
            }
            report.frames_before_topology += 1;
            std::thread::sleep(Duration::from_millis(1));
            continue;
        }
        report.gaps.see(h.sequence);
        let t = topology.as_ref().expect("checked above");
        let (nv, nt) = (t.header.vertex_count as usize, t.triangles.len());
        let garment = GarmentView::split(&frame_data, nv, nt).expect("validated length");
        let matching = body.as_ref().filter(|(s, _)| *s == h.sequence);
        if matching.is_none() {
            report.body_mismatches += 1;
        }
        let keep_going = sink
            .show(&RenderFrame {
                header: &h,
                body: body.as_ref().map(|(_, b)| b),
                garment,
                triangles: &t.triangles,
                avatar: &t.avatar,
            })
            .map_err(|e| stage_err("render", e))?;
        h.stamps.rendered_ns = monotonic_ns();
        latency.add(&h);
        report.frames_shown += 1;
        if report.frames_shown.is_multiple_of(300) {
            eprintln!("render: {} frames shown", report.frames_shown);
        }
        if !keep_going {
            report.sink_closed = true;
            break;
        }
        if end_after.is_some() {
            report.end_of_stream = true;
            break;
        }
    }
    report.stopped_by_signal = stop.load(Ordering::Relaxed);
    Ok(report)
}
