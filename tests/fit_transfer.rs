//! The fitting pipeline end to end on small meshes (a few hundred garment vertices).

use tryon::fit::align::KinectPose;
use tryon::fit::measure::rms_distance;
use tryon::fit::{fit, Body, FitOptions, FitOutcome};
use tryon::garment::procedural::{build, GarmentKind};
use tryon::garment::{Garment, Grade};
use tryon::measurements::{Measurements, Preset, RestPose};
use tryon::skeleton::Joint;

fn body(p: Preset) -> Body {
    let m = Measurements::preset(p);
    let av = tryon::avatar::body::build_parametric(&m, RestPose::A, 4000).unwrap();
    Body::at_rest(&format!("{p:?}"), av)
}

fn tshirt(grade: Grade, cut_for: Preset) -> Garment {
    build(
        GarmentKind::Tshirt,
        grade,
        &Measurements::preset(cut_for),
        600,
    )
    .unwrap()
}

fn quick() -> FitOptions {
    FitOptions {
        restore_steps: Some(15),
        ..FitOptions::default()
    }
}

#[test]
fn a_fit_between_two_parametric_bodies_ends_with_no_penetrating_vertex_and_the_area_within_one_percent(
) {
    let (r, t) = (body(Preset::Standard), body(Preset::Slim));
    let out = fit(&tshirt(Grade::M, Preset::Standard), &r, &t, &quick()).unwrap();
    let rep = &out.report;
    assert_eq!(rep.penetrating_vertices, 0, "{rep:?}");
    assert!(rep.area_change.abs() <= 0.01, "{rep:?}");
    // ... and it is not stretched to fit the slimmer body either.
    assert!(rep.world_area_change.abs() <= 0.01, "{rep:?}");
    assert!(rep.within_limits_fraction >= 0.99, "{rep:?}");
    assert!(rep.fitted, "{:?}", rep.failure);
    // The grade is kept: the rest state is the one the garment came with.
    let g = tshirt(Grade::M, Preset::Standard);
    assert_eq!(out.garment.tri_uv, g.tri_uv);
    assert!(out.garment.positions.iter().all(|p| p.is_finite()));
}

#[test]
fn the_loop_transfer_returns_within_5_mm() {
    let (a, b, c) = (
        body(Preset::Standard),
        body(Preset::Slim),
        body(Preset::Strong),
    );
    let o = quick();
    let first = fit(&tshirt(Grade::L, Preset::Standard), &a, &a, &o).unwrap();
    let on_b = fit(&first.garment, &a, &b, &o).unwrap();
    let on_c = fit(&on_b.garment, &b, &c, &o).unwrap();
    let back = fit(&on_c.garment, &c, &a, &o).unwrap();
    let rms = rms_distance(&first.garment.positions, &back.garment.positions);
    println!(
        "loop standard → slim → strong → standard: {:.2} mm RMS",
        rms * 1e3
    );
    assert!(rms <= 0.005, "loop RMS {:.2} mm", rms * 1e3);
}

#[test]
fn a_garment_far_too_small_ends_with_a_clear_report_not_a_hang() {
    let (r, t) = (body(Preset::Child), body(Preset::Strong));
    let out = fit(&tshirt(Grade::S, Preset::Child), &r, &t, &quick()).unwrap();
    let rep = &out.report;
    assert!(!rep.fitted);
    // Too small, measured here: the shirt's widest girth (sections of its mesh every
    // centimetre) against the strong body's chest girth.
    let g = tshirt(Grade::S, Preset::Child);
    let mesh = tryon::geometry::TriMesh {
        positions: g.positions.clone(),
        triangles: g.triangles.clone(),
    };
    let (lo, hi) = g
        .positions
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    // The torso's loop (around the shirt's vertical axis), from the hem to 60% of its
    // height: below the armholes, where a section would take in the sleeves.
    let c = g.positions.iter().copied().sum::<glam::Vec3>() / g.positions.len() as f32;
    let widest = (0..((hi - lo) * 60.0) as usize)
        .filter_map(|k| {
            let y = lo + 0.005 + 0.01 * k as f32;
            tryon::avatar::measure::body_loop(&mesh, y, glam::Vec2::new(c.x, c.z))
        })
        .map(|l| tryon::avatar::measure::perimeter(&l))
        .fold(0.0f32, f32::max);
    let chest = Measurements::preset(Preset::Strong).chest;
    eprintln!("widest girth of the shirt {widest:.3} m, chest {chest} m");
    assert!(
        widest < 0.9 * chest,
        "widest girth {widest} m, chest {chest} m"
    );
    // ... and the report says so, in those words.
    let why = rep.failure.as_deref().unwrap_or("");
    assert!(why.contains("too small for this body"), "{why}");
    // Bounded: the stages stop at their frame limits (not a hang, however long they take).
    let o = quick();
    assert!(rep.frames_untangle <= o.untangle_frames.1 && rep.frames_drape <= o.drape_frames.1);
}

