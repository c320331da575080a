//! Resolution: a procedural garment is re-cut from the same pattern at another vertex
//! count (down to ~300 or up to ~20K), which keeps its material coordinates, seams and
//! grade; [`Embedding`] maps a fine garment onto a coarse one (each fine vertex gets the
//! coarse triangle and barycentric coordinates it lies on), so a fine mesh can be shown
//! on a coarse simulation.
//!
//! Any garment (a loaded Berkeley or MakeHuman mesh) is downsampled by
//! [`super::downsample::downsample`]; the embedding works for both.

use super::procedural::{build, GarmentKind};
use super::{Garment, Grade, Result};
use crate::measurements::Measurements;
use glam::{Vec2, Vec3};

/// Fine vertices expressed on coarse triangles.
#[derive(Clone, Debug, Default)]
pub struct Embedding {
    /// Coarse triangle of each fine vertex.
    pub triangle: Vec<u32>,
    /// Barycentric coordinates in that triangle.
    pub bary: Vec<[f32; 3]>,
    /// Offset along the coarse triangle's normal (metres), kept so shapes are preserved.
    pub offset: Vec<f32>,
}

/// The same garment (kind, grade, body) re-cut at `target_vertices`.
pub fn recut(
    kind: GarmentKind,
    grade: Grade,
    body: &Measurements,
    target_vertices: usize,
) -> Result<Garment> {
    build(kind, grade, body, target_vertices)
}

/// The split `k` (each triangle into k²) that brings a garment file of `n` vertices
/// nearest `target`, where that is at least 2 (the file has under about a third of the
/// target): None for a file near the target or over it.
pub fn refine_factor(n: usize, target: usize) -> Option<u32> {
    if n == 0 {
        return None;
    }
    // A split by k has about k² times the vertices.
    let k = ((target as f64 / n as f64).sqrt().round() as u32).min(8);
    (k >= 2).then_some(k)
}

/// `g` refined by splitting every triangle into `k`² (each edge into `k` equal parts; the
/// new vertices on an edge are shared by the triangles beside it, seams included), with
/// positions and material coordinates interpolated, and the [`Embedding`] of the refined
/// garment in `g` (exact: every fine triangle lies inside one of `g`'s, so it has that
/// triangle's deformation gradient wherever `g` is simulated).
pub fn subdivide(g: &Garment, k: u32) -> (Garment, Embedding) {
    let k = k.max(1);
    let mut fine = Garment {
        name: g.name.clone(),
        positions: g.positions.clone(),
        triangles: Vec::with_capacity(g.triangles.len() * (k * k) as usize),
        tri_uv: Vec::with_capacity(g.triangles.len() * (k * k) as usize),
        texture_uv: Vec::new(),
        tri_panel: Vec::with_capacity(g.triangles.len() * (k * k) as usize),
        panels: g.panels.clone(),
        built: Vec::new(),
    };
    let mut emb = Embedding::default();
    // Coarse vertices first, each on the first triangle that has it.
    let mut placed = vec![false; g.positions.len()];
    emb.triangle = vec![0; g.positions.len()];
    emb.bary = vec![[1.0, 0.0, 0.0]; g.positions.len()];
    for (t, tri) in g.triangles.iter().enumerate() {
        for (c, &v) in tri.iter().enumerate() {
            if !placed[v as usize] {
                placed[v as usize] = true;
                emb.triangle[v as usize] = t as u32;
                let mut w = [0.0; 3];
                w[c] = 1.0;
                emb.bary[v as usize] = w;
            }
        }
    }
    let mut edge_points: std::collections::HashMap<(u32, u32), Vec<u32>> = Default::default();
    for (t, tri) in g.triangles.iter().enumerate() {
        let [pa, pb, pc] = tri.map(|i| g.positions[i as usize]);
        let [ua, ub, uc] = g.tri_uv[t];
        let [ta, tb, tc] = g.obj_uv()[t];
        // Lattice point (i, j): bary ((k-i-j)/k, i/k, j/k).
        let bary = |i: u32, j: u32| {
            let kf = k as f32;
            [(k - i - j) as f32 / kf, i as f32 / kf, j as f32 / kf]
        };
        let mut index = vec![u32::MAX; ((k + 1) * (k + 2) / 2) as usize];
        let slot = |i: u32, j: u32| (i * (2 * k + 3 - i) / 2 + j) as usize;
        for i in 0..=k {
            for j in 0..=k - i {
                let w = bary(i, j);
                let corner = [(i == 0 && j == 0), (i == k), (j == k)];
                let id = if let Some(c) = corner.iter().position(|&b| b) {
                    tri[c]
                } else {
                    // On an edge: shared with the triangle beside it, keyed by the edge's
                    // ends and the position along it from the lower-numbered end.
                    let on_edge = if j == 0 {
                        Some((tri[0], tri[1], i))
                    } else if i == 0 {
                        Some((tri[0], tri[2], j))
                    } else if i + j == k {
                        Some((tri[1], tri[2], j))
                    } else {
                        None
                    };
                    let new_vertex = |fine: &mut Garment, emb: &mut Embedding| {
                        fine.positions.push(pa * w[0] + pb * w[1] + pc * w[2]);
                        emb.triangle.push(t as u32);
                        emb.bary.push(w);
                        fine.positions.len() as u32 - 1
                    };
                    match on_edge {
                        Some((a, b, step)) => {
                            let (lo, hi, step) = if a < b {
                                (a, b, step)
                            } else {
                                (b, a, k - step)
                            };
                            let pts = edge_points
                                .entry((lo, hi))
                                .or_insert_with(|| vec![u32::MAX; k as usize + 1]);
                            if pts[step as usize] == u32::MAX {
                                pts[step as usize] = new_vertex(&mut fine, &mut emb);
                            }
                            pts[step as usize]
                        }
                        None => new_vertex(&mut fine, &mut emb),
                    }
                };
                index[slot(i, j)] = id;
            }
        }
        let uv = |i: u32, j: u32| {
            let w = bary(i, j);
            ua * w[0] + ub * w[1] + uc * w[2]
        };
        let tex = |i: u32, j: u32| {
            let w = bary(i, j);
            ta * w[0] + tb * w[1] + tc * w[2]
        };
        let mut push = |a: (u32, u32), b: (u32, u32), c: (u32, u32)| {
            fine.triangles.push([
                index[slot(a.0, a.1)],
                index[slot(b.0, b.1)],
                index[slot(c.0, c.1)],
            ]);
            fine.tri_uv.push([uv(a.0, a.1), uv(b.0, b.1), uv(c.0, c.1)]);
            fine.texture_uv
                .push([tex(a.0, a.1), tex(b.0, b.1), tex(c.0, c.1)]);
            fine.tri_panel.push(g.tri_panel[t]);
        };
        for i in 0..k {
            for j in 0..k - i {
                push((i, j), (i + 1, j), (i, j + 1));
                if i + j + 1 < k {
                    push((i + 1, j), (i + 1, j + 1), (i, j + 1));
                }
            }
        }
    }
    emb.offset = vec![0.0; fine.positions.len()];
    if !g.built.is_empty() {
        // A fitted garment refined: its built shape refined the same way.
        emb.apply(&g.built, &g.triangles, &mut fine.built);
    }
    (fine, emb)
}

