//! OBJ garments: plain OBJ (rest state = its own 3D shape) and the UC Berkeley Garment
//! Library (ArcSim): the combined `NAME.obj` whose per-corner `vt` are material
//! coordinates (metres), or the `NAME-m.obj` (material, flat, z = 0) + `NAME-w.obj`
//! (world) pair with one vertex per corner chart, welded here by world position.
//! Berkeley world files are Z up: converted to Y up by (x, y, z) → (x, z, −y).

use super::{Garment, GarmentError, Result};
use crate::geometry::TriMesh;
use glam::{Vec2, Vec3};
use std::path::Path;

/// A parsed OBJ: positions, texture coordinates, triangulated faces of
/// (position index, texture index or u32::MAX), and the group of each face.
#[derive(Clone, Debug, Default)]
pub struct ObjData {
    pub positions: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub faces: Vec<[(u32, u32); 3]>,
    pub face_group: Vec<u16>,
    pub groups: Vec<String>,
    /// tryon's `#b x y z` lines: the garment's built shape ([`Garment::built`]), one per
    /// vertex (a comment to other readers).
    pub built: Vec<Vec3>,
    /// tryon's `#r FACE u v u v u v` lines: a face's rest shape where it is not its `vt`
    /// (face index from 0).
    pub rest: Vec<(usize, [Vec2; 3])>,
}

