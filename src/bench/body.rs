//! Pose-driven collision bodies for the benchmarks: a joint trajectory (avatar space) is
//! turned into a Kinect-style stream, cleaned ([`Cleaner`]) and retargeted onto the A-pose
//! rest skeleton ([`Retargeter`]) exactly as the live sim does, and the retargeted joints
//! drive the scene's capsule body. Unlike [`WalkingCapsules`], the torso capsules follow
//! the pelvis frame rigidly, so a body that turns or jumps carries its torso along.

use crate::avatar::lbs::JointPose;
use crate::clean::{CleanConfig, CleanStats, Cleaner};
use crate::cloth::collision::Colliders;
use crate::drive::AvatarDriver;
use crate::geometry::Capsule;
use crate::measurements::{Measurements, RestPose};
use crate::motion::{capsules_from_joints, BodyMotion};
use crate::pose::{PoseFrame, TrackingState};
use crate::skeleton::retarget::{RestSkeleton, RetargetOptions, RetargetStats, Retargeter};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Mat3, Quat, Vec3};

/// Joint positions of one frame, avatar space.
pub type Joints = [Vec3; JOINT_COUNT];

/// Number of torso capsules at the front of [`capsules_from_joints`]' list (hip..chest).
const TORSO_CAPSULES: usize = 5;

/// Orthonormal pelvis frame: Y along the spine, X along the hips (left), Z forward.
fn pelvis_frame(j: &Joints) -> Option<Mat3> {
    let y = (j[Joint::SpineShoulder.index()] - j[Joint::SpineBase.index()]).normalize_or_zero();
    let hips = j[Joint::HipLeft.index()] - j[Joint::HipRight.index()];
    let x = (hips - y * hips.dot(y)).normalize_or_zero();
    if y == Vec3::ZERO || x == Vec3::ZERO {
        return None;
    }
    Some(Mat3::from_cols(x, y, x.cross(y)))
}

/// The capsule body of `j`: limbs, shoulders, neck and head from the joints, the torso
/// capsules (built for the rest pose) moved rigidly with the pelvis frame.
pub fn body_capsules(
    m: &Measurements,
    rest: &Joints,
    j: &Joints,
    legs: bool,
    tmp: &mut Vec<Capsule>,
    out: &mut Vec<Capsule>,
) {
    capsules_from_joints(m, rest, legs, tmp);
    capsules_from_joints(m, j, legs, out);
    let (Some(f0), Some(f1)) = (pelvis_frame(rest), pelvis_frame(j)) else {
        return;
    };
    let r = f1 * f0.transpose();
    let o0 = rest[Joint::SpineBase.index()];
    let o1 = j[Joint::SpineBase.index()];
    for k in 0..TORSO_CAPSULES.min(out.len()) {
        let c = tmp[k];
        out[k] = Capsule {
            a: o1 + r * (c.a - o0),
            b: o1 + r * (c.b - o0),
            ..c
        };
    }
}

/// What the stream pipeline did with a trajectory.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct StreamStats {
    pub clean: CleanStats,
    pub retarget_frames: u64,
    pub degenerate_bones: u64,
    pub bad_orientations: u64,
    /// Frames without a usable pose (dropped by the cleaner or non-finite): body held.
    pub held_frames: u64,
}

/// Runs stream frames through the cleaner and the retargeter (A-pose rest skeleton of
/// `m`); a dropped frame holds the last body.
pub fn clean_and_retarget(m: &Measurements, frames: &[PoseFrame]) -> (Vec<JointPose>, StreamStats) {
    let rest = m.rest_joints(RestPose::A);
    let mut cleaner = Cleaner::new(CleanConfig::default());
    let mut rt = Retargeter::new(RestSkeleton::new(rest), RetargetOptions::default());
    let mut last = JointPose::rest(&rest);
    let mut out = Vec::with_capacity(frames.len());
    let mut held = 0;
    for f in frames {
        match cleaner.clean(*f) {
            Some(c) => {
                let r = rt.retarget(&c);
                if r.world_positions.iter().all(|q| q.is_finite())
                    && r.world_rotations.iter().all(|q| q.is_finite())
                {
                    last = JointPose {
                        world_positions: r.world_positions,
                        world_rotations: r.world_rotations,
                    };
                } else {
                    held += 1;
                }
            }
            None => held += 1,
        }
        out.push(last);
    }
    let rs: RetargetStats = rt.stats;
    let stats = StreamStats {
        clean: cleaner.stats,
        retarget_frames: rs.frames,
        degenerate_bones: rs.degenerate_bones,
        bad_orientations: rs.bad_orientations,
        held_frames: held,
    };
    (out, stats)
}

