//! `tryon bench avatar`: scaled-LBS skinning on a 10K-vertex body and the collision-body
//! update, per frame of a swinging pose.

use super::{BenchError, Result};
use crate::avatar::body::build_parametric;
use crate::avatar::collision::{parts_for_upper_body, CollisionBody};
use crate::avatar::lbs::{JointPose, Skinner};
use crate::measurements::{Measurements, Preset, RestPose};
use crate::skeleton::{Joint, JOINT_COUNT};
use crate::stats::median;
use glam::{Quat, Vec3};
use serde_json::{json, Value};
use std::time::Instant;

/// What `tryon bench avatar` runs.
#[derive(Debug, Clone, Copy)]
pub struct AvatarBenchOptions {
    /// Vertices of the body to skin.
    pub vertices: usize,
    /// Frames per run.
    pub frames: usize,
    /// Runs (the median is reported).
    pub runs: usize,
}

/// A moving pose for benchmarks: arms and legs swinging (rotation about X / Z per frame).
pub fn swing_pose(rest: &[Vec3; JOINT_COUNT], frame: usize) -> JointPose {
    let mut p = JointPose::rest(rest);
    let t = frame as f32 * 0.05;
    for (j, axis, amp) in [
        (Joint::ShoulderLeft, Vec3::Z, 0.6),
        (Joint::ShoulderRight, Vec3::Z, -0.6),
        (Joint::HipLeft, Vec3::X, 0.4),
        (Joint::HipRight, Vec3::X, -0.4),
        (Joint::SpineMid, Vec3::Y, 0.2),
    ] {
        p.world_rotations[j.index()] = Quat::from_axis_angle(axis, amp * t.sin());
    }
    // World rotations: children of a rotated joint carry its rotation.
    for j in crate::skeleton::joints::topological_order() {
        if let Some(par) = j.parent() {
            if p.world_rotations[j.index()] == Quat::IDENTITY {
                p.world_rotations[j.index()] = p.world_rotations[par.index()];
            } else {
                p.world_rotations[j.index()] =
                    p.world_rotations[par.index()] * p.world_rotations[j.index()];
            }
        }
    }
    p
}

/// Median ms per frame of skinning, of the collision-body update, and of the collision
/// body straight from the pose, over `runs` runs of `frames` frames.
pub fn run(a: &AvatarBenchOptions) -> Result<Value> {
    if a.frames == 0 || a.runs == 0 {
        return Err(BenchError::Invalid(
            "--frames and --runs must be positive".into(),
        ));
    }
    let m = Measurements::preset(Preset::Standard);
    eprintln!("building a {}-vertex body...", a.vertices);
    let av = build_parametric(&m, RestPose::A, a.vertices)?;
    let rest = m.rest_joints(RestPose::A);
    let mut sk = Skinner::new(&av)?;
    let mut col = CollisionBody::build(&av, &parts_for_upper_body(), 1500)?;
    let poses: Vec<JointPose> = (0..64).map(|f| swing_pose(&rest, f)).collect();
    let (mut skin_ms, mut col_ms, mut lean_ms) = (Vec::new(), Vec::new(), Vec::new());
    for run in 0..a.runs {
        let t = Instant::now();
        for f in 0..a.frames {
            sk.skin_kinect(&poses[f % poses.len()]);
        }
        skin_ms.push(t.elapsed().as_secs_f64() * 1e3 / a.frames as f64);
        let t = Instant::now();
        for _ in 0..a.frames {
            col.update(&sk);
        }
        col_ms.push(t.elapsed().as_secs_f64() * 1e3 / a.frames as f64);
        // Collision body straight from the pose (only its own vertices skinned).
        let t = Instant::now();
        for f in 0..a.frames {
            sk.pose_kinect(&poses[f % poses.len()]);
            col.update_from_pose(&sk);
        }
        lean_ms.push(t.elapsed().as_secs_f64() * 1e3 / a.frames as f64);
        eprintln!(
            "run {}: skin {:.4} ms/frame, collision {:.4} ms/frame",
            run + 1,
            skin_ms[run],
            col_ms[run]
        );
    }
    if !sk.positions.iter().all(|p| p.is_finite()) {
        return Err(BenchError::Invalid(
            "skinning produced a non-finite vertex".into(),
        ));
    }
    let (s, c, l) = (median(&skin_ms), median(&col_ms), median(&lean_ms));
    Ok(json!({
                "vertices": av.mesh.positions.len(),
                "triangles": av.mesh.triangles.len(),
                "frames": a.frames,
                "runs": a.runs,
                "skin_ms_per_frame": s,
                "skin_ms_runs": skin_ms,
                "skin_target_ms": 0.3,
                "collision_ms_per_frame": c,
                "collision_ms_runs": col_ms,
                "collision_from_pose_ms_per_frame": l,
                "collision_target_ms": 0.2,
                "collision_vertices": col.mesh.positions.len(),
                "collision_capsules": col.capsules.len(),
    }))
}