/// Reads an OBJ (v, vt, f with v/vt/vn, negative indices, polygons fan-triangulated, g/o).
pub fn read_obj(path: &Path) -> Result<ObjData> {
    let text = std::fs::read_to_string(path).map_err(|error| GarmentError::Io {
        path: path.into(),
        error,
    })?;
    let mut d = ObjData {
        groups: vec!["default".into()],
        ..Default::default()
    };
    let mut group = 0u16;
    for (ln, line) in text.lines().enumerate() {
        let err = |what: String| GarmentError::Parse {
            path: path.into(),
            line: ln + 1,
            what,
        };
        let mut w = line.split_whitespace();
        let Some(tag) = w.next() else { continue };
        let nums = |w: std::str::SplitWhitespace, n: usize| -> Result<Vec<f32>> {
            let v: Vec<f32> = w
                .take(n)
                .map(|s| s.parse::<f32>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| err(format!("bad number: {e}")))?;
            if v.len() < n.min(2) || v.iter().any(|x| !x.is_finite()) {
                return Err(err(format!("expected {n} finite numbers")));
            }
            Ok(v)
        };
        match tag {
            "v" => {
                let v = nums(w, 3)?;
                if v.len() < 3 {
                    return Err(err("a vertex needs 3 coordinates".into()));
                }
                d.positions.push(Vec3::new(v[0], v[1], v[2]));
            }
            "#b" => {
                let v = nums(w, 3)?;
                if v.len() < 3 {
                    return Err(err("a built-shape point needs 3 coordinates".into()));
                }
                d.built.push(Vec3::new(v[0], v[1], v[2]));
            }
            "#r" => {
                let face: usize = w
                    .next()
                    .and_then(|f| f.parse().ok())
                    .filter(|&f: &usize| f >= 1)
                    .ok_or_else(|| err("a rest-shape line needs a face number from 1".into()))?;
                let v = nums(w, 6)?;
                if v.len() < 6 {
                    return Err(err("a rest-shape line needs 6 coordinates".into()));
                }
                let c = |k: usize| Vec2::new(v[2 * k], v[2 * k + 1]);
                d.rest.push((face - 1, [c(0), c(1), c(2)]));
            }
            "vt" => {
                let v = nums(w, 2)?;
                d.uvs.push(Vec2::new(v[0], v[1]));
            }
            "g" | "o" => {
                let name = w.collect::<Vec<_>>().join(" ");
                group = match d.groups.iter().position(|g| *g == name) {
                    Some(i) => i as u16,
                    None => {
                        d.groups.push(name);
                        (d.groups.len() - 1) as u16
                    }
                };
            }
            "f" => {
                let mut corners = Vec::with_capacity(4);
                for c in w {
                    let mut it = c.split('/');
                    let resolve = |s: Option<&str>, n: usize| -> Result<u32> {
                        match s {
                            None | Some("") => Ok(u32::MAX),
                            Some(s) => {
                                let i: i64 =
                                    s.parse().map_err(|_| err(format!("bad index `{s}`")))?;
                                let k = if i < 0 { n as i64 + i } else { i - 1 };
                                if k < 0 || k >= n as i64 {
                                    return Err(err(format!("index {i} out of range 1..={n}")));
                                }
                                Ok(k as u32)
                            }
                        }
                    };
                    let v = resolve(it.next(), d.positions.len())?;
                    if v == u32::MAX {
                        return Err(err("a face corner without a vertex".into()));
                    }
                    let t = resolve(it.next(), d.uvs.len())?;
                    corners.push((v, t));
                }
                if corners.len() < 3 {
                    return Err(err("a face needs at least 3 corners".into()));
                }
                for k in 1..corners.len() - 1 {
                    d.faces.push([corners[0], corners[k], corners[k + 1]]);
                    d.face_group.push(group);
                }
            }
            _ => {}
        }
    }
    if d.faces.is_empty() {
        return Err(GarmentError::Invalid {
            path: path.into(),
            what: "no faces".into(),
        });
    }
    Ok(d)
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// A plain OBJ garment (Y up, front +Z, its unit from its size): rest state = its own
/// shape.
pub fn load_plain(path: &Path) -> Result<Garment> {
    let mut g = plain_raw(path, read_obj(path)?)?;
    let frame = super::frame::FileFrame {
        metres_per_unit: super::frame::detect_units(&g.positions),
        ..super::frame::FileFrame::TRYON
    };
    frame.apply(&mut g);
    Ok(g)
}

/// A plain OBJ in its file's own coordinates.
pub(super) fn plain_raw(path: &Path, d: ObjData) -> Result<Garment> {
    let tris = d.faces.iter().map(|f| f.map(|c| c.0)).collect();
    let mut g = Garment::from_rest_shape(&stem(path), d.positions, tris);
    g.drop_degenerate();
    g.drop_unused_vertices();
    g.validate()?;
    Ok(g)
}

/// Whether every face corner has a `vt`.
pub fn has_full_uv(d: &ObjData) -> bool {
    !d.uvs.is_empty() && d.faces.iter().all(|f| f.iter().all(|c| c.1 != u32::MAX))
}

/// Whether the `vt` of an OBJ are material (pattern) coordinates in the positions' unit
/// rather than texture coordinates: every corner has one, the median triangle's `vt` area
/// is within a factor 2 of its 3D area (texture atlases: 0.003-0.005 on the MakeHuman
/// clothes in decimetres; Berkeley: 0.72-1.0), and the `vt` reach outside the unit square
/// a texture lives in.
pub fn has_material_uv(d: &ObjData) -> bool {
    if !has_full_uv(d) {
        return false;
    }
    let outside = d
        .uvs
        .iter()
        .any(|t| t.x < -0.01 || t.y < -0.01 || t.x > 1.01 || t.y > 1.01);
    if !outside {
        return false;
    }
    let mut ratio: Vec<f32> = d
        .faces
        .iter()
        .filter_map(|f| {
            let [a, b, c] = f.map(|k| d.positions[k.0 as usize]);
            let [p, q, r] = f.map(|k| d.uvs[k.1 as usize]);
            let world = 0.5 * (b - a).cross(c - a).length();
            let uv = 0.5 * (q - p).perp_dot(r - p).abs();
            (world > 0.0).then_some(uv / world)
        })
        .collect();
    if ratio.is_empty() {
        return false;
    }
    let mid = ratio.len() / 2;
    let (_, m, _) = ratio.select_nth_unstable_by(mid, f32::total_cmp);
    (0.5..=2.0).contains(m)
}

/// First line of a garment OBJ written by tryon (`tryon fit`): positions in metres, Y up,
/// `vt` per vertex and panel = material (pattern) coordinates in metres, `#r` rest shapes
/// where they differ, `g` per panel.
pub const TRYON_OBJ_HEADER: &str = "# tryon fitted garment";

/// Whether `path` is a garment OBJ written by tryon (already on a tryon body, in its
/// frame: it is loaded with its material coordinates and not placed again).
pub fn is_tryon_obj(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; TRYON_OBJ_HEADER.len()];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|_| head == TRYON_OBJ_HEADER.as_bytes())
}

