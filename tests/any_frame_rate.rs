//! The cloth advances by the time that passed, however many poses one step covers: the
//! body moves through the skipped ones within the substeps.

use tryon::scene::Scene;
use tryon::simulate::Prepared;

/// The 500-vertex T-shirt on the walking avatar after `frames` frames of the motion,
/// stepped `k` poses at a time, with `substeps` substeps per frame.
fn walk(k: usize, frames: usize, substeps: Option<u32>) -> Vec<glam::Vec3> {
    let mut s = Scene::builtin("tshirt-walk").unwrap();
    s.garment.vertices = 500;
    if let Some(n) = substeps {
        s.solver.substeps = n;
    }
    let mut p = Prepared::new(&s).unwrap();
    p.settle(tryon::drive::SETTLE_FRAMES);
    for _ in 0..frames / k {
        let r = p.step_poses(k);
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
fn a_walk_stepped_two_four_or_six_poses_at_a_time_ends_as_close_to_every_pose_as_one_more_substep_does(
) {
    let frames = 36;
    let every = walk(1, frames, None);
    // Cloth on a moving body is chaotic: one substep more (16 -> 17) already moves the
    // folds ~2 cm RMS after 36 frames. Skipped poses may differ by that much, not more
    // than twice it; a shirt that slid off a shoulder is tens of centimetres away.
    let substeps = Scene::builtin("tshirt-walk").unwrap().solver.substeps;
    let floor = rms_mm(&walk(1, frames, Some(substeps + 1)), &every);
    eprintln!("one substep more: {floor:.1} mm RMS from the every-pose walk");
    for k in [2, 4, 6] {
        let x = walk(k, frames, None);
        let d = rms_mm(&x, &every);
        eprintln!("{k} poses per step: {d:.1} mm RMS from the every-pose walk");
        assert!(
            d <= 2.0 * floor.max(5.0),
            "{k} poses per step: {d:.1} mm RMS, floor {floor:.1}"
        );
        assert!(centroid(&x).distance(centroid(&every)) < 0.05);
    }
}
