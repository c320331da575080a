//! Stage 1, align (paper §4.2-4.4): T's skeleton onto R's. Per joint a rotation (swing
//! from the bone directions, Alg. 1, plus the twist of R's joint frames, Alg. 2) and per
//! bone a length scale c = |R bone| / |T bone|; T's mesh skinned with those by scaled LBS
//! is the tr-body: T's shape with R's pose and bone lengths, which the garment fits.
//!
//! Poses are kept as [`KinectPose`]: parent-relative (local) rotations of the 25 Kinect
//! joints plus the root position, so that the restore stage can SLERP them joint by joint.

use crate::avatar::lbs::JointPose;
use crate::pose::PoseFrame;
use crate::skeleton::joints::topological_order;
use crate::skeleton::retarget::{RestSkeleton, RetargetOptions, Retargeter, STREAM_TO_AVATAR};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Quat, Vec3};

/// A pose of the Kinect skeleton: local rotations (joint-frame convention of
/// `avatar::lbs::JointPose`, `local[j] = world[parent]⁻¹ · world[j]`) and the root
/// (SpineBase) position, avatar space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KinectPose {
    pub local: [Quat; JOINT_COUNT],
    pub root: Vec3,
}

impl KinectPose {
    /// The rest pose of a skeleton.
    pub fn rest(rest: &[Vec3; JOINT_COUNT]) -> KinectPose {
        KinectPose {
            local: [Quat::IDENTITY; JOINT_COUNT],
            root: rest[Joint::SpineBase.index()],
        }
    }

    /// From world rotations (as `skeleton::retarget` gives them).
    pub fn from_world(world: &[Quat; JOINT_COUNT], root: Vec3) -> KinectPose {
        let mut local = [Quat::IDENTITY; JOINT_COUNT];
        for j in Joint::ALL {
            local[j.index()] = match j.parent() {
                Some(p) => (world[p.index()].conjugate() * world[j.index()]).normalize(),
                None => world[j.index()],
            };
        }
        KinectPose { local, root }
    }

    /// World rotations by composing the local ones parents first.
    pub fn world_rotations(&self) -> [Quat; JOINT_COUNT] {
        let mut w = [Quat::IDENTITY; JOINT_COUNT];
        for j in topological_order() {
            let i = j.index();
            w[i] = match j.parent() {
                Some(p) => (w[p.index()] * self.local[i]).normalize(),
                None => self.local[i],
            };
        }
        w
    }

    /// Joint positions by forward kinematics on `rest`, each bone's length scaled by
    /// `length[parent]` (the scale of the bone from the parent toward its first child;
    /// offsets to other children keep their length, as scaled LBS does with thickness 1).
    pub fn joint_positions(
        &self,
        rest: &[Vec3; JOINT_COUNT],
        length: &[f32; JOINT_COUNT],
    ) -> [Vec3; JOINT_COUNT] {
        let w = self.world_rotations();
        let mut p = *rest;
        for j in topological_order() {
            let i = j.index();
            p[i] = match j.parent() {
                None => self.root,
                Some(pa) => {
                    let k = pa.index();
                    let d = rest[i] - rest[k];
                    let axis = axis_of(rest, pa);
                    let along = axis * d.dot(axis);
                    p[k] + w[k] * (along * length[k] + (d - along))
                }
            };
        }
        p
    }

    /// The pose as the skinner takes it (positions unscaled).
    pub fn joint_pose(&self, rest: &[Vec3; JOINT_COUNT]) -> JointPose {
        JointPose {
            world_positions: self.joint_positions(rest, &[1.0; JOINT_COUNT]),
            world_rotations: self.world_rotations(),
        }
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.root.is_finite() && self.local.iter().all(|q| q.is_finite())
    }
}

/// Unit axis of joint `j`'s bone: toward its first child (the parametric rig's tail).
pub fn axis_of(rest: &[Vec3; JOINT_COUNT], j: Joint) -> Vec3 {
    match j.children().next() {
        Some(c) => (rest[c.index()] - rest[j.index()]).normalize_or(Vec3::Y),
        None => match j.parent() {
            Some(p) => (rest[j.index()] - rest[p.index()]).normalize_or(Vec3::Y),
            None => Vec3::Y,
        },
    }
}

/// The alignment of T onto R: the tr-body's pose and per-joint bone length scales.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    pub pose: KinectPose,
    /// Length scale of each joint's bone (toward its first child); 1 for leaves.
    pub length: [f32; JOINT_COUNT],
    /// RMS distance (m) of the tr-body's joints to R's posed joints (thickness 1).
    pub joint_rms: f32,
}

/// Shortest-arc rotation carrying +Y onto the rest bone ending at `j` (the bind frame of
/// the `pose` convention, as `synth::bind_frame`).
fn bind(rest: &[Vec3; JOINT_COUNT], j: Joint) -> Quat {
    crate::synth::bind_frame(rest, j)
}

