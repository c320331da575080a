//! Real garments on real motion (issue 28): the run metrics, garment files as users have
//! them, and any motion as a scene's. Small meshes and few frames; the matrix itself is
//! `tryon bench garments`. Tests that need the assets folder print why they skip.

mod gate;

use std::path::PathBuf;
use tryon::bench::garments::{GarmentCase, GarmentsPlan, MotionCase, RunCase, STANDARD};
use tryon::scene::Scene;
use tryon::simulate::{run_scene, Prepared};

fn data() -> Option<PathBuf> {
    gate::assets_root()
}

fn scene_file(dir: &std::path::Path, text: &str) -> Scene {
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    Scene::from_file(&p).unwrap()
}

fn tshirt_walk(k: usize) -> RunCase {
    RunCase {
        garment: GarmentCase {
            name: "tshirt".into(),
            source: "procedural",
            kind: Some("tshirt".into()),
            file: None,
            vertices: 300,
        },
        motion: MotionCase {
            name: "walk".into(),
            source: "synthetic",
            value: "walk".into(),
        },
        body: STANDARD,
        poses_per_step: k,
        motion_frames: 6,
    }
}

#[test]
fn every_run_reports_the_issues_fields_and_a_skipped_pose_run_its_distance_to_the_every_pose_run() {
    let plan = GarmentsPlan {
        quick: true,
        runs: vec![tshirt_walk(1), tshirt_walk(2)],
        skipped: Vec::new(),
        pictures: None,
        peer: false,
    };
    let r = tryon::bench::garments::run(&plan).unwrap();
    let runs = r["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "{r}");
    for k in [
        "garment",
        "garment_source",
        "motion",
        "motion_source",
        "body",
        "simulated_vertices",
        "poses_per_step",
        "stayed_on",
        "within_limits_fraction",
        "max_strain",
        "penetrating_vertices_last",
        "pinched_vertices_last",
        "median_ms_per_frame",
    ] {
        assert!(runs.iter().all(|x| !x[k].is_null()), "{k} missing: {r}");
    }
    assert!(runs[0].get("rms_vs_every_pose_mm").is_none());
    let rms = runs[1]["rms_vs_every_pose_mm"].as_f64().unwrap();
    assert!(rms.is_finite() && rms >= 0.0, "{rms}");
    // Both end at the same motion time: 6 poses in 6 steps, or in 3.
    assert_eq!(runs[0]["steps"], 6);
    assert_eq!(runs[1]["steps"], 3);
}

#[test]
fn the_every_pose_run_is_zero_millimetres_from_itself() {
    let scene = tshirt_walk(1).scene();
    let last = || {
        let mut p = Prepared::new(&scene).unwrap();
        p.settle(tryon::drive::SETTLE_FRAMES);
        for _ in 0..6 {
            p.step_poses(1);
        }
        p.cloth.x
    };
    let (a, b) = (last(), last());
    assert_eq!(tryon::bench::body_measure::rms_distance(&a, &b), 0.0);
}

#[test]
fn a_bvh_capture_is_a_scenes_motion_and_simulate_reports_the_bench_fields() {
    let Some(d) = data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let bvh = d.join("mocap/bvh/cmu/131_01.bvh");
    let s = scene_file(
        dir.path(),
        &format!(
            "name = 'cmu'\n[body]\nmotion = '{}'\n[garment]\nvertices = 300\n",
            bvh.display()
        ),
    );
    let mut p = Prepared::new(&s).unwrap();
    let r = run_scene(&s, &mut p, 4, None).unwrap();
    assert_eq!(r.summary["motion_source"], "bvh");
    assert_eq!(r.summary["motion"], "131_01");
    for k in [
        "stayed_on",
        "within_limits_fraction",
        "max_strain",
        "penetrating_vertices_last",
        "pinched_vertices_last",
        "median_ms_per_frame",
    ] {
        assert!(!r.summary[k].is_null(), "{k}: {}", r.summary);
    }
    assert_eq!(r.metrics.frames, 4);
    // The same file named relative to the assets folder.
    let s = scene_file(
        dir.path(),
        "name = 'cmu'\n[body]\nmotion = 'mocap/bvh/cmu/131_01.bvh'\n[garment]\nvertices = 300\n",
    );
    assert!(Prepared::new(&s).is_ok());
}

#[test]
fn a_missing_motion_file_and_an_unknown_extension_are_named_in_the_error() {
    let dir = tempfile::tempdir().unwrap();
    for (motion, want) in [
        ("no-such-walk.bvh", "no-such-walk.bvh"),
        ("walk.fbx", ".fbx"),
        ("moonwalk", "moonwalk"),
    ] {
        let s = scene_file(
            dir.path(),
            &format!("name = 'bad'\n[body]\nmotion = '{motion}'\n[garment]\nvertices = 300\n"),
        );
        let e = Prepared::new(&s).err().expect("refused").to_string();
        assert!(e.contains("body.motion") && e.contains(want), "{e}");
    }
    let s = scene_file(
        dir.path(),
        "name = 'bad'\n[garment]\nfile = 'x.obj'\nup = 'w'\n",
    );
    let e = s.load_options().unwrap_err().to_string();
    assert!(e.contains("garment.up") && e.contains("`w`"), "{e}");
}

#[test]
fn a_berkeley_pair_goes_on_the_torso_as_its_combined_file_does() {
    let Some(d) = data() else { return };
    let m = tryon::measurements::Measurements::preset(tryon::measurements::Preset::Standard);
    let j = m.rest_joints(tryon::measurements::RestPose::A);
    let dir = d.join("garments/berkeley/Garments/tshirt/coarse");
    let placed = |file: &str| {
        let mut s = Scene::default();
        s.garment.file = Some(dir.join(file));
        s.garment.vertices = 100_000;
        let g = s.garment().unwrap();
        let c = g.positions.iter().copied().sum::<glam::Vec3>() / g.vertex_count() as f32;
        let top = g.positions.iter().map(|p| p.y).fold(f32::MIN, f32::max);
        (c, top)
    };
    let (c, top) = placed("tshirt-m.obj");
    let (c2, _) = placed("tshirt.obj");
    let chest = j[tryon::skeleton::Joint::SpineMid.index()];
    let shoulder = j[tryon::skeleton::Joint::ShoulderLeft.index()];
    assert!((top - shoulder.y - 0.04).abs() < 1e-3, "top {top}");
    assert!(c.x.abs() < 0.05 && c.z.abs() < 0.05, "centroid {c}");
    assert!(
        c.y > chest.y - 0.15 && c.y < shoulder.y,
        "centroid {c} against the chest {chest}"
    );
    assert!(c.distance(c2) < 0.03, "pair {c} against combined {c2}");
    // Pants hang from the waist.
    let mut s = Scene::default();
    s.garment.file = Some(d.join("garments/berkeley/Garments/pants/isotropic/pants-iso.obj"));
    s.garment.vertices = 100_000;
    assert!(s.legwear().unwrap());
    let g = s.garment().unwrap();
    let top = g.positions.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    assert!((top - tryon::scene::waist_height(&j) - 0.02).abs() < 1e-3);
}

#[test]
fn a_makehuman_garment_obj_in_decimetres_is_read_in_metres() {
    let Some(d) = data() else { return };
    let p = d.join("garments/makehuman/male_casualsuit04/male_casualsuit04.obj");
    let l = tryon::garment::load_with(&p, &Default::default()).unwrap();
    assert_eq!(l.kind, tryon::garment::FileKind::Plain);
    assert_eq!(l.frame.metres_per_unit, 0.1);
    let ys: Vec<f32> = l.garment.positions.iter().map(|p| p.y).collect();
    let h =
        ys.iter().cloned().fold(f32::MIN, f32::max) - ys.iter().cloned().fold(f32::MAX, f32::min);
    assert!((1.0..2.0).contains(&h), "{h} m tall");
    // Stated in the scene, the unit wins.
    let mut s = Scene::default();
    s.garment.file = Some(p);
    s.garment.units = Some("m".into());
    assert_eq!(s.load_options().unwrap().metres_per_unit, Some(1.0));
}

#[test]
fn downsampling_keeps_berkeley_seams_and_gives_a_makehuman_garment_its_coarse_shape_at_rest() {
    let Some(d) = data() else { return };
    let t = tryon::garment::load(
        &d.join("garments/berkeley/Garments/tshirt/isotropic/tshirt-iso.obj"),
        None,
    )
    .unwrap();
    assert!(
        t.panels.len() > 1,
        "one chart per pattern piece: {}",
        t.panels.len()
    );
    let down = tryon::garment::downsample::downsample(&t, 2000).unwrap();
    let mut panels: Vec<u16> = down.tri_panel.clone();
    panels.sort_unstable();
    panels.dedup();
    assert_eq!(panels.len(), t.panels.len());
    let suit = tryon::garment::load(
        &d.join("garments/makehuman/male_casualsuit02/male_casualsuit02.mhclo"),
        None,
    )
    .unwrap();
    assert!(tryon::garment::downsample::is_rest_shape(&suit));
    let coarse = tryon::garment::downsample::downsample(&suit, 1500).unwrap();
    assert!(coarse.vertex_count() <= 1500);
    assert!(tryon::garment::downsample::is_rest_shape(&coarse));
}

#[test]
fn a_mhclo_garment_is_a_fit_input_on_the_makehuman_body_it_is_bound_to() {
    let Some(d) = data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(["--assets", &d.display().to_string(), "fit", "--garment"])
        .arg(d.join("garments/makehuman/male_casualsuit04/male_casualsuit04.mhclo"))
        .args(["--target-body", "standard", "--json", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Fitted or not (the solver's business), the fit ran on the garment as bound.
    let line = stdout.lines().rev().find(|l| l.starts_with('{'));
    let j: serde_json::Value = serde_json::from_str(line.unwrap_or("{}")).unwrap();
    assert_eq!(j["reference"], "makehuman", "{stdout}\n{stderr}");
    assert_eq!(j["garment_vertices"], 1696, "{stdout}\n{stderr}");
    assert!(dir.path().join("fitted.obj").is_file());
}

#[test]
fn the_sim_takes_a_garment_file_over_its_scenes_garment() {
    let Some(d) = data() else { return };
    let f = d.join("garments/berkeley/Garments/tshirt/coarse/tshirt.obj");
    let sim = tryon::pipeline::build_scene_sim_with("tshirt", None, Some(&f)).unwrap();
    assert_eq!(sim.garment_name, "tshirt");
    // The coarse file's 330 vertices, each triangle split in four towards the scene's
    // 2,000 (tryon::garment::resample::refine_factor: k = 2).
    assert_eq!(tryon::garment::resample::refine_factor(330, 2000), Some(2));
    assert_eq!(sim.cloth.vertex_count(), 1266);
}

#[test]
fn procedural_pants_fit_their_body_and_a_berkeley_waistband_too_small_for_it_is_tried_on_one_it_fits(
) {
    // Procedural legwear is cut for the scene's body: its waistband fits it.
    let s = Scene::builtin("pants-walk").unwrap();
    let e = s
        .waist_ease_at_rest()
        .unwrap()
        .expect("legwear has a waistband");
    assert!(e.fits(0.1) && e.ease.abs() < 0.05, "{e:?}");
    assert!(
        Scene::builtin("tshirt-walk")
            .unwrap()
            .waist_ease_at_rest()
            .unwrap()
            .is_none(),
        "a top has no waistband ease"
    );
    let Some(d) = data() else { return };
    let g = GarmentCase {
        name: "berkeley/pants-iso".into(),
        source: "berkeley",
        kind: None,
        file: Some(d.join("garments/berkeley/Garments/pants/isotropic/pants-iso.obj")),
        // The matrix's resolution: coarser, the band's rest comes out shorter (-5.1% at 500).
        vertices: 2000,
    };
    let walk = MotionCase {
        name: "walk".into(),
        source: "synthetic",
        value: "walk".into(),
    };
    let on = |body| {
        RunCase {
            garment: g.clone(),
            motion: walk.clone(),
            body,
            poses_per_step: 1,
            motion_frames: 2,
        }
        .scene()
        .waist_ease_at_rest()
        .unwrap()
        .unwrap()
    };
    // The library's pants are sized for a slimmer body than the standard one (0.80 m waist).
    let standard = on(STANDARD);
    assert!(!standard.fits(0.1), "{standard:?}");
    let b = tryon::bench::garments::sized_body(&g, &walk, 2);
    assert_eq!(b, tryon::bench::garments::SLIM);
    let slim = on(b);
    assert!(slim.fits(0.1) && slim.ease > standard.ease, "{slim:?}");
}
