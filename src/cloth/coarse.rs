//! A coarse level for fine garments: stretch limited on a downsampled copy of the mesh and
//! the coarse correction carried to every fine vertex.
//!
//! Gauss-Seidel edge constraints move a load by about one ring per sweep, so the finer the
//! mesh the softer it is for the same sweeps: a 20K T-shirt walking with one sweep per
//! substep sagged until 40% of its area was over the +10% limit. The coarse level
//! (the garment downsampled, [`crate::garment::downsample`], whose vertices are a subset
//! of the fine ones) caps every coarse edge at its material length × (1 + `stretch`) in
//! top-down sweeps, and each fine vertex moves by the coarse displacement interpolated in
//! the coarse triangle it is embedded in through material space (as hierarchical
//! position-based dynamics does).
//! Only stretch is capped: a coarse edge shorter than its material length is a fold or a
//! wrinkle of the fine mesh, which the coarse level must not flatten.

use crate::garment::{downsample::downsample, resample::Embedding, Garment, Result};
use glam::Vec3;

/// Coarse sweeps per call. Equal shares, not masses and not shock propagation: on the
/// walking 20K shirt, moving the lower end the whole way (which carries a hanging sheet's
/// load in one sweep) blew up within 8 frames, and equal shares with 2 sweeps left 1% of
/// the area over the limit where 4 left none on most frames.
const SWEEPS: u32 = 4;

/// The coarse level of a fine garment.
#[derive(Clone, Debug)]
pub struct CoarseLevel {
    /// Fine vertex of each coarse vertex.
    fine_of: Vec<u32>,
    /// Coarse edges (coarse indices), top to bottom, and their longest allowed length.
    edges: Vec<[u32; 2]>,
    max_len: Vec<f32>,
    /// Per fine vertex: the coarse triangle's corners and barycentric coordinates.
    corners: Vec<[u32; 3]>,
    bary: Vec<[f32; 3]>,
    xc: Vec<Vec3>,
    pinned: Vec<bool>,
    moved: Vec<Vec3>,
    /// Coarse vertices.
    pub vertices: usize,
}