#[test]
fn the_demo_fast_path_puts_the_default_shirt_on_the_users_avatar_without_resizing_it() {
    let user = body(Preset::Slim);
    let out = tryon::fit::fit_default_scene(&user.avatar, "user", 600).unwrap();
    let rep = &out.report;
    assert_eq!(rep.garment, "tshirt-M");
    assert_eq!(rep.penetrating_vertices, 0, "{rep:?}");
    assert_eq!(rep.off_body_vertices, 0, "{rep:?}");
    assert_eq!(
        out.garment.tri_uv,
        tshirt(Grade::M, Preset::Standard).tri_uv
    );
    assert!(rep.frames_untangle <= 60 && rep.frames_drape <= 60);
}

/// The loop's first leg, for `fitting_a_fitted_shirt_again_onto_the_same_body_...`.
fn refit_rms() -> f32 {
    let a = body(Preset::Standard);
    let o = quick();
    let first = fit(&tshirt(Grade::M, Preset::Standard), &a, &a, &o).unwrap();
    let again = fit(&first.garment, &a, &a, &o).unwrap();
    rms_distance(&first.garment.positions, &again.garment.positions)
}

#[test]
fn fitting_a_fitted_shirt_again_onto_the_same_body_leaves_it_where_it_was() {
    // The substep-end friction holds what the sweeps would slide along the skin: with
    // the body's own collision mesh and the fit's damping the shirt must stay within 1 mm.
    let with = refit_rms();
    eprintln!("refit RMS: {:.2} mm", with * 1e3);
    assert!(
        with <= 0.001,
        "refit moved the shirt {:.2} mm RMS",
        with * 1e3
    );
}

#[test]
fn a_fitted_shirt_keeps_the_shape_it_was_made_in_as_its_bending_rest_through_its_obj() {
    let (r, t) = (body(Preset::Standard), body(Preset::Slim));
    let g = tshirt(Grade::M, Preset::Standard);
    let out = fit(&g, &r, &t, &quick()).unwrap();
    // Moved onto the slim body, built as cut for the standard one.
    assert_eq!(out.garment.built, g.positions);
    assert_ne!(out.garment.positions, g.positions);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fitted.obj");
    tryon::fit::output::write_obj(&out.garment, &path).unwrap();
    let back = tryon::garment::obj::load_tryon(&path).unwrap();
    let far = |a: &[glam::Vec3], b: &[glam::Vec3]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| p.distance(*q))
            .fold(0.0f32, f32::max)
    };
    assert_eq!(back.built.len(), g.positions.len());
    assert!(far(&back.built, &g.positions) < 1e-5);
    assert!(far(&back.positions, &out.garment.positions) < 1e-5);
    // A second fit keeps it too: the folds of the first are not its rest.
    let again = fit(&back, &t, &r, &quick()).unwrap();
    assert!(far(&again.garment.built, &g.positions) < 1e-5);
    // A built shape that does not match the vertices is refused, by name.
    let mut bad = back.clone();
    bad.built.pop();
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("built shape"), "{e}");
}

