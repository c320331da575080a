//! Importers on the real captures in the assets folder's `mocap/` (skipped, saying why, without it).

mod gate;

use std::path::PathBuf;
use tryon::import;
use tryon::pose::TrackingState;
use tryon::skeleton::Joint;

fn mocap(rel: &str) -> Option<PathBuf> {
    gate::asset(&format!("mocap/{rel}"))
}

#[test]
fn the_labanotation_kinect_csv_imports_with_states_and_100ns_timestamps() {
    let Some(p) = mocap("kinect_v2/labanotation/Ges01_wavehand.csv") else {
        return;
    };
    let imp = import::kinect_csv::import(&p).unwrap();
    assert_eq!(imp.frames.len(), 154);
    assert!((imp.rate_hz - 30.0).abs() < 1.5, "{}", imp.rate_hz);
    assert_eq!(imp.frames[0].timestamp_ns, 0);
    let f = &imp.frames[0];
    assert!(!f.has_orientations());
    // First joint of the first line: 0.0111604,-0.367822,2.69467,2
    let sb = f.joint(Joint::SpineBase);
    assert!((sb.position - glam::Vec3::new(0.0111604, -0.367822, 2.69467)).length() < 1e-6);
    assert_eq!(sb.state, TrackingState::Tracked);
    // The person faces the camera: their left shoulder at -X.
    assert!(f.joint(Joint::ShoulderLeft).position.x < f.joint(Joint::ShoulderRight).position.x);
    let inferred = imp
        .frames
        .iter()
        .flat_map(|f| f.joints.iter())
        .filter(|s| s.state == TrackingState::Inferred)
        .count();
    assert!(inferred > 0);
}

#[test]
fn keraal_files_import_with_orientations_except_on_leaves() {
    let Some(p) = mocap("kinect_v2/keraal/G3-Kinect-CTK-P1T1-Unknown-C-0.txt") else {
        return;
    };
    let imp = import::keraal::import(&p, 30.0).unwrap();
    assert_eq!(imp.frames.len(), 197);
    let f = &imp.frames[10];
    for j in Joint::ALL {
        let o = f.joint(j).orientation;
        if j.is_leaf() {
            assert!(o.is_none(), "{j:?}");
        } else {
            let q = o.unwrap();
            assert!((q.length() - 1.0).abs() < 1e-2, "{j:?} {q:?}");
        }
    }
    assert_eq!(imp.frames[30].timestamp_ns, 1_000_000_000);
}

#[test]
fn a_malformed_line_names_the_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.txt");
    let mut line: Vec<String> = (0..175).map(|_| "0.5".to_string()).collect();
    line[9] = "zz".into();
    std::fs::write(
        &p,
        format!("{}\n{}\n", vec!["0.1"; 175].join(" "), line.join(" ")),
    )
    .unwrap();
    let e = import::keraal::import(&p, 30.0).unwrap_err().to_string();
    assert!(e.contains("bad.txt:2") && e.contains("SpineMid.z"), "{e}");
    let c = dir.path().join("bad.csv");
    std::fs::write(&c, "123,1,2,3\n").unwrap();
    let e = import::kinect_csv::import(&c).unwrap_err().to_string();
    assert!(e.contains("bad.csv:1") && e.contains("101"), "{e}");
}

#[test]
fn a_cmu_bvh_walk_imports_at_30_hz_as_a_person_sized_skeleton_facing_the_camera() {
    let Some(p) = mocap("bvh/cmu/131_01.bvh") else {
        return;
    };
    let imp = import::bvh::import(&p, 30.0, None).unwrap();
    // 994 frames at 120 Hz = 8.275 s → 249 frames at 30 Hz.
    assert_eq!(imp.frames.len(), 249);
    let f = &imp.frames[0];
    let head = f.joint(Joint::Head).position;
    let foot = f.joint(Joint::FootLeft).position;
    let h = head.y - foot.y;
    assert!((1.3..2.0).contains(&h), "head above foot {h} m");
    assert!(
        (foot.y + 1.0).abs() < 0.1,
        "feet on the floor 1 m below the camera: {foot}"
    );
    assert!(f.joint(Joint::ShoulderLeft).position.x < f.joint(Joint::ShoulderRight).position.x);
    // The whole walk in front of the sensor (it walks 4 m towards it).
    let near = imp
        .frames
        .iter()
        .flat_map(|f| f.joints.iter().map(|s| s.position.z))
        .fold(f32::MAX, f32::min);
    assert!(near > 0.5, "a joint at z = {near} m");
    // Placed by its first frame instead: the root starts 2.5 m in front.
    let o = import::bvh::BvhOptions {
        rate_hz: 30.0,
        unit: None,
        placement: import::bvh::Placement::FirstFrame,
    };
    let first = import::bvh::import_with(&p, &o).unwrap();
    assert_eq!(first.naming, "CMU/3ds Max");
    let root = first.imported.frames[0].joint(Joint::SpineBase).position;
    assert!((root.z - 2.5).abs() < 1e-3, "{root}");
    // Orientations follow the bone ending at the joint.
    for f in imp.frames.iter().step_by(40) {
        let e = f.joint(Joint::ElbowLeft).position;
        let w = f.joint(Joint::WristLeft);
        let y = w.orientation.unwrap() * glam::Vec3::Y;
        assert!(y.dot((w.position - e).normalize()) > 0.999);
    }
}

#[test]
fn a_makehuman_bvh_pose_imports_too() {
    let Some(p) = mocap("bvh/makehuman_poses/standing01.bvh") else {
        return;
    };
    let imp = import::bvh::import(&p, 30.0, None).unwrap();
    let f = &imp.frames[0];
    let h = f.joint(Joint::Head).position.y - f.joint(Joint::FootLeft).position.y;
    assert!((1.2..2.0).contains(&h), "height {h}");
}

#[test]
fn no_cmu_bone_collapses_to_zero_length() {
    let Some(p) = mocap("bvh/cmu/131_02.bvh") else {
        return;
    };
    let imp = import::bvh::import(&p, 30.0, None).unwrap();
    let f = &imp.frames[0];
    for j in Joint::ALL {
        let Some(pj) = j.parent() else { continue };
        let l = f.joint(j).position.distance(f.joint(pj).position);
        assert!(l > 0.01, "{j:?} is {l} m from {pj:?}");
    }
}
