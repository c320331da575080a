//! Cleaning a pose stream (a stage of its own; capture runs it before publishing).
//!
//! Rules, in the order they run, each counted in [`CleanStats`]:
//! - **Out-of-order / duplicate timestamps**: a frame whose `timestamp_ns` is not after the
//!   last accepted one is **dropped**.
//! - **Non-finite values**: a joint with a NaN/∞ coordinate is treated as not tracked.
//! - **Bad quaternions**: zero-length or non-finite orientations are **dropped** (the joint
//!   keeps its position, orientation `None`); non-unit ones are **renormalised**.
//! - **Too few joints**: a frame with fewer than `min_joints` tracked-or-inferred joints
//!   is **dropped** (the body is not really there).
//! - **Whole-body jump**: the root, or the tracked joints on average, moving faster than
//!   `max_root_speed` m/s between accepted frames means tracking was lost and reacquired
//!   (or the body turned in one frame): the frame is kept, **flagged**
//!   (counted) and the filters and held values **restart** there (no smoothing across).
//! - **Not-tracked joints**: **hold** the last good position (and orientation); a joint
//!   never seen stays not tracked at the origin.
//! - **Inferred joints**: **blend** `inferred_weight` of the sensor's guess with the last
//!   good position (state stays `Inferred`, as a flag).
//! - **Jitter**: a One Euro filter (Casiez et al. 2012) per coordinate on positions, with
//!   `min_cutoff` (Hz; lower = smoother at rest), `beta` (speed coefficient; higher = less
//!   lag when moving) and `d_cutoff` (Hz, for the speed estimate). Orientations are not
//!   filtered (retargeting uses only their twist).

use crate::pose::{PoseFrame, TrackingState};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Quat, Vec3};
use std::f32::consts::TAU;

/// Parameters of the cleaner (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CleanConfig {
    pub min_joints: usize,
    pub max_root_speed: f32,
    pub inferred_weight: f32,
    /// One Euro filter; `None` switches it off.
    pub one_euro: Option<OneEuroParams>,
}

/// One Euro filter parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuroParams {
    pub min_cutoff: f32,
    pub beta: f32,
    pub d_cutoff: f32,
}

impl Default for OneEuroParams {
    /// Tuned for Kinect-like skeletons at 30 Hz, metres: 1.5 Hz at rest, β = 0.5 s/m.
    fn default() -> Self {
        OneEuroParams {
            min_cutoff: 1.5,
            beta: 0.5,
            d_cutoff: 1.0,
        }
    }
}

impl Default for CleanConfig {
    fn default() -> Self {
        CleanConfig {
            min_joints: crate::pose::MIN_PRESENT_JOINTS,
            max_root_speed: 6.0,
            inferred_weight: 0.5,
            one_euro: Some(OneEuroParams::default()),
        }
    }
}

/// Counters, one per rule.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct CleanStats {
    pub frames_in: u64,
    pub frames_out: u64,
    pub dropped_duplicate_timestamp: u64,
    pub dropped_out_of_order: u64,
    pub dropped_too_few_joints: u64,
    pub non_finite_joints: u64,
    pub bad_quaternions: u64,
    pub renormalised_quaternions: u64,
    pub body_jumps: u64,
    pub held_joints: u64,
    pub blended_inferred: u64,
}

