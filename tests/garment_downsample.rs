//! Downsampling any garment (issue 4, resolution): material area, outlines, seams, and
//! the fine mesh shown on the coarse one.

mod gate;

use std::path::PathBuf;
use tryon::garment::downsample::downsample;
use tryon::garment::procedural::{build, GarmentKind};
use tryon::garment::resample::Embedding;
use tryon::garment::{Garment, Grade};
use tryon::measurements::{Measurements, Preset};

/// Edges used by one triangle: (count, total length).
fn outline(g: &Garment) -> (usize, f32) {
    let mut e: Vec<(u32, u32)> = g
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    e.sort_unstable();
    let mut n = 0;
    let mut len = 0.0;
    let mut i = 0;
    while i < e.len() {
        let mut j = i + 1;
        while j < e.len() && e[j] == e[i] {
            j += 1;
        }
        if j - i == 1 {
            n += 1;
            len += g.positions[e[i].0 as usize].distance(g.positions[e[i].1 as usize]);
        }
        i = j;
    }
    (n, len)
}

/// The garment's boundary edges (on one triangle only), as segments.
fn boundary_edges(g: &Garment) -> Vec<(glam::Vec3, glam::Vec3)> {
    let mut count = std::collections::HashMap::new();
    for t in &g.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    count
        .into_iter()
        .filter(|&(_, n)| n == 1)
        .map(|((a, b), _)| (g.positions[a as usize], g.positions[b as usize]))
        .collect()
}

fn distance_to_segment(p: glam::Vec3, a: glam::Vec3, b: glam::Vec3) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-20)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// Vertices on triangles of two panels or more (the seams).
fn seam_vertices(g: &Garment) -> usize {
    let mut first = vec![u16::MAX; g.vertex_count()];
    let mut seam = vec![false; g.vertex_count()];
    for (t, tri) in g.triangles.iter().enumerate() {
        for &v in tri {
            let p = g.tri_panel[t];
            if first[v as usize] == u16::MAX {
                first[v as usize] = p;
            } else if first[v as usize] != p {
                seam[v as usize] = true;
            }
        }
    }
    seam.iter().filter(|&&s| s).count()
}

/// The Berkeley isotropic T-shirt (3,546 vertices), or None with the skip reason printed.
fn berkeley_tshirt() -> Option<PathBuf> {
    gate::asset("garments/berkeley/Garments/tshirt/isotropic/tshirt-iso.obj")
}

fn check(fine: &Garment, target: usize) -> Garment {
    let coarse = downsample(fine, target).unwrap();
    let n = coarse.vertex_count();
    assert!(
        n <= target && n * 20 >= target * 19,
        "{n} vertices for {target}"
    );
    let (a, b) = (fine.material_area(), coarse.material_area());
    assert!((a - b).abs() / a < 0.01, "{}: {a} m² → {b} m²", fine.name);
    // The outline's vertices only slide along it: every coarse outline vertex lies on the
    // fine outline, so the coarse outline is inscribed in the fine one and no longer than
    // it (chords of its wiggles, a procedural cut-out's steps: 2.2-2.3% shorter at 500).
    let (lf, lc) = (outline(fine).1, outline(&coarse).1);
    assert!(lc <= lf * (1.0 + 1e-5), "outline {lf} m → {lc} m");
    let segments = boundary_edges(fine);
    for v in boundary_edges(&coarse)
        .into_iter()
        .flat_map(|(a, b)| [a, b])
    {
        let off = segments
            .iter()
            .map(|&(a, b)| distance_to_segment(v, a, b))
            .fold(f32::MAX, f32::min);
        assert!(
            off < 1e-4,
            "{}: an outline vertex {off} m off the fine outline",
            fine.name
        );
    }
    // Every triangle is a proper one in the pattern.
    for t in 0..coarse.triangles.len() {
        assert!(coarse.material_area_of(t) > 0.0, "triangle {t} flipped");
    }
    // The fine mesh shown on the coarse one stays on it, each vertex on a coarse
    // triangle of its own panel (material space, so the two sleeves never swap).
    let emb = Embedding::new(fine, &coarse);
    let mut panels_of = vec![Vec::new(); fine.vertex_count()];
    for (t, tri) in fine.triangles.iter().enumerate() {
        for &v in tri {
            panels_of[v as usize].push(fine.tri_panel[t]);
        }
    }
    for (v, &t) in emb.triangle.iter().enumerate() {
        let p = coarse.tri_panel[t as usize];
        assert!(
            panels_of[v].contains(&p),
            "vertex {v} on panel {p}, its own {:?}",
            panels_of[v]
        );
    }
    let worst = emb.max_error(fine, &coarse);
    // (within 3 cm, as for a re-cut: where a coarse triangle spans a curved stretch)
    assert!(worst < 0.03, "fine mesh {worst} m off the coarse one");
    coarse
}