impl CoarseLevel {
    /// `fine` downsampled to about `target` vertices; coarse edges capped at `stretch`
    /// (e.g. 0.05: 5% over the material length).
    pub fn new(fine: &Garment, target: usize, stretch: f32) -> Result<CoarseLevel> {
        let coarse = downsample(fine, target)?;
        // Kept vertices keep their positions exactly: find them by bit pattern.
        let key = |p: Vec3| p.to_array().map(f32::to_bits);
        let index: std::collections::HashMap<[u32; 3], u32> = fine
            .positions
            .iter()
            .enumerate()
            .map(|(i, &p)| (key(p), i as u32))
            .collect();
        let fine_of = coarse
            .positions
            .iter()
            .map(|&p| index.get(&key(p)).copied())
            .collect::<Option<Vec<u32>>>()
            .ok_or_else(|| crate::garment::GarmentError::Build {
                name: fine.name.clone(),
                what: "a downsampled vertex is not one of the garment's own".into(),
            })?;
        let mut edges: Vec<([u32; 2], f32)> = Vec::new();
        for (t, tri) in coarse.triangles.iter().enumerate() {
            let uv = coarse.tri_uv[t];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                edges.push(([a.min(b), a.max(b)], uv[k].distance(uv[(k + 1) % 3])));
            }
        }
        edges.sort_by_key(|e| e.0);
        edges.dedup_by_key(|e| e.0);
        let height =
            |e: &[u32; 2]| coarse.positions[e[0] as usize].y + coarse.positions[e[1] as usize].y;
        edges.sort_by(|a, b| height(&b.0).total_cmp(&height(&a.0)));
        let emb = Embedding::new(fine, &coarse);
        let corners = emb
            .triangle
            .iter()
            .map(|&t| coarse.triangles[t as usize])
            .collect();
        let n = coarse.positions.len();
        Ok(CoarseLevel {
            fine_of,
            max_len: edges.iter().map(|e| e.1 * (1.0 + stretch)).collect(),
            edges: edges.into_iter().map(|e| e.0).collect(),
            corners,
            bary: emb.bary,
            xc: vec![Vec3::ZERO; n],
            pinned: vec![false; n],
            moved: vec![Vec3::ZERO; n],
            vertices: n,
        })
    }

    /// One coarse sweep on `x` (`w`: the fine inverse masses; a coarse vertex whose fine
    /// vertex is pinned is pinned). Returns the coarse edges corrected.
    pub fn correct(&mut self, x: &mut [Vec3], w: &[f32]) -> u32 {
        for (k, &f) in self.fine_of.iter().enumerate() {
            self.xc[k] = x[f as usize];
            self.pinned[k] = w[f as usize] == 0.0;
        }
        let mut corrected = 0;
        for _ in 0..SWEEPS {
            for (e, &lmax) in self.edges.iter().zip(&self.max_len) {
                let (i, j) = (e[0] as usize, e[1] as usize);
                let d = self.xc[j] - self.xc[i];
                let l = d.length();
                if l <= lmax {
                    continue;
                }
                let (fi, fj) = match (self.pinned[i], self.pinned[j]) {
                    (true, true) => continue,
                    (true, false) => (0.0, 1.0),
                    (false, true) => (1.0, 0.0),
                    (false, false) => (0.5, 0.5),
                };
                let corr = d * ((l - lmax) / l);
                self.xc[i] += corr * fi;
                self.xc[j] -= corr * fj;
                corrected += 1;
            }
        }
        if corrected == 0 {
            return 0;
        }
        for (k, &f) in self.fine_of.iter().enumerate() {
            self.moved[k] = self.xc[k] - x[f as usize];
        }
        for (i, (c, b)) in self.corners.iter().zip(&self.bary).enumerate() {
            if w[i] == 0.0 {
                continue;
            }
            let m = &self.moved;
            x[i] += m[c[0] as usize] * b[0] + m[c[1] as usize] * b[1] + m[c[2] as usize] * b[2];
        }
        corrected
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1 m sheet of n×n vertices hanging in the XY plane (top row at y = 0.5).
    fn hanging(n: usize) -> Garment {
        let mut g = crate::garment::procedural::sheet(n, 1.0, Vec3::ZERO);
        for p in &mut g.positions {
            *p = Vec3::new(p.x, -p.z, 0.0);
        }
        g
    }

    #[test]
    fn a_stretched_fine_sheet_is_pulled_back_to_its_coarse_cap_and_its_pins_hold() {
        // Hanging from its top row, stretched 50% downwards.
        let g = hanging(40);
        let mut x: Vec<Vec3> = g
            .positions
            .iter()
            .map(|p| Vec3::new(p.x, 0.5 + (p.y - 0.5) * 1.5, p.z))
            .collect();
        let top = x.iter().map(|p| p.y).fold(f32::MIN, f32::max);
        let w: Vec<f32> = x
            .iter()
            .map(|p| if p.y >= top - 1e-6 { 0.0 } else { 1.0 })
            .collect();
        let mut c = CoarseLevel::new(&g, 200, 0.05).unwrap();
        assert!(c.vertices <= 220, "{}", c.vertices);
        let before = x.clone();
        assert!(c.correct(&mut x, &w) > 0);
        for _ in 0..200 {
            c.correct(&mut x, &w);
        }
        // Pinned vertices stay; the bottom rises from 1.5 × its depth.
        for i in 0..x.len() {
            if w[i] == 0.0 {
                assert_eq!(x[i], before[i]);
            }
        }
        let depth = |x: &[Vec3]| top - x.iter().map(|p| p.y).fold(f32::MAX, f32::min);
        let (d0, d1) = (depth(&before), depth(&x));
        assert!(d0 > 1.49 && d1 < 1.2, "{d0} -> {d1}");
        // Every coarse edge within its cap (diagonals allow a little more than 1.05 ×).
        for (e, &lmax) in c.edges.iter().zip(&c.max_len) {
            let [a, b] = e.map(|k| x[c.fine_of[k as usize] as usize]);
            assert!(a.distance(b) < lmax * 1.02, "{} > {lmax}", a.distance(b));
        }
        assert!(x.iter().all(|p| p.is_finite()));
    }

    #[test]
    fn a_slack_sheet_is_left_as_it_is() {
        let g = hanging(30);
        // Compressed 20%: every coarse edge is shorter than its material length.
        let mut x: Vec<Vec3> = g.positions.iter().map(|p| *p * 0.8).collect();
        let before = x.clone();
        let w = vec![1.0; x.len()];
        let mut c = CoarseLevel::new(&g, 150, 0.05).unwrap();
        assert_eq!(c.correct(&mut x, &w), 0);
        assert_eq!(x, before);
    }
}
