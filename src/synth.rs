//! Synthetic motions, so the project needs no external data.
//!
//! The skeleton is the default avatar's: `Measurements::preset(Standard).rest_joints(T)`,
//! so bone lengths match the default avatar exactly. Motions are written as per-joint
//! local rotations in the avatar's space (Y up, facing +Z, left at +X), forward kinematics
//! with the joint-frame convention (joint j's rotation carries its outgoing bones), then
//! the body is placed in Kinect camera space: turned 180° about Y (facing the camera) and
//! moved to [`CAMERA_OFFSET`] (2.5 m in front of the sensor, floor 1 m below it).
//!
//! Orientations follow Kinect's convention (`pose` module docs): joint j carries the
//! orientation of the bone ending at it, `G[parent(j)] · B_j` turned into camera space,
//! where `G` is the posed joint rotation and `B_j` the shortest-arc rotation carrying +Y
//! onto the rest bone direction. Leaf joints carry none (as Kinect). The root carries
//! `G[root] · B` with B taken on the spine. Deterministic for a seed (SplitMix64).

use crate::measurements::{Measurements, Preset, RestPose};
use crate::pose::{JointSample, PoseFrame, TrackingState};
use crate::skeleton::joints::topological_order;
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Quat, Vec3};
use std::f32::consts::{PI, TAU};

/// Where the avatar-space origin (between the feet) lands in camera space.
pub const CAMERA_OFFSET: Vec3 = Vec3::new(0.0, -1.0, 2.5);

/// A built-in motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Motion {
    /// Walking in place (a treadmill gait, 0.9 strides/s) with opposite arm swing.
    Walk,
    /// Arms swinging forward and back with forearm twist (pronation), 0.5 Hz.
    ArmSwing,
    /// Turning the whole body 90° left and right about the vertical, 0.25 Hz.
    Turn,
    /// From a T-pose to arms crossed in front of the chest and back, 0.25 Hz.
    CrossArms,
    /// Squatting down and up, 0.4 Hz, arms held forward.
    Squat,
    /// Standing still in the T-pose (the rest pose of the default avatar).
    TPose,
}

impl Motion {
    pub const ALL: [Motion; 6] = [
        Motion::Walk,
        Motion::ArmSwing,
        Motion::Turn,
        Motion::CrossArms,
        Motion::Squat,
        Motion::TPose,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Motion::Walk => "walk",
            Motion::ArmSwing => "arm-swing",
            Motion::Turn => "turn",
            Motion::CrossArms => "cross-arms",
            Motion::Squat => "squat",
            Motion::TPose => "t-pose",
        }
    }
}

impl std::str::FromStr for Motion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Motion::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Motion::ALL.iter().map(|m| m.name()).collect();
                format!("unknown motion `{s}` (known: {})", names.join(", "))
            })
    }
}

impl std::fmt::Display for Motion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Sensor imperfections added to the clean motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SynthOptions {
    /// Standard deviation of Gaussian position noise, metres (orientations get
    /// `noise / 0.1 m` radians of rotation noise).
    pub noise: f32,
    /// Per joint and frame: probability of "not tracked" (position zero, as Kinect reports)
    /// and, separately, of "inferred" (position off by ~3 cm).
    pub dropouts: f32,
    pub seed: u64,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            noise: 0.0,
            dropouts: 0.0,
            seed: 1,
        }
    }
}

/// Small deterministic PRNG (SplitMix64).
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f32 {
        let u1 = self.uniform().max(1e-7);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
    }
    pub fn normal3(&mut self) -> Vec3 {
        Vec3::new(self.normal(), self.normal(), self.normal())
    }
}

/// The rest skeleton the motions drive (default avatar, T-pose, avatar space).
pub fn rest_skeleton() -> [Vec3; JOINT_COUNT] {
    Measurements::preset(Preset::Standard).rest_joints(RestPose::T)
}

/// Avatar space → Kinect camera space (a 180° turn about Y, then [`CAMERA_OFFSET`]).
pub fn avatar_to_camera(p: Vec3) -> Vec3 {
    Vec3::new(-p.x, p.y, -p.z) + CAMERA_OFFSET
}

fn rx(a: f32) -> Quat {
    Quat::from_rotation_x(a)
}
fn ry(a: f32) -> Quat {
    Quat::from_rotation_y(a)
}
fn rz(a: f32) -> Quat {
    Quat::from_rotation_z(a)
}

