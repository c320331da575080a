//! Capture: a pose source (recording replay or UDP datagrams), cleaned, handed to a sink.
//!
//! - [`Replay`]: iterator over a recording's frames that sleeps to keep the recorded pace
//!   (scaled by `speed`), or yields as fast as possible, optionally looping. Looped passes
//!   get consecutive `seq` and timestamps shifted past the previous pass, so downstream
//!   sees one monotonic stream.
//! - [`UdpListener`]: frames as JSON datagrams (the `/pose` message format of
//!   `recording`, quaternion x y z w) from a sensor bridge; bad datagrams are counted.
//! - [`run_capture`]: source → `Cleaner` → `FnMut(PoseFrame)` sink, with per-second
//!   progress; the shared-memory publisher plugs in as the sink.

use crate::clean::{CleanStats, Cleaner};
use crate::pose::PoseFrame;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// How fast a replay goes: the one pace of every replay (this iterator, the capture
/// process loop, `tryon capture --pace`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pace {
    /// At the recording's own timestamps, `speed` times faster (1 = recorded pace).
    Recorded { speed: f64 },
    /// As fast as the source yields frames (latency benchmarks, tests).
    AsFastAsPossible,
}

impl Pace {
    /// When a frame `offset_ns` of stream time after the first is due, after the replay
    /// started: `None` as fast as possible.
    pub fn due(&self, offset_ns: u64) -> Option<Duration> {
        match *self {
            Pace::Recorded { speed } => {
                Some(Duration::from_nanos((offset_ns as f64 / speed) as u64))
            }
            Pace::AsFastAsPossible => None,
        }
    }