#[test]
fn a_fine_procedural_shirt_downsampled_to_500_vertices_keeps_its_area_outline_and_seams() {
    let m = Measurements::preset(Preset::Standard);
    let fine = build(GarmentKind::Tshirt, Grade::M, &m, 8000).unwrap();
    let coarse = check(&fine, 500);
    assert_eq!(coarse.panels, fine.panels);
    for p in 0..fine.panels.len() as u16 {
        assert!(coarse.tri_panel.contains(&p), "panel {p} lost");
    }
    assert!(seam_vertices(&coarse) > 0, "the seams came apart");
}

#[test]
fn the_berkeley_tshirt_downsamples_from_3546_to_300_1000_and_2000_vertices() {
    let Some(p) = berkeley_tshirt() else { return };
    let fine = tryon::garment::load(&p, None).unwrap();
    assert_eq!(fine.vertex_count(), 3546);
    for target in [300, 1000, 2000] {
        check(&fine, target);
    }
}

#[test]
fn a_fitted_garment_downsamples_to_the_coarse_mesh_of_the_garment_as_made_and_keeps_its_built_shape(
) {
    let m = Measurements::preset(Preset::Standard);
    let made = build(GarmentKind::Tshirt, Grade::M, &m, 2000).unwrap();
    // Moved into "folds": a wave that would reorder the shortest edges.
    let folded: Vec<_> = made
        .positions
        .iter()
        .map(|p| *p + glam::Vec3::new(0.02 * (40.0 * p.y).sin(), 0.0, 0.015 * (30.0 * p.x).cos()))
        .collect();
    let fitted = made.moved_to(folded.clone());
    let a = downsample(&made, 600).unwrap();
    let b = downsample(&fitted, 600).unwrap();
    assert_eq!(a.triangles, b.triangles, "another coarse mesh");
    assert_eq!(a.tri_uv, b.tri_uv);
    assert!(
        a.built.is_empty(),
        "a garment as made needs no separate built shape"
    );
    assert_eq!(b.built, a.positions, "the built shape of the kept vertices");
    // The kept vertices sit where the fit left them.
    for (p, q) in b.positions.iter().zip(&b.built) {
        let i = made.positions.iter().position(|x| x == q).unwrap();
        assert_eq!(*p, folded[i]);
    }
    b.validate().unwrap();
}

#[test]
fn a_garment_with_fewer_vertices_than_the_target_comes_back_unchanged_and_an_absurd_target_is_refused(
) {
    let m = Measurements::preset(Preset::Standard);
    let g = build(GarmentKind::Skirt, Grade::M, &m, 400).unwrap();
    let same = downsample(&g, 10_000).unwrap();
    assert_eq!(same.positions, g.positions);
    let e = downsample(&g, 3).unwrap_err().to_string();
    assert!(e.contains("below 50"), "{e}");
}

