//! MakeHuman `.mhclo` garments: every garment vertex is bound to three vertices of the
//! MakeHuman base mesh (`base.obj`, hm08) with barycentric weights and an offset, which
//! gives a worn state on that body. Units: MakeHuman decimetres → metres (× 0.1), Y up
//! (unchanged). The rest state is the garment's own 3D shape (its OBJ has texture UVs, not
//! pattern coordinates), brought out of the base body where it was modelled under the skin
//! ([`bring_out_of_body`]).

use super::obj::{read_obj, ObjData};
use super::{Garment, GarmentError, Result};
use glam::Vec3;
use std::path::Path;

/// One binding: three base-mesh vertices, weights, offset (decimetres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Binding {
    pub verts: [u32; 3],
    pub weights: [f32; 3],
    pub offset: Vec3,
}

/// Reads the bindings of a `.mhclo` file and the name of its OBJ.
pub fn read_mhclo(path: &Path) -> Result<(Vec<Binding>, String)> {
    let text = std::fs::read_to_string(path).map_err(|error| GarmentError::Io {
        path: path.into(),
        error,
    })?;
    let mut obj = None;
    let mut in_verts = false;
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let parse_err = |what: String| GarmentError::Parse {
            path: path.into(),
            line: ln + 1,
            what,
        };
        let w: Vec<&str> = line.split_whitespace().collect();
        if let Some(rest) = line.strip_prefix("obj_file ") {
            obj = Some(rest.trim().to_string());
            continue;
        }
        if w[0] == "verts" {
            in_verts = true;
            continue;
        }
        if !in_verts {
            continue;
        }
        let nums: std::result::Result<Vec<f64>, _> = w.iter().map(|s| s.parse::<f64>()).collect();
        let Ok(nums) = nums else {
            // A new section (e.g. `delete_verts`) ends the binding list.
            in_verts = false;
            continue;
        };
        // Vertex indices are whole numbers: `-3` or `12.5` cast to u32 would bind to vertex
        // 0 or 12 without a word.
        let index = |k: usize| -> Result<u32> {
            w[k].parse::<u32>().map_err(|_| {
                parse_err(format!(
                    "base vertex index `{}` is not a whole number ≥ 0",
                    w[k]
                ))
            })
        };
        let b = match nums.len() {
            1 => Binding {
                verts: [index(0)?; 3],
                weights: [1.0, 0.0, 0.0],
                offset: Vec3::ZERO,
            },
            9 => Binding {
                verts: [index(0)?, index(1)?, index(2)?],
                weights: [nums[3] as f32, nums[4] as f32, nums[5] as f32],
                offset: Vec3::new(nums[6] as f32, nums[7] as f32, nums[8] as f32),
            },
            n => {
                return Err(parse_err(format!(
                    "a binding needs 1 or 9 numbers, found {n}"
                )))
            }
        };
        if !b
            .weights
            .iter()
            .chain(b.offset.as_ref())
            .all(|v| v.is_finite())
        {
            return Err(parse_err("non-finite weight or offset".into()));
        }
        out.push(b);
    }
    let obj = obj.ok_or_else(|| GarmentError::Invalid {
        path: path.into(),
        what: "no `obj_file` line".into(),
    })?;
    Ok((out, obj))
}