    /// The names `--pace` takes.
    pub const NAMES: [&'static str; 2] = ["recorded", "fast"];

    /// `--pace NAME` with `--speed S` (for `recorded`).
    pub fn from_name(name: &str, speed: f64) -> Result<Pace, String> {
        match name {
            "recorded" => {
                if speed.is_finite() && speed > 0.0 && speed <= 1000.0 {
                    Ok(Pace::Recorded { speed })
                } else {
                    Err(format!("speed {speed} is not in (0, 1000]"))
                }
            }
            "fast" => Ok(Pace::AsFastAsPossible),
            other => Err(format!("pace `{other}` is not recorded or fast")),
        }
    }

    /// The `--pace` name and `--speed` of this pace.
    pub fn name_and_speed(self) -> (&'static str, f64) {
        match self {
            Pace::Recorded { speed } => ("recorded", speed),
            Pace::AsFastAsPossible => ("fast", 1.0),
        }
    }
}

/// Paced iterator over recorded frames.
pub struct Replay {
    frames: Vec<PoseFrame>,
    pace: Pace,
    looping: bool,
    i: usize,
    pass: u64,
    /// Wall-clock start and the stream time it corresponds to.
    start: Option<(Instant, u64)>,
    period_ns: u64,
    /// When the last frame handed out was due after the start ([`Pace::due`]).
    last_due: Option<Duration>,
}

impl Replay {
    /// `frames` in recorded order. A speed that is not finite and positive is refused.
    pub fn new(frames: Vec<PoseFrame>, pace: Pace, looping: bool) -> Result<Replay, String> {
        if let Pace::Recorded { speed: s } = pace {
            if !(s.is_finite() && s > 0.0 && s <= 1000.0) {
                return Err(format!("speed {s} is not in (0, 1000]"));
            }
        }
        let period_ns = match (frames.first(), frames.last()) {
            (Some(a), Some(b)) if frames.len() > 1 => {
                let span = b.timestamp_ns.saturating_sub(a.timestamp_ns);
                span + span / (frames.len() as u64 - 1)
            }
            _ => 33_333_333,
        };
        Ok(Replay {
            frames,
            pace,
            looping,
            i: 0,
            pass: 0,
            start: None,
            period_ns: period_ns.max(1),
            last_due: None,
        })
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

impl Replay {
    /// When the frame last handed out was due after the replay's start (`None` as fast
    /// as possible): the pace it keeps, without reading a clock.
    pub fn last_due(&self) -> Option<Duration> {
        self.last_due
    }
}

impl Iterator for Replay {
    type Item = PoseFrame;

    fn next(&mut self) -> Option<PoseFrame> {
        if self.frames.is_empty() {
            return None;
        }
        if self.i == self.frames.len() {
            if !self.looping {
                return None;
            }
            self.i = 0;
            self.pass += 1;
        }
        let n = self.frames.len() as u64;
        let mut f = self.frames[self.i];
        let t0 = self.frames[0].timestamp_ns;
        f.timestamp_ns = f.timestamp_ns - t0.min(f.timestamp_ns) + self.pass * self.period_ns + t0;
        f.seq = self.pass * n + self.i as u64;
        self.i += 1;
        let (wall0, st0) = *self.start.get_or_insert((Instant::now(), f.timestamp_ns));
        self.last_due = self.pace.due(f.timestamp_ns.saturating_sub(st0));
        if let Some(due) = self.last_due {
            let now = wall0.elapsed();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        Some(f)
    }
}

/// Counters of a UDP listener.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct UdpStats {
    pub datagrams: u64,
    pub rejected: u64,
}

/// Receives JSON pose datagrams on a UDP socket.
pub struct UdpListener {
    socket: UdpSocket,
    buf: Vec<u8>,
    pub stats: UdpStats,
    /// The last rejection reason (for logs).
    pub last_error: Option<String>,
}

impl UdpListener {
    /// `addr` as `udp://HOST:PORT` or `HOST:PORT`.
    pub fn bind(addr: &str) -> std::io::Result<UdpListener> {
        let a = addr.strip_prefix("udp://").unwrap_or(addr);
        let socket = UdpSocket::bind(a)?;
        Ok(UdpListener {
            socket,
            buf: vec![0u8; 65536],
            stats: UdpStats::default(),
            last_error: None,
        })
    }

    pub fn local_addr(&self) -> std::io::Result<std::net::SocketAddr> {
        self.socket.local_addr()
    }

    /// Next valid frame, waiting at most `timeout`; `Ok(None)` on timeout.
    pub fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<PoseFrame>> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.socket.set_read_timeout(Some(left))?;
            match self.socket.recv_from(&mut self.buf) {
                Ok((n, from)) => {
                    self.stats.datagrams += 1;
                    match crate::recording::frame_from_json(&self.buf[..n]) {
                        Ok(f) => return Ok(Some(f)),
                        Err(e) => {
                            self.stats.rejected += 1;
                            self.last_error = Some(format!("datagram from {from}: {e}"));
                        }
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(None)
                }
                Err(e) => return Err(e),
            }
        }
    }
}

/// Summary of one capture run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct CaptureSummary {
    pub frames_in: u64,
    pub frames_published: u64,
    pub seconds: f64,
    pub clean: CleanStats,
}

/// Pulls frames from `source` until it ends or `stop()` says so, cleans them and hands
/// the survivors to `sink`. `progress` is called about once per second.
pub fn run_capture(
    source: &mut dyn FnMut() -> Option<PoseFrame>,
    cleaner: &mut Cleaner,
    sink: &mut dyn FnMut(PoseFrame),
    stop: &dyn Fn() -> bool,
    progress: &mut dyn FnMut(&CaptureSummary),
) -> CaptureSummary {
    let t0 = Instant::now();
    let mut last_report = t0;
    let mut s = CaptureSummary::default();
    while !stop() {
        let Some(f) = source() else { break };
        s.frames_in += 1;
        if let Some(c) = cleaner.clean(f) {
            sink(c);
            s.frames_published += 1;
        }
        if last_report.elapsed() >= Duration::from_secs(1) {
            last_report = Instant::now();
            s.seconds = t0.elapsed().as_secs_f64();
            s.clean = cleaner.stats;
            progress(&s);
        }
    }
    s.seconds = t0.elapsed().as_secs_f64();
    s.clean = cleaner.stats;
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{synthesize, Motion, SynthOptions};

    #[test]
    fn a_looped_replay_keeps_seq_and_timestamps_increasing() {
        let f = synthesize(Motion::Walk, 0.2, 30.0, &SynthOptions::default());
        let n = f.len();
        let out: Vec<PoseFrame> = Replay::new(f, Pace::AsFastAsPossible, true)
            .unwrap()
            .take(3 * n)
            .collect();
        for w in out.windows(2) {
            assert_eq!(w[1].seq, w[0].seq + 1);
            assert!(w[1].timestamp_ns > w[0].timestamp_ns);
        }
    }

    #[test]
    fn an_absurd_speed_is_refused() {
        assert!(Replay::new(vec![], Pace::Recorded { speed: 0.0 }, false).is_err());
        assert!(Replay::new(vec![], Pace::Recorded { speed: f64::NAN }, false).is_err());
    }
}
