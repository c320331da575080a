//! sim loop: receive the newest pose → check → step the stages → publish body + garment.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::rate::PoseInterpolator;
use super::{primary_body, Rejections, Result, SequenceGaps, SimStages};
use crate::payload::{
    garment_slice_len, monotonic_ns, topology_id, topology_slice, validate_pose, FrameHeader,
    PosePayload, AVATAR_WORDS, FLAG_END_OF_STREAM,
};
use crate::transport::wait::Poller;
use crate::transport::{
    Publish, Subscribe, Transport, BODY, GARMENT, POSE, STEP_STARTED, TOPOLOGY,
};

/// Step bounds (s): a paused stream must not make one huge step, a burst no zero step.
pub const MIN_DT: f32 = 1.0 / 240.0;
pub const MAX_DT: f32 = 0.2;
/// `dt` of the first step (no previous pose): one sensor frame at 30 Hz.
pub const FIRST_DT: f32 = 1.0 / 30.0;

/// The one dt clamp: into [`MIN_DT`, `MAX_DT`] (the sim loop's step from the capture
/// stamps, and every cloth step's guard).
pub fn clamp_dt(dt: f32) -> f32 {
    dt.clamp(MIN_DT, MAX_DT)
}

#[derive(Debug, Clone, Default)]
pub struct SimOptions {
    /// Subscribe to poses only once a renderer listens, so the first frames are not lost
    /// (capture in turn waits for the sim). Off for a sim that only records.
    pub wait_for_render: bool,
    /// Step every pose in order instead of the newest (deterministic replays, tests).
    pub every_pose: bool,
    /// Fixed sim/display rate with pose interpolation; None = one step per new pose.
    pub rate_hz: Option<f64>,
    /// Stop after this many steps.
    pub max_frames: Option<u64>,
    /// Busy-poll for the next pose instead of sleeping until it is due (`--realtime`, on
    /// a core of its own): a core that idles between poses ran the next step 30-40%
    /// slower here (a VM's idle vCPU), p95 9.3-9.6 ms against 5.5-5.9 spinning.
    pub spin_wait: bool,
    /// SCHED_FIFO during each step only (`--realtime`): nothing preempts a step, and the
    /// spin between steps stays in normal scheduling, where the kernel's real-time
    /// throttle (95% of each second) does not stop it.
    pub fifo_steps: bool,
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SimReport {
    pub poses_received: u64,
    /// Poses taken into a step together with a newer one (the sim was behind): the body
    /// moved through them within that step's substeps.
    pub poses_drained_unread: u64,
    pub gaps: SequenceGaps,
    pub rejected: Rejections,
    pub frames_published: u64,
    pub step_ms_mean: f64,
    pub step_ms_max: f64,
    pub end_of_stream: bool,
    pub stopped_by_signal: bool,
    /// Mean ms per step of each stage that ran, in pipeline order.
    pub stage_ms: Vec<(String, f64)>,
    /// How far the garment's centroid moved in the frame of the avatar's SpineMid, at most,
    /// from where it sat once settled ([`DRIFT_FROM_FRAME`]); metres. A garment that
    /// stays on keeps it to centimetres.
    pub garment_drift_max_m: f32,
    /// Steps the cloth solver undid for a NaN or a blow-up ([`SimStages::nan_rollbacks`]).
    pub nan_rollbacks: u64,
}

/// The frame from which [`SimReport::garment_drift_max_m`] is measured: after the
/// driver's blend-in from the rest pose (0.5 s) and the garment's first settling.
pub const DRIFT_FROM_FRAME: u64 = 30;

/// The garment's centroid in the frame of the body's SpineMid joint.
fn garment_on_spine(
    positions: &[glam::Vec3],
    body: &crate::payload::BodyPayload,
) -> Option<glam::Vec3> {
    if positions.is_empty() {
        return None;
    }
    let j = crate::skeleton::Joint::SpineMid.index();
    let spine = glam::Vec3::from_array(body.world_positions[j]);
    let q = glam::Quat::from_array(body.world_rotations[j]);
    let c = positions.iter().copied().sum::<glam::Vec3>() / positions.len() as f32;
    let local = q.conjugate() * (c - spine);
    local.is_finite().then_some(local)
}

/// Tells the renderer and the recorder that the stream ended (after `h`).
fn send_end(
    body: &mut impl Publish<crate::payload::BodyPayload>,
    garment: &mut impl Publish<f32>,
    h: FrameHeader,
) -> Result<()> {
    let eos = FrameHeader {
        flags: FLAG_END_OF_STREAM,
        ..h
    };
    body.send(&eos, &[])?;
    garment.send(&eos, &[])?;
    Ok(())
}

/// Runs the sim loop until end of stream, `max_frames`, or `stop`.
pub fn run_sim<T: Transport>(
    transport: &T,
    stages: &mut dyn SimStages,
    opts: &SimOptions,
    stop: &AtomicBool,
) -> Result<SimReport> {
    let layout = stages.layout();
    let (nv, nt) = (layout.vertex_count, layout.triangles.len());
    let topo = topology_id(nv, &layout.triangles);
    let mut body_pub = transport.publisher(BODY, 1)?;
    let mut garment_pub = transport.publisher(GARMENT, garment_slice_len(nv, nt))?;
    let mut topo_pub = transport.publisher(TOPOLOGY, AVATAR_WORDS + 3 * nt)?;
    let mut started_pub = transport.publisher(STEP_STARTED, 1)?;
    let topo_header = FrameHeader {
        vertex_count: nv as u32,
        triangle_count: nt as u32,
        topology_id: topo,
        ..FrameHeader::default()
    };
    topo_pub.send(
        &topo_header,
        &[&topology_slice(&layout.avatar, &layout.triangles)],
    )?;
    if opts.wait_for_render {
        let mut said = false;
        while garment_pub.subscriber_count() == 0 && !stop.load(Ordering::Relaxed) {
            if !said {
                eprintln!(
                    "sim: waiting for the renderer (session {})",
                    transport.session()
                );
                said = true;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let mut poses = transport.subscriber(POSE, opts.every_pose)?;

    let mut report = SimReport::default();
    let mut scratch: Vec<f32> = Vec::with_capacity(garment_slice_len(nv, nt));
    let mut poller = if opts.spin_wait {
        Poller::spinning()
    } else {
        Poller::default()
    };
    let mut interp = PoseInterpolator::default();
    let mut last_capture_ns: Option<u64> = None;
    let mut next_tick = Instant::now();
    let mut waiting_said = false;
    let mut step_total = 0.0f64;
    let mut settled: Option<glam::Vec3> = None;

    while !stop.load(Ordering::Relaxed) {
        if opts
            .max_frames
            .is_some_and(|m| report.frames_published >= m)
        {
            break;
        }
        topo_pub.update_connections()?;
        // Take the newest pose (or the next, in every_pose mode) and check it.
        let take = |h: &FrameHeader, b: &[PosePayload]| {
            let mut h = *h;
            h.stamps.sim_received_ns = monotonic_ns();
            validate_pose(&h, b).map(|()| (h, primary_body(b).copied()))
        };
        // Every pose waiting (one at a time in every_pose mode), checked: the sim steps
        // the newest, and moves the body through the older ones on the way.
        let got = if opts.every_pose {
            poses.receive_next(take)?.into_iter().collect()
        } else {
            poses.receive_all(take)?
        };
        let mut batch: Vec<(FrameHeader, PosePayload)> = Vec::with_capacity(got.len());
        let mut ended = None;
        for g in got {
            match g {
                Err(e) => report.rejected.reject("sim", &e),
                Ok((h, body)) => {
                    poller.arrived();
                    report.poses_received += 1;
                    report.gaps.see(h.sequence);
                    if h.is_end_of_stream() {
                        ended = Some(h);
                        break;
                    }
                    if let Some(b) = body {
                        batch.push((h, b));
                    }
                }
            }
        }
        // The end of the stream ends the loop, but the poses that came before it in the
        // same batch are stepped first (a short or fast stream otherwise lost its last
        // frames: `demo --in-process --frames 1` drew nothing). At a fixed rate the
        // interpolator has no frame due yet for them: the stream just ends.
        if let Some(h) = ended {
            report.end_of_stream = true;
            if batch.is_empty() || opts.rate_hz.is_some() {
                send_end(&mut body_pub, &mut garment_pub, h)?;
                break;
            }
        }
        report.poses_drained_unread += batch.len().saturating_sub(1) as u64;

        // Decide what to step: the fresh poses, or (fixed rate) an interpolated one.
        let (header, step_poses, dt) = match (opts.rate_hz, batch.last().copied()) {
            (None, None) => {
                if poses.publisher_count() == 0 && !waiting_said {
                    eprintln!("sim: waiting for capture (session {})", transport.session());
                    waiting_said = true;
                }
                poller.idle_with(|d| {
                    poses.wait(d);
                });
                continue;
            }
            (None, Some((h, _))) => {
                // The time since the last pose stepped, however many came since.
                let dt = match last_capture_ns {
                    Some(prev) => clamp_dt(h.capture_time_ns.saturating_sub(prev) as f32 * 1e-9),
                    None => FIRST_DT,
                };
                last_capture_ns = Some(h.capture_time_ns);
                let all: Vec<PosePayload> = batch.iter().map(|(_, p)| *p).collect();
                (h, all, dt)
            }
            (Some(hz), _) => {
                for (h, pose) in &batch {
                    interp.push(*h, *pose);
                }
                let period = Duration::from_secs_f64(1.0 / hz.max(1.0));
                let now = Instant::now();
                if now < next_tick || interp.latest().is_none() {
                    std::thread::sleep(
                        (next_tick.saturating_duration_since(now)).min(Duration::from_micros(500)),
                    );
                    continue;
                }
                next_tick = (next_tick + period).max(now);
                let Some((h, pose)) = interp.sample(now) else {
                    continue;
                };
                (h, vec![pose], period.as_secs_f32())
            }
        };

        started_pub.send(&header, &[])?;
        let fifo = opts.fifo_steps && crate::process::realtime::fifo();
        let t0 = Instant::now();
        let out = stages.step_poses(&step_poses, dt);
        let step_s = t0.elapsed().as_secs_f64();
        step_total += step_s;
        report.step_ms_max = report.step_ms_max.max(step_s * 1e3);
        let mut h = header;
        h.stamps.sim_done_ns = monotonic_ns();
        h.body_count = 1;
        h.vertex_count = nv as u32;
        h.triangle_count = nt as u32;
        h.topology_id = topo;
        h.stamps.sim_published_ns = monotonic_ns();
        body_pub.send(&h, &[std::slice::from_ref(&out.body)])?;
        if out.positions.len() == nv && out.strain.len() == nt {
            // Straight from the stages' buffers into shared memory: one copy.
            garment_pub.send(&h, &[flat3(out.positions), flat2(out.strain)])?;
        } else {
            // A stage that returned slices of the wrong length is a bug; send a frame of
            // the right size with NaN where data is missing, so the renderer rejects it
            // visibly (and counts it) instead of drawing garbage.
            scratch.clear();
            scratch.extend(out.positions.iter().take(nv).flat_map(|p| p.to_array()));
            scratch.resize(3 * nv, f32::NAN);
            scratch.extend(out.strain.iter().take(nt).flat_map(|s| s.to_array()));
            scratch.resize(garment_slice_len(nv, nt), f32::NAN);
            garment_pub.send(&h, &[&scratch])?;
        }
        if fifo {
            crate::process::realtime::normal();
        }
        report.frames_published += 1;
        if let Some(c) = garment_on_spine(out.positions, &out.body) {
            if report.frames_published == DRIFT_FROM_FRAME {
                settled = Some(c);
            }
            if let Some(s) = settled {
                report.garment_drift_max_m = report.garment_drift_max_m.max(c.distance(s));
            }
        }
        if report.frames_published.is_multiple_of(300) {
            eprintln!("sim: {} frames published", report.frames_published);
        }
        if let Some(h) = ended {
            send_end(&mut body_pub, &mut garment_pub, h)?;
            break;
        }
    }
    report.stopped_by_signal = stop.load(Ordering::Relaxed);
    if !report.end_of_stream && !report.stopped_by_signal {
        // Stopped by `max_frames`: the renderer ends with us instead of waiting.
        send_end(&mut body_pub, &mut garment_pub, FrameHeader::default())?;
    }
    report.stage_ms = stages.stage_ms();
    report.nan_rollbacks = stages.nan_rollbacks();
    if report.frames_published > 0 {
        report.step_ms_mean = step_total * 1e3 / report.frames_published as f64;
    }
    Ok(report)
}

/// glam's `Vec3` is a `#[repr(C)]` struct of three `f32`, so its slice is a float slice.
fn flat3(v: &[glam::Vec3]) -> &[f32] {
    const _: () = assert!(std::mem::size_of::<glam::Vec3>() == 12);
    // SAFETY: repr(C) {x, y, z: f32}, size 12, align 4: `len * 3` initialised floats.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<f32>(), v.len() * 3) }
}

/// glam's `Vec2` is a `#[repr(C)]` struct of two `f32`.
fn flat2(v: &[glam::Vec2]) -> &[f32] {
    const _: () = assert!(std::mem::size_of::<glam::Vec2>() == 8);
    // SAFETY: repr(C) {x, y: f32}, size 8, align 4: `len * 2` initialised floats.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<f32>(), v.len() * 2) }
}
