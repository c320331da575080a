//! Per-hop latency from the stage stamps every frame carries (`payload::StageStamps`).
//!
//! Hops (keys of the `hops` object; IPC hops contain "->"):
//! * `capture clean`: read from the source → published (cleaning, pacing excluded)
//! * `capture->sim`: published by capture → taken by sim (transport + sim's wait)
//! * `sim compute`: taken by sim → stages done (retarget, skin, cloth, strain)
//! * `sim->render`: published by sim → taken by render (transport + render's wait)
//! * `render`: taken by render → drawn
//!
//! `end_to_end`: pose published by capture → garment frame taken by the renderer.

use std::collections::BTreeMap;

use crate::payload::FrameHeader;

pub const HOPS: [&str; 5] = [
    "capture clean",
    "capture->sim",
    "sim compute",
    "sim->render",
    "render",
];

/// Durations in nanoseconds, one list per hop.
#[derive(Debug, Clone, Default)]
pub struct LatencyCollector {
    pub hops: [Vec<u64>; 5],
    pub end_to_end: Vec<u64>,
    /// Frames left out at the start (see [`WARMUP_FRAMES`]), and how many were.
    pub warmup: usize,
    skipped: usize,
}

/// Frames a pipeline's report leaves out at the start: until a consumer has seen two
/// arrivals it does not know the stream's period and waits for the transport's wake-up
/// instead of spinning at the due time (measured: the first two capture->sim hops 110-170
/// µs, the rest at most 49 µs).
pub const WARMUP_FRAMES: usize = 5;

/// p50/p95/p99/max of one hop, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Percentiles {
    pub p50_us: f64,
    pub p95_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
    pub count: usize,
}

/// The JSON shape of a latency report.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LatencyReport {
    pub frames: usize,
    /// Frames left out at the start (not in `frames`).
    #[serde(default)]
    pub warmup_frames: usize,
    pub hops: BTreeMap<String, Percentiles>,
    pub end_to_end: Percentiles,
}

fn span(from: u64, to: u64) -> Option<u64> {
    (from != 0 && to >= from).then(|| to - from)
}

impl LatencyCollector {
    /// A collector that leaves out the first `frames` frames.
    pub fn with_warmup(frames: usize) -> Self {
        Self {
            warmup: frames,
            ..Self::default()
        }
    }

    /// Adds the hops of one frame whose stamps are all filled in (rendered included).
    pub fn add(&mut self, h: &FrameHeader) {
        if self.skipped < self.warmup {
            self.skipped += 1;
            return;
        }
        let s = &h.stamps;
        let spans = [
            span(s.captured_ns, s.capture_published_ns),
            span(s.capture_published_ns, s.sim_received_ns),
            span(s.sim_received_ns, s.sim_done_ns),
            span(s.sim_published_ns, s.render_received_ns),
            span(s.render_received_ns, s.rendered_ns),
        ];
        for (list, v) in self.hops.iter_mut().zip(spans) {
            if let Some(v) = v {
                list.push(v);
            }
        }
        if let Some(v) = span(s.capture_published_ns, s.render_received_ns) {
            self.end_to_end.push(v);
        }
    }

    pub fn merge(&mut self, other: &LatencyCollector) {
        for (a, b) in self.hops.iter_mut().zip(&other.hops) {
            a.extend_from_slice(b);
        }
        self.end_to_end.extend_from_slice(&other.end_to_end);
    }

    pub fn report(&self) -> LatencyReport {
        LatencyReport {
            frames: self.end_to_end.len(),
            warmup_frames: self.skipped,
            hops: HOPS
                .iter()
                .zip(&self.hops)
                .map(|(n, v)| (n.to_string(), percentiles(v)))
                .collect(),
            end_to_end: percentiles(&self.end_to_end),
        }
    }
}

/// Nearest-rank percentiles of nanosecond durations, in microseconds (zeros when empty).
pub fn percentiles(ns: &[u64]) -> Percentiles {
    let mut v = ns.to_vec();
    v.sort_unstable();
    let at = |p: f64| -> f64 {
        if v.is_empty() {
            return 0.0;
        }
        let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
        v[rank.clamp(1, v.len()) - 1] as f64 / 1e3
    };
    Percentiles {
        p50_us: at(50.0),
        p95_us: at(95.0),
        p99_us: at(99.0),
        max_us: v.last().map_or(0.0, |&x| x as f64 / 1e3),
        count: v.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles_of_one_to_a_hundred() {
        let ns: Vec<u64> = (1..=100).map(|i| i * 1000).collect();
        let p = percentiles(&ns);
        assert_eq!(
            (p.p50_us, p.p95_us, p.p99_us, p.max_us),
            (50.0, 95.0, 99.0, 100.0)
        );
        assert_eq!(percentiles(&[]).count, 0);
    }

    #[test]
    fn each_hop_is_the_difference_of_its_two_stamps() {
        let mut h = FrameHeader::default();
        let s = &mut h.stamps;
        (s.captured_ns, s.capture_published_ns, s.sim_received_ns) = (1_000, 3_000, 7_000);
        (s.sim_done_ns, s.sim_published_ns) = (17_000, 18_000);
        (s.render_received_ns, s.rendered_ns) = (22_000, 50_000);
        let mut c = LatencyCollector::default();
        c.add(&h);
        let r = c.report();
        assert_eq!(r.hops["capture->sim"].p50_us, 4.0);
        assert_eq!(r.hops["sim compute"].p50_us, 10.0);
        assert_eq!(r.hops["sim->render"].p50_us, 4.0);
        assert_eq!(r.hops["render"].p50_us, 28.0);
        assert_eq!(r.end_to_end.p50_us, 19.0);
        let j = serde_json::to_value(&r).unwrap();
        assert!(j["hops"]["sim->render"]["p99_us"].is_number());
    }

    #[test]
    fn the_warmup_frames_are_left_out_of_the_figures() {
        let mut h = FrameHeader::default();
        let s = &mut h.stamps;
        (s.capture_published_ns, s.sim_received_ns) = (1_000, 500_000);
        (s.sim_done_ns, s.sim_published_ns, s.render_received_ns) = (600_000, 600_000, 700_000);
        let mut c = LatencyCollector::with_warmup(2);
        c.add(&h);
        c.add(&h);
        h.stamps.sim_received_ns = 2_000;
        c.add(&h);
        let r = c.report();
        assert_eq!((r.frames, r.warmup_frames), (1, 2));
        assert_eq!(r.hops["capture->sim"].max_us, 1.0);
    }

    #[test]
    fn a_frame_with_a_missing_stamp_adds_nothing_for_that_hop() {
        let mut h = FrameHeader::default();
        h.stamps.render_received_ns = 10;
        let mut c = LatencyCollector::default();
        c.add(&h);
        assert!(c.hops.iter().all(|v| v.is_empty()) && c.end_to_end.is_empty());
    }
}