/// Avatar-space joints → a tracked stream frame (camera space, no orientations).
pub fn to_stream_frame(seq: u64, rate_hz: f32, j: &Joints) -> PoseFrame {
    let cam = j.map(crate::synth::avatar_to_camera);
    PoseFrame::from_positions(
        seq,
        (seq as f64 * 1e9 / rate_hz as f64).round() as u64,
        &cam,
    )
}

/// A body replaying one retargeted pose per frame (sample and hold between frames): the
/// skinned avatar's collision body (mesh + capsules) when it has one, else the capsule
/// body from the joints.
pub struct PoseDriven {
    pub m: Measurements,
    pub rest: Joints,
    pub frames: Vec<JointPose>,
    pub dt: f32,
    pub legs: bool,
    avatar: Option<Box<AvatarDriver>>,
    tmp: Vec<Capsule>,
}

impl PoseDriven {
    /// Capsules from the joints.
    pub fn new(m: Measurements, frames: Vec<JointPose>, dt: f32, legs: bool) -> PoseDriven {
        PoseDriven {
            m,
            rest: m.rest_joints(RestPose::A),
            frames,
            dt,
            legs,
            avatar: None,
            tmp: Vec::new(),
        }
    }

    /// The skinned avatar of `m` (what the built-in scenes collide with).
    pub fn on_avatar(
        m: Measurements,
        frames: Vec<JointPose>,
        dt: f32,
        legs: bool,
    ) -> crate::drive::Result<PoseDriven> {
        let d = AvatarDriver::new(
            &m,
            &crate::drive::parts_for(legs),
            crate::drive::DriverOptions::default(),
        )?;
        let mut p = PoseDriven::new(m, frames, dt, legs);
        p.avatar = Some(Box::new(d));
        Ok(p)
    }

    /// The pose shown at time `t`.
    pub fn pose_at(&self, t: f32) -> JointPose {
        let i = (t / self.dt).round().max(0.0) as usize;
        self.frames
            .get(i.min(self.frames.len().saturating_sub(1)))
            .copied()
            .unwrap_or(JointPose::rest(&self.rest))
    }

    /// The joints shown at time `t`.
    pub fn joints_at(&self, t: f32) -> Joints {
        self.pose_at(t).world_positions
    }
}

impl BodyMotion for PoseDriven {
    fn colliders_at(&mut self, t: f32, out: &mut Colliders) {
        let pose = self.pose_at(t);
        if let Some(d) = &mut self.avatar {
            d.set_pose(&pose);
            d.colliders_into(out);
            return;
        }
        body_capsules(
            &self.m,
            &self.rest,
            &pose.world_positions,
            self.legs,
            &mut self.tmp,
            &mut out.capsules,
        );
        out.mesh = None;
    }
}

/// True when `j` is `root` or below it in the skeleton.
pub fn in_subtree(j: Joint, root: Joint) -> bool {
    let mut c = Some(j);
    while let Some(k) = c {
        if k == root {
            return true;
        }
        c = k.parent();
    }
    false
}

/// Rotates the subtree of `root` about the joint `root` (its position stays).
pub fn rotate_subtree(j: &mut Joints, root: Joint, q: Quat) {
    let o = j[root.index()];
    for k in crate::skeleton::Joint::ALL {
        if k != root && in_subtree(k, root) {
            j[k.index()] = o + q * (j[k.index()] - o);
        }
    }
}

/// Points one arm: the upper arm along `upper`, the forearm (and hand) along `fore`, with
/// the rest bone lengths (unit directions, avatar space).
pub fn aim_arm(j: &mut Joints, rest: &Joints, left: bool, upper: Vec3, fore: Vec3) {
    let (sh, el, wr) = if left {
        (Joint::ShoulderLeft, Joint::ElbowLeft, Joint::WristLeft)
    } else {
        (Joint::ShoulderRight, Joint::ElbowRight, Joint::WristRight)
    };
    let d_up = rest[el.index()] - rest[sh.index()];
    let q_up = Quat::from_rotation_arc(
        d_up.normalize(),
        upper.try_normalize().unwrap_or(d_up.normalize()),
    );
    let cur_up = j[el.index()] - j[sh.index()];
    let q0 = Quat::from_rotation_arc(cur_up.normalize(), (q_up * d_up).normalize());
    rotate_subtree(j, sh, q0);
    let cur_fore = j[wr.index()] - j[el.index()];
    let q1 = Quat::from_rotation_arc(
        cur_fore.normalize(),
        fore.try_normalize().unwrap_or(cur_fore.normalize()),
    );
    rotate_subtree(j, el, q1);
}

/// Marks joints as not tracked (position zero, as the Kinect reports them).
pub fn drop_tracking(f: &mut PoseFrame) {
    for s in &mut f.joints {
        s.state = TrackingState::NotTracked;
        s.position = Vec3::ZERO;
        s.orientation = None;
    }
}