/// Local joint rotations (avatar space, parent frame) and root offset at time `t`.
fn pose_at(motion: Motion, t: f32) -> ([Quat; JOINT_COUNT], Vec3) {
    use Joint::*;
    let mut l = [Quat::IDENTITY; JOINT_COUNT];
    let mut root = Vec3::ZERO;
    let mut set = |j: Joint, q: Quat| l[j.index()] = q;
    // Arms lowered from the T-pose to hang near the body.
    let lower = 1.3;
    match motion {
        Motion::TPose => {}
        Motion::Walk => {
            let ph = TAU * 0.9 * t;
            let s = ph.sin();
            set(HipLeft, rx(-0.45 * s));
            set(HipRight, rx(0.45 * s));
            set(KneeLeft, rx(0.7 * (ph + 0.6).sin().max(0.0)));
            set(KneeRight, rx(0.7 * (-(ph + 0.6).sin()).max(0.0)));
            set(ShoulderLeft, rx(0.35 * s) * rz(-lower));
            set(ShoulderRight, rx(-0.35 * s) * rz(lower));
            set(ElbowLeft, ry(-0.3));
            set(ElbowRight, ry(0.3));
            set(SpineBase, ry(0.08 * s));
            set(SpineMid, ry(-0.1 * s));
            root.y = 0.02 * (2.0 * ph).cos();
        }
        Motion::ArmSwing => {
            let s = (TAU * 0.5 * t).sin();
            set(ShoulderLeft, rx(-0.8 * s) * rz(-lower));
            set(ShoulderRight, rx(0.8 * s) * rz(lower));
            // Bend the elbow forward, and twist the forearm about its own axis.
            set(ElbowLeft, ry(-0.4 - 0.3 * s) * rx(0.6 * s));
            set(ElbowRight, ry(0.4 - 0.3 * s) * rx(0.6 * s));
        }
        Motion::Turn => {
            set(SpineBase, ry(0.5 * PI * (TAU * 0.25 * t).sin()));
            set(ShoulderLeft, rz(-lower));
            set(ShoulderRight, rz(lower));
        }
        Motion::CrossArms => {
            let b = 0.5 - 0.5 * (TAU * 0.25 * t).cos();
            set(ShoulderLeft, ry(-1.3 * b) * rz(-0.25 * b));
            set(ShoulderRight, ry(1.3 * b) * rz(0.25 * b));
            set(ElbowLeft, ry(-1.5 * b));
            set(ElbowRight, ry(1.5 * b));
        }
        Motion::Squat => {
            let b = 0.5 - 0.5 * (TAU * 0.4 * t).cos();
            set(HipLeft, rx(-1.1 * b));
            set(HipRight, rx(-1.1 * b));
            set(KneeLeft, rx(2.0 * b));
            set(KneeRight, rx(2.0 * b));
            set(AnkleLeft, rx(-0.9 * b));
            set(AnkleRight, rx(-0.9 * b));
            set(SpineBase, rx(0.35 * b));
            set(ShoulderLeft, ry(-1.5) * rz(-0.1));
            set(ShoulderRight, ry(1.5) * rz(0.1));
        }
    }
    (l, root)
}

/// Posed world rotations (joint-frame convention) and positions, avatar space; feet kept
/// on the floor (the lowest foot/ankle stays at its rest height).
pub fn pose_avatar(motion: Motion, t: f32) -> ([Quat; JOINT_COUNT], [Vec3; JOINT_COUNT]) {
    let rest = rest_skeleton();
    let (local, root) = pose_at(motion, t);
    let mut g = [Quat::IDENTITY; JOINT_COUNT];
    let mut p = rest;
    for j in topological_order() {
        let i = j.index();
        match j.parent() {
            None => {
                g[i] = local[i];
                p[i] = rest[i] + root;
            }
            Some(pj) => {
                let pi = pj.index();
                g[i] = (g[pi] * local[i]).normalize();
                p[i] = p[pi] + g[pi] * (rest[i] - rest[pi]);
            }
        }
    }
    let low = |s: &[Vec3; JOINT_COUNT]| {
        [
            Joint::FootLeft,
            Joint::FootRight,
            Joint::AnkleLeft,
            Joint::AnkleRight,
        ]
        .iter()
        .map(|j| s[j.index()].y)
        .fold(f32::INFINITY, f32::min)
    };
    let dy = low(&rest) - low(&p);
    if motion != Motion::TPose {
        for q in &mut p {
            q.y += dy;
        }
    }
    (g, p)
}

/// Shortest-arc rotation carrying +Y onto the rest bone ending at `j` (the bind frame).
pub fn bind_frame(rest: &[Vec3; JOINT_COUNT], j: Joint) -> Quat {
    let d = match j.parent() {
        Some(p) => rest[j.index()] - rest[p.index()],
        None => rest[Joint::SpineMid.index()] - rest[j.index()],
    };
    crate::skeleton::retarget::arc(Vec3::Y, d.normalize())
}

