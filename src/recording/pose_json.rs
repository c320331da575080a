//! A pose frame as JSON: the compact array form of the UDP datagrams and of recordings
//! made before the object form ([`frame_to_json`], [`frame_from_json`]), and the object
//! form of `/pose` in a recording, which the Foxglove app can show
//! ([`frame_to_record_json`], [`frame_from_record_json`]; module docs of the parent).

use crate::pose::{JointSample, PoseFrame, TrackingState};
use crate::skeleton::{JOINT_COUNT, JOINT_NAMES};
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// The `/pose` message: arrays indexed by Kinect v2 joint order (no per-joint keys, so
/// decoding stays cheap); states are Kinect's numbers (0 not tracked, 1 inferred, 2 tracked).
#[derive(Serialize, Deserialize)]
pub(super) struct WireFrame {
    seq: u64,
    timestamp_ns: u64,
    body_id: u64,
    positions: [[Option<f32>; 3]; JOINT_COUNT],
    orientations: [Option<[f32; 4]>; JOINT_COUNT],
    states: [u8; JOINT_COUNT],
}

fn finite(v: f32) -> Option<f32> {
    v.is_finite().then_some(v)
}

/// The JSON encoding of a frame on [`POSE_TOPIC`] (also the UDP datagram format).
pub fn frame_to_json(f: &PoseFrame) -> Vec<u8> {
    let w = WireFrame {
        seq: f.seq,
        timestamp_ns: f.timestamp_ns,
        body_id: f.body_id,
        positions: f.joints.map(|s| {
            [
                finite(s.position.x),
                finite(s.position.y),
                finite(s.position.z),
            ]
        }),
        // A non-finite quaternion goes as null ("no orientation"): `[null, ...]` would be
        // refused by every reader. Recordings refuse it before writing.
        orientations: f.joints.map(|s| {
            s.orientation
                .filter(|q| q.is_finite())
                .map(|q| q.to_array())
        }),
        states: f.joints.map(|s| s.state as u8),
    };
    serde_json::to_vec(&w).expect("serialising plain numbers cannot fail")
}

/// Parses one JSON frame (see module docs); the error says which field is wrong.
pub fn frame_from_json(data: &[u8]) -> std::result::Result<PoseFrame, String> {
    if let Some(f) = super::fast::parse(data) {
        return Ok(f);
    }
    let w: WireFrame = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    let mut f = PoseFrame {
        seq: w.seq,
        timestamp_ns: w.timestamp_ns,
        body_id: w.body_id,
        ..PoseFrame::default()
    };
    let c = |v: Option<f32>| v.unwrap_or(f32::NAN);
    for (i, s) in f.joints.iter_mut().enumerate() {
        let p = w.positions[i];
        *s = JointSample {
            position: Vec3::new(c(p[0]), c(p[1]), c(p[2])),
            orientation: w.orientations[i].map(Quat::from_array),
            state: TrackingState::from_kinect(w.states[i] as i64).ok_or_else(|| {
                format!(
                    "states[{i}] ({}) = {} is not 0, 1 or 2",
                    JOINT_NAMES[i], w.states[i]
                )
            })?,
        };
    }
    Ok(f)
}

/// A recorded joint ([`POSE_TOPIC`] in a file): objects, so that the Foxglove app can
/// show them (its schema parser takes no nested arrays and no `null` unions).
#[derive(Serialize, Deserialize)]
struct RecJoint {
    #[serde(default)]
    name: String,
    state: u8,
    position: RecXyz,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    orientation: Option<RecQuat>,
}

#[derive(Serialize, Deserialize, Default)]
struct RecXyz {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    x: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    y: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    z: Option<f32>,
}

#[derive(Serialize, Deserialize)]
struct RecQuat {
    x: f32,
    y: f32,
    z: f32,
    w: f32,
}

#[derive(Serialize, Deserialize)]
struct RecFrame {
    seq: u64,
    timestamp_ns: u64,
    body_id: u64,
    joints: Vec<RecJoint>,
}

/// The JSON of a frame as a recording holds it on [`POSE_TOPIC`] (module docs).
pub fn frame_to_record_json(f: &PoseFrame) -> Vec<u8> {
    let w = RecFrame {
        seq: f.seq,
        timestamp_ns: f.timestamp_ns,
        body_id: f.body_id,
        joints: f
            .joints
            .iter()
            .enumerate()
            .map(|(i, s)| RecJoint {
                name: JOINT_NAMES[i].to_string(),
                state: s.state as u8,
                position: RecXyz {
                    x: finite(s.position.x),
                    y: finite(s.position.y),
                    z: finite(s.position.z),
                },
                orientation: s.orientation.filter(|q| q.is_finite()).map(|q| RecQuat {
                    x: q.x,
                    y: q.y,
                    z: q.z,
                    w: q.w,
                }),
            })
            .collect(),
    };
    serde_json::to_vec(&w).expect("serialising plain numbers cannot fail")
}

/// Parses one recorded frame ([`frame_to_record_json`]); the error says what is wrong.
pub fn frame_from_record_json(data: &[u8]) -> std::result::Result<PoseFrame, String> {
    let w: RecFrame = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    if w.joints.len() != JOINT_COUNT {
        return Err(format!("{} joints, {JOINT_COUNT} expected", w.joints.len()));
    }
    let mut f = PoseFrame {
        seq: w.seq,
        timestamp_ns: w.timestamp_ns,
        body_id: w.body_id,
        ..PoseFrame::default()
    };
    let c = |v: Option<f32>| v.unwrap_or(f32::NAN);
    for (i, (s, j)) in f.joints.iter_mut().zip(&w.joints).enumerate() {
        if !j.name.is_empty() && j.name != JOINT_NAMES[i] {
            return Err(format!(
                "joints[{i}] is `{}`, `{}` expected (Kinect v2 order)",
                j.name, JOINT_NAMES[i]
            ));
        }
        *s = JointSample {
            position: Vec3::new(c(j.position.x), c(j.position.y), c(j.position.z)),
            orientation: j
                .orientation
                .as_ref()
                .map(|q| Quat::from_xyzw(q.x, q.y, q.z, q.w)),
            state: TrackingState::from_kinect(j.state as i64).ok_or_else(|| {
                format!(
                    "joints[{i}] ({}) state {} is not 0, 1 or 2",
                    JOINT_NAMES[i], j.state
                )
            })?,
        };
    }
    Ok(f)
}
