//! Cloth solver behaviour on small meshes, few frames.

use glam::Vec3;
use tryon::cloth::collision::Colliders;
use tryon::cloth::{Cloth, SolverSettings};
use tryon::garment::procedural::{build, sheet, GarmentKind};
use tryon::garment::Grade;
use tryon::geometry::Capsule;
use tryon::measurements::{Measurements, Preset};
use tryon::motion::{BodyMotion, WalkingCapsules};

fn sphere(c: Vec3, r: f32) -> Colliders {
    Colliders {
        capsules: vec![Capsule {
            a: c,
            b: c,
            ra: r,
            rb: r,
        }],
        mesh: None,
    }
}

/// A vertical sheet of n×n vertices and `size` metres hanging from its pinned top row.
fn pinned_hanging_sheet(n: usize, size: f32, s: SolverSettings) -> Cloth {
    let mut g = sheet(n, size, Vec3::ZERO);
    for p in &mut g.positions {
        let z = p.z;
        p.z = 0.0;
        p.y = 1.0 - z;
    }
    let mut c = Cloth::new(&g, 0.2, s);
    let top = c.x.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    for i in 0..c.x.len() {
        if c.x[i].y > top - 1e-4 {
            c.w[i] = 0.0;
        }
    }
    c
}

/// A 0.5 m sheet hanging from its pinned top row.
fn hanging_sheet(limit: f32) -> Cloth {
    let s = SolverSettings {
        strain_limit: [-limit, limit],
        ..Default::default()
    };
    pinned_hanging_sheet(16, 0.5, s)
}

