//! CPU side of drawing: turns a [`RenderFrame`] into one vertex list (triangles, one colour
//! per triangle, so the stress map stays per triangle) plus screen-space overlay quads
//! (the skeleton; text is `gpu_text`'s). Also linear blend skinning for bodies sent as bone
//! matrices.

use super::{Bounds, GarmentShading, MeshData, RenderError, RenderFrame, Result};
use crate::stress_map::stress_color;
use glam::{Mat4, Vec2, Vec3};

/// What the fragment shader does with a vertex.
pub const KIND_LIT: f32 = 0.0;
/// Drawn with its colour as is (e.g. the strain-colour test, flat swatches).
pub const KIND_UNLIT: f32 = 1.0;
/// Position is already in normalised device coordinates (overlay), drawn as is.
pub const KIND_SCREEN: f32 = 2.0;

/// GPU vertex: 40 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub pos: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 3],
    pub kind: f32,
}

/// Colour of the garment when the stress map is off (linear RGB, a muted denim blue).
pub const FABRIC: [f32; 3] = [0.16, 0.27, 0.50];
/// Skin tone of the body (linear RGB).
pub const SKIN: [f32; 3] = [0.62, 0.43, 0.33];
/// Background (linear RGB).
pub const BACKGROUND: [f32; 3] = [0.020, 0.024, 0.035];
const SKELETON: [f32; 3] = [1.0, 0.55, 0.05];

/// Triangles skipped while building vertices because a corner was not finite.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BuildStats {
    pub skipped_triangles: usize,
}

fn check_indices(what: &'static str, n: usize, tris: &[[u32; 3]]) -> Result<()> {
    if let Some((k, t)) = tris
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
    {
        return Err(RenderError::BadMesh {
            what,
            detail: format!("triangle {k} = {t:?} refers past the {n} vertices"),
        });
    }
    Ok(())
}

fn normals_of(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    crate::geometry::TriMesh {
        positions: positions.to_vec(),
        triangles: triangles.to_vec(),
    }
    .vertex_normals()
}

fn push_triangles(
    out: &mut Vec<Vertex>,
    stats: &mut BuildStats,
    positions: &[Vec3],
    normals: &[Vec3],
    triangles: &[[u32; 3]],
    color: impl Fn(usize) -> [f32; 3],
    kind: f32,
) {
    for (k, t) in triangles.iter().enumerate() {
        let p = t.map(|i| positions[i as usize]);
        if !p.iter().all(|v| v.is_finite()) {
            stats.skipped_triangles += 1;
            continue;
        }
        let c = color(k);
        let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        for (corner, &i) in t.iter().enumerate() {
            let n = normals[i as usize];
            let n = if n.is_finite() && n != Vec3::ZERO {
                n
            } else {
                face
            };
            out.push(Vertex {
                pos: p[corner].to_array(),
                normal: n.to_array(),
                color: c,
                kind,
            });
        }
    }
}

/// Bounds of everything the frame draws (body, garment, skeleton).
pub fn frame_bounds(frame: &RenderFrame) -> Option<Bounds> {
    let parts = [
        frame.body.as_ref().and_then(|b| Bounds::of(&b.positions)),
        frame
            .garment
            .as_ref()
            .and_then(|g| Bounds::of(&g.positions)),
        frame.skeleton.as_ref().and_then(|s| Bounds::of(s.iter())),
    ];
    parts.into_iter().flatten().reduce(Bounds::union)
}