/// Aligns the target skeleton (rest joints `t_rest`) onto the reference skeleton
/// (`r_rest` posed by `r_pose`): swing from R's posed joint positions and twist from R's
/// joint frames (given to the retargeter as sensor orientations in the `pose`
/// convention, uncalibrated), then length scales from the rest bone lengths.
pub fn align(
    t_rest: &[Vec3; JOINT_COUNT],
    r_rest: &[Vec3; JOINT_COUNT],
    r_pose: &KinectPose,
) -> Alignment {
    align_with(t_rest, r_rest, r_pose, true)
}

/// [`align`], with twist compensation (Alg. 2) on or off: off, the tr-skel takes only the
/// swing of R's bones, so a forearm turned about itself in R is not turned in the tr-skel
/// (the paper's Fig. 4 without it).
pub fn align_with(
    t_rest: &[Vec3; JOINT_COUNT],
    r_rest: &[Vec3; JOINT_COUNT],
    r_pose: &KinectPose,
    twist: bool,
) -> Alignment {
    let r_joints = r_pose.joint_positions(r_rest, &[1.0; JOINT_COUNT]);
    let r_world = r_pose.world_rotations();
    let mut frame =
        PoseFrame::from_positions(0, 0, &r_joints.map(|p| STREAM_TO_AVATAR.conjugate() * p));
    for j in Joint::ALL {
        if let (Some(p), false) = (j.parent(), j.is_leaf()) {
            let o = r_world[p.index()] * bind(r_rest, j);
            frame.joints[j.index()].orientation =
                Some((STREAM_TO_AVATAR.conjugate() * o).normalize());
        }
    }
    let mut rt = Retargeter::new(
        RestSkeleton::new(*t_rest),
        RetargetOptions {
            twist,
            calibrate_twist: false,
            translate_root: false,
        },
    );
    let out = rt.retarget(&frame);
    let root = r_joints[Joint::SpineBase.index()];
    let pose = KinectPose::from_world(&out.world_rotations, root);
    let mut length = [1.0f32; JOINT_COUNT];
    for j in Joint::ALL {
        if let Some(c) = j.children().next() {
            let lr = r_rest[c.index()].distance(r_rest[j.index()]);
            let lt = t_rest[c.index()].distance(t_rest[j.index()]);
            if lr.is_finite() && lt > 1e-4 {
                length[j.index()] = lr / lt;
            }
        }
    }
    let got = pose.joint_positions(t_rest, &length);
    let rms = (got
        .iter()
        .zip(&r_joints)
        .map(|(a, b)| a.distance_squared(*b))
        .sum::<f32>()
        / JOINT_COUNT as f32)
        .sqrt();
    Alignment {
        pose,
        length,
        joint_rms: rms,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurements::{Measurements, Preset, RestPose};

    #[test]
    fn aligning_a_skeleton_onto_itself_is_the_identity() {
        let r = Measurements::preset(Preset::Standard).rest_joints(RestPose::A);
        let a = align(&r, &r, &KinectPose::rest(&r));
        for q in a.pose.local {
            assert!(q.angle_between(Quat::IDENTITY) < 1e-3, "{q:?}");
        }
        assert!(a.length.iter().all(|&c| (c - 1.0).abs() < 1e-5));
        assert!(a.joint_rms < 1e-4);
    }

    #[test]
    fn a_child_aligned_onto_an_adult_takes_the_adults_bone_lengths_and_twist() {
        let t = Measurements::preset(Preset::Child).rest_joints(RestPose::A);
        let r = Measurements::preset(Preset::Standard).rest_joints(RestPose::A);
        // R with its left forearm twisted 40° about the bone and the upper arm raised.
        let mut rp = KinectPose::rest(&r);
        let fore = axis_of(&r, Joint::ElbowLeft);
        rp.local[Joint::ElbowLeft.index()] = Quat::from_axis_angle(fore, 0.7);
        rp.local[Joint::ShoulderLeft.index()] = Quat::from_rotation_z(0.5);
        let a = align(&t, &r, &rp);
        let e = Joint::ElbowLeft.index();
        let c = Joint::WristLeft.index();
        let want = r[c].distance(r[e]) / t[c].distance(t[e]);
        assert!((a.length[e] - want).abs() < 1e-5 && want > 1.2, "{want}");
        // The twist about the forearm survives the alignment.
        let w_t = a.pose.world_rotations()[e];
        let w_r = rp.world_rotations()[e];
        let tw = crate::skeleton::swing_twist::twist_angle(w_r.conjugate() * w_t, fore);
        assert!(tw.abs() < 0.05, "twist off by {tw}");
        // Single-child bones end where R's do (the rest differ only by thickness offsets).
        let got = a.pose.joint_positions(&t, &a.length);
        let want_r = rp.joint_positions(&r, &[1.0; JOINT_COUNT]);
        let hand = Joint::HandLeft.index();
        assert!(
            (got[hand] - got[e])
                .normalize()
                .dot((want_r[hand] - want_r[e]).normalize())
                > 0.999
        );
    }
}
