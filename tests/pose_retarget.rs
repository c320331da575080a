//! Swing/twist retargeting (Alg. 1 + 2) on synthetic and real streams.

mod gate;

use glam::{Quat, Vec3};
use tryon::pose::PoseFrame;
use tryon::skeleton::retarget::{RestSkeleton, RetargetOptions, Retargeter};
use tryon::skeleton::swing_twist::twist_angle;
use tryon::skeleton::Joint;
use tryon::synth::{pose_avatar, rest_skeleton, synthesize, Motion, SynthOptions};

/// Kinect camera space → avatar space, written out here rather than taken from the
/// implementation: the sensor faces the person, so the avatar (facing +Z, +X its left) is
/// the camera's view turned half about Y.
fn camera_to_avatar(v: Vec3) -> Vec3 {
    Vec3::new(-v.x, v.y, -v.z)
}

fn retargeter(twist: bool) -> Retargeter {
    Retargeter::new(
        RestSkeleton::new(rest_skeleton()),
        RetargetOptions {
            twist,
            ..RetargetOptions::default()
        },
    )
}

#[test]
fn the_rest_skeleton_in_camera_space_retargets_to_identity_rotations() {
    let rest = rest_skeleton();
    // A half turn is its own inverse: the same map takes the avatar into the camera.
    let cam = rest.map(camera_to_avatar);
    let f = PoseFrame::from_positions(0, 0, &cam);
    for twist in [false, true] {
        let out = retargeter(twist).retarget(&f);
        for j in Joint::ALL {
            let q = out.world_rotations[j.index()];
            assert!(q.dot(Quat::IDENTITY).abs() > 1.0 - 1e-5, "{j:?} {q:?}");
            assert!(out.world_positions[j.index()].distance(rest[j.index()]) < 1e-5);
        }
    }
}

#[test]
fn retargeted_bone_directions_match_the_input_within_1e_4() {
    let rest = rest_skeleton();
    for m in Motion::ALL {
        for twist in [false, true] {
            let mut r = retargeter(twist);
            for f in synthesize(m, 2.0, 10.0, &SynthOptions::default()) {
                let out = r.retarget(&f);
                for j in Joint::ALL {
                    let Some(p) = j.parent() else { continue };
                    let want =
                        camera_to_avatar(f.joint(j).position - f.joint(p).position).normalize();
                    let got = (out.world_positions[j.index()] - out.world_positions[p.index()])
                        .normalize();
                    assert!(
                        got.distance(want) < 1e-4,
                        "{m} twist {twist} {j:?}: {got} vs {want}"
                    );
                    // Bone lengths are the rest skeleton's.
                    let l0 = rest[j.index()].distance(rest[p.index()]);
                    let l = out.world_positions[j.index()].distance(out.world_positions[p.index()]);
                    assert!((l - l0).abs() < 1e-4);
                    // Local rotations recompose the world ones.
                    let w = out.world_rotations[p.index()] * out.local_rotations[j.index()];
                    assert!(w.dot(out.world_rotations[j.index()]).abs() > 1.0 - 1e-5);
                }
            }
        }
    }
}

#[test]
fn twist_compensation_recovers_the_synthetic_forearm_twist_that_swing_alone_misses() {
    let frames = synthesize(Motion::ArmSwing, 2.0, 15.0, &SynthOptions::default());
    let (mut on, mut off) = (retargeter(true), retargeter(false));
    let (mut err_on, mut err_off) = (0f32, 0f32);
    for (i, f) in frames.iter().enumerate() {
        let (g, _) = pose_avatar(Motion::ArmSwing, i as f32 / 15.0);
        let a = on.retarget(f);
        let b = off.retarget(f);
        assert!(a.twist_applied && !b.twist_applied);
        let want = g[Joint::ElbowLeft.index()];
        let ang = |q: Quat| 2.0 * q.dot(want).abs().min(1.0).acos();
        err_on = err_on.max(ang(a.world_rotations[Joint::ElbowLeft.index()]));
        err_off = err_off.max(ang(b.world_rotations[Joint::ElbowLeft.index()]));
    }
    assert!(err_on < 2e-3, "with twist: {err_on} rad off");
    // Swing alone inherits part of the twist through the parent; the rest is lost.
    assert!(
        err_off > 0.1,
        "without twist the forearm twist is lost: {err_off} rad"
    );
}