/// Scene vertices in world space: body, garment and (if `floor`) a checkered floor under
/// the content that fades into the background.
pub fn scene_vertices(
    frame: &RenderFrame,
    stress_map: bool,
    lit: bool,
    floor: bool,
) -> Result<(Vec<Vertex>, BuildStats)> {
    let mut out = Vec::new();
    let mut stats = BuildStats::default();
    let kind = if lit { KIND_LIT } else { KIND_UNLIT };
    if let Some(b) = &frame.body {
        check_indices("body mesh", b.positions.len(), &b.triangles)?;
        let computed;
        let normals = if b.normals.len() == b.positions.len() {
            &b.normals
        } else {
            computed = normals_of(&b.positions, &b.triangles);
            &computed
        };
        push_triangles(
            &mut out,
            &mut stats,
            &b.positions,
            normals,
            &b.triangles,
            |_| SKIN,
            kind,
        );
    }
    if let Some(g) = &frame.garment {
        check_indices("garment mesh", g.positions.len(), &g.triangles)?;
        let n_tri = g.triangles.len();
        let per_tri = |len: usize, what: &str| {
            if len == n_tri {
                Ok(())
            } else {
                Err(RenderError::BadMesh {
                    what: "garment shading",
                    detail: format!("{len} {what} for {n_tri} triangles"),
                })
            }
        };
        match &g.shading {
            GarmentShading::Strain { eta, .. } => per_tri(eta.len(), "strain values")?,
            GarmentShading::Colors(c) => per_tri(c.len(), "colours")?,
            GarmentShading::Fabric(_) => {}
        }
        let normals = normals_of(&g.positions, &g.triangles);
        let color = |k: usize| match &g.shading {
            GarmentShading::Strain { eta, limit } if stress_map => {
                stress_color(eta[k][0], eta[k][1], *limit)
            }
            GarmentShading::Strain { .. } => FABRIC,
            GarmentShading::Colors(c) => c[k],
            GarmentShading::Fabric(c) => *c,
        };
        push_triangles(
            &mut out,
            &mut stats,
            &g.positions,
            &normals,
            &g.triangles,
            color,
            kind,
        );
    }
    if floor {
        if let Some(b) = frame_bounds(frame) {
            floor_vertices(&mut out, b);
        }
    }
    Ok((out, stats))
}

fn floor_vertices(out: &mut Vec<Vertex>, b: Bounds) {
    let r = b.radius();
    let c = b.center();
    let y = b.min.y - 0.002 * r;
    let tile = (r / 4.0).max(0.05);
    let n = 16i32;
    for i in -n..n {
        for j in -n..n {
            let (x0, z0) = (c.x + i as f32 * tile, c.z + j as f32 * tile);
            let mid = Vec2::new(x0 + 0.5 * tile - c.x, z0 + 0.5 * tile - c.z).length();
            let fade = ((mid - 1.0 * r) / (2.5 * r)).clamp(0.0, 1.0);
            let base = if (i + j).rem_euclid(2) == 0 {
                [0.30, 0.31, 0.33]
            } else {
                [0.22, 0.23, 0.25]
            };
            let col = std::array::from_fn(|k| base[k] + (BACKGROUND[k] - base[k]) * fade);
            let q = [
                Vec3::new(x0, y, z0),
                Vec3::new(x0, y, z0 + tile),
                Vec3::new(x0 + tile, y, z0 + tile),
                Vec3::new(x0 + tile, y, z0),
            ];
            for k in [0, 1, 2, 0, 2, 3] {
                out.push(Vertex {
                    pos: q[k].to_array(),
                    normal: [0.0, 1.0, 0.0],
                    color: col,
                    kind: KIND_LIT,
                });
            }
        }
    }
}

/// Overlay quads in normalised device coordinates for a `width`×`height` target.
pub struct Overlay {
    pub width: u32,
    pub height: u32,
    pub vertices: Vec<Vertex>,
}

impl Overlay {
    pub fn new(width: u32, height: u32) -> Overlay {
        Overlay {
            width,
            height,
            vertices: Vec::new(),
        }
    }

    fn ndc(&self, px: f32, py: f32) -> [f32; 3] {
        [
            2.0 * px / self.width as f32 - 1.0,
            1.0 - 2.0 * py / self.height as f32,
            0.0,
        ]
    }

    /// A filled pixel-space quad given by its four corners.
    fn quad(&mut self, c: [Vec2; 4], color: [f32; 3]) {
        for k in [0, 1, 2, 0, 2, 3] {
            let pos = self.ndc(c[k].x, c[k].y);
            self.vertices.push(Vertex {
                pos,
                normal: [0.0; 3],
                color,
                kind: KIND_SCREEN,
            });
        }
    }

