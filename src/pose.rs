//! Pose frames: one Kinect v2 skeleton sample (25 joints) as every stream in tryon carries it.
//!
//! Coordinate convention (Kinect v2 camera space): metres, right-handed, origin at the
//! sensor, +Y up, +Z from the sensor towards the scene. A person facing the camera looks
//! along -Z and has their left at -X (Kinect's "sensor's right"). The avatar's space
//! (`measurements`) is the same person seen from behind: facing +Z, left at +X; the
//! retargeter maps one onto the other by a 180° turn about Y.
//!
//! Orientation convention (Kinect's): `orientation` of joint j is the absolute (camera
//! space) orientation of the bone that ENDS at j (parent(j) → j); its local +Y axis points
//! along that bone. The two perpendicular axes are source-specific, so twist is measured
//! relative to the first oriented frame (see `skeleton::retarget`). Leaf joints
//! (Head, feet, hand tips, thumbs) have no orientation in Kinect files.
//! Quaternions are glam's `Quat`; every file boundary states its component order
//! (MCAP JSON and Kinect files: x y z w).

use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// How a sensor vouches for a joint (Kinect v2's `TrackingState`, same numeric values).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackingState {
    /// Not seen; position meaningless (Kinect reports zeros).
    #[default]
    NotTracked = 0,
    /// Guessed by the sensor from neighbouring joints.
    Inferred = 1,
    /// Seen.
    Tracked = 2,
}

impl TrackingState {
    /// From Kinect's numeric state (0, 1, 2); anything else is `None`.
    pub fn from_kinect(v: i64) -> Option<TrackingState> {
        match v {
            0 => Some(TrackingState::NotTracked),
            1 => Some(TrackingState::Inferred),
            2 => Some(TrackingState::Tracked),
            _ => None,
        }
    }
}

/// One joint of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointSample {
    /// Camera space, metres (module docs).
    pub position: Vec3,
    /// Absolute orientation of the bone ending at this joint, when the source has one.
    pub orientation: Option<Quat>,
    pub state: TrackingState,
}

/// Joints a usable frame has present (the cleaner's default `min_joints`).
pub const MIN_PRESENT_JOINTS: usize = 8;
/// The smallest extent (m, along one axis) of a usable frame's joints: a child is ~1 m tall.
pub const MIN_BODY_EXTENT: f32 = 0.1;

/// One skeleton sample of one tracked body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseFrame {
    /// Sequence number given by the producer (consecutive for a gap-free stream).
    pub seq: u64,
    /// Capture time, nanoseconds (source clock; recordings start near 0).
    pub timestamp_ns: u64,
    /// Sensor's body tracking id.
    pub body_id: u64,
    /// Kinect v2 joint order (`skeleton::Joint`).
    pub joints: [JointSample; JOINT_COUNT],
}

impl Default for PoseFrame {
    fn default() -> Self {
        PoseFrame {
            seq: 0,
            timestamp_ns: 0,
            body_id: 0,
            joints: [JointSample::default(); JOINT_COUNT],
        }
    }
}

impl PoseFrame {
    /// Joint sample by name.
    pub fn joint(&self, j: Joint) -> &JointSample {
        &self.joints[j.index()]
    }

    /// Positions only.
    pub fn positions(&self) -> [Vec3; JOINT_COUNT] {
        self.joints.map(|s| s.position)
    }

    /// Whether any joint carries an orientation.
    pub fn has_orientations(&self) -> bool {
        self.joints.iter().any(|s| s.orientation.is_some())
    }

    /// Why this frame cannot drive a body, or `None` when it can: fewer than
    /// [`MIN_PRESENT_JOINTS`] joints present (tracked or inferred, with a finite position),
    /// or the present joints within [`MIN_BODY_EXTENT`] of each other (an all-zero frame).
    /// Importers and the fit refuse a source whose frames are all unusable, rather than
    /// fitting or driving the rest pose in silence.
    pub fn unusable(&self) -> Option<String> {
        let present: Vec<Vec3> = self
            .joints
            .iter()
            .filter(|s| s.state != TrackingState::NotTracked && s.position.is_finite())
            .map(|s| s.position)
            .collect();
        if present.len() < MIN_PRESENT_JOINTS {
            return Some(format!(
                "{} of {JOINT_COUNT} joints present with a finite position (at least {MIN_PRESENT_JOINTS})",
                present.len()
            ));
        }
        let lo = present.iter().fold(Vec3::INFINITY, |a, p| a.min(*p));
        let hi = present.iter().fold(Vec3::NEG_INFINITY, |a, p| a.max(*p));
        let extent = (hi - lo).max_element();
        (extent < MIN_BODY_EXTENT).then(|| {
            format!("its joints lie within {extent:.3} m of each other (a body spans at least {MIN_BODY_EXTENT} m)")
        })
    }

