//! The real sim stages on a short piece of the checked-in walk.

use tryon::drive::{DriverOptions, SceneSim};
use tryon::pipeline::build_scene_sim;
use tryon::process::source::{pose_payload, ReplaySource};
use tryon::process::{PoseSource, SimStages, SourcePoll};
use tryon::recording::default_recording;

fn poses(n: usize) -> Vec<tryon::payload::PosePayload> {
    let mut src = ReplaySource::open(&default_recording(), false).unwrap();
    let mut out = Vec::new();
    while out.len() < n {
        match src.poll().unwrap() {
            SourcePoll::Frame(f) => out.push(f.bodies[0]),
            _ => break,
        }
    }
    out
}

#[test]
fn the_garment_follows_the_walking_avatar_without_nan_or_penetration() {
    let mut sim = build_scene_sim("tshirt", None).unwrap();
    let layout = sim.layout();
    assert!(layout.vertex_count > 1500, "{}", layout.vertex_count);
    let start: Vec<_> = sim.positions().to_vec();
    let t = std::time::Instant::now();
    let ps = poses(20);
    for p in &ps {
        let out = sim.step(p, 1.0 / 30.0);
        assert_eq!(out.positions.len(), layout.vertex_count);
        assert_eq!(out.strain.len(), layout.triangles.len());
        assert!(out.positions.iter().all(|v| v.is_finite()));
    }
    eprintln!(
        "{} steps in {:.1} ms; timers {:?}",
        ps.len(),
        t.elapsed().as_secs_f64() * 1e3,
        sim.driver.timers
    );
    let moved = sim
        .positions()
        .iter()
        .zip(&start)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0f32, f32::max);
    assert!(moved > 0.005, "the garment did not move: {moved}");
    // The garment stays on the avatar: its centre near the spine, nothing flung away.
    let spine = sim.driver.pose.world_positions[tryon::skeleton::Joint::SpineMid.index()];
    let n = sim.positions().len() as f32;
    let centre = sim.positions().iter().copied().sum::<glam::Vec3>() / n;
    assert!(
        centre.distance(spine) < 0.25,
        "garment centre {centre} vs spine {spine}"
    );
    let far = sim
        .positions()
        .iter()
        .filter(|p| p.distance(spine) > 1.0)
        .count();
    assert_eq!(
        far, 0,
        "{far} garment vertices more than 1 m from the spine"
    );
    let mut c = tryon::cloth::collision::Colliders::default();
    sim.driver.colliders_into(&mut c);
    let pen = sim.cloth.penetrating_vertices(&c, 0.01);
    assert!(
        pen < layout.vertex_count / 20,
        "{pen} vertices inside the body"
    );
    // The body payload is the retargeted pose: finite, unit rotations.
    let b = sim.driver.body_payload(1);
    assert!(
        (0..25).all(|j| b.position(j).is_finite() && (b.rotation(j).length() - 1.0).abs() < 1e-3)
    );
}

#[test]
fn a_pose_payload_round_trips_through_the_driver_frame() {
    let p = poses(1)[0];
    let f = tryon::drive::pose_frame_from_payload(&p, 3, 99);
    assert_eq!(pose_payload(&f), p);
    let _ = SceneSim::new;
    let _ = DriverOptions::default();
}

#[test]
fn a_user_of_other_measurements_starts_in_the_standard_garment_fitted_onto_their_avatar() {
    use tryon::garment::procedural::{build, GarmentKind};
    use tryon::garment::Grade;
    use tryon::measurements::{Measurements, Preset};
    let sim = build_scene_sim("tshirt", Some("slim")).unwrap();
    let area: f32 = sim.cloth.rest.iter().map(|r| r.area).sum();
    let n = sim.cloth.x.len();
    let standard = build(
        GarmentKind::Tshirt,
        Grade::M,
        &Measurements::preset(Preset::Standard),
        2000,
    )
    .unwrap()
    .material_area();
    let cut_for_slim = build(
        GarmentKind::Tshirt,
        Grade::M,
        &Measurements::preset(Preset::Slim),
        2000,
    )
    .unwrap()
    .material_area();
    // The grade is the standard body's (the paper's transfer), not re-cut for the user.
    assert!(
        (area - standard).abs() < 1e-3 * standard,
        "{area} vs {standard}"
    );
    assert!((cut_for_slim - standard).abs() > 0.02 * standard);
    assert!(sim.positions().iter().all(|p| p.is_finite()));
    assert!(n > 1500);
}

#[test]
fn the_sim_stages_of_a_refined_scene_send_the_refined_garment_fitted_onto_the_avatar() {
    // A slim user: the sim fits the standard shirt onto the avatar, then refines it.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("refined.toml");
    std::fs::write(
        &p,
        "name = 'refined'\n[garment]\nvertices = 300\nrefine = 2\n",
    )
    .unwrap();
    let mut sim = build_scene_sim(p.to_str().unwrap(), Some("slim")).unwrap();
    let simulated = sim.cloth.driver().expect("a simulated level").vertices();
    let layout = sim.layout();
    assert_eq!(layout.vertex_count, sim.cloth.vertex_count());
    assert!(
        layout.vertex_count > 3 * simulated,
        "{} of {simulated}",
        layout.vertex_count
    );
    for p in &poses(5) {
        let out = sim.step(p, 1.0 / 30.0);
        assert_eq!(out.positions.len(), layout.vertex_count);
        assert_eq!(out.strain.len(), layout.triangles.len());
        assert!(out.positions.iter().all(|v| v.is_finite()));
    }
    assert!(sim.cloth.stage_names().contains(&"fine_level"));
}