    pub fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, color: [f32; 3]) {
        self.quad(
            [
                Vec2::new(x, y),
                Vec2::new(x, y + h),
                Vec2::new(x + w, y + h),
                Vec2::new(x + w, y),
            ],
            color,
        );
    }

    /// A line `thickness` pixels wide between two pixel positions.
    pub fn line(&mut self, a: Vec2, b: Vec2, thickness: f32, color: [f32; 3]) {
        let d = (b - a).normalize_or_zero();
        let n = Vec2::new(-d.y, d.x) * 0.5 * thickness;
        self.quad([a + n, a - n, b - n, b + n], color);
    }

    /// Bones (joint to parent) and joints, projected with `view_proj`; joints behind the
    /// camera or not finite are left out.
    pub fn skeleton(&mut self, joints: &[Vec3; crate::skeleton::JOINT_COUNT], view_proj: Mat4) {
        use crate::skeleton::Joint;
        let (w, h) = (self.width as f32, self.height as f32);
        let px = |p: Vec3| -> Option<Vec2> {
            let c = view_proj * p.extend(1.0);
            (p.is_finite() && c.w > 1e-6).then(|| {
                let n = c.truncate() / c.w;
                Vec2::new((n.x + 1.0) * 0.5 * w, (1.0 - n.y) * 0.5 * h)
            })
        };
        let t = (self.height as f32 / 240.0).max(1.5);
        for j in Joint::ALL {
            if let (Some(p), Some(a)) = (j.parent(), px(joints[j.index()])) {
                if let Some(b) = px(joints[p.index()]) {
                    self.line(a, b, t, SKELETON);
                }
            }
        }
        for j in Joint::ALL {
            if let Some(a) = px(joints[j.index()]) {
                self.rect(
                    a.x - t * 1.5,
                    a.y - t * 1.5,
                    t * 3.0,
                    t * 3.0,
                    [1.0, 1.0, 0.9],
                );
            }
        }
    }
}

/// A body at rest with skin weights, posed on the CPU from bone matrices (linear blend
/// skinning: p = Σ wᵢ Mᵢ p_rest, up to four influences per vertex).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkinnedMesh {
    pub rest: MeshData,
    /// Bone indices per vertex.
    pub joints: Vec<[u16; 4]>,
    /// Weights per vertex (summing to 1).
    pub weights: Vec<[f32; 4]>,
}

impl SkinnedMesh {
    /// The mesh posed by `bones` (rest space → world). A bone index past `bones` is an error.
    pub fn pose(&self, bones: &[Mat4]) -> Result<MeshData> {
        let n = self.rest.positions.len();
        if self.joints.len() != n || self.weights.len() != n {
            return Err(RenderError::BadMesh {
                what: "skinned body",
                detail: format!(
                    "{n} vertices but {} joint sets and {} weight sets",
                    self.joints.len(),
                    self.weights.len()
                ),
            });
        }
        let normals = if self.rest.normals.len() == n {
            self.rest.normals.clone()
        } else {
            normals_of(&self.rest.positions, &self.rest.triangles)
        };
        let mut pos = Vec::with_capacity(n);
        let mut nor = Vec::with_capacity(n);
        for (v, (joints, weights)) in self.joints.iter().zip(&self.weights).enumerate() {
            let mut m = Mat4::ZERO;
            for (&b, &w) in joints.iter().zip(weights) {
                let b = b as usize;
                if w == 0.0 {
                    continue;
                }
                let bone = bones.get(b).ok_or_else(|| RenderError::BadMesh {
                    what: "skinned body",
                    detail: format!("vertex {v} uses bone {b} of {}", bones.len()),
                })?;
                m += *bone * w;
            }
            pos.push(m.transform_point3(self.rest.positions[v]));
            nor.push(m.transform_vector3(normals[v]).normalize_or_zero());
        }
        Ok(MeshData {
            positions: pos,
            normals: nor,
            triangles: self.rest.triangles.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_triangle() -> MeshData {
        MeshData {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![],
            triangles: vec![[0, 1, 2]],
        }
    }

    #[test]
    fn an_index_past_the_vertices_is_refused_with_the_triangle_named() {
        let mut m = one_triangle();
        m.triangles.push([0, 1, 7]);
        let f = RenderFrame {
            body: Some(m),
            ..Default::default()
        };
        let e = scene_vertices(&f, true, true, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("triangle 1"), "{e}");
    }

    #[test]
    fn a_nan_vertex_skips_its_triangle_and_is_counted() {
        let mut m = one_triangle();
        m.positions.push(Vec3::NAN);
        m.triangles.push([0, 1, 3]);
        let f = RenderFrame {
            body: Some(m),
            ..Default::default()
        };
        let (v, s) = scene_vertices(&f, true, true, false).unwrap();
        assert_eq!((v.len(), s.skipped_triangles), (3, 1));
    }

    #[test]
    fn skinning_with_two_half_weights_averages_the_bones() {
        let s = SkinnedMesh {
            rest: one_triangle(),
            joints: vec![[0, 1, 0, 0]; 3],
            weights: vec![[0.5, 0.5, 0.0, 0.0]; 3],
        };
        let bones = [
            Mat4::IDENTITY,
            Mat4::from_translation(Vec3::new(0.0, 0.0, 2.0)),
        ];
        let m = s.pose(&bones).unwrap();
        assert!((m.positions[1] - Vec3::new(1.0, 0.0, 1.0)).length() < 1e-6);
        assert!(s.pose(&bones[..1]).is_err());
    }
}
