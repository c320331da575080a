//! Scaled LBS identities (paper Eq. 3-6) on the parametric body.

mod gate;

use glam::{Quat, Vec3};
use tryon::avatar::body::build_parametric;
use tryon::avatar::lbs::{JointPose, Skinner};
use tryon::avatar::Avatar;
use tryon::measurements::{Measurements, Preset, RestPose};
use tryon::skeleton::retarget::{RestSkeleton, RetargetOptions, Retargeter};
use tryon::skeleton::{joints::topological_order, Joint, JOINT_COUNT};

fn body() -> (Avatar, [Vec3; JOINT_COUNT]) {
    let m = Measurements::preset(Preset::Standard);
    (
        build_parametric(&m, RestPose::A, 2500).unwrap(),
        m.rest_joints(RestPose::A),
    )
}

/// World rotations from local ones (parents first), as the retargeter produces them.
fn world(local: &[(Joint, Quat)]) -> [Quat; JOINT_COUNT] {
    let mut w = [Quat::IDENTITY; JOINT_COUNT];
    for j in topological_order() {
        let l = local
            .iter()
            .find(|x| x.0 == j)
            .map_or(Quat::IDENTITY, |x| x.1);
        w[j.index()] = j.parent().map_or(Quat::IDENTITY, |p| w[p.index()]) * l;
    }
    w
}

#[test]
fn identity_rotations_and_unit_scales_return_the_rest_mesh() {
    let (a, rest) = body();
    let mut s = Skinner::new(&a).unwrap();
    s.skin_kinect(&JointPose::rest(&rest));
    let worst = s
        .positions
        .iter()
        .zip(&a.mesh.positions)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0f32, f32::max);
    assert!(worst <= 1e-6, "rest pose moved a vertex by {worst} m");
    let n = a.mesh.vertex_normals();
    let worst_n = s
        .normals
        .iter()
        .zip(&n)
        .map(|(x, y)| x.distance(*y))
        .fold(0.0f32, f32::max);
    assert!(worst_n < 1e-4, "rest normals differ by {worst_n}");
}

#[test]
fn scaling_a_bone_moves_its_children_by_the_asked_amount_and_nothing_above() {
    let (a, rest) = body();
    let mut s = Skinner::new(&a).unwrap();
    let upper = s.bone_of(Joint::ShoulderLeft).unwrap();
    assert!(s.set_bone_scale(upper, 1.2, 1.0).is_empty());
    let heads = s.scaled_rest_heads();
    let at = |j: Joint| heads[s.bone_of(j).unwrap()];
    let bone = rest[Joint::ElbowLeft.index()] - rest[Joint::ShoulderLeft.index()];
    let moved = at(Joint::ElbowLeft) - rest[Joint::ElbowLeft.index()];
    assert!((moved - bone * 0.2).length() < 1e-5, "elbow moved {moved}");
    // Descendants translate with it; joints above or beside stay put.
    let wrist = at(Joint::WristLeft) - rest[Joint::WristLeft.index()];
    assert!((wrist - bone * 0.2).length() < 1e-5);
    for j in [
        Joint::ShoulderLeft,
        Joint::SpineShoulder,
        Joint::ElbowRight,
        Joint::Head,
        Joint::KneeLeft,
    ] {
        assert!(at(j).distance(rest[j.index()]) < 1e-6, "{j:?} moved");
    }
    // Skinned: vertices bound only to bones outside the arm do not move.
    s.skin_kinect(&JointPose::rest(&rest));
    let arm: Vec<usize> = [
        Joint::ShoulderLeft,
        Joint::ElbowLeft,
        Joint::WristLeft,
        Joint::HandLeft,
    ]
    .iter()
    .map(|&j| s.bone_of(j).unwrap())
    .collect();
    let mut checked = 0;
    for (v, (jw, ww)) in a.weights.joints.iter().zip(&a.weights.weights).enumerate() {
        if (0..4).all(|k| ww[k] == 0.0 || !arm.contains(&(jw[k] as usize))) {
            assert!(s.positions[v].distance(a.mesh.positions[v]) < 1e-6);
            checked += 1;
        }
    }
    assert!(checked > a.mesh.positions.len() / 2);
}

