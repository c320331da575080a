//! The cloth advances by the time that passed, however many poses one step covers: the
//! body moves through the skipped ones within the substeps.

use tryon::scene::Scene;
use tryon::simulate::Prepared;

/// The 500-vertex T-shirt on the walking avatar after `frames` frames of the motion,
/// stepped `k` poses at a time, with `substeps` substeps per frame.
fn walk(k: usize, frames: usize, substeps: Option<u32>) -> Vec<glam::Vec3> {
    walk_with(k, frames, substeps, false)
}

/// As [`walk`]; with `latest_only` each step has only its last pose, as a sim whose
/// stream dropped the ones in between.
fn walk_with(k: usize, frames: usize, substeps: Option<u32>, latest_only: bool) -> Vec<glam::Vec3> {
    let mut s = Scene::builtin("tshirt-walk").unwrap();
    s.garment.vertices = 500;
    if let Some(n) = substeps {
        s.solver.substeps = n;
    }
    let mut p = Prepared::new(&s).unwrap();
    p.settle(tryon::drive::SETTLE_FRAMES);
    for _ in 0..frames / k {
        let r = if latest_only {
            p.step_latest_only(k)
        } else {
            p.step_poses(k)
        };
        assert_eq!(r.nan_rollbacks, 0);
    }
    assert_eq!(p.frame, frames);
    p.cloth.x.clone()
}

fn rms_mm(a: &[glam::Vec3], b: &[glam::Vec3]) -> f32 {
    let s: f32 = a.iter().zip(b).map(|(p, q)| p.distance_squared(*q)).sum();
    (s / a.len() as f32).sqrt() * 1e3
}

fn centroid(v: &[glam::Vec3]) -> glam::Vec3 {
    v.iter().sum::<glam::Vec3>() / v.len() as f32
}

#[test]
fn a_walk_stepped_two_four_or_six_poses_at_a_time_is_the_walk_stepped_pose_by_pose() {
    let frames = 36;
    let every = walk(1, frames, None);
    for k in [2, 4, 6] {
        let x = walk(k, frames, None);
        let d = rms_mm(&x, &every);
        eprintln!("{k} poses per step: {d:.2} mm RMS from the every-pose walk");
        assert_eq!(x, every, "{k} poses per step: {d:.2} mm RMS");
    }
}

#[test]
fn a_walk_that_only_has_every_second_fourth_or_sixth_pose_stays_on_and_near_the_every_pose_walk() {
    let frames = 36;
    let every = walk(1, frames, None);
    // Cloth on a moving body is chaotic: one substep more (16 -> 17) moves the folds
    // 2-5 cm RMS after 36 frames (and a change in the last bit of the body's time as
    // much). Without the poses in between, the body moves linearly through the gap.
    let substeps = Scene::builtin("tshirt-walk").unwrap().solver.substeps;
    let floor = rms_mm(&walk(1, frames, Some(substeps + 1)), &every);
    eprintln!("one substep more: {floor:.1} mm RMS from the every-pose walk");
    for k in [2, 4, 6] {
        let x = walk_with(k, frames, None, true);
        let d = rms_mm(&x, &every);
        eprintln!("1 pose in {k}: {d:.1} mm RMS from the every-pose walk");
        assert!(
            d <= 2.0 * floor.max(10.0),
            "every {k}th pose: {d:.1} mm RMS, floor {floor:.1}"
        );
        assert!(centroid(&x).distance(centroid(&every)) < 0.05);
    }
}