#[test]
fn rotating_a_forearms_sensor_orientation_about_its_bone_changes_the_twist_not_the_swing() {
    let frames = synthesize(Motion::CrossArms, 1.0, 10.0, &SynthOptions::default());
    let f = frames[5];
    let mut g = f;
    let wrist = Joint::WristLeft.index();
    let elbow = Joint::ElbowLeft.index();
    let axis = (f.joints[wrist].position - f.joints[elbow].position).normalize();
    let o = f.joints[wrist].orientation.unwrap();
    g.joints[wrist].orientation = Some(Quat::from_axis_angle(axis, 0.5) * o);
    let mut r1 = retargeter(true);
    let mut r2 = retargeter(true);
    r1.retarget(&frames[0]);
    r2.retarget(&frames[0]);
    let a = r1.retarget(&f);
    let b = r2.retarget(&g);
    let rest_dir = RestSkeleton::new(rest_skeleton()).bone_dir(Joint::WristLeft);
    // Swing: the bone goes to the same place, and every position is unchanged.
    let da = a.world_rotations[elbow] * rest_dir;
    let db = b.world_rotations[elbow] * rest_dir;
    assert!(da.distance(db) < 1e-5);
    for j in 0..25 {
        assert!(a.world_positions[j].distance(b.world_positions[j]) < 1e-5);
    }
    // Twist: differs by the 0.5 rad about the bone.
    let d = a.world_rotations[elbow].conjugate() * b.world_rotations[elbow];
    assert!(
        (twist_angle(d, rest_dir) - 0.5).abs() < 1e-3,
        "{}",
        twist_angle(d, rest_dir)
    );
}

#[test]
fn a_stream_without_orientations_runs_without_twist_and_a_nan_joint_does_not_spread() {
    let mut f = synthesize(Motion::Walk, 0.5, 30.0, &SynthOptions::default())[3];
    for s in f.joints.iter_mut() {
        s.orientation = None;
    }
    f.joints[Joint::KneeLeft.index()].position = Vec3::NAN;
    let mut r = retargeter(true);
    let out = r.retarget(&f);
    assert!(!out.twist_applied);
    assert!(out.world_positions.iter().all(|p| p.is_finite()));
    assert!(out.world_rotations.iter().all(|q| q.is_finite()));
    assert!(r.stats.degenerate_bones >= 2);
}

#[test]
fn real_kinect_streams_retarget_to_finite_poses() {
    let Some(base) = gate::asset("mocap/kinect_v2") else {
        return;
    };
    let k = tryon::import::keraal::import(
        &base.join("keraal/G3-Kinect-ELK-P1T1-Unknown-C-0.txt"),
        30.0,
    )
    .unwrap();
    let c =
        tryon::import::kinect_csv::import(&base.join("labanotation/Ges03_drawlines.csv")).unwrap();
    for (frames, twist) in [(k.frames, true), (c.frames, false)] {
        let mut cl = tryon::clean::Cleaner::new(tryon::clean::CleanConfig::default());
        let mut r = retargeter(true);
        for f in frames {
            let Some(f) = cl.clean(f) else { continue };
            let out = r.retarget(&f);
            assert_eq!(out.twist_applied, twist);
            assert!(out.world_positions.iter().all(|p| p.is_finite()));
            // The head stays above the hips (the stream's person is upright).
            assert!(out.world_positions[Joint::Head.index()].y > out.world_positions[0].y + 0.3);
        }
    }
}

#[test]
fn a_sensor_orientation_that_contradicts_the_bone_gives_no_twist_and_is_counted() {
    let frames = synthesize(Motion::ArmSwing, 1.0, 10.0, &SynthOptions::default());
    let mut g = frames[4];
    let wrist = Joint::WristLeft.index();
    let o = g.joints[wrist].orientation.unwrap();
    // Tip the sensor's bone axis 90° away from the bone the positions show.
    let bone = g.joints[wrist].position - g.joints[Joint::ElbowLeft.index()].position;
    let across = bone.normalize().any_orthonormal_vector();
    g.joints[wrist].orientation = Some(Quat::from_axis_angle(across, 1.57) * o);
    let mut r = retargeter(true);
    r.retarget(&frames[0]);
    let a = r.retarget(&g);
    // The same as if that orientation were missing.
    let mut h = g;
    h.joints[wrist].orientation = None;
    let mut plain = retargeter(true);
    plain.retarget(&frames[0]);
    let b = plain.retarget(&h);
    assert_eq!(r.stats.inconsistent_orientations, 1);
    let e = Joint::ElbowLeft.index();
    assert!(a.world_rotations[e].dot(b.world_rotations[e]).abs() > 1.0 - 1e-6);
}