/// A garment OBJ written by tryon ([`TRYON_OBJ_HEADER`]): Y-up world positions, per-corner
/// `vt` material coordinates and one group per panel, so a fitted garment loads back with
/// its grade (a plain OBJ would take the draped shape as its rest state).
pub fn load_tryon(path: &Path) -> Result<Garment> {
    let d = read_obj(path)?;
    let texture_uv = corner_material(&d, path)?;
    let mut tri_uv = texture_uv.clone();
    for &(f, rest) in &d.rest {
        *tri_uv.get_mut(f).ok_or_else(|| GarmentError::Invalid {
            path: path.into(),
            what: format!(
                "a rest shape (#r) for face {} of {}",
                f + 1,
                texture_uv.len()
            ),
        })? = rest;
    }
    // Panels: the groups that hold faces, in their order (the default group only when a
    // face is outside every named one).
    let mut used: Vec<u16> = d.face_group.clone();
    used.sort_unstable();
    used.dedup();
    let g = Garment {
        name: stem(path),
        positions: d.positions.clone(),
        triangles: d.faces.iter().map(|f| f.map(|c| c.0)).collect(),
        tri_uv,
        texture_uv,
        tri_panel: d
            .face_group
            .iter()
            .map(|g| used.binary_search(g).unwrap_or(0) as u16)
            .collect(),
        panels: used.iter().map(|&g| d.groups[g as usize].clone()).collect(),
        built: d.built.clone(),
    };
    g.validate()?;
    Ok(g)
}

/// A Berkeley combined OBJ: world positions (Z up, turned to Y up) + per-corner material
/// `vt`.
pub fn load_berkeley_combined(path: &Path) -> Result<Garment> {
    let mut g = berkeley_combined_raw(path, &read_obj(path)?)?;
    super::frame::FileFrame::BERKELEY.apply(&mut g);
    Ok(g)
}

/// A combined OBJ in its file's own coordinates.
pub(super) fn berkeley_combined_raw(path: &Path, d: &ObjData) -> Result<Garment> {
    let tri_uv = corner_material(d, path)?;
    let g = Garment {
        name: stem(path),
        positions: d.positions.clone(),
        triangles: d.faces.iter().map(|f| f.map(|c| c.0)).collect(),
        tri_panel: vec![0; tri_uv.len()],
        tri_uv,
        texture_uv: Vec::new(),
        panels: vec!["pattern".into()],
        built: Vec::new(),
    };
    finish_berkeley(g)
}

/// The material coordinates (`vt`) of every face corner; an error names the first face
/// with a corner that has none.
fn corner_material(d: &ObjData, path: &Path) -> Result<Vec<[Vec2; 3]>> {
    d.faces
        .iter()
        .enumerate()
        .map(|(k, f)| {
            if f.iter().any(|c| c.1 == u32::MAX) {
                return Err(GarmentError::Invalid {
                    path: path.into(),
                    what: format!(
                        "face {} has a corner without material coordinates (vt)",
                        k + 1
                    ),
                });
            }
            Ok(f.map(|c| d.uvs[c.1 as usize]))
        })
        .collect()
}

/// A Berkeley `-m.obj` / `-w.obj` pair: same corner charts; world vertices that coincide
/// (seams) are welded; Z up turned to Y up.
pub fn load_berkeley_pair(material: &Path, world: &Path) -> Result<Garment> {
    let mut g = berkeley_pair_raw(material, world)?;
    super::frame::FileFrame::BERKELEY.apply(&mut g);
    Ok(g)
}

/// A pair in the world file's own coordinates.
pub(super) fn berkeley_pair_raw(material: &Path, world: &Path) -> Result<Garment> {
    let m = read_obj(material)?;
    let w = read_obj(world)?;
    if m.positions.len() != w.positions.len() || m.faces.len() != w.faces.len() {
        return Err(GarmentError::Invalid {
            path: world.into(),
            what: format!(
                "{} vertices / {} faces, but {} has {} / {}",
                w.positions.len(),
                w.faces.len(),
                material.display(),
                m.positions.len(),
                m.faces.len()
            ),
        });
    }
    let wp: Vec<Vec3> = w.positions.clone();
    // Weld by position: sort by a coarse key, compare neighbours within 1e-5 m.
    let mut order: Vec<u32> = (0..wp.len() as u32).collect();
    order.sort_by(|&a, &b| wp[a as usize].x.total_cmp(&wp[b as usize].x));
    let mut map: Vec<u32> = (0..wp.len() as u32).collect();
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if wp[j as usize].x - wp[i as usize].x > 1e-5 {
                break;
            }
            if wp[j as usize].distance(wp[i as usize]) < 1e-5 && map[j as usize] == j {
                map[j as usize] = map[i as usize];
            }
        }
    }
    let mut g = Garment {
        name: stem(material).trim_end_matches("-m").to_string(),
        positions: wp,
        panels: vec!["pattern".into()],
        ..Default::default()
    };
    for f in &m.faces {
        g.triangles.push(f.map(|c| map[c.0 as usize]));
        g.tri_uv
            .push(f.map(|c| m.positions[c.0 as usize].truncate()));
        g.tri_panel.push(0);
    }
    finish_berkeley(g)
}