#[test]
fn slenderizing_below_the_papers_limit_is_clamped_to_point_nine_with_a_warning() {
    let (a, rest) = body();
    let mut s = Skinner::new(&a).unwrap();
    let b = s.bone_of(Joint::SpineMid).unwrap();
    let w = s.set_bone_scale(b, 1.0, 0.8);
    assert_eq!(w.len(), 1);
    assert_eq!((w[0].what, w[0].used), ("thickness", 0.9));
    assert_eq!(s.bone_scale(b), (1.0, 0.9));
    // Thickness-only scaling keeps the joints and narrows the waist.
    let heads = s.scaled_rest_heads();
    assert!(
        heads[s.bone_of(Joint::SpineShoulder).unwrap()]
            .distance(rest[Joint::SpineShoulder.index()])
            < 1e-6
    );
    s.skin_kinect(&JointPose::rest(&rest));
    let r = |p: &[Vec3], v: usize| (p[v] - Vec3::new(0.0, p[v].y, 0.0)).length();
    let dominant = a.weights.dominant();
    let v = (0..a.mesh.positions.len())
        .find(|&v| dominant[v] as usize == b && a.weights.weights[v][0] > 0.99)
        .unwrap();
    assert!(r(&s.positions, v) < r(&a.mesh.positions, v));
}

#[test]
fn a_swung_arm_lands_the_skinned_elbow_and_wrist_where_forward_kinematics_puts_them() {
    let (a, rest) = body();
    let mut s = Skinner::new(&a).unwrap();
    let raise = Quat::from_axis_angle(Vec3::Z, 1.0);
    let mut pose = JointPose::rest(&rest);
    pose.world_rotations = world(&[
        (Joint::ShoulderLeft, raise),
        (Joint::SpineMid, Quat::from_axis_angle(Vec3::Y, 0.3)),
    ]);
    pose.world_positions[0] += Vec3::new(0.1, 0.0, 0.2);
    s.skin_kinect(&pose);
    assert!(s.positions.iter().all(|p| p.is_finite()));
    assert!(s
        .normals
        .iter()
        .all(|n| (n.length() - 1.0).abs() < 1e-3 || *n == Vec3::ZERO));
    let heads: Vec<Vec3> = s.world_heads().collect();
    let sh = heads[s.bone_of(Joint::ShoulderLeft).unwrap()];
    let el = heads[s.bone_of(Joint::ElbowLeft).unwrap()];
    let q = pose.world_rotations[Joint::ShoulderLeft.index()];
    let want = sh + q * (rest[Joint::ElbowLeft.index()] - rest[Joint::ShoulderLeft.index()]);
    assert!(el.distance(want) < 1e-5);
    assert!(heads[s.bone_of(Joint::SpineBase).unwrap()].distance(pose.world_positions[0]) < 1e-6);
}

#[test]
fn nan_and_zero_quaternions_in_a_frame_are_replaced_and_counted_never_spread() {
    let (a, rest) = body();
    let mut s = Skinner::new(&a).unwrap();
    let mut pose = JointPose::rest(&rest);
    pose.world_rotations[Joint::ElbowLeft.index()] = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
    pose.world_rotations[Joint::KneeRight.index()] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    pose.world_positions[0] = Vec3::splat(f32::NAN);
    s.skin_kinect(&pose);
    assert!(s.positions.iter().all(|p| p.is_finite()));
    assert_eq!(s.rejected_inputs, 3);
}

#[test]
fn a_real_kinect_frame_poses_the_avatar_without_nan_and_points_the_arm_where_the_sensor_saw_it() {
    let Some(path) = gate::asset("mocap/kinect_v2/labanotation/Ges01_wavehand.csv") else {
        return;
    };
    // The project's own reader and retargeter (their tests are in pose_import.rs and
    // pose_retarget.rs); the truth here is the sensor's own positions.
    let frames = tryon::import::kinect_csv::import(&path).unwrap().frames;
    let (a, rest) = body();
    let mut s = Skinner::new(&a).unwrap();
    let mut rt = Retargeter::new(RestSkeleton::new(rest), RetargetOptions::default());
    for f in frames.iter().step_by(40).take(5) {
        // Kinect camera space → avatar space: the sensor faces the person, so the avatar
        // facing +Z is the camera's view turned half about Y: (x, y, z) → (−x, y, −z).
        let p: [Vec3; JOINT_COUNT] =
            std::array::from_fn(|j| f.joints[j].position * Vec3::new(-1.0, 1.0, -1.0));
        let r = rt.retarget(f);
        let pose = JointPose {
            world_positions: r.world_positions,
            world_rotations: r.world_rotations,
        };
        s.skin_kinect(&pose);
        assert!(s.positions.iter().chain(&s.normals).all(|v| v.is_finite()));
        let heads: Vec<Vec3> = s.world_heads().collect();
        let at = |j: Joint| heads[s.bone_of(j).unwrap()];
        let got = (at(Joint::ElbowLeft) - at(Joint::ShoulderLeft)).normalize();
        let want = (p[Joint::ElbowLeft.index()] - p[Joint::ShoulderLeft.index()]).normalize();
        assert!(got.dot(want) > 0.999, "upper arm {got} vs sensor {want}");
    }
}
