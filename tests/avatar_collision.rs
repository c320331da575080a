//! The collision body: only the asked parts, fitted capsules, a decimated mesh that follows.

use glam::{Quat, Vec3};
use tryon::avatar::body::build_parametric;
use tryon::avatar::collision::CollisionBody;
use tryon::avatar::lbs::{JointPose, Skinner};
use tryon::measurements::{Measurements, Preset, RestPose};
use tryon::skeleton::{BodyPart, Joint};

#[test]
fn a_t_shirt_collision_body_has_torso_and_arm_capsules_and_no_legs() {
    let m = Measurements::preset(Preset::Standard);
    let a = build_parametric(&m, RestPose::A, 3000).unwrap();
    let parts = [BodyPart::Torso, BodyPart::LeftArm, BodyPart::RightArm];
    let c = CollisionBody::build(&a, &parts, 800).unwrap();
    assert!(!c.capsules.is_empty());
    for &b in &c.capsule_bones {
        assert!(
            parts.contains(&a.rig.body_part(b)),
            "capsule on {}",
            a.rig.bones[b].name
        );
    }
    let names: Vec<&str> = c
        .capsule_bones
        .iter()
        .map(|&b| a.rig.bones[b].name.as_str())
        .collect();
    assert!(
        names.contains(&"ShoulderLeft") && names.contains(&"SpineMid"),
        "{names:?}"
    );
    assert!(
        !names
            .iter()
            .any(|n| n.contains("Knee") || n.contains("Hip")),
        "{names:?}"
    );
    // Decimated, and no vertex below the crotch (no legs).
    let n = c.mesh.positions.len();
    assert!(n > 200 && n < 1600, "{n} collision vertices");
    let crotch = m.landmarks().crotch_y;
    let lowest = c
        .mesh
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::MAX, f32::min);
    assert!(lowest > crotch - 0.1, "lowest collision vertex at {lowest}");
    // Capsule radii are body-sized: upper arm a few centimetres, torso a dozen.
    for (cap, &b) in c.capsules.iter().zip(&c.capsule_bones) {
        assert!(
            cap.ra > 0.01 && cap.ra < 0.25 && cap.rb > 0.01 && cap.rb < 0.25,
            "{}: {cap:?}",
            a.rig.bones[b].name
        );
    }
    assert_eq!(c.normals.len(), n);
}

#[test]
fn the_collision_body_follows_the_skinned_pose() {
    let m = Measurements::preset(Preset::Standard);
    let rest = m.rest_joints(RestPose::A);
    let a = build_parametric(&m, RestPose::A, 3000).unwrap();
    let mut c = CollisionBody::build(&a, &[BodyPart::LeftArm], 300).unwrap();
    let mut s = Skinner::new(&a).unwrap();
    let mut pose = JointPose::rest(&rest);
    let q = Quat::from_axis_angle(Vec3::Z, 0.8);
    for j in [
        Joint::ShoulderLeft,
        Joint::ElbowLeft,
        Joint::WristLeft,
        Joint::HandLeft,
        Joint::HandTipLeft,
        Joint::ThumbLeft,
    ] {
        pose.world_rotations[j.index()] = q;
    }
    s.skin_kinect(&pose);
    c.update(&s);
    for (p, &v) in c.mesh.positions.iter().zip(&c.source) {
        assert_eq!(*p, s.positions[v as usize]);
    }
    let i = c
        .capsule_bones
        .iter()
        .position(|&b| a.rig.bones[b].name == "ShoulderLeft")
        .unwrap();
    let sh = rest[Joint::ShoulderLeft.index()];
    let want = sh + q * (rest[Joint::ElbowLeft.index()] - sh);
    assert!(c.capsules[i].a.distance(sh) < 1e-5);
    assert!(c.capsules[i].b.distance(want) < 1e-5);
    assert!(c.normals.iter().all(|n| n.is_finite()));
}

#[test]
fn asking_for_no_part_is_an_error() {
    let a = build_parametric(&Measurements::preset(Preset::Child), RestPose::A, 2000).unwrap();
    assert!(CollisionBody::build(&a, &[], 500).is_err());
}

#[test]
fn updating_from_the_pose_alone_gives_the_same_collision_mesh_as_full_skinning() {
    let m = Measurements::preset(Preset::Standard);
    let rest = m.rest_joints(RestPose::A);
    let a = build_parametric(&m, RestPose::A, 2500).unwrap();
    let parts = [BodyPart::Torso, BodyPart::LeftArm, BodyPart::RightArm];
    let mut full = CollisionBody::build(&a, &parts, 500).unwrap();
    let mut lean = full.clone();
    let mut s = Skinner::new(&a).unwrap();
    let mut pose = JointPose::rest(&rest);
    pose.world_rotations[Joint::SpineMid.index()] = Quat::from_axis_angle(Vec3::Y, 0.4);
    pose.world_positions[0] += Vec3::X * 0.3;
    s.pose_kinect(&pose);
    lean.update_from_pose(&s);
    s.skin();
    full.update(&s);
    for (p, q) in full.mesh.positions.iter().zip(&lean.mesh.positions) {
        assert!(p.distance(*q) < 1e-6);
    }
    assert_eq!(full.capsules, lean.capsules);
}

/// Largest angle (degrees) between a face's normal and its vertices' normals.
fn worst_fold(c: &CollisionBody) -> f32 {
    let m = &c.mesh;
    let mut worst = 0.0f32;
    for t in &m.triangles {
        let [a, b, d] = t.map(|i| m.positions[i as usize]);
        let n = (b - a).cross(d - a).normalize_or_zero();
        for &i in t {
            let cos = c.normals[i as usize].dot(n).clamp(-1.0, 1.0);
            worst = worst.max(cos.acos().to_degrees());
        }
    }
    worst
}

#[test]
fn a_collision_body_asked_for_the_bodys_own_vertex_count_is_the_bodys_own_mesh_without_folds() {
    let m = Measurements::preset(Preset::Standard);
    let a = build_parametric(&m, RestPose::A, 4000).unwrap();
    let parts = BodyPart::ALL;
    let full = CollisionBody::build(&a, &parts, usize::MAX).unwrap();
    assert_eq!(full.mesh.positions, a.mesh.positions);
    assert_eq!(full.mesh.triangles, a.mesh.triangles);
    let clustered = CollisionBody::build(&a, &parts, 3000).unwrap();
    assert!(clustered.mesh.positions.len() < a.mesh.positions.len());
    eprintln!(
        "worst face against its vertex normals: {:.0}° on the body's mesh, {:.0}° clustered to {} vertices",
        worst_fold(&full),
        worst_fold(&clustered),
        clustered.mesh.positions.len()
    );
    assert!(worst_fold(&full) < 90.0);
}
