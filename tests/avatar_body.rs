//! The parametric body: closed, outward, embedded, measured back within 2% of what was asked
//! by a tailor's measure that finds the heights on the mesh itself (tests/tailor).

use tryon::avatar::body::build_parametric;
mod tailor;

use tailor::tailor;
use tryon::avatar::measure::{closedness, components, self_intersections};
use tryon::measurements::{Measurements, Preset, RestPose};

fn within(got: f32, want: f32, tol: f32) -> bool {
    ((got - want) / want).abs() <= tol
}

fn check(m: &Measurements, pose: RestPose, vertices: usize, what: &str) {
    let a = build_parametric(m, pose, vertices).unwrap();
    let c = closedness(&a.mesh);
    assert!(c.watertight, "{what}: {c:?}");
    assert_eq!(components(&a.mesh).1, 1, "{what}: one connected surface");
    assert_eq!(
        self_intersections(&a.mesh),
        0,
        "{what}: self-intersections in the rest pose"
    );
    let n = a.mesh.positions.len() as f32;
    assert!(
        (n / vertices as f32 - 1.0).abs() < 0.25,
        "{what}: {n} vertices for {vertices} asked"
    );
    let got = tailor(&a.mesh);
    for (name, g, w) in [
        ("height", got.height, m.height),
        ("chest", got.chest, m.chest),
        ("waist", got.waist, m.waist),
        ("hip", got.hip, m.hip),
        ("neck", got.neck, m.neck),
    ] {
        assert!(within(g, w, 0.02), "{what} {name}: measured {g}, asked {w}");
    }
    let lo = a
        .mesh
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::MAX, f32::min);
    assert!(
        lo.abs() < 1e-5,
        "{what}: feet on y = 0, lowest vertex at {lo}"
    );
}

#[test]
fn every_preset_is_closed_outward_embedded_and_measures_back_within_two_percent() {
    for p in [
        Preset::Slim,
        Preset::Standard,
        Preset::Strong,
        Preset::Child,
    ] {
        check(
            &Measurements::preset(p),
            RestPose::A,
            3000,
            &format!("{p:?}"),
        );
    }
}

#[test]
fn t_and_relaxed_rest_poses_and_the_resolution_range_keep_the_guarantees() {
    let m = Measurements::preset(Preset::Standard);
    check(&m, RestPose::T, 2000, "T pose 2K");
    check(&m, RestPose::Relaxed, 4000, "relaxed 4K");
}

#[test]
fn the_checked_measurements_of_the_acceptance_script_come_back_within_two_percent() {
    let mut m = Measurements::preset(Preset::Standard);
    m.chest = 0.857;
    m.waist = 0.795;
    m.hip = 0.904;
    check(&m, RestPose::A, 6000, "acceptance body");
}

#[test]
fn absurd_measurements_and_resolutions_are_refused_with_the_field_named() {
    let mut m = Measurements::preset(Preset::Standard);
    m.height = -1.0;
    let e = build_parametric(&m, RestPose::A, 3000)
        .unwrap_err()
        .to_string();
    assert!(e.contains("height"), "{e}");
    let mut m = Measurements::preset(Preset::Standard);
    m.waist = 1.6;
    assert!(build_parametric(&m, RestPose::A, 3000).is_err());
    let e = build_parametric(&Measurements::preset(Preset::Standard), RestPose::A, 10)
        .unwrap_err()
        .to_string();
    assert!(e.contains("vertices"), "{e}");
}

#[test]
fn the_parametric_weights_are_normalised_non_negative_and_at_most_four() {
    let a = build_parametric(&Measurements::preset(Preset::Standard), RestPose::A, 2500).unwrap();
    a.check().unwrap();
    assert_eq!(a.weights.len(), a.mesh.positions.len());
    for w in &a.weights.weights {
        assert!(w.iter().all(|&x| x >= 0.0));
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }
    // Smooth across joints: some vertices blend two or more bones.
    let blended = a.weights.weights.iter().filter(|w| w[1] > 0.1).count();
    assert!(
        blended > a.mesh.positions.len() / 20,
        "only {blended} blended vertices"
    );
}

#[test]
fn leg_weights_never_leak_across_the_gap_to_the_other_leg() {
    use tryon::skeleton::Joint;
    let m = Measurements::preset(Preset::Standard);
    let a = build_parametric(&m, RestPose::A, 4000).unwrap();
    let right: Vec<u16> = [
        Joint::HipRight,
        Joint::KneeRight,
        Joint::AnkleRight,
        Joint::FootRight,
    ]
    .iter()
    .map(|&j| a.rig.kinect[j.index()].unwrap() as u16)
    .collect();
    let below = m.landmarks().crotch_y - 0.05;
    let mut seen = 0;
    for (v, p) in a.mesh.positions.iter().enumerate() {
        if p.x > 0.0 && p.y < below {
            seen += 1;
            let (j, w) = (a.weights.joints[v], a.weights.weights[v]);
            assert!(
                (0..4).all(|k| w[k] == 0.0 || !right.contains(&j[k])),
                "left-leg vertex {v} at {p} weighted to the right leg"
            );
        }
    }
    assert!(seen > 100);
}