#[test]
fn a_scene_naming_a_fine_garment_file_simulates_it_at_the_scenes_vertex_count() {
    let Some(p) = berkeley_tshirt() else { return };
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("berkeley.toml");
    std::fs::write(
        &scene,
        format!(
            "[garment]\nfile = \"{}\"\nvertices = 800\n",
            p.display().to_string().replace('\\', "/")
        ),
    )
    .unwrap();
    let s = tryon::scene::Scene::from_file(&scene).unwrap();
    let g = s.garment().unwrap();
    assert!(
        (760..=800).contains(&g.vertex_count()),
        "{}",
        g.vertex_count()
    );
    // The solver runs that garment: the same vertices, a few frames on the walking body,
    // finite and still where it was put (its centroid within 5 cm).
    let mut p = tryon::simulate::Prepared::new(&s).unwrap();
    assert_eq!(p.cloth.x.len(), g.vertex_count());
    p.settle(3);
    // Relative to the spine: the body walks.
    let on_spine = |p: &tryon::simulate::Prepared| {
        let spine = p.motion.joint_pose().unwrap().world_positions
            [tryon::skeleton::Joint::SpineMid.index()];
        p.cloth.x.iter().copied().sum::<glam::Vec3>() / p.cloth.x.len() as f32 - spine
    };
    let start = on_spine(&p);
    for _ in 0..5 {
        p.step();
    }
    assert!(p.cloth.x.iter().all(|v| v.is_finite()));
    let moved = on_spine(&p).distance(start);
    assert!(
        moved < 0.05,
        "the garment's centroid moved {moved} m in 5 frames"
    );
}

#[test]
fn a_coarse_garment_file_is_refined_by_the_split_that_comes_nearest_the_target() {
    assert_eq!(tryon::garment::resample::refine_factor(127, 2000), Some(4));
    assert_eq!(tryon::garment::resample::refine_factor(445, 2000), Some(2));
    assert_eq!(tryon::garment::resample::refine_factor(235, 2000), Some(3));
    // Near the target, over it, or a tiny file (capped at 8, 64 times the triangles).
    assert_eq!(tryon::garment::resample::refine_factor(1545, 2000), None);
    assert_eq!(tryon::garment::resample::refine_factor(3000, 2000), None);
    assert_eq!(tryon::garment::resample::refine_factor(4, 2000), Some(8));
    assert_eq!(tryon::garment::resample::refine_factor(0, 2000), None);
}

#[test]
fn a_coarse_garment_file_in_a_scene_is_simulated_refined_with_its_material_area() {
    // A 3 x 3 grid OBJ with material coordinates = its shape (36 cm square).
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("sheet.obj");
    let mut obj = String::new();
    for r in 0..3 {
        for c in 0..3 {
            obj += &format!(
                "v {} {} 0\nvt {} {}\n",
                c as f32 * 0.18,
                r as f32 * 0.18,
                c as f32 * 0.18,
                r as f32 * 0.18
            );
        }
    }
    for r in 0..2 {
        for c in 0..2 {
            let a = r * 3 + c + 1;
            obj += &format!("f {a}/{a} {}/{} {}/{}\n", a + 1, a + 1, a + 4, a + 4);
            obj += &format!("f {a}/{a} {}/{} {}/{}\n", a + 4, a + 4, a + 3, a + 3);
        }
    }
    std::fs::write(&p, obj).unwrap();
    let area = |g: &Garment| -> f32 {
        g.tri_uv
            .iter()
            .map(|[a, b, c]| 0.5 * (*b - *a).perp_dot(*c - *a).abs())
            .sum()
    };
    let mut s = tryon::scene::Scene::default();
    s.garment.file = Some(p);
    s.garment.vertices = 9;
    let own = s.garment().unwrap();
    assert_eq!(own.vertex_count(), 9);
    s.garment.vertices = 150;
    let fine = s.garment().unwrap();
    // k = 4 (150 / 9 is about 4²): every edge in four, the 3 x 3 grid becomes 9 x 9.
    assert_eq!(fine.vertex_count(), 81);
    assert_eq!(fine.triangles.len(), 16 * own.triangles.len());
    assert!(
        (area(&fine) - area(&own)).abs() < 1e-5,
        "{} {}",
        area(&fine),
        area(&own)
    );
}
