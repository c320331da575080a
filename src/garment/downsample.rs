//! Downsampling any garment (a loaded Berkeley or MakeHuman mesh, say) to a target vertex
//! count by half-edge collapses, shortest edge first, in material space.
//!
//! - A collapse removes one vertex and moves its triangles' corners onto a neighbour; the
//!   neighbour's material coordinates in each of those triangles' charts are found by
//!   unfolding around the removed vertex (charts may differ from triangle to triangle).
//! - Outlines and seams (edges with one triangle, or between two panels) are features:
//!   their vertices only slide along them, and their corners (ends, junctions) stay.
//! - A collapse is refused when it would flip or squash a triangle (in material or world
//!   space), break the mesh's manifoldness, or change the material area of the removed
//!   vertex's star by more than [`STAR_AREA_TOLERANCE`] (an outline's curve cut short).
//!
//! - A garment whose rest state is its own 3D shape (a MakeHuman garment, a plain OBJ:
//!   [`super::Garment::from_rest_shape`]) gets the rest state of its coarse shape: each
//!   coarse triangle laid flat. Unfolding a curved star into one chart does not keep its
//!   edge lengths, so the coarse garment started strained where the fine one was at rest.
//!   Garments with a pattern (Berkeley, procedural) keep their material coordinates.
//!
//! [`super::resample::Embedding`] then shows the fine mesh on the coarse one.

use super::{Garment, GarmentError, Result};
use glam::{Vec2, Vec3};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Largest material-area change of one collapse, as a share of the removed vertex's star.
pub const STAR_AREA_TOLERANCE: f32 = 0.02;

/// Smallest triangle quality (4√3·area / Σ edge², 1 for equilateral) a collapse may make.
const MIN_QUALITY: f32 = 0.3;

struct Mesh {
    x: Vec<Vec3>,
    tris: Vec<[u32; 3]>,
    uv: Vec<[Vec2; 3]>,
    panel: Vec<u16>,
    alive: Vec<bool>,
    /// Alive triangles of each vertex.
    vt: Vec<Vec<u32>>,
    gone: Vec<bool>,
    corner: Vec<bool>,
}

/// Signed material area (positive for the pattern's orientation), as
/// [`Garment::material_area_of`] but of corners not yet stored.
fn signed_area([a, b, c]: [Vec2; 3]) -> f32 {
    0.5 * (b - a).perp_dot(c - a)
}

/// Signed, so a flipped triangle scores below zero.
fn quality(uv: [Vec2; 3]) -> f32 {
    let [a, b, c] = uv;
    let s = (b - a).length_squared() + (c - b).length_squared() + (a - c).length_squared();
    if s <= 0.0 {
        0.0
    } else {
        4.0 * 3f32.sqrt() * signed_area(uv) / s
    }
}

impl Mesh {
    fn corner_of(&self, t: u32, v: u32) -> usize {
        self.tris[t as usize].iter().position(|&i| i == v).unwrap()
    }

    /// Alive triangles holding both `a` and `b`.
    fn edge_tris(&self, a: u32, b: u32) -> Vec<u32> {
        self.vt[a as usize]
            .iter()
            .copied()
            .filter(|&t| self.tris[t as usize].contains(&b))
            .collect()
    }

    fn neighbours(&self, a: u32) -> Vec<u32> {
        let mut n: Vec<u32> = self.vt[a as usize]
            .iter()
            .flat_map(|&t| self.tris[t as usize])
            .filter(|&v| v != a)
            .collect();
        n.sort_unstable();
        n.dedup();
        n
    }

    /// Outline (one triangle) or seam (two panels, or more than two triangles).
    fn is_feature_edge(&self, a: u32, b: u32) -> bool {
        let e = self.edge_tris(a, b);
        e.len() != 2 || self.panel[e[0] as usize] != self.panel[e[1] as usize]
    }

    fn feature_neighbours(&self, a: u32) -> Vec<u32> {
        self.neighbours(a)
            .into_iter()
            .filter(|&v| self.is_feature_edge(a, v))
            .collect()
    }