/// Loads a MakeHuman garment bound to `base` (the MakeHuman base mesh `base.obj`,
/// decimetres; its group `body` is the skin the garment is brought out of).
pub fn load(path: &Path, base: &ObjData) -> Result<Garment> {
    let base_positions_dm = &base.positions;
    let (bind, obj_name) = read_mhclo(path)?;
    let obj_path = path.with_file_name(&obj_name);
    let ObjData {
        faces,
        positions,
        uvs,
        ..
    } = read_obj(&obj_path)?;
    if bind.len() != positions.len() {
        return Err(GarmentError::Invalid {
            path: path.into(),
            what: format!(
                "{} bindings for {} vertices in {}",
                bind.len(),
                positions.len(),
                obj_path.display()
            ),
        });
    }
    let mut p = Vec::with_capacity(bind.len());
    for (i, b) in bind.iter().enumerate() {
        let mut q = b.offset;
        for k in 0..3 {
            let v = base_positions_dm.get(b.verts[k] as usize).ok_or_else(|| {
                GarmentError::Invalid {
                    path: path.into(),
                    what: format!(
                        "binding of vertex {i} names base vertex {} of {}",
                        b.verts[k],
                        base_positions_dm.len()
                    ),
                }
            })?;
            q += *v * b.weights[k];
        }
        p.push(q * crate::geometry::MAKEHUMAN_TO_METRES);
    }
    let tris: Vec<[u32; 3]> = faces.iter().map(|f| f.map(|c| c.0)).collect();
    if let Some(body) = body_surface(base) {
        bring_out_of_body(&mut p, &tris, &body);
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut g = Garment::from_rest_shape(&name, p, tris);
    // Its texture coordinates, for the OBJ a fit writes (the rest state stays its shape).
    if faces.iter().flatten().all(|c| (c.1 as usize) < uvs.len()) {
        g.texture_uv = faces.iter().map(|f| f.map(|c| uvs[c.1 as usize])).collect();
    }
    g.drop_degenerate();
    g.validate()?;
    Ok(g)
}

/// How far above the skin a garment vertex brought out of the body sits (m).
pub const OUT_OF_BODY: f32 = 0.003;

/// How deep under the skin a vertex may be and still be brought out (m): deeper ones are
/// not the garment's surface under the skin but something the nearest skin does not
/// explain (left where they are).
const MAX_DEPTH: f32 = 0.05;

/// The base mesh's group `body` (the skin, without the helper geometry around it) in
/// metres, its vertices renumbered densely. `None` without such a group.
pub fn body_surface(base: &ObjData) -> Option<crate::geometry::TriMesh> {
    let g = base.groups.iter().position(|n| n == "body")? as u16;
    let mut remap = vec![u32::MAX; base.positions.len()];
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for (f, &fg) in base.faces.iter().zip(&base.face_group) {
        if fg != g {
            continue;
        }
        let t = f.map(|(v, _)| {
            let v = v as usize;
            if remap[v] == u32::MAX {
                remap[v] = positions.len() as u32;
                positions.push(base.positions[v] * crate::geometry::MAKEHUMAN_TO_METRES);
            }
            remap[v]
        });
        triangles.push(t);
    }
    let mut mesh = crate::geometry::TriMesh {
        positions,
        triangles,
    };
    if mesh.triangles.is_empty() {
        return None;
    }
    if crate::avatar::measure::signed_volume(&mesh) < 0.0 {
        mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    Some(mesh)
}

/// Moves the vertices of `p` (triangles `tris`) that lie under `body`'s skin (behind the
/// nearest skin triangle, less than [`MAX_DEPTH`] deep) to at least [`OUT_OF_BODY`] above
/// it, and their neighbourhood smoothly with them (a moved vertex alone would leave
/// slivers in the rest shape). Returns how many were under the skin. MakeHuman draws
/// clothes over the body and deletes the body's vertices under them (`delete_verts`), so
/// a tight garment is often modelled partly under the skin: `female_sportsuit01` has 201
/// of its 1,797 vertices there. Taken as the rest shape as it is, those parts are
/// smaller than the body, and the first contact stretches them out past the limits.
pub fn bring_out_of_body(
    p: &mut [Vec3],
    tris: &[[u32; 3]],
    body: &crate::geometry::TriMesh,
) -> usize {
    let normals = body.vertex_normals();
    let mut surf = crate::cloth::body::BodySurface::default();
    surf.set_path(&[(body, &normals)]);
    // Per vertex under the skin: the outward normal and how far out along it it must go.
    let mut need: Vec<Option<(Vec3, f32)>> = vec![None; p.len()];
    for (q, n) in p.iter().zip(need.iter_mut()) {
        let t = surf.nearest(*q);
        if t == crate::cloth::body::NONE {
            continue;
        }
        let c = surf.closest(t, *q, 1.0);
        let depth = -(*q - c.point).dot(c.normal);
        if depth > 0.0 && depth < MAX_DEPTH {
            *n = Some((c.normal, depth + OUT_OF_BODY));
        }
    }
    let under = need.iter().flatten().count();
    if under == 0 {
        return 0;
    }
    let mut nbr: Vec<Vec<u32>> = vec![Vec::new(); p.len()];
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            if a < p.len() && b < p.len() {
                nbr[a].push(b as u32);
                nbr[b].push(a as u32);
            }
        }
    }
    // The displacement field: smoothed over the garment's edges, each vertex under the
    // skin kept at least as far out as it must go.
    let mut d = vec![Vec3::ZERO; p.len()];
    let enforce = |d: &mut [Vec3]| {
        for (di, n) in d.iter_mut().zip(&need) {
            if let Some((n, h)) = n {
                let along = di.dot(*n);
                if along < *h {
                    *di += *n * (*h - along);
                }
            }
        }
    };
    enforce(&mut d);
    for _ in 0..SMOOTHING_ROUNDS {
        let prev = d.clone();
        for (i, di) in d.iter_mut().enumerate() {
            if nbr[i].is_empty() {
                continue;
            }
            let s: Vec3 = nbr[i].iter().map(|&j| prev[j as usize]).sum();
            *di = 0.5 * prev[i] + 0.5 * s / nbr[i].len() as f32;
        }
        enforce(&mut d);
    }
    for (q, di) in p.iter_mut().zip(&d) {
        *q += *di;
    }
    under
}

