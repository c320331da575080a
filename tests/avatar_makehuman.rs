//! The MakeHuman body with its MPFB2 rigs (skips, saying why, without the assets folder: `TRYON_ASSETS`).

mod gate;

use std::path::PathBuf;
use tryon::avatar::lbs::{JointPose, Skinner};
use tryon::avatar::makehuman::{load, MakeHumanRig};
use tryon::skeleton::Joint;

fn dir() -> Option<PathBuf> {
    gate::asset("bodies/makehuman/base.obj").and_then(|p| p.parent().map(PathBuf::from))
}

#[test]
fn the_makehuman_body_loads_with_13380_vertices_and_the_cmu_mb_rig() {
    let Some(d) = dir() else { return };
    let a = load(&d, MakeHumanRig::CmuMb).unwrap();
    assert_eq!(a.mesh.positions.len(), 13_380);
    assert_eq!(a.rig.bones.len(), 31);
    a.check().unwrap();
    // Metres, about 1.67 m tall, Y up; left at +X.
    let (lo, hi) = tryon::avatar::measure::bounds(&a.mesh.positions);
    assert!((hi.y - lo.y - 1.67).abs() < 0.05, "height {}", hi.y - lo.y);
    let rest = a.rig.kinect_rest_joints();
    assert!(rest[Joint::ShoulderLeft.index()].x > 0.0);
    assert!(rest[Joint::Head.index()].y > rest[Joint::SpineBase.index()].y);
    assert!(tryon::avatar::measure::signed_volume(&a.mesh) > 0.0);
    // Every Kinect joint but the leaves drives a bone.
    assert_eq!(a.rig.kinect.iter().flatten().count(), 19);
    let mut s = Skinner::new(&a).unwrap();
    s.skin_kinect(&JointPose::rest(&rest));
    let worst = s
        .positions
        .iter()
        .zip(&a.mesh.positions)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max);
    assert!(worst < 1e-5, "rest pose moved a vertex by {worst}");
}

#[test]
fn the_game_engine_rig_loads_with_its_53_bones_and_normalised_weights() {
    let Some(d) = dir() else { return };
    let a = load(&d, MakeHumanRig::GameEngine).unwrap();
    assert_eq!(a.mesh.positions.len(), 13_380);
    assert_eq!(a.rig.bones.len(), 53);
    assert!(a
        .weights
        .weights
        .iter()
        .all(|w| (w.iter().sum::<f32>() - 1.0).abs() < 1e-4));
    assert_eq!(
        a.rig.bones[a.rig.kinect[Joint::ElbowLeft.index()].unwrap()].name,
        "lowerarm_l"
    );
}

#[test]
fn a_raised_left_arm_moves_the_makehuman_left_hand_and_leaves_the_right_foot() {
    let Some(d) = dir() else { return };
    let a = load(&d, MakeHumanRig::CmuMb).unwrap();
    let rest = a.rig.kinect_rest_joints();
    let mut s = Skinner::new(&a).unwrap();
    let mut pose = JointPose::rest(&rest);
    let q = glam::Quat::from_axis_angle(glam::Vec3::Z, 1.0);
    for j in [
        Joint::ShoulderLeft,
        Joint::ElbowLeft,
        Joint::WristLeft,
        Joint::HandLeft,
    ] {
        pose.world_rotations[j.index()] = q;
    }
    s.skin_kinect(&pose);
    assert!(s.positions.iter().all(|p| p.is_finite()));
    let heads: Vec<glam::Vec3> = s.world_heads().collect();
    let hand = heads[a.rig.bone("LeftHand").unwrap()];
    let sh = rest[Joint::ShoulderLeft.index()];
    let want = sh + q * (rest[Joint::WristLeft.index()] - sh);
    assert!(
        hand.distance(want) < 1e-4,
        "hand at {hand}, expected {want}"
    );
    let foot = a.rig.bone("RightFoot").unwrap();
    assert!(heads[foot].distance(a.rig.bones[foot].head) < 1e-6);
}
