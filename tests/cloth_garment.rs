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
fn a_recut_garment_keeps_its_material_area_within_two_and_a_half_percent_and_embeds_the_fine_one() {
    let m = Measurements::preset(Preset::Standard);
    let fine = build(GarmentKind::Tshirt, Grade::M, &m, 4000).unwrap();
    let coarse = recut(GarmentKind::Tshirt, Grade::M, &m, 1000).unwrap();
    assert!(coarse.vertex_count() < fine.vertex_count() / 3);
    let (a, b) = (fine.material_area(), coarse.material_area());
    // Re-cutting discretises the neck and armhole outlines at the coarse edge length:
    // measured 1.1-2.2% below the fine area between 4000 and 1000..500 vertices, so
    // this checks 2.5% (the 1% needs a true decimator; see the README).
    assert!((a - b).abs() / a < 0.025, "fine {a} m², coarse {b} m²");
    // The fine mesh shown on the coarse one lands on it (within 3 cm at the cut outlines,
    // where the coarse neck and armholes are cut a coarse edge away).
    let worst = Embedding::new(&fine, &coarse).max_error(&fine, &coarse);
    assert!(worst < 0.03, "{worst}");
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