/// Jacobi rounds of smoothing the displacement of [`bring_out_of_body`]: it reaches about
/// this many edges beyond the vertices under the skin.
const SMOOTHING_ROUNDS: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::TriMesh;

    /// A flat square patch of `n`×`n` vertices, 2 cm apart, at height `y`.
    fn patch(n: u32, y: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let h = (n - 1) as f32 * 0.01;
                p.push(Vec3::new(i as f32 * 0.02 - h, y, j as f32 * 0.02 - h));
            }
        }
        let mut t = Vec::new();
        for i in 0..n - 1 {
            for j in 0..n - 1 {
                let v = i * n + j;
                t.push([v, v + 1, v + n]);
                t.push([v + 1, v + n + 1, v + n]);
            }
        }
        (p, t)
    }

    #[test]
    fn a_garment_modelled_under_the_skin_is_brought_out_and_the_rest_of_it_stays() {
        let body = TriMesh::uv_sphere(Vec3::ZERO, 0.2, 48, 96);
        // A patch just above the top of the sphere: its middle dips 1 cm under the skin.
        let (mut p, t) = patch(9, 0.205);
        for q in p.iter_mut() {
            q.y -= 0.015 * (1.0 - q.x.abs() / 0.08).max(0.0) * (1.0 - q.z.abs() / 0.08).max(0.0);
        }
        let far = Vec3::new(0.5, 0.5, 0.5);
        p.push(far);
        let inside = |q: &Vec3| q.length() < 0.2;
        let before = p.iter().filter(|q| inside(q)).count();
        assert!(before >= 5, "the test patch dips under the skin: {before}");
        let moved = bring_out_of_body(&mut p, &t, &body);
        assert_eq!(moved, before);
        // Out of the sphere (its facets lie up to 0.1 mm inside the true sphere).
        for q in &p[..p.len() - 1] {
            assert!(
                q.length() > 0.2,
                "{q} still under the skin ({})",
                q.length()
            );
        }
        assert_eq!(
            p[p.len() - 1],
            far,
            "a vertex far from the body does not move"
        );
        // Smoothly: no edge of the patch changed its length by more than half.
        let (p0, _) = patch(9, 0.205);
        for tri in &t {
            for k in 0..3 {
                let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
                let (l0, l1) = (p0[a].distance(p0[b]), p[a].distance(p[b]));
                assert!((l1 / l0 - 1.0).abs() < 0.5, "edge {a}-{b}: {l0} to {l1}");
            }
        }
    }
}