    /// Tries to collapse `a` into `b`; true when done.
    fn collapse(&mut self, a: u32, b: u32) -> bool {
        if self.corner[a as usize] {
            return false;
        }
        let edge = self.edge_tris(a, b);
        if edge.is_empty() || edge.len() > 2 {
            return false;
        }
        let feats = self.feature_neighbours(a);
        if !feats.is_empty() {
            // Slide along the outline or seam only, never off it or round a corner.
            if feats.len() != 2 || !feats.contains(&b) {
                return false;
            }
        }
        // Link condition: the only common neighbours are the edge triangles' apexes.
        let apex: Vec<u32> = edge
            .iter()
            .map(|&t| {
                *self.tris[t as usize]
                    .iter()
                    .find(|&&v| v != a && v != b)
                    .unwrap()
            })
            .collect();
        let nb = self.neighbours(b);
        let common = self
            .neighbours(a)
            .into_iter()
            .filter(|v| *v != b && nb.binary_search(v).is_ok())
            .count();
        if common != apex.len() {
            return false;
        }
        // b's material coordinates in each triangle of a's star, by unfolding across the
        // shared edges (a, v) from the edge triangles, never across a feature edge.
        let star = self.vt[a as usize].clone();
        let mut b_uv: Vec<Option<Vec2>> = vec![None; star.len()];
        let mut queue: Vec<usize> = Vec::new();
        for (k, &t) in star.iter().enumerate() {
            if edge.contains(&t) {
                b_uv[k] = Some(self.uv[t as usize][self.corner_of(t, b)]);
                queue.push(k);
            }
        }
        while let Some(k) = queue.pop() {
            let t = star[k];
            let tri = self.tris[t as usize];
            for &v in &tri {
                if v == a || v == b || self.is_feature_edge(a, v) {
                    continue;
                }
                for (j, &s) in star.iter().enumerate() {
                    if b_uv[j].is_some() || !self.tris[s as usize].contains(&v) {
                        continue;
                    }
                    // The rigid map of t's chart onto s's that carries edge (a, v) over.
                    let (ta, tv) = (
                        self.uv[t as usize][self.corner_of(t, a)],
                        self.uv[t as usize][self.corner_of(t, v)],
                    );
                    let (sa, sv) = (
                        self.uv[s as usize][self.corner_of(s, a)],
                        self.uv[s as usize][self.corner_of(s, v)],
                    );
                    let (dt, ds) = ((tv - ta).normalize_or_zero(), (sv - sa).normalize_or_zero());
                    let rot = Vec2::new(dt.dot(ds), dt.perp_dot(ds));
                    let p = b_uv[k].unwrap() - ta;
                    b_uv[j] = Some(sa + rot.rotate(p));
                    queue.push(j);
                }
            }
        }
        // The new triangles, checked before anything changes.
        let mut before = 0.0f32;
        let mut after = 0.0f32;
        let mut changed: Vec<(u32, [Vec2; 3])> = Vec::new();
        for (k, &t) in star.iter().enumerate() {
            let uv = self.uv[t as usize];
            before += signed_area(uv);
            if edge.contains(&t) {
                continue;
            }
            let Some(bu) = b_uv[k] else {
                return false;
            };
            let c = self.corner_of(t, a);
            let mut nuv = uv;
            nuv[c] = bu;
            if quality(nuv) < MIN_QUALITY {
                return false;
            }
            let p = self.tris[t as usize].map(|i| self.x[i as usize]);
            let mut q = p;
            q[c] = self.x[b as usize];
            let (n0, n1) = (
                (p[1] - p[0]).cross(p[2] - p[0]),
                (q[1] - q[0]).cross(q[2] - q[0]),
            );
            if n0.dot(n1) <= 0.3 * n0.length() * n1.length() {
                return false;
            }
            after += signed_area(nuv);
            changed.push((t, nuv));
        }
        if (after - before).abs() > STAR_AREA_TOLERANCE * before.abs() {
            return false;
        }
        // Apply.
        for &t in &edge {
            self.alive[t as usize] = false;
            for v in self.tris[t as usize] {
                self.vt[v as usize].retain(|&s| s != t);
            }
        }
        for (t, nuv) in changed {
            let c = self.corner_of(t, a);
            self.tris[t as usize][c] = b;
            self.uv[t as usize] = nuv;
            self.vt[b as usize].push(t);
        }
        self.vt[a as usize].clear();
        self.gone[a as usize] = true;
        true
    }
}

