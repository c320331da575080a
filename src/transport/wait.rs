//! How a consumer waits for the next message without a wake-up syscall on the hot path.
//!
//! A notification (futex, socket) costs tens of microseconds to wake a sleeping process,
//! more than the whole zero-copy hop. Frames arrive at a steady rate (30 Hz sensor, or as
//! fast as the sim runs), so the poller learns the inter-arrival period and sleeps until
//! shortly before the next frame is due, then spins until it arrives. A stream that stalls falls back to 1 ms sleeps.
//!
//! Where the transport signals its sends ([`crate::transport::Subscribe::wait`]), the
//! sleeps are waits that a new message ends at once, so a frame that comes early (a sim
//! step that took less than the last) costs a wake-up (about 0.1 ms measured) instead of
//! the rest of a 1 ms sleep. Waiting on the signal alone, without the spin, the renderer
//! took 90-100 µs (p50) per frame against 20-30 µs.

use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct Poller {
    last_arrival: Option<Instant>,
    /// Smoothed inter-arrival period (seconds); 0 until two arrivals were seen.
    period_s: f64,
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
        let now = Instant::now();
        if let Some(last) = self.last_arrival {
            let dt = (now - last).as_secs_f64();
            self.period_s = if self.period_s == 0.0 {
                dt
            } else {
                0.8 * self.period_s + 0.2 * dt
            };
        }
        self.last_arrival = Some(now);
    }

    /// Call when a poll found nothing: sleeps or spins, as the learned period says.
    pub fn idle(&mut self) {
        self.idle_with(std::thread::sleep)
    }

    /// [`Poller::idle`] where `wait(d)` blocks for at most `d` and returns early when a
    /// message is signalled (e.g. `|d| { sub.wait(d); }`).
    pub fn idle_with(&mut self, mut wait: impl FnMut(Duration)) {
        if self.spin_only {
            std::hint::spin_loop();
            return;
        }
        let Some(last) = self.last_arrival else {
            wait(Duration::from_millis(1));
            return;
        };
        let since = last.elapsed();
        let period = Duration::from_secs_f64(self.period_s);
        let guard = self.guard.max(period / 10);
        // Sleep only while the spin window is still more than a sleep's own overshoot away.
        let spin_from = period.saturating_sub(guard);
        if since + Duration::from_micros(300) < spin_from {
            wait((spin_from - since).min(Duration::from_millis(1)));
        } else if since < 3 * period + guard {
            // Due now: spin. No yield_now: on a busy machine a yield hands the core away
            // for a whole time slice, which is exactly the latency tail we avoid.
            std::hint::spin_loop();
        } else {
            wait(Duration::from_millis(1)); // stalled
        }
    }
}
