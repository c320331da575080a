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
use glam::Vec3;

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

fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    // Ericson, Real-Time Collision Detection 5.1.5.
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    [1.0 - v - w, v, w]
}

impl Embedding {
    /// Embeds `fine` (same pattern, same placement) in `coarse` by nearest triangle.
    /// Build-time only (O(fine × coarse / bucket)); uses a coarse-triangle grid.
    pub fn new(fine: &Garment, coarse: &Garment) -> Embedding {
        let mut e = Embedding::default();
        let cell = 0.05f32;
        let key = |p: Vec3| {
            let g = (p / cell).floor();
            (g.x as i32, g.y as i32, g.z as i32)
        };
        let mut buckets: std::collections::BTreeMap<(i32, i32, i32), Vec<u32>> = Default::default();
        for (t, tri) in coarse.triangles.iter().enumerate() {
            let c = tri
                .iter()
                .map(|&i| coarse.positions[i as usize])
                .sum::<Vec3>()
                / 3.0;
            buckets.entry(key(c)).or_default().push(t as u32);
        }
        for &p in &fine.positions {
            let (kx, ky, kz) = key(p);
            let mut best = (f32::MAX, 0u32, [1.0, 0.0, 0.0]);
            for r in 1..4 {
                for dx in -r..=r {
                    for dy in -r..=r {
                        for dz in -r..=r {
                            if let Some(ts) = buckets.get(&(kx + dx, ky + dy, kz + dz)) {
                                for &t in ts {
                                    let [a, b, c] = coarse.triangles[t as usize]
                                        .map(|i| coarse.positions[i as usize]);
                                    let w = closest_on_triangle(p, a, b, c);
                                    let q = a * w[0] + b * w[1] + c * w[2];
                                    let d = q.distance_squared(p);
                                    if d < best.0 {
                                        best = (d, t, w);
                                    }
                                }
                            }
                        }
                    }
                }
                if best.0 < f32::MAX {
                    break;
                }
            }
            let [a, b, c] = coarse.triangles[best.1 as usize].map(|i| coarse.positions[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            let q = a * best.2[0] + b * best.2[1] + c * best.2[2];
            e.triangle.push(best.1);
            e.bary.push(best.2);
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
