//! Stage 4, restore T (paper §3 stage 5): from the tr-body back to the target body over a
//! number of steps. De-slenderize first (thickness back to 1 while the pose holds), then
//! every joint's local rotation by SLERP of the stored quaternions, every bone length
//! scale linearly back to 1 and the root linearly to T's, all at the same pace.

use super::align::{Alignment, KinectPose};
use crate::skeleton::JOINT_COUNT;

/// The body at one step: pose, bone length scales, thickness (all bones).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    pub pose: KinectPose,
    pub length: [f32; JOINT_COUNT],
    pub thickness: f32,
}

/// The restore schedule: `deslenderize_steps` steps of thickness, then `pose_steps` of
/// pose and lengths. Step 0 is the tr-body, the last step is T.
#[derive(Clone, Copy, Debug)]
pub struct RestoreSchedule {
    pub from: Alignment,
    pub thickness: f32,
    pub to: KinectPose,
    pub deslenderize_steps: usize,
    pub pose_steps: usize,
}

impl RestoreSchedule {
    pub fn new(from: Alignment, thickness: f32, to: KinectPose, pose_steps: usize) -> Self {
        // De-slenderizing moves the skin by at most 10% of a radius: a few steps suffice.
        let deslenderize_steps = if thickness < 1.0 {
            (pose_steps / 4).max(1)
        } else {
            0
        };
        RestoreSchedule {
            from,
            thickness,
            to,
            deslenderize_steps,
            pose_steps: pose_steps.max(1),
        }
    }

    /// Number of steps after the start (the body at `state(len())` is T).
    pub fn len(&self) -> usize {
        self.deslenderize_steps + self.pose_steps
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The body at step `k` (0..=len()).
    pub fn state(&self, k: usize) -> BodyState {
        let d = self.deslenderize_steps;
        if k <= d && d > 0 {
            let s = k as f32 / d as f32;
            return BodyState {
                pose: self.from.pose,
                length: self.from.length,
                thickness: self.thickness + (1.0 - self.thickness) * s,
            };
        }
        let s = ((k - d) as f32 / self.pose_steps as f32).clamp(0.0, 1.0);
        let mut local = self.from.pose.local;
        for (q, to) in local.iter_mut().zip(&self.to.local) {
            *q = q.slerp(*to, s).normalize();
        }
        let mut length = self.from.length;
        for c in &mut length {
            *c += (1.0 - *c) * s;
        }
        BodyState {
            pose: KinectPose {
                local,
                root: self.from.pose.root.lerp(self.to.root, s),
            },
            length,
            thickness: 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Joint;
    use glam::{Quat, Vec3};

    fn alignment() -> Alignment {
        let mut pose = KinectPose {
            local: [Quat::IDENTITY; JOINT_COUNT],
            root: Vec3::new(0.0, 1.0, 0.0),
        };
        pose.local[Joint::ElbowLeft.index()] = Quat::from_rotation_z(1.0);
        Alignment {
            pose,
            length: [1.2; JOINT_COUNT],
            joint_rms: 0.0,
        }
    }

    #[test]
    fn the_schedule_deslenderizes_first_then_slerps_to_the_target() {
        let to = KinectPose {
            local: [Quat::IDENTITY; JOINT_COUNT],
            root: Vec3::new(0.0, 0.9, 0.0),
        };
        let s = RestoreSchedule::new(alignment(), 0.9, to, 8);
        assert_eq!(s.len(), 10);
        let a = s.state(0);
        assert_eq!((a.thickness, a.length[0]), (0.9, 1.2));
        let b = s.state(2);
        assert_eq!((b.thickness, b.length[0], b.pose.root.y), (1.0, 1.2, 1.0));
        let mid = s.state(6);
        let e = mid.pose.local[Joint::ElbowLeft.index()];
        assert!((e.angle_between(Quat::IDENTITY) - 0.5).abs() < 1e-4);
        assert!((mid.length[3] - 1.1).abs() < 1e-6);
        let end = s.state(10);
        assert!(end
            .pose
            .local
            .iter()
            .all(|q| q.angle_between(Quat::IDENTITY) < 1e-4));
        assert_eq!((end.length[0], end.pose.root), (1.0, to.root));
    }
}