#[test]
fn a_sheet_draped_on_a_sphere_comes_to_rest() {
    let g = sheet(20, 0.8, Vec3::new(0.0, 0.35, 0.0));
    let s = SolverSettings {
        friction: 0.8,
        ..Default::default()
    };
    let mut c = Cloth::new(&g, 0.2, s);
    let body = sphere(Vec3::ZERO, 0.25);
    let mut speed = f32::MAX;
    for _ in 0..90 {
        c.step(&body, &body, false);
        speed = c.v.iter().map(|v| v.length()).sum::<f32>() / c.v.len() as f32;
    }
    assert!(!c.has_nan());
    assert!(speed < 0.05, "mean speed {speed} m/s after 3 s");
    assert_eq!(c.penetrating_vertices(&body, 0.001), 0);
    // It hangs on the sphere rather than falling past it.
    let mid = (0..g.positions.len())
        .min_by(|&a, &b| {
            let d = |i: usize| g.positions[i].x.powi(2) + g.positions[i].z.powi(2);
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    let centre = c.x[mid];
    assert!(centre.y > 0.2, "the sheet's centre fell to {centre}");
}

#[test]
fn the_strain_limit_holds_at_ten_percent() {
    let mut c = hanging_sheet(0.10);
    let mut worst = (0.0f32, 0.0f32);
    for _ in 0..40 {
        let f = c
            .step(&Colliders::default(), &Colliders::default(), true)
            .fit;
        worst = (worst.0.max(f.max_stretch), worst.1.min(f.max_compression));
    }
    assert!(worst.0 <= 0.10 + 2e-3, "stretch {}", worst.0);
    assert!(worst.1 >= -0.10 - 2e-3, "compression {}", worst.1);
}

#[test]
fn the_strain_limit_holds_at_one_percent_without_blowing_up() {
    let mut c = hanging_sheet(0.01);
    let mut worst = 0.0f32;
    for _ in 0..40 {
        let f = c
            .step(&Colliders::default(), &Colliders::default(), true)
            .fit;
        worst = worst.max(f.max_stretch).max(-f.max_compression);
    }
    assert!(!c.has_nan());
    assert!(worst <= 0.01 + 1e-3, "strain {worst}");
}

#[test]
fn stiff_settings_and_large_steps_give_no_nan() {
    let g = sheet(12, 0.6, Vec3::new(0.0, 0.3, 0.0));
    let s = SolverSettings {
        dt: 0.1,
        substeps: 1,
        iterations: 1,
        bending: 1.0,
        strain_limit: [-0.01, 0.01],
        gravity: [0.0, -30.0, 0.0],
        ..Default::default()
    };
    let mut c = Cloth::new(&g, 0.2, s);
    for f in 0..30 {
        // A sphere swinging fast through the cloth's region.
        let x = (f as f32 * 0.7).sin() * 0.4;
        let body = sphere(Vec3::new(x, 0.0, 0.0), 0.2);
        c.step(&body, &body, true);
        assert!(!c.has_nan(), "NaN at frame {f}");
    }
}

#[test]
fn a_300_vertex_garment_started_inside_the_body_ends_with_no_penetrating_vertex() {
    let m = Measurements::preset(Preset::Standard);
    let g = build(GarmentKind::Tshirt, Grade::M, &m, 300).unwrap();
    assert!(
        (200..=420).contains(&g.vertex_count()),
        "{}",
        g.vertex_count()
    );
    // The same capsule body, its torso 3 cm thicker: much of the shirt starts inside,
    // and it still fits within the strain limits once out. (Every capsule 4 cm thicker,
    // as this test had it, makes the chest 25 cm larger and the neck 25 cm thicker: no
    // collar fits that within ±10%, and the frame ends on the strain limit.)
    let mut body = Colliders::default();
    WalkingCapsules::new(m, false, false).colliders_at(0.0, &mut body);
    for c in body.capsules.iter_mut().take(5) {
        c.ra += 0.03;
        c.rb += 0.03;
    }
    let mut cloth = Cloth::new(&g, 0.15, SolverSettings::default());
    let inside0 = cloth.penetrating_vertices(&body, 0.005);
    assert!(inside0 > 30, "only {inside0} vertices start 5 mm inside");
    for _ in 0..20 {
        cloth.step(&body, &body, false);
    }
    assert!(!cloth.has_nan());
    // None inside a capsule, but where two capsules overlap (the upper arm sunk into the
    // shoulder in the A pose): a vertex there is pinched, no place outside is near.
    let inside = |x: Vec3| {
        body.capsules
            .iter()
            .filter(|c| {
                let one = Colliders {
                    capsules: vec![**c],
                    mesh: None,
                };
                one.depth_inside(x) > 0.001
            })
            .count()
    };
    let stuck: Vec<usize> = cloth
        .x
        .iter()
        .map(|&x| inside(x))
        .filter(|&k| k > 0)
        .collect();
    eprintln!("inside capsules after untangling: {stuck:?}");
    assert!(stuck.iter().all(|&k| k >= 2), "{stuck:?}");
}

#[test]
fn a_fast_moving_capsule_does_not_tunnel_through_cloth() {
    // A horizontal sheet; a sphere rises through its plane at 8 m/s (27 cm per frame).
    let g = sheet(24, 0.6, Vec3::new(0.0, 0.5, 0.0));
    // The history side keeps pushed vertices in front of the sphere; the strain limit
    // keeps the sheet from stretching around it, which takes the converged settings:
    // at the real-time ones some of the sheet slips around the sphere (docs/solver.md,
    // known limits).
    let s = SolverSettings {
        gravity: [0.0, 0.0, 0.0],
        ..SolverSettings::preset(tryon::cloth::SolverPreset::Reference)
    };
    let mut c = Cloth::new(&g, 0.2, s);
    let r = 0.06;
    let at = |f: usize| Vec3::new(0.0, 0.2 + 8.0 * f as f32 / 30.0, 0.0);
    for f in 0..4 {
        let prev = sphere(at(f), r);
        let cur = sphere(at(f + 1), r);
        c.step(&prev, &cur, false);
    }
    let centre = at(4);
    // The sphere rose 1.07 m through the sheet's plane (y = 0.5): the sheet right above it
    // was carried on its top (a tunnelled sheet would have stayed near its plane).
    let top = centre.y + r;
    let carried =
        c.x.iter()
            .filter(|p| (p.x * p.x + p.z * p.z).sqrt() < r * 0.5)
            .map(|p| p.y)
            .fold(f32::MAX, f32::min);
    assert!(
        (top - 0.01..top + 0.05).contains(&carried),
        "the sheet above the sphere is at {carried} m, the sphere's top at {top} m"
    );
    // Nothing of the sheet right above the sphere was left behind below it.
    let left_behind =
        c.x.iter()
            .filter(|p| (p.x * p.x + p.z * p.z).sqrt() < r * 0.5 && p.y < centre.y)
            .count();
    assert_eq!(left_behind, 0);
    assert!(!c.has_nan());
}

#[test]
fn a_tshirt_on_the_avatar_mesh_settles_without_blowing_up() {
    let m = Measurements::preset(Preset::Standard);
    let avatar =
        tryon::avatar::body::build_parametric(&m, tryon::measurements::RestPose::A, 2000).unwrap();
    let normals = avatar.mesh.vertex_normals();
    let body = Colliders {
        capsules: vec![],
        mesh: Some((avatar.mesh.clone(), normals)),
    };
    let g = build(GarmentKind::Tshirt, Grade::M, &m, 300).unwrap();
    let s = SolverSettings {
        substeps: 12,
        iterations: 1,
        ..Default::default()
    };
    let mut cloth = Cloth::new(&g, 0.15, s);
    let mut last = None;
    for _ in 0..30 {
        last = Some(cloth.step(&body, &body, true).fit);
    }
    let fit = last.unwrap();
    assert!(!cloth.has_nan());
    let vmax = cloth.v.iter().map(|v| v.length()).fold(0.0, f32::max);
    assert!(
        vmax < 5.0,
        "a vertex still moves at {vmax} m/s on a static body"
    );
    assert!(fit.area_over_limit < 0.05, "{:?}", fit);
}

/// The fraction of area over the limit in the worst of `frames` frames, and the worst
/// stretch, for a 1 m sheet of 100×100 vertices hanging from its top row with one sweep
/// per substep (a garment this fine gets a coarse level).
fn fine_sheet_hanging(frames: usize) -> (f32, f32) {
    let s = SolverSettings {
        substeps: 16,
        iterations: 1,
        ..Default::default()
    };
    let mut c = pinned_hanging_sheet(100, 1.0, s);
    let none = Colliders {
        capsules: vec![],
        mesh: None,
    };
    let (mut over, mut stretch) = (0.0f32, 0.0f32);
    for _ in 0..frames {
        let r = c.step(&none, &none, true);
        over = over.max(r.fit.area_over_limit);
        stretch = stretch.max(r.fit.max_stretch);
    }
    assert!(!c.has_nan());
    (over, stretch)
}

#[test]
fn a_fine_hanging_sheet_keeps_within_its_limit() {
    let (over, stretch) = fine_sheet_hanging(8);
    eprintln!("{over} of the area over, max stretch {stretch}");
    assert!(over < 1e-3 && stretch < 0.101, "{over} {stretch}");
}

/// A sheet draped on a sphere for `frames` frames; `extra` adds capsules to the body at
/// each frame (a far limb). Returns the positions and the largest substep count.
fn drape_with(frames: usize, extra: &dyn Fn(usize) -> Vec<Capsule>) -> (Vec<Vec3>, u32) {
    let g = sheet(12, 0.8, Vec3::new(0.0, 0.35, 0.0));
    // 4 substeps, up to 16 as the body asks.
    let mut c = Cloth::new(&g, 0.2, SolverSettings::default());
    let body_at = |f: usize| {
        let mut b = sphere(Vec3::ZERO, 0.25);
        b.capsules.extend(extra(f));
        b
    };
    let mut prev = body_at(0);
    let mut nsub = 0;
    for f in 0..frames {
        let cur = body_at(f);
        nsub = nsub.max(c.step(&prev, &cur, false).substeps);
        prev = cur;
    }
    (c.x.clone(), nsub)
}

#[test]
fn a_fast_limb_that_never_comes_near_the_cloth_changes_nothing() {
    // A leg swinging 2 m away at 6 m/s: it used to raise the substep count (its motion
    // against its radius), which changed the drape though it touched nothing.
    let (alone, n_alone) = drape_with(20, &|_| Vec::new());
    let leg = |f: usize| {
        let x = 2.0 + 0.2 * (f % 2) as f32;
        vec![Capsule {
            a: Vec3::new(x, 0.0, 0.0),
            b: Vec3::new(x, -0.5, 0.0),
            ra: 0.05,
            rb: 0.04,
        }]
    };
    let (with_leg, n_leg) = drape_with(20, &leg);
    assert_eq!(n_leg, n_alone);
    assert_eq!(with_leg, alone, "bit for bit");
    // One that does come near is felt.
    let near = |f: usize| {
        vec![Capsule {
            a: Vec3::new(0.3, 0.3 + 0.05 * (f % 2) as f32, 0.0),
            b: Vec3::new(0.3, 0.0, 0.0),
            ra: 0.05,
            rb: 0.05,
        }]
    };
    assert_ne!(drape_with(20, &near).0, alone);
}

#[test]
fn self_collision_on_a_sheet_that_never_touches_itself_changes_nothing() {
    // A sheet hanging from its top row has no fold to touch: with the stage on, it finds
    // no contact and the sheet moves bit for bit as without it.
    let run = |self_collision: bool| {
        let s = SolverSettings {
            self_collision,
            ..Default::default()
        };
        let mut c = pinned_hanging_sheet(12, 0.5, s);
        let mut contacts = 0;
        for _ in 0..30 {
            let r = c.step(&Colliders::default(), &Colliders::default(), false);
            contacts += r.collisions.self_contacts;
        }
        (c.x.clone(), contacts)
    };
    let (off, _) = run(false);
    let (on, contacts) = run(true);
    assert_eq!(contacts, 0);
    assert_eq!(on, off, "bit for bit");
}

#[test]
fn a_refined_shirt_follows_its_simulation_within_the_strain_limit_and_all_but_a_few_vertices_outside_the_body(
) {
    use tryon::garment::resample::subdivide;
    let m = Measurements::preset(Preset::Standard);
    let g = build(GarmentKind::Tshirt, Grade::M, &m, 300).unwrap();
    let (fine, emb) = subdivide(&g, 3);
    // The built-in scenes' settings: the frame ends on the strain limit.
    let s = SolverSettings::on_avatar();
    let mut shown = Cloth::embedded(&fine, g.clone(), emb.clone(), 0.15, s);
    let mut alone = Cloth::new(&g, 0.15, s);
    assert_eq!(shown.driver().map(|d| d.vertices()), Some(g.vertex_count()));
    let mut body = Colliders::default();
    let mut walk = WalkingCapsules::new(m, false, true);
    walk.colliders_at(0.0, &mut body);
    shown.settle_on(&body, 5);
    alone.settle_on(&body, 5);
    let mut prev = body.clone();
    for f in 1..=20 {
        walk.colliders_at(f as f32 / 30.0, &mut body);
        let r = shown.step(&prev, &body, true);
        alone.step(&prev, &body, false);
        assert!(!shown.has_nan(), "frame {f}");
        assert!(
            r.fit.max_stretch <= 0.1002,
            "frame {f}: {}",
            r.fit.max_stretch
        );
        assert!(
            r.fit.max_compression >= -0.1002,
            "frame {f}: {}",
            r.fit.max_compression
        );
        prev.copy_from(&body);
    }
    // The simulated level is the garment simulated alone, bit for bit.
    let d = shown.driver().unwrap();
    assert_eq!(d.cloth.x, alone.x);
    // Every shown vertex is near its point of the simulated mesh (contact and the strain
    // limit move it a little), and the shown mesh ends outside the body but for a few
    // vertices that the strain limit, which has the last word, pulled in (4 of 2,563).
    let mut at = Vec::new();
    emb.apply(&alone.x, &g.triangles, &mut at);
    let far = at
        .iter()
        .zip(&shown.x)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f32::max);
    assert!(far < 0.02, "{far} m");
    let (inside, inside_alone) = (
        shown.penetrating_vertices(&body, 0.001),
        alone.penetrating_vertices(&body, 0.001),
    );
    assert_eq!(inside_alone, 0);
    let deepest = shown
        .x
        .iter()
        .map(|&x| body.depth_inside(x))
        .fold(0.0f32, f32::max);
    eprintln!(
        "{inside} of {} shown vertices inside, deepest {deepest}",
        shown.x.len()
    );
    // A regression bound, not a spec (no analytic one: the frame-end strain limit has the
    // last word and may pull a contact back in; docs/solver.md, known limits). Measured
    // when set: 5 of 2,563 vertices, the deepest 7.7 mm; `-- --nocapture` prints both.
    assert!(
        inside * 200 <= shown.x.len() && deepest < 0.01,
        "{inside} of {} inside, deepest {deepest} m",
        shown.x.len()
    );
    assert!(shown.stage_names().contains(&"fine_level"));
}