    /// Frame from positions, every joint tracked, no orientations.
    pub fn from_positions(
        seq: u64,
        timestamp_ns: u64,
        positions: &[Vec3; JOINT_COUNT],
    ) -> PoseFrame {
        let mut f = PoseFrame {
            seq,
            timestamp_ns,
            ..PoseFrame::default()
        };
        for (s, p) in f.joints.iter_mut().zip(positions) {
            s.position = *p;
            s.state = TrackingState::Tracked;
        }
        f
    }
}

/// Azure Kinect body-tracking joints (K4ABT_JOINT_*, index order) mapped onto Kinect v2.
/// `None` = dropped (no Kinect v2 counterpart). Azure's camera space is X right, Y down,
/// Z forward, millimetres; [`from_azure_kinect`] converts to Kinect v2 camera space.
pub const AZURE_KINECT_TO_V2: [(&str, Option<Joint>); 32] = [
    ("PELVIS", Some(Joint::SpineBase)),
    ("SPINE_NAVEL", Some(Joint::SpineMid)),
    ("SPINE_CHEST", Some(Joint::SpineShoulder)),
    ("NECK", Some(Joint::Neck)),
    ("CLAVICLE_LEFT", None),
    ("SHOULDER_LEFT", Some(Joint::ShoulderLeft)),
    ("ELBOW_LEFT", Some(Joint::ElbowLeft)),
    ("WRIST_LEFT", Some(Joint::WristLeft)),
    ("HAND_LEFT", Some(Joint::HandLeft)),
    ("HANDTIP_LEFT", Some(Joint::HandTipLeft)),
    ("THUMB_LEFT", Some(Joint::ThumbLeft)),
    ("CLAVICLE_RIGHT", None),
    ("SHOULDER_RIGHT", Some(Joint::ShoulderRight)),
    ("ELBOW_RIGHT", Some(Joint::ElbowRight)),
    ("WRIST_RIGHT", Some(Joint::WristRight)),
    ("HAND_RIGHT", Some(Joint::HandRight)),
    ("HANDTIP_RIGHT", Some(Joint::HandTipRight)),
    ("THUMB_RIGHT", Some(Joint::ThumbRight)),
    ("HIP_LEFT", Some(Joint::HipLeft)),
    ("KNEE_LEFT", Some(Joint::KneeLeft)),
    ("ANKLE_LEFT", Some(Joint::AnkleLeft)),
    ("FOOT_LEFT", Some(Joint::FootLeft)),
    ("HIP_RIGHT", Some(Joint::HipRight)),
    ("KNEE_RIGHT", Some(Joint::KneeRight)),
    ("ANKLE_RIGHT", Some(Joint::AnkleRight)),
    ("FOOT_RIGHT", Some(Joint::FootRight)),
    ("HEAD", Some(Joint::Head)),
    ("NOSE", None),
    ("EYE_LEFT", None),
    ("EAR_LEFT", None),
    ("EYE_RIGHT", None),
    ("EAR_RIGHT", None),
];

/// Converts 32 Azure Kinect joints (positions in mm, Azure camera space, orientation x y z w,
/// confidence 0 none / 1 low / 2 medium / 3 high) to Kinect v2 joints: metres, X and Y
/// negated (a 180° turn about Z, so orientations turn with it). Confidence 1 → inferred,
/// 2..3 → tracked. Orientation axes keep Azure's per-joint conventions (constant offsets
/// that twist calibration absorbs).
pub fn from_azure_kinect(
    positions_mm: &[Vec3; 32],
    orientations: &[Quat; 32],
    confidence: &[u8; 32],
) -> [JointSample; JOINT_COUNT] {
    let turn = Quat::from_rotation_z(std::f32::consts::PI);
    let mut out = [JointSample::default(); JOINT_COUNT];
    for (i, (_, j)) in AZURE_KINECT_TO_V2.iter().enumerate() {
        let Some(j) = j else { continue };
        let p = positions_mm[i] * 0.001;
        out[j.index()] = JointSample {
            position: Vec3::new(-p.x, -p.y, p.z),
            orientation: Some((turn * orientations[i]).normalize()),
            state: match confidence[i] {
                0 => TrackingState::NotTracked,
                1 => TrackingState::Inferred,
                _ => TrackingState::Tracked,
            },
        };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_azure_table_maps_every_kinect_v2_joint_exactly_once() {
        for j in Joint::ALL {
            let n = AZURE_KINECT_TO_V2
                .iter()
                .filter(|(_, m)| *m == Some(j))
                .count();
            assert_eq!(n, 1, "{j:?}");
        }
    }

    #[test]
    fn azure_millimetres_with_y_down_become_metres_with_y_up() {
        let mut p = [Vec3::ZERO; 32];
        p[26] = Vec3::new(100.0, -500.0, 2000.0); // head, above the camera centre
        let j = from_azure_kinect(&p, &[Quat::IDENTITY; 32], &[3; 32]);
        let h = j[Joint::Head.index()];
        assert!((h.position - Vec3::new(-0.1, 0.5, 2.0)).length() < 1e-6);
        assert_eq!(h.state, TrackingState::Tracked);
    }
}
