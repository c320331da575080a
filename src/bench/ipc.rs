//! `tryon bench ipc`: the IPC hop of a garment-sized frame between two processes over
//! iceoryx2. This process publishes, a second `tryon` process receives; the hop is
//! published → received, from the header stamps.

use super::{BenchError, Result};
use crate::payload::{garment_slice_len, monotonic_ns, FrameHeader, FLAG_END_OF_STREAM};
use crate::process::latency::percentiles;
use crate::process::stop_flag;
use crate::transport::shm::ShmTransport;
use crate::transport::wait::Poller;
use crate::transport::{Publish, Subscribe, Topic, Transport};
use serde_json::{json, Value};
use std::io::Read;
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

fn io(what: &str, op: &'static str, source: std::io::Error) -> BenchError {
    BenchError::Io {
        path: what.into(),
        op,
        source,
    }
}

/// A garment-sized topic of its own, so a benchmark never disturbs a running demo.
const BENCH_GARMENT: Topic<f32> = Topic::new("bench-garment", 0, 16);

/// What `tryon bench ipc` sends.
#[derive(Debug, Clone, Copy)]
pub struct IpcBenchOptions {
    /// Garment vertices per frame.
    pub vertices: usize,
    /// Triangles per frame (strain values).
    pub triangles: usize,
    /// Frames to send.
    pub frames: u64,
    /// Send rate (frames per second).
    pub rate: f64,
    /// Subscriber busy-polls instead of the sim's adaptive wait.
    pub spin: bool,
}

/// `tryon bench ipc`: this process publishes garment frames, a second `tryon` process
/// receives them; the hop is published → received, from the header stamps.
pub fn run(a: &IpcBenchOptions) -> Result<Value> {
    let tris = a.triangles;
    let len = garment_slice_len(a.vertices, tris);
    let session = format!("bench-ipc-{}", std::process::id());
    let transport = ShmTransport::new(&session, "bench-pub")?;
    let mut publisher = transport.publisher(BENCH_GARMENT, len)?;
    let exe = std::env::current_exe().map_err(|e| io("tryon", "locate the executable", e))?;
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
        .spawn()
        .map_err(|e| io("tryon bench ipc --role subscriber", "start", e))?;
    let t0 = Instant::now();
    while publisher.subscriber_count() == 0 {
        if t0.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            return Err(BenchError::Invalid(
                "the subscriber process did not connect within 20 s".into(),
            ));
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
    if let Some(mut out) = child.stdout.take() {
        out.read_to_string(&mut text)
            .map_err(|e| io("the subscriber's output", "read", e))?;
    }
    let st = child
        .wait()
        .map_err(|e| io("the subscriber", "wait for", e))?;
    if !st.success() {
        return Err(BenchError::Invalid(format!(
            "the subscriber process failed ({st})"
        )));
    }
    let sub: Value = serde_json::from_str(text.trim()).map_err(|error| BenchError::Json {
        what: "the subscriber's output".into(),
        error,
    })?;
    Ok(json!({
        "hops": {"sim->render": sub["hop"]},
        // Publisher side alone: loan + copy of the frame into shared memory + send.
        "publisher_send": percentiles(&send_ns),
        // Latest wins: a frame is received, or dropped unread behind a newer one
        // (`drained`), or overwritten in the subscriber's queue before it looked.
        "received": sub["received"],
        "drained": sub["drained"],
        "in_order": sub["in_order"],
        "last_sequence": sub["last_sequence"],
        "corrupt_frames": sub["corrupt_frames"],
        "sent": a.frames,
        "bytes": len * 4,
        "vertices": a.vertices,
        "triangles": tris,
        "rate_hz": a.rate,
        "subscriber_wait": if a.spin { "spin" } else { "adaptive" },
    }))
}

/// The subscriber side (`tryon bench ipc --role subscriber`): receives until the end of
/// stream and prints `{hop, received, drained, in_order, last_sequence, corrupt_frames}`
/// as one JSON line.
pub fn subscriber(session: &str, len: usize, spin: bool) -> Result<()> {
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
    let (mut corrupt, mut drained, mut in_order, mut last) = (0usize, 0usize, true, None);
    while !stop.load(Ordering::Relaxed) && t0.elapsed() < Duration::from_secs(600) {
        let got = sub.receive_latest(|h, d| {
            let now = monotonic_ns();
            // Touch the data as a renderer would (upload): read every element, and check
            // it is what the publisher wrote (element i is i·1e-3).
            let wrong = d
                .iter()
                .enumerate()
                .filter(|&(i, &v)| v != i as f32 * 1e-3)
                .count();
            (
                now.saturating_sub(h.stamps.sim_published_ns),
                h.is_end_of_stream(),
                d.len(),
                wrong,
                h.sequence,
            )
        })?;
        match got {
            None => poller.idle(),
            Some(l) => {
                poller.arrived();
                let (hop, eos, n, wrong, seq) = l.value;
                if eos {
                    break;
                }
                if n != len {
                    return Err(BenchError::Invalid(format!(
                        "bench ipc: frame of {n} floats, expected {len}"
                    )));
                }
                corrupt += (wrong > 0) as usize;
                in_order &= last.is_none_or(|p| seq > p);
                last = Some(seq);
                drained += l.drained;
                hops.push(hop);
            }
        }
    }
    let p = percentiles(&hops);
    println!(
        "{}",
        serde_json::json!({
            "hop": p,
            "received": hops.len(),
            "drained": drained,
            "in_order": in_order,
            "last_sequence": last,
            "corrupt_frames": corrupt,
        })
    );
    Ok(())
}