fn finish_berkeley(mut g: Garment) -> Result<Garment> {
    g.drop_degenerate();
    g.drop_unused_vertices();
    for t in 0..g.triangles.len() {
        if g.material_area_of(t) < 0.0 {
            let [a, b, c] = g.tri_uv[t];
            g.tri_uv[t] = [a, b, c].map(|p| Vec2::new(-p.x, p.y));
        }
    }
    chart_panels(&mut g);
    g.validate()?;
    Ok(g)
}

/// One panel per pattern piece: triangles joined across an edge whose two ends have the
/// same material coordinates on both sides (one chart) are one panel; an edge where the
/// charts differ is a seam, which downsampling keeps ([`super::downsample`]).
fn chart_panels(g: &mut Garment) {
    let n = g.triangles.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut edges: Vec<(u32, u32, usize)> = Vec::with_capacity(3 * n);
    for (t, tri) in g.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), t));
        }
    }
    edges.sort_unstable();
    let uv_of = |t: usize, v: u32| {
        let c = g.triangles[t].iter().position(|&i| i == v).unwrap_or(0);
        g.tri_uv[t][c]
    };
    let same = |p: Vec2, q: Vec2| p.distance(q) < 1e-5;
    for w in edges.windows(2) {
        let ((a, b, s), (a2, b2, t)) = (w[0], w[1]);
        if (a, b) != (a2, b2) {
            continue;
        }
        if same(uv_of(s, a), uv_of(t, a)) && same(uv_of(s, b), uv_of(t, b)) {
            let (rs, rt) = (root(&mut parent, s), root(&mut parent, t));
            parent[rs] = rt;
        }
    }
    let mut label = vec![u16::MAX; n];
    let mut count = 0u16;
    for t in 0..n {
        let r = root(&mut parent, t);
        if label[r] == u16::MAX {
            label[r] = count;
            count = count.saturating_add(1);
        }
        g.tri_panel[t] = label[r];
    }
    g.panels = (0..count).map(|k| format!("panel-{k}")).collect();
}

/// A body mesh for collision: MakeHuman `base.obj` (group `body` only, decimetres → metres)
/// or any OBJ in metres.
pub fn read_body_mesh(path: &Path) -> Result<TriMesh> {
    let d = read_obj(path)?;
    let body = d.groups.iter().position(|g| g == "body");
    let scale = if body.is_some() {
        crate::geometry::MAKEHUMAN_TO_METRES
    } else {
        1.0
    };
    let mut tris: Vec<[u32; 3]> = d
        .faces
        .iter()
        .zip(&d.face_group)
        .filter(|(_, &g)| body.is_none_or(|b| b as u16 == g))
        .map(|(f, _)| f.map(|c| c.0))
        .collect();
    let mut g = Garment::from_rest_shape(
        "body",
        d.positions.iter().map(|&p| p * scale).collect(),
        std::mem::take(&mut tris),
    );
    g.drop_unused_vertices();
    let mesh = g.to_trimesh();
    // A collider of no area collides with nothing: the garment would just fall.
    let area: f32 = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    // A NaN area (coordinates so large the cross product overflows) fails too.
    if area.is_nan() || area < MIN_BODY_AREA {
        return Err(GarmentError::Invalid {
            path: path.into(),
            what: format!(
                "a body mesh of {} triangles and {area:.2e} m² of surface: a body collider needs at least {MIN_BODY_AREA} m²",
                mesh.triangles.len()
            ),
        });
    }
    Ok(mesh)
}

/// The least surface a body mesh collider has (m²); a person has about 1.8.
pub const MIN_BODY_AREA: f32 = 0.01;