impl CleanStats {
    pub fn dropped(&self) -> u64 {
        self.dropped_duplicate_timestamp + self.dropped_out_of_order + self.dropped_too_few_joints
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct OneEuro {
    x: Vec3,
    dx: Vec3,
}

fn alpha(cutoff: f32, dt: f32) -> f32 {
    let tau = 1.0 / (TAU * cutoff);
    1.0 / (1.0 + tau / dt)
}

impl OneEuro {
    fn step(&mut self, x: Vec3, dt: f32, p: &OneEuroParams) -> Vec3 {
        let dx = (x - self.x) / dt;
        let a_d = alpha(p.d_cutoff, dt);
        self.dx += a_d * (dx - self.dx);
        let cutoff = Vec3::splat(p.min_cutoff) + p.beta * self.dx.abs();
        let a = Vec3::new(
            alpha(cutoff.x, dt),
            alpha(cutoff.y, dt),
            alpha(cutoff.z, dt),
        );
        self.x += a * (x - self.x);
        self.x
    }
}

/// Stateful cleaner: feed frames in arrival order.
pub struct Cleaner {
    pub config: CleanConfig,
    pub stats: CleanStats,
    last_ts: Option<u64>,
    last_root: Option<Vec3>,
    good: [Option<(Vec3, Option<Quat>)>; JOINT_COUNT],
    filters: [Option<OneEuro>; JOINT_COUNT],
}

impl Cleaner {
    pub fn new(config: CleanConfig) -> Cleaner {
        Cleaner {
            config,
            stats: CleanStats::default(),
            last_ts: None,
            last_root: None,
            good: [None; JOINT_COUNT],
            filters: [None; JOINT_COUNT],
        }
    }

    fn restart(&mut self) {
        self.good = [None; JOINT_COUNT];
        self.filters = [None; JOINT_COUNT];
    }

    /// Cleans one frame; `None` = dropped (counted in `stats`).
    pub fn clean(&mut self, mut f: PoseFrame) -> Option<PoseFrame> {
        let st = &mut self.stats;
        st.frames_in += 1;
        if let Some(last) = self.last_ts {
            if f.timestamp_ns == last {
                st.dropped_duplicate_timestamp += 1;
                return None;
            }
            if f.timestamp_ns < last {
                st.dropped_out_of_order += 1;
                return None;
            }
        }
        let mut present = 0;
        for s in f.joints.iter_mut() {
            if !s.position.is_finite() {
                st.non_finite_joints += 1;
                s.state = TrackingState::NotTracked;
                s.position = Vec3::ZERO;
            }
            if let Some(q) = s.orientation {
                let l2 = q.length_squared();
                if !(q.is_finite() && l2 > 1e-8) {
                    st.bad_quaternions += 1;
                    s.orientation = None;
                } else if (l2 - 1.0).abs() > 2e-3 {
                    st.renormalised_quaternions += 1;
                    s.orientation = Some(q.normalize());
                }
            }
            if s.state != TrackingState::NotTracked {
                present += 1;
            }
        }
        if present < self.config.min_joints {
            st.dropped_too_few_joints += 1;
            return None;
        }
        let dt = self
            .last_ts
            .map(|l| (f.timestamp_ns - l) as f32 * 1e-9)
            .unwrap_or(0.0);
        // Whole-body jump: judged on the root, or the mean of present joints without it.
        let root_s = f.joints[Joint::SpineBase.index()];
        let root = if root_s.state != TrackingState::NotTracked {
            Some(root_s.position)
        } else {
            None
        };
        // Also the joints' mean displacement: a body turned about its root in one frame
        // (tracking flipped, or lost and found facing the other way) leaves the root in
        // place, and filtering across the jump would blend every joint through the body.
        let allowed = (self.config.max_root_speed * dt).max(0.05);
        let root_jump =
            matches!((root, self.last_root), (Some(r), Some(r0)) if r.distance(r0) > allowed);
        let (mut sum, mut cnt) = (0.0f32, 0usize);
        for (s, g) in f.joints.iter().zip(&self.good) {
            if let (TrackingState::Tracked, Some((p, _))) = (s.state, g) {
                sum += s.position.distance(*p);
                cnt += 1;
            }
        }
        let whole_body_jump = cnt >= self.config.min_joints && sum > allowed * cnt as f32;
        if root_jump || whole_body_jump {
            self.stats.body_jumps += 1;
            self.restart();
        }
        let st = &mut self.stats;
        for (i, s) in f.joints.iter_mut().enumerate() {
            match (s.state, self.good[i]) {
                (TrackingState::NotTracked, Some((p, q))) => {
                    st.held_joints += 1;
                    s.position = p;
                    s.orientation = s.orientation.or(q);
                    continue; // a held value is not a measurement: no filter step
                }
                (TrackingState::NotTracked, None) => continue,
                (TrackingState::Inferred, Some((p, _))) => {
                    st.blended_inferred += 1;
                    s.position = p.lerp(s.position, self.config.inferred_weight);
                }
                _ => {}
            }
            if let Some(params) = &self.config.one_euro {
                match (&mut self.filters[i], dt > 0.0) {
                    (Some(flt), true) => s.position = flt.step(s.position, dt, params),
                    (slot, _) => {
                        *slot = Some(OneEuro {
                            x: s.position,
                            dx: Vec3::ZERO,
                        })
                    }
                }
            }
            self.good[i] = Some((s.position, s.orientation));
        }
        if let Some(r) = root {
            self.last_root = Some(r);
        }
        self.last_ts = Some(f.timestamp_ns);
        self.stats.frames_out += 1;
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{synthesize, Motion, SynthOptions};

    fn frames() -> Vec<PoseFrame> {
        synthesize(Motion::Walk, 1.0, 30.0, &SynthOptions::default())
    }

    #[test]
    fn duplicate_and_out_of_order_timestamps_are_dropped_and_counted() {
        let f = frames();
        let mut c = Cleaner::new(CleanConfig::default());
        assert!(c.clean(f[0]).is_some());
        assert!(c.clean(f[2]).is_some());
        assert!(c.clean(f[2]).is_none());
        assert!(c.clean(f[1]).is_none());
        assert_eq!(c.stats.dropped_duplicate_timestamp, 1);
        assert_eq!(c.stats.dropped_out_of_order, 1);
    }

    #[test]
    fn a_nan_joint_is_held_at_its_last_good_position_and_never_spreads() {
        let f = frames();
        let mut c = Cleaner::new(CleanConfig {
            one_euro: None,
            ..CleanConfig::default()
        });
        let a = c.clean(f[0]).unwrap();
        let mut b = f[1];
        b.joints[Joint::ElbowLeft.index()].position.y = f32::NAN;
        b.joints[Joint::ElbowLeft.index()].orientation = Some(Quat::from_xyzw(0.0, 0.0, 0.0, 0.0));
        let out = c.clean(b).unwrap();
        let e = out.joint(Joint::ElbowLeft);
        assert_eq!(e.position, a.joint(Joint::ElbowLeft).position);
        assert!(out.joints.iter().all(|s| s.position.is_finite()));
        assert_eq!(c.stats.non_finite_joints, 1);
        assert_eq!(c.stats.bad_quaternions, 1);
        assert_eq!(c.stats.held_joints, 1);
    }

    #[test]
    fn a_non_unit_quaternion_is_renormalised() {
        let mut f = frames()[0];
        f.joints[1].orientation = Some(Quat::from_xyzw(0.0, 0.0, 0.0, 2.0));
        let mut c = Cleaner::new(CleanConfig::default());
        let out = c.clean(f).unwrap();
        assert_eq!(out.joints[1].orientation, Some(Quat::IDENTITY));
        assert_eq!(c.stats.renormalised_quaternions, 1);
    }

    #[test]
    fn a_frame_with_almost_no_joints_is_dropped() {
        let mut f = frames()[0];
        for s in f.joints.iter_mut().skip(3) {
            s.state = TrackingState::NotTracked;
        }
        let mut c = Cleaner::new(CleanConfig::default());
        assert!(c.clean(f).is_none());
        assert_eq!(c.stats.dropped_too_few_joints, 1);
    }

    #[test]
    fn a_sudden_jump_of_the_whole_body_restarts_the_filter_instead_of_smearing() {
        let f = frames();
        let mut c = Cleaner::new(CleanConfig::default());
        c.clean(f[0]).unwrap();
        let mut b = f[1];
        for s in b.joints.iter_mut() {
            s.position.x += 1.0;
        }
        let out = c.clean(b).unwrap();
        assert_eq!(c.stats.body_jumps, 1);
        // No smoothing across the jump: the frame comes out where it was measured.
        assert_eq!(out.joints[0].position, b.joints[0].position);
    }

    #[test]
    fn a_body_turned_about_its_root_in_one_frame_restarts_the_filter_too() {
        let f = frames();
        let mut c = Cleaner::new(CleanConfig::default());
        c.clean(f[0]).unwrap();
        let mut b = f[1];
        let o = b.joints[Joint::SpineBase.index()].position;
        let q = Quat::from_rotation_y(std::f32::consts::PI);
        for s in b.joints.iter_mut() {
            s.position = o + q * (s.position - o);
        }
        let out = c.clean(b).unwrap();
        assert_eq!(c.stats.body_jumps, 1);
        let hand = Joint::HandLeft.index();
        assert_eq!(out.joints[hand].position, b.joints[hand].position);
        // A walking stream has none.
        let mut c = Cleaner::new(CleanConfig::default());
        for fr in &f {
            c.clean(*fr);
        }
        assert_eq!(c.stats.body_jumps, 0);
    }

    #[test]
    fn the_one_euro_filter_reduces_jitter_on_a_still_pose() {
        let noisy = synthesize(
            Motion::TPose,
            2.0,
            30.0,
            &SynthOptions {
                noise: 0.01,
                dropouts: 0.0,
                seed: 3,
            },
        );
        let clean = synthesize(Motion::TPose, 0.1, 30.0, &SynthOptions::default())[0];
        let mut c = Cleaner::new(CleanConfig::default());
        let (mut e_in, mut e_out) = (0.0, 0.0);
        for (k, f) in noisy.iter().enumerate() {
            let o = c.clean(*f).unwrap();
            if k >= 10 {
                e_in += f.joints[7].position.distance(clean.joints[7].position);
                e_out += o.joints[7].position.distance(clean.joints[7].position);
            }
        }
        assert!(e_out < 0.6 * e_in, "filtered {e_out} vs raw {e_in}");
    }
}