/// `g` with at most about `target` vertices (it stops early, with what it reached, when no
/// allowed collapse is left); positions (and the built shape) of kept vertices are
/// unchanged.
pub fn downsample(g: &Garment, target: usize) -> Result<Garment> {
    g.validate()?;
    if target < 50 {
        return Err(GarmentError::Build {
            name: g.name.clone(),
            what: format!("downsampling target {target} is below 50 vertices"),
        });
    }
    let n = g.positions.len();
    if n <= target {
        return Ok(g.clone());
    }
    let rest_shape = is_rest_shape(g);
    let mut vt = vec![Vec::new(); n];
    for (t, tri) in g.triangles.iter().enumerate() {
        for &v in tri {
            vt[v as usize].push(t as u32);
        }
    }
    // Collapses are chosen on the built shape: a fitted garment (moved into a body's
    // folds) comes out as the same coarse mesh as the garment as made, its built shape
    // carried along.
    let mut m = Mesh {
        x: g.built_shape().to_vec(),
        tris: g.triangles.clone(),
        uv: g.tri_uv.clone(),
        panel: g.tri_panel.clone(),
        alive: vec![true; g.triangles.len()],
        vt,
        gone: vec![false; n],
        corner: vec![false; n],
    };
    // Corners: feature vertices that are not on exactly one feature line, or where it
    // turns by more than 30° (a sleeve's hem meeting its seam).
    for a in 0..n as u32 {
        let f = m.feature_neighbours(a);
        m.corner[a as usize] = match f.len() {
            0 => false,
            2 => {
                let (p, q) = (m.x[f[0] as usize], m.x[f[1] as usize]);
                let x = m.x[a as usize];
                (x - p).normalize_or_zero().dot((q - x).normalize_or_zero())
                    < 30f32.to_radians().cos()
            }
            _ => true,
        };
    }
    // Both directions of an edge, keyed by its length in µm. Positions never move, so an
    // entry stays current while both ends are alive and still share a triangle.
    let mut heap = BinaryHeap::new();
    let push_edge = |heap: &mut BinaryHeap<_>, m: &Mesh, a: u32, b: u32| {
        let l = (m.x[a as usize].distance(m.x[b as usize]) * 1e6) as u64;
        heap.push(Reverse((l, a, b)));
        heap.push(Reverse((l, b, a)));
    };
    for t in &g.triangles {
        for k in 0..3 {
            push_edge(&mut heap, &m, t[k], t[(k + 1) % 3]);
        }
    }
    let mut left = n;
    while left > target {
        let Some(Reverse((_, a, b))) = heap.pop() else {
            break;
        };
        if m.gone[a as usize] || m.gone[b as usize] || m.edge_tris(a, b).is_empty() {
            continue;
        }
        if m.collapse(a, b) {
            left -= 1;
            for v in m.neighbours(b) {
                push_edge(&mut heap, &m, b, v);
            }
        }
    }
    // Compact.
    let mut index = vec![u32::MAX; n];
    let mut out = Garment {
        name: format!("{}@{}", g.name, left),
        panels: g.panels.clone(),
        ..Default::default()
    };
    for t in 0..m.tris.len() {
        if !m.alive[t] {
            continue;
        }
        let tri = m.tris[t].map(|v| {
            if index[v as usize] == u32::MAX {
                index[v as usize] = out.positions.len() as u32;
                out.positions.push(g.positions[v as usize]);
                if !g.built.is_empty() {
                    out.built.push(g.built[v as usize]);
                }
            }
            index[v as usize]
        });
        out.triangles.push(tri);
        out.tri_uv.push(m.uv[t]);
        out.tri_panel.push(m.panel[t]);
    }
    if rest_shape {
        let shape = out.built_shape().to_vec();
        out.tri_uv = out
            .triangles
            .iter()
            .map(|t| super::flatten_triangle(t.map(|i| shape[i as usize])))
            .collect();
    }
    out.validate()?;
    Ok(out)
}

/// Whether `g`'s rest state is its own built shape: every triangle's material edge
/// lengths are its 3D edge lengths (within 0.1%).
pub fn is_rest_shape(g: &Garment) -> bool {
    let x = g.built_shape();
    g.triangles.iter().zip(&g.tri_uv).all(|(t, uv)| {
        (0..3).all(|k| {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let l3 = x[a].distance(x[b]);
            let l2 = uv[k].distance(uv[(k + 1) % 3]);
            (l3 - l2).abs() <= 1e-3 * l3.max(1e-6)
        })
    })
}
