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

use hdrhistogram::Histogram;
use ringbuf::HeapRb;

use crate::payload::FrameHeader;

pub const HOPS: [&str; 5] = [
    "capture clean",
    "capture->sim",
    "sim compute",
    "sim->render",
    "render",
];

/// Significant figures the histograms keep: a reported figure is at most 0.1% above the
/// duration it stands for (and exact below 2.048 µs).
pub const SIGNIFICANT_FIGURES: u8 = 3;

/// An empty histogram of nanosecond durations that grows to whatever is recorded.
pub fn histogram() -> Histogram<u64> {
    Histogram::new(SIGNIFICANT_FIGURES).expect("3 significant figures is a valid precision")
}

/// Records one duration (ns). The histogram grows to hold it (`saturating_record` would
/// clamp it to the current range instead); past ~146 years it is clamped.
pub fn record(h: &mut Histogram<u64>, ns: u64) {
    if h.record(ns).is_err() {
        h.saturating_record(ns);
    }
}

/// Durations in nanoseconds, one histogram per hop.
pub struct LatencyCollector {
    pub hops: [Histogram<u64>; 5],
    pub end_to_end: Histogram<u64>,
    /// Frames left out at the start (see [`WARMUP_FRAMES`]), and how many were.
    pub warmup: usize,
    skipped: usize,
    /// The last [`WINDOW_FRAMES`] end-to-end latencies: the live history, whose median is
    /// taken each time it has filled with new frames.
    recent: HeapRb<u64>,
    fresh: usize,
    /// The median end-to-end latency of each window of [`WINDOW_FRAMES`] frames, in
    /// order (µs): a latency that grows over a long run shows here.
    pub window_p50_us: Vec<f64>,
}

/// Frames per window of [`LatencyCollector::window_p50_us`]: 3 s of a 30 Hz stream, or
/// 20 s of a sim that steps at 5 Hz under load.
pub const WINDOW_FRAMES: usize = 100;

/// A copy for a report: the figures and the windows so far; the window being filled
/// starts over in the copy.
impl Clone for LatencyCollector {
    fn clone(&self) -> Self {
        Self {
            hops: self.hops.clone(),
            end_to_end: self.end_to_end.clone(),
            warmup: self.warmup,
            skipped: self.skipped,
            recent: HeapRb::new(WINDOW_FRAMES),
            fresh: 0,
            window_p50_us: self.window_p50_us.clone(),
        }
    }
}

impl std::fmt::Debug for LatencyCollector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LatencyCollector")
            .field("frames", &self.end_to_end.len())
            .field("warmup", &self.warmup)
            .field("window_p50_us", &self.window_p50_us)
            .finish()
    }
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
    /// Median end-to-end latency of each window of [`WINDOW_FRAMES`] frames, µs.
    #[serde(default)]
    pub end_to_end_window_p50_us: Vec<f64>,
}

impl Default for LatencyCollector {
    fn default() -> Self {
        Self {
            hops: std::array::from_fn(|_| histogram()),
            end_to_end: histogram(),
            warmup: 0,
            skipped: 0,
            recent: HeapRb::new(WINDOW_FRAMES),
            fresh: 0,
            window_p50_us: Vec::new(),
        }
    }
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
        for (h, v) in self.hops.iter_mut().zip(spans) {
            if let Some(v) = v {
                record(h, v);
            }
        }
        if let Some(v) = span(s.capture_published_ns, s.render_received_ns) {
            record(&mut self.end_to_end, v);
            self.recent.push_overwrite(v);
            self.fresh += 1;
            if self.fresh == WINDOW_FRAMES {
                self.fresh = 0;
                let (a, b) = self.recent.as_slices();
                let mut w: Vec<u64> = a.iter().chain(b).copied().collect();
                w.sort_unstable();
                self.window_p50_us.push(w[w.len() / 2] as f64 / 1e3);
            }
        }
    }

    pub fn merge(&mut self, other: &LatencyCollector) {
        for (a, b) in self.hops.iter_mut().zip(&other.hops) {
            add(a, b);
        }
        add(&mut self.end_to_end, &other.end_to_end);
        self.window_p50_us.extend(&other.window_p50_us);
    }

    pub fn report(&self) -> LatencyReport {
        LatencyReport {
            frames: self.end_to_end.len() as usize,
            warmup_frames: self.skipped,
            hops: HOPS
                .iter()
                .zip(&self.hops)
                .map(|(n, h)| (n.to_string(), percentiles_of(h)))
                .collect(),
            end_to_end: percentiles_of(&self.end_to_end),
            end_to_end_window_p50_us: self.window_p50_us.clone(),
        }
    }
}