/// A material-space match farther than this from the vertex as placed (m) is not used.
const FAR_MATCH: f32 = 0.01;

/// The coarse triangle nearest to `p` in space, of any panel, by brute force: only for a
/// vertex with no coarse triangle within 3 cells (15 cm) of it.
fn nearest_anywhere(coarse: &Garment, p: Vec3) -> (u32, [f32; 3]) {
    let mut best = (f32::MAX, 0u32, [1.0, 0.0, 0.0]);
    for (t, tri) in coarse.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| coarse.positions[i as usize]);
        let w = crate::geometry::closest_on_triangle(p, a, b, c)
            .0
            .to_array();
        let d = (a * w[0] + b * w[1] + c * w[2]).distance_squared(p);
        if d < best.0 {
            best = (d, t as u32, w);
        }
    }
    (best.1, best.2)
}

/// Coarse triangles bucketed on a grid of 5 cm cells, in pattern space per panel or in
/// space.
struct Buckets {
    cells: std::collections::HashMap<(u16, i32, i32, i32), Vec<u32>>,
}

const BUCKET: f32 = 0.05;

fn cell_of(p: Vec3) -> [i32; 3] {
    (p / BUCKET).floor().as_ivec3().to_array()
}

impl Buckets {
    /// Each triangle in every cell its box (`corners`) overlaps, under `panel`.
    fn new(n: usize, corners: impl Fn(usize) -> [Vec3; 3], panel: impl Fn(usize) -> u16) -> Self {
        let mut cells: std::collections::HashMap<_, Vec<u32>> = Default::default();
        for t in 0..n {
            let [a, b, c] = corners(t);
            let (lo, hi) = (cell_of(a.min(b).min(c)), cell_of(a.max(b).max(c)));
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        cells.entry((panel(t), x, y, z)).or_default().push(t as u32);
                    }
                }
            }
        }
        Buckets { cells }
    }

    /// The triangle nearest to `q` (of `corners`) in the cells up to 3 rings around it:
    /// the first ring that holds any, and one more unless `q` lies inside one.
    fn nearest(
        &self,
        panel: u16,
        q: Vec3,
        corners: impl Fn(usize) -> [Vec3; 3],
    ) -> Option<(u32, [f32; 3])> {
        let k = cell_of(q);
        let mut best: Option<(f32, u32, [f32; 3])> = None;
        let mut last_ring = 3;
        for r in 0..=3i32 {
            for dx in -r..=r {
                for dy in -r..=r {
                    for dz in -r..=r {
                        if dx.abs().max(dy.abs()).max(dz.abs()) != r {
                            continue;
                        }
                        let Some(ts) = self.cells.get(&(panel, k[0] + dx, k[1] + dy, k[2] + dz))
                        else {
                            continue;
                        };
                        for &t in ts {
                            let [a, b, c] = corners(t as usize);
                            let w = crate::geometry::closest_on_triangle(q, a, b, c)
                                .0
                                .to_array();
                            let d = (a * w[0] + b * w[1] + c * w[2]).distance_squared(q);
                            if best.is_none_or(|b| d < b.0) {
                                best = Some((d, t, w));
                            }
                        }
                    }
                }
            }
            if best.is_some_and(|b| b.0 == 0.0) || r >= last_ring {
                break;
            }
            if best.is_some() {
                last_ring = r + 1;
            }
        }
        best.map(|(_, t, w)| (t, w))
    }
}