/// Synthesises `seconds · rate_hz` frames (rounded) of `motion`.
pub fn synthesize(
    motion: Motion,
    seconds: f32,
    rate_hz: f32,
    opt: &SynthOptions,
) -> Vec<PoseFrame> {
    let n = if seconds.is_finite() && rate_hz.is_finite() && seconds > 0.0 && rate_hz > 0.0 {
        (seconds * rate_hz).round() as usize
    } else {
        0
    };
    let rest = rest_skeleton();
    let binds: [Quat; JOINT_COUNT] = Joint::ALL.map(|j| bind_frame(&rest, j));
    let turn = ry(PI);
    let mut rng = Rng::new(opt.seed);
    let noise = opt.noise.max(0.0);
    let drop = opt.dropouts.clamp(0.0, 1.0);
    (0..n)
        .map(|i| {
            let t = i as f32 / rate_hz;
            let (g, p) = pose_avatar(motion, t);
            let mut f = PoseFrame {
                seq: i as u64,
                timestamp_ns: (i as f64 * 1e9 / rate_hz as f64).round() as u64,
                body_id: 1,
                ..PoseFrame::default()
            };
            for j in Joint::ALL {
                let k = j.index();
                let orient = (!j.is_leaf()).then(|| {
                    let gp = j.parent().map(|pj| g[pj.index()]).unwrap_or(g[k]);
                    let mut q = turn * gp * binds[k];
                    if noise > 0.0 {
                        let v = rng.normal3() * (noise / 0.1);
                        q = Quat::from_scaled_axis(v) * q;
                    }
                    q.normalize()
                });
                let mut pos = avatar_to_camera(p[k]);
                if noise > 0.0 {
                    pos += rng.normal3() * noise;
                }
                let mut state = TrackingState::Tracked;
                if drop > 0.0 {
                    if rng.uniform() < drop {
                        state = TrackingState::NotTracked;
                        pos = Vec3::ZERO;
                    } else if rng.uniform() < drop {
                        state = TrackingState::Inferred;
                        pos += rng.normal3() * 0.03;
                    }
                }
                f.joints[k] = JointSample {
                    position: pos,
                    orientation: if state == TrackingState::NotTracked {
                        None
                    } else {
                        orient
                    },
                    state,
                };
            }
            f
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthesis_is_deterministic_for_a_seed_and_differs_across_seeds() {
        let o = SynthOptions {
            noise: 0.01,
            dropouts: 0.05,
            seed: 7,
        };
        let a = synthesize(Motion::Walk, 0.5, 30.0, &o);
        let b = synthesize(Motion::Walk, 0.5, 30.0, &o);
        assert_eq!(a, b);
        let c = synthesize(Motion::Walk, 0.5, 30.0, &SynthOptions { seed: 8, ..o });
        assert_ne!(a, c);
    }

    #[test]
    fn every_motion_keeps_the_default_avatars_bone_lengths() {
        let rest = rest_skeleton();
        for m in Motion::ALL {
            for f in synthesize(m, 1.0, 10.0, &SynthOptions::default()) {
                for j in Joint::ALL {
                    let Some(p) = j.parent() else { continue };
                    let l0 = rest[j.index()].distance(rest[p.index()]);
                    let l = f.joint(j).position.distance(f.joint(p).position);
                    assert!((l - l0).abs() < 1e-4, "{m} {j:?}: {l} vs {l0}");
                }
            }
        }
    }

    #[test]
    fn orientations_point_their_y_axis_along_the_bone_ending_at_the_joint() {
        for f in synthesize(Motion::ArmSwing, 1.0, 10.0, &SynthOptions::default()) {
            let w = f.joint(Joint::WristLeft);
            let e = f.joint(Joint::ElbowLeft);
            let d = (w.position - e.position).normalize();
            let y = w.orientation.unwrap() * Vec3::Y;
            assert!(y.distance(d) < 1e-4);
            assert!(f.joint(Joint::Head).orientation.is_none());
        }
    }

    #[test]
    fn the_t_pose_faces_the_camera_with_its_left_at_minus_x() {
        let f = &synthesize(Motion::TPose, 0.1, 30.0, &SynthOptions::default())[0];
        assert!(f.joint(Joint::HandLeft).position.x < -0.5);
        assert!((f.joint(Joint::SpineBase).position.z - 2.5).abs() < 0.05);
        // The feet point at the camera.
        assert!(f.joint(Joint::FootLeft).position.z < f.joint(Joint::AnkleLeft).position.z);
    }
}