fn add(into: &mut Histogram<u64>, from: &Histogram<u64>) {
    into.add(from)
        .expect("auto-resizing histograms of the same precision always add");
}

/// Nearest-rank percentiles of nanosecond durations, in microseconds (zeros when empty),
/// to [`SIGNIFICANT_FIGURES`].
pub fn percentiles(ns: &[u64]) -> Percentiles {
    let mut h = histogram();
    ns.iter().for_each(|&v| record(&mut h, v));
    percentiles_of(&h)
}

/// Nearest-rank percentiles of a histogram of nanosecond durations, in microseconds: the
/// HdrHistogram reports the highest duration of the bucket holding the rank (zeros when
/// empty).
pub fn percentiles_of(h: &Histogram<u64>) -> Percentiles {
    if h.is_empty() {
        return Percentiles {
            p50_us: 0.0,
            p95_us: 0.0,
            p99_us: 0.0,
            max_us: 0.0,
            count: 0,
        };
    }
    let at = |q: f64| h.value_at_quantile(q) as f64 / 1e3;
    Percentiles {
        p50_us: at(0.50),
        p95_us: at(0.95),
        p99_us: at(0.99),
        max_us: h.max() as f64 / 1e3,
        count: h.len() as usize,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles_of_one_to_a_hundred_are_exact_below_two_microseconds() {
        let ns: Vec<u64> = (1..=100).map(|i| i * 10).collect();
        let p = percentiles(&ns);
        assert_eq!(
            (p.p50_us, p.p95_us, p.p99_us, p.max_us, p.count),
            (0.5, 0.95, 0.99, 1.0, 100)
        );
        assert_eq!(percentiles(&[]).count, 0);
        assert_eq!(percentiles(&[]).max_us, 0.0);
    }

    /// `got` stands for `want` to three significant figures: never below, at most 0.1% above.
    fn within_precision(got: f64, want: f64) -> bool {
        got >= want && got <= want * 1.001
    }

    #[test]
    fn longer_durations_are_reported_to_three_significant_figures() {
        let ns: Vec<u64> = (1..=100).map(|i| i * 1_234_567).collect();
        let p = percentiles(&ns);
        for (got, k) in [
            (p.p50_us, 50),
            (p.p95_us, 95),
            (p.p99_us, 99),
            (p.max_us, 100),
        ] {
            let want = (k * 1_234_567) as f64 / 1e3;
            assert!(within_precision(got, want), "p{k}: {got} for {want}");
        }
    }

    #[test]
    fn merged_collectors_report_the_figures_of_all_their_frames() {
        let (mut a, mut b) = (LatencyCollector::default(), LatencyCollector::default());
        (1..=50).for_each(|i| record(&mut a.end_to_end, i * 10));
        (51..=100).for_each(|i| record(&mut b.end_to_end, i * 10));
        a.merge(&b);
        let r = a.report();
        assert_eq!(
            (r.frames, r.end_to_end.p50_us, r.end_to_end.max_us),
            (100, 0.5, 1.0)
        );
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
        for (hop, want) in [
            ("capture->sim", 4.0),
            ("sim compute", 10.0),
            ("sim->render", 4.0),
            ("render", 28.0),
        ] {
            let got = r.hops[hop].p50_us;
            assert!(within_precision(got, want), "{hop}: {got} µs, want {want}");
        }
        assert!(within_precision(r.end_to_end.p50_us, 19.0));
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
        assert!(c.hops.iter().all(|h| h.is_empty()) && c.end_to_end.is_empty());
    }
}
