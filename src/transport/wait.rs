//! How a consumer waits for the next message without a wake-up syscall on the hot path.
//!
//! A notification (futex, socket) costs tens of microseconds to wake a sleeping process,
//! more than the whole zero-copy hop. Frames arrive at a steady rate (30 Hz sensor, or as
//! fast as the sim runs), so the poller learns the inter-arrival period and sleeps until
//! shortly before the next frame is due, then spins until it arrives. A stream that stalls falls back to 1 ms sleeps.

use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct Poller {
    last_arrival: Option<Instant>,
    /// Smoothed inter-arrival period (seconds); 0 until two arrivals were seen.
    period_s: f64,
    /// Smoothed absolute deviation of the inter-arrival time from `period_s` (seconds):
    /// a sim whose step time varies publishes irregularly, and the spin window must
    /// open early enough to catch its early frames.
    jitter_s: f64,
    /// Spin this long before the expected arrival.
    guard: Duration,
    /// Always spin, never sleep (benchmarks of the transport itself).
    pub spin_only: bool,
}

impl Default for Poller {
    fn default() -> Self {
        Self {
            last_arrival: None,
            period_s: 0.0,
            jitter_s: 0.0,
            guard: Duration::from_millis(2),
            spin_only: false,
        }
    }
}

impl Poller {
    pub fn spinning() -> Self {
        Self {
            spin_only: true,
            ..Self::default()
        }
    }

    /// Call when a message arrived.
    pub fn arrived(&mut self) {
        self.arrived_at(Instant::now());
    }

    fn arrived_at(&mut self, now: Instant) {
        if let Some(last) = self.last_arrival {
            let dt = (now - last).as_secs_f64();
            if self.period_s == 0.0 {
                self.period_s = dt;
            } else {
                self.jitter_s = 0.9 * self.jitter_s + 0.1 * (dt - self.period_s).abs();
                self.period_s = 0.8 * self.period_s + 0.2 * dt;
            }
        }
        self.last_arrival = Some(now);
    }

    /// From when to when after the last arrival the poller spins (`None` until it has
    /// seen two arrivals): from a guard before the expected arrival, wider where arrivals
    /// vary, until three periods have passed without one (a stalled stream).
    pub fn spin_window(&self) -> Option<(Duration, Duration)> {
        if self.last_arrival.is_none() || self.period_s <= 0.0 {
            return None;
        }
        let period = Duration::from_secs_f64(self.period_s);
        let guard = self
            .guard
            .max(period / 10)
            .max(Duration::from_secs_f64(4.0 * self.jitter_s))
            .min(period / 2); // never spin more than half the time
        Some((period.saturating_sub(guard), 3 * period + guard))
    }

    /// Call when a poll found nothing: sleeps or spins, as the learned period says.
    pub fn idle(&mut self) {
        if self.spin_only {
            std::hint::spin_loop();
            return;
        }
        let (Some(last), Some((spin_from, spin_until))) = (self.last_arrival, self.spin_window())
        else {
            std::thread::sleep(Duration::from_millis(1));
            return;
        };
        let since = last.elapsed();
        // Sleep only while the spin window is still more than a sleep's own overshoot away.
        if since + Duration::from_micros(300) < spin_from {
            std::thread::sleep((spin_from - since).min(Duration::from_millis(1)));
        } else if since < spin_until {
            // Due now: spin. No yield_now: on a busy machine a yield hands the core away
            // for a whole time slice, which is exactly the latency tail we avoid.
            std::hint::spin_loop();
        } else {
            std::thread::sleep(Duration::from_millis(1)); // stalled
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fed(gaps_ms: &[u64]) -> Poller {
        let mut p = Poller::default();
        let mut t = Instant::now();
        p.arrived_at(t);
        for g in gaps_ms.iter().cycle().take(60) {
            t += Duration::from_millis(*g);
            p.arrived_at(t);
        }
        p
    }

    #[test]
    fn a_steady_stream_is_awaited_by_spinning_just_before_its_next_frame() {
        let (from, until) = fed(&[33]).spin_window().unwrap();
        assert!(from > Duration::from_millis(29) && from < Duration::from_millis(31), "{from:?}");
        assert!(until > Duration::from_millis(99), "{until:?}");
    }

    #[test]
    fn an_irregular_stream_opens_the_spin_window_earlier() {
        // A sim whose step takes 5 or 25 ms publishes 13 or 53 ms apart around 33.
        let (from, _) = fed(&[13, 53]).spin_window().unwrap();
        assert!(from < Duration::from_millis(20), "{from:?}");
        assert!(Poller::default().spin_window().is_none());
    }
}
