//! Garment model, loaders and resolution.

mod gate;

use std::path::PathBuf;
use tryon::garment::procedural::{build, GarmentKind};
use tryon::garment::resample::{recut, Embedding};
use tryon::garment::{fabric::Fabric, obj, Grade};
use tryon::measurements::{Measurements, Preset};

fn data() -> Option<PathBuf> {
    gate::assets_root()
}

#[test]
fn a_recut_garment_loses_no_more_area_than_its_coarser_outline_cuts_and_embeds_the_fine_one() {
    let m = Measurements::preset(Preset::Standard);
    let fine = build(GarmentKind::Tshirt, Grade::M, &m, 4000).unwrap();
    let coarse = recut(GarmentKind::Tshirt, Grade::M, &m, 1000).unwrap();
    assert!(coarse.vertex_count() < fine.vertex_count() / 3);
    let (a, b) = (fine.material_area(), coarse.material_area());
    // Re-cutting places the cut outlines on the coarse grid, the neckline (the torso's
    // boundary above the hem) and the armholes (the seams between a sleeve and the
    // torso): along each, at most half a coarse edge of cloth is gained or lost. Hems
    // and sleeve ends are rings at their exact height. (A garment kept to 1% is the
    // decimator's job: `downsample`, tests/garment_downsample.rs.)
    let bound = cut_outline_length(&fine) * mean_edge(&coarse) / 2.0;
    eprintln!(
        "fine {a:.4} m², recut {b:.4} m² ({:+.2}%), bound {bound:.4} m² ({:.2}%)",
        100.0 * (b / a - 1.0),
        100.0 * bound / a
    );
    assert!(
        (a - b).abs() <= bound,
        "fine {a} m², coarse {b} m², bound {bound}"
    );
    // The fine mesh shown on the coarse one lands on it (within 3 cm at the cut outlines,
    // where the coarse neck and armholes are cut a coarse edge away).
    let worst = Embedding::new(&fine, &coarse).max_error(&fine, &coarse);
    assert!(worst < 0.03, "{worst}");
}

/// Edges of `g` and how many triangles have each.
fn edges(g: &tryon::garment::Garment) -> std::collections::HashMap<(u32, u32), usize> {
    let mut count = std::collections::HashMap::new();
    for t in &g.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    count
}

/// The length of `g`'s outlines that the pattern cuts across its grid: the torso's
/// boundary above its mid height (the neckline) and the sleeve-to-torso seams.
fn cut_outline_length(g: &tryon::garment::Garment) -> f32 {
    let sleeve = |t: usize| g.panels[g.tri_panel[t] as usize].contains("sleeve");
    let mut tris: std::collections::HashMap<(u32, u32), Vec<usize>> = Default::default();
    for (i, t) in g.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            tris.entry((a.min(b), a.max(b))).or_default().push(i);
        }
    }
    let (lo, hi) = g
        .positions
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    let mid = (lo + hi) / 2.0;
    tris.into_iter()
        .filter(|((a, b), ts)| match ts[..] {
            [t] => {
                !sleeve(t) && g.positions[*a as usize].y > mid && g.positions[*b as usize].y > mid
            }
            [t, u] => sleeve(t) != sleeve(u),
            _ => false,
        })
        .map(|((a, b), _)| g.positions[a as usize].distance(g.positions[b as usize]))
        .sum()
}

fn mean_edge(g: &tryon::garment::Garment) -> f32 {
    let e = edges(g);
    e.keys()
        .map(|&(a, b)| g.positions[a as usize].distance(g.positions[b as usize]))
        .sum::<f32>()
        / e.len() as f32
}

#[test]
fn a_truncated_obj_is_rejected_with_its_name_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap();
    let e = obj::read_obj(&p).unwrap_err().to_string();
    assert!(e.contains("bad.obj:4") && e.contains("out of range"), "{e}");
}

#[test]
fn the_berkeley_tshirt_loads_with_material_coordinates_in_both_forms() {
    let Some(d) = data() else { return };
    let base = d.join("garments/berkeley/Garments/tshirt/coarse");
    let combined = obj::load_berkeley_combined(&base.join("tshirt.obj")).unwrap();
    let pair =
        obj::load_berkeley_pair(&base.join("tshirt-m.obj"), &base.join("tshirt-w.obj")).unwrap();
    assert_eq!(combined.vertex_count(), 330);
    assert_eq!(combined.triangles.len(), 604);
    assert_eq!(pair.triangles.len(), 604);
    let (a, b) = (combined.material_area(), pair.material_area());
    assert!(a > 0.3 && (a - b).abs() / a < 1e-3, "{a} vs {b}");
    // Z up became Y up: the garment is taller than it is deep.
    let ext = |k: usize| {
        let v: Vec<f32> = combined.positions.iter().map(|p| p.to_array()[k]).collect();
        v.iter().cloned().fold(f32::MIN, f32::max) - v.iter().cloned().fold(f32::MAX, f32::min)
    };
    assert!(ext(1) > ext(2));
}

