//! Bridging a 30 Hz sensor and a faster sim/display rate.
//!
//! `PoseInterpolator` keeps the last two received poses and samples between them: at the
//! moment pose k arrives the output is still pose k-1, and it reaches pose k one sensor
//! period later (positions lerp, orientations nlerp on the shorter arc). The motion is
//! smooth at any output rate and never extrapolates past what the sensor saw, at the cost
//! of one sensor period of delay. The default sim mode (one step per new pose) has no such
//! delay; this is for a display that must not judder.

use std::time::Instant;

use crate::payload::{FrameHeader, PosePayload};
use crate::skeleton::joints::JOINT_COUNT;

#[derive(Debug, Clone, Default)]
pub struct PoseInterpolator {
    prev: Option<(FrameHeader, PosePayload)>,
    latest: Option<(FrameHeader, PosePayload, Instant)>,
}

impl PoseInterpolator {
    /// A pose arrived now.
    pub fn push(&mut self, h: FrameHeader, pose: PosePayload) {
        self.push_at(h, pose, Instant::now());
    }

    pub fn push_at(&mut self, h: FrameHeader, pose: PosePayload, at: Instant) {
        if let Some((lh, lp, _)) = self.latest.take() {
            self.prev = Some((lh, lp));
        }
        self.latest = Some((h, pose, at));
    }

    pub fn latest(&self) -> Option<&PosePayload> {
        self.latest.as_ref().map(|(_, p, _)| p)
    }

    /// The pose to show at `now`, with the header of the newest pose (its stamps are what
    /// the latency report follows).
    pub fn sample(&self, now: Instant) -> Option<(FrameHeader, PosePayload)> {
        let (lh, lp, at) = self.latest.as_ref()?;
        let Some((ph, pp)) = &self.prev else {
            return Some((*lh, *lp));
        };
        let period_ns = lh.capture_time_ns.saturating_sub(ph.capture_time_ns);
        if period_ns == 0 || pp.body_id != lp.body_id {
            return Some((*lh, *lp));
        }
        let alpha = (now.saturating_duration_since(*at).as_nanos() as f64 / period_ns as f64)
            .clamp(0.0, 1.0) as f32;
        Some((*lh, blend(pp, lp, alpha)))
    }
}

/// `a` at alpha 0, `b` at alpha 1. Joints without orientation in either pose keep `b`'s.
pub fn blend(a: &PosePayload, b: &PosePayload, alpha: f32) -> PosePayload {
    let mut out = *b;
    for j in 0..JOINT_COUNT {
        out.positions[j] = a.position(j).lerp(b.position(j), alpha).to_array();
        if let (Some(qa), Some(qb)) = (a.orientation(j), b.orientation(j)) {
            let qa = if qa.dot(qb) < 0.0 { -qa } else { qa };
            out.orientations[j] = qa.lerp(qb, alpha).normalize().to_array();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn pose_at(x: f32) -> PosePayload {
        PosePayload {
            positions: [[x, 1.0, 0.0]; JOINT_COUNT],
            ..PosePayload::default()
        }
    }

    #[test]
    fn the_output_walks_from_the_previous_to_the_newest_pose_over_one_sensor_period() {
        let mut i = PoseInterpolator::default();
        let t0 = Instant::now();
        let h = |ms: u64| FrameHeader {
            capture_time_ns: ms * 1_000_000,
            ..FrameHeader::default()
        };
        i.push_at(h(0), pose_at(0.0), t0);
        i.push_at(h(40), pose_at(1.0), t0);
        let x = |d: u64| i.sample(t0 + Duration::from_millis(d)).unwrap().1.positions[0][0];
        assert_eq!(x(0), 0.0);
        assert!((x(10) - 0.25).abs() < 1e-4);
        assert_eq!(x(40), 1.0);
        assert_eq!(x(100), 1.0, "never extrapolates past the newest pose");
    }

    #[test]
    fn orientations_blend_on_the_shorter_arc() {
        let mut a = PosePayload::default();
        let mut b = PosePayload::default();
        a.orientation_valid[0] = 1;
        b.orientation_valid[0] = 1;
        let q = glam::Quat::from_rotation_y(0.4);
        a.orientations[0] = q.to_array();
        b.orientations[0] = (-q).to_array(); // the same rotation, other sign
        let m = blend(&a, &b, 0.5).orientation(0).unwrap();
        assert!(m.angle_between(q) < 1e-3, "{m:?}");
    }
}