fn centre(p: &[glam::Vec3]) -> glam::Vec3 {
    p.iter().copied().sum::<glam::Vec3>() / p.len() as f32
}

/// The standard body's shirt fitted onto it, then onto the same body moved by `change`
/// (reached in the restore): the two poses and the two fits, the second fitted.
fn fit_then_move(
    change: impl FnOnce(&mut KinectPose),
) -> (KinectPose, FitOutcome, KinectPose, FitOutcome) {
    let a = body(Preset::Standard);
    let mut pose = a.pose;
    change(&mut pose);
    let moved = a.clone().posed(pose);
    let o = quick();
    assert!(o.hold_mirror_slip);
    let on_a = fit(&tshirt(Grade::M, Preset::Standard), &a, &a, &o).unwrap();
    let on_moved = fit(&on_a.garment, &a, &moved, &o).unwrap();
    assert!(on_moved.report.fitted, "{:?}", on_moved.report.failure);
    (a.pose, on_a, pose, on_moved)
}

#[test]
fn the_sideways_slip_hold_lets_a_body_that_steps_sideways_in_its_restore_carry_its_shirt() {
    // The hold takes out the garment's sideways motion over the skin, not over the world:
    // a target standing 8 cm to the side is reached in the restore (the root moves), and
    // the shirt must arrive on it as centred as it was on the reference.
    let (a, on_a, pose, on_moved) = fit_then_move(|p| p.root.x += 0.08);
    let offset = |out: &FitOutcome, root_x: f32| centre(&out.garment.positions).x - root_x;
    let (before, after) = (offset(&on_a, a.root.x), offset(&on_moved, pose.root.x));
    println!(
        "shirt centre off the root: {:.2} mm on the reference, {:.2} mm on the moved body",
        before * 1e3,
        after * 1e3
    );
    assert!((after - before).abs() < 0.002, "{before} → {after}");
}

/// The least-squares turn about the vertical axis (radians) that takes `a` to `b`, both
/// about their own centres.
fn turn_about_vertical(a: &[glam::Vec3], b: &[glam::Vec3]) -> f32 {
    let (ca, cb) = (centre(a), centre(b));
    let (mut sin, mut cos) = (0.0f32, 0.0f32);
    for (p, q) in a.iter().zip(b) {
        let (u, v) = (*p - ca, *q - cb);
        // A turn by θ about +y takes (x, z) to (x cos θ + z sin θ, −x sin θ + z cos θ).
        sin += u.z * v.x - u.x * v.z;
        cos += u.x * v.x + u.z * v.z;
    }
    sin.atan2(cos)
}

#[test]
fn the_slip_hold_lets_a_body_that_turns_in_its_restore_turn_its_shirt_with_it() {
    // The turn about the body's vertical axis is held over the skin as well: a target
    // turned 20° is reached in the restore (the root turns), and the shirt must turn
    // with it, not stay facing where the reference faced.
    let turn = 20f32.to_radians();
    let (_, on_a, _, on_turned) = fit_then_move(|p| {
        let root = Joint::SpineBase.index();
        p.local[root] = glam::Quat::from_rotation_y(turn) * p.local[root];
    });
    let got = turn_about_vertical(&on_a.garment.positions, &on_turned.garment.positions);
    println!(
        "shirt turned {:.2}° with a body turned {:.0}°",
        got.to_degrees(),
        turn.to_degrees()
    );
    assert!(
        (got - turn).abs() < 0.5f32.to_radians(),
        "{got} against {turn}"
    );
}

#[test]
fn a_restore_friction_that_is_not_a_friction_coefficient_is_refused_by_name() {
    let a = body(Preset::Standard);
    let g = tshirt(Grade::M, Preset::Standard);
    for bad in [f32::NAN, -0.5] {
        let o = FitOptions {
            restore_friction: bad,
            ..quick()
        };
        let e = fit(&g, &a, &a, &o).err().expect("refused");
        assert!(e.to_string().contains("restore_friction"), "{e}");
    }
}