impl Embedding {
    /// Embeds `fine` in `coarse` through material space: each fine vertex lies at its
    /// pattern coordinates in the coarse triangle of the same panel that covers them, or
    /// the nearest one where the coarse outline cuts a corner. Where the two garments do
    /// not have the same panels (two sleeves share a name and their charts overlap, so
    /// only the panel index tells them apart), or a material match lands far from the
    /// vertex as placed, the nearest triangle in space (of the vertex's panel where the
    /// panels agree). The offset along the coarse normal is measured as placed.
    /// Build-time only.
    pub fn new(fine: &Garment, coarse: &Garment) -> Embedding {
        let same_panels = fine.panels == coarse.panels
            && fine.tri_panel.len() == fine.triangles.len()
            && coarse.tri_panel.len() == coarse.triangles.len();
        let placed = |t: usize| coarse.triangles[t].map(|i| coarse.positions[i as usize]);
        let pattern = |t: usize| coarse.tri_uv[t].map(|u| u.extend(0.0));
        let coarse_panel = |t: usize| if same_panels { coarse.tri_panel[t] } else { 0 };
        // Panel and pattern position of each fine vertex: its first triangle's corner.
        let mut at: Vec<Option<(u16, Vec2)>> = vec![None; fine.positions.len()];
        if same_panels {
            for (t, tri) in fine.triangles.iter().enumerate() {
                for (k, &v) in tri.iter().enumerate() {
                    at[v as usize].get_or_insert((fine.tri_panel[t], fine.tri_uv[t][k]));
                }
            }
        }
        let n = coarse.triangles.len();
        let in_pattern = same_panels.then(|| Buckets::new(n, pattern, coarse_panel));
        let in_space = Buckets::new(n, placed, coarse_panel);
        let mut e = Embedding::default();
        for (v, &p) in fine.positions.iter().enumerate() {
            let panel = at[v].map_or(0, |a| a.0);
            let on_it = |&(t, w): &(u32, [f32; 3])| {
                let [a, b, c] = placed(t as usize);
                (a * w[0] + b * w[1] + c * w[2]).distance(p) < FAR_MATCH
            };
            let (t, w) = at[v]
                .zip(in_pattern.as_ref())
                .and_then(|((panel, u), g)| g.nearest(panel, u.extend(0.0), pattern))
                .filter(on_it)
                .or_else(|| in_space.nearest(panel, p, placed))
                .unwrap_or_else(|| nearest_anywhere(coarse, p));
            let [a, b, c] = placed(t as usize);
            let n = (b - a).cross(c - a).normalize_or_zero();
            let q = a * w[0] + b * w[1] + c * w[2];
            e.triangle.push(t);
            e.bary.push(w);
            e.offset.push((p - q).dot(n));
        }
        e
    }

    /// Fine positions from the coarse simulation's positions (`tris` = coarse triangles).
    /// Farthest a fine vertex lands from its own position when shown on `coarse` as
    /// placed (m): how well the coarse mesh carries the fine one.
    pub fn max_error(&self, fine: &Garment, coarse: &Garment) -> f32 {
        let mut shown = Vec::new();
        self.apply(&coarse.positions, &coarse.triangles, &mut shown);
        shown
            .iter()
            .zip(&fine.positions)
            .map(|(p, q)| p.distance(*q))
            .fold(0.0f32, f32::max)
    }

    pub fn apply(&self, coarse_x: &[Vec3], tris: &[[u32; 3]], out: &mut Vec<Vec3>) {
        out.clear();
        for ((&t, w), &o) in self.triangle.iter().zip(&self.bary).zip(&self.offset) {
            let [a, b, c] = tris[t as usize].map(|i| coarse_x[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            out.push(a * w[0] + b * w[1] + c * w[2] + n * o);
        }
    }
}