#[test]
fn a_makehuman_garment_is_placed_by_its_binding_on_the_base_mesh() {
    let Some(d) = data() else { return };
    let g = tryon::garment::load(
        &d.join("garments/makehuman/male_casualsuit04/male_casualsuit04.mhclo"),
        Some(&d.join("bodies/makehuman/base.obj")),
    )
    .unwrap();
    assert_eq!(g.vertex_count(), 1696);
    let h = g.positions.iter().map(|p| p.y).fold(f32::MIN, f32::max)
        - g.positions.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    assert!(
        (1.0..2.0).contains(&h),
        "a suit {h} m tall (decimetres not converted?)"
    );
}

#[test]
fn a_berkeley_fabric_maps_to_its_density_and_stiffness() {
    let Some(d) = data() else { return };
    let f = Fabric::load(&d.join("garments/berkeley/Materials/gray-interlock.json")).unwrap();
    assert!(f.density > 0.1 && f.density < 0.5);
    let denim = Fabric::load(&d.join("garments/berkeley/Materials/11oz-black-denim.json")).unwrap();
    assert!(denim.membrane_stiffness.unwrap() > f.membrane_stiffness.unwrap());
}

#[test]
fn procedural_shirts_have_no_sliver_triangles_at_any_resolution() {
    // The sleeve's cap band takes up the slanted armhole in even steps; starting every
    // opening vertex's first row at one axial position made slivers (quality 0.02 at 20K).
    let m = Measurements::preset(Preset::Standard);
    for (kind, n) in [
        (GarmentKind::Tshirt, 2_000),
        (GarmentKind::Tshirt, 20_000),
        (GarmentKind::LongSleeve, 2_000),
    ] {
        let g = build(kind, Grade::M, &m, n).unwrap();
        let worst = g
            .tri_uv
            .iter()
            .filter_map(|&uv| tryon::cloth::strain::TriRest::new(uv))
            .map(|r| r.quality)
            .fold(f32::MAX, f32::min);
        assert!(
            worst > 0.04,
            "{kind:?} at {n}: worst triangle quality {worst}"
        );
    }
}

#[test]
fn a_refined_garment_keeps_its_material_area_and_seams_and_embeds_exactly_in_the_one_it_refines() {
    use tryon::garment::resample::subdivide;
    let m = Measurements::preset(Preset::Standard);
    let g = build(GarmentKind::Tshirt, Grade::M, &m, 300).unwrap();
    let (fine, emb) = subdivide(&g, 3);
    fine.validate().unwrap();
    assert_eq!(fine.triangles.len(), 9 * g.triangles.len());
    // Welded: each edge's 2 new vertices are shared by the triangles beside it (seams
    // too), so the count is vertices + 2 per edge + 1 per triangle.
    let mut edges: Vec<(u32, u32)> = g
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let expect = g.vertex_count() + 2 * edges.len() + g.triangles.len();
    assert_eq!(fine.vertex_count(), expect);
    let (a, b) = (g.material_area(), fine.material_area());
    assert!((a - b).abs() / a < 1e-5, "{a} against {b} m²");
    assert!(
        emb.max_error(&fine, &g) < 1e-5,
        "{}",
        emb.max_error(&fine, &g)
    );
    assert_eq!(subdivide(&g, 1).0.vertex_count(), g.vertex_count());
    // A garment moved off its built shape (fitted) refines that shape with it: the
    // refined one's built shape is the refined made garment's positions.
    assert!(fine.built.is_empty());
    let moved = g.moved_to(g.positions.iter().map(|p| *p * 1.1).collect());
    let (fine_moved, _) = subdivide(&moved, 3);
    fine_moved.validate().unwrap();
    let worst = fine_moved
        .built
        .iter()
        .zip(&fine.positions)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0f32, f32::max);
    assert_eq!(fine_moved.built.len(), fine.vertex_count());
    assert!(worst < 1e-5, "{worst} m");
}
