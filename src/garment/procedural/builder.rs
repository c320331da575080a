//! A garment mesh under construction: vertices, triangles with per-corner material
//! (pattern) coordinates, and the ellipse sizes the panels are cut to.

use crate::garment::Garment;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Mesh under construction: positions, triangles with per-corner material coordinates.
#[derive(Default)]
pub(super) struct Builder {
    pub(super) g: Garment,
}

impl Builder {
    pub(super) fn vertex(&mut self, p: Vec3) -> u32 {
        self.g.positions.push(p);
        (self.g.positions.len() - 1) as u32
    }
    pub(super) fn panel(&mut self, name: &str) -> u16 {
        self.g.panels.push(name.to_string());
        (self.g.panels.len() - 1) as u16
    }
    pub(super) fn ring(&mut self, pts: &[Vec3]) -> Vec<u32> {
        pts.iter().map(|&p| self.vertex(p)).collect()
    }

    /// A tube through closed rings of equal length. `panels` = (first column, panel id),
    /// sorted by column, first at 0; a panel runs to the next panel's first column.
    /// `keep(row, col)` decides whether the quad (row, col) exists (cut-outs).
    /// Returns the range of triangles it added.
    pub(super) fn tube(
        &mut self,
        rings: &[Vec<u32>],
        panels: &[(usize, u16)],
        keep: &dyn Fn(usize, usize) -> bool,
        straight_rows: bool,
    ) -> std::ops::Range<usize> {
        let first = self.g.triangles.len();
        let n = rings[0].len();
        let pos = |i: u32| self.g.positions[i as usize];
        // v per (row, column), accumulated along columns (k = 0..=n, n wraps to 0).
        let mut v_prev: Vec<f32> = vec![0.0; n + 1];
        let mut uv_rows: Vec<(Vec<f32>, Vec<f32>)> = Vec::with_capacity(rings.len());
        for (r, ring) in rings.iter().enumerate() {
            let mut s = vec![0.0f32; n + 1];
            for k in 0..n {
                s[k + 1] = s[k] + pos(ring[k]).distance(pos(ring[(k + 1) % n]));
            }
            let mut v = vec![0.0f32; n + 1];
            if r > 0 {
                let below = &rings[r - 1];
                for k in 0..=n {
                    v[k] = v_prev[k] + pos(ring[k % n]).distance(pos(below[k % n]));
                }
                if straight_rows {
                    // Rows are straight lines of the pattern (sleeves, legs: rings are
                    // parallel circles); the mean keeps the first row's length right.
                    let mean = (0..n).map(|k| v[k] - v_prev[k]).sum::<f32>() / n as f32;
                    let base = v_prev[0];
                    v.iter_mut().for_each(|x| *x = base + mean);
                }
            }
            v_prev.clone_from(&v);
            uv_rows.push((s, v));
        }
        let panel_of = |k: usize| -> (u16, usize, usize) {
            let mut idx = 0;
            for (j, &(c, _)) in panels.iter().enumerate() {
                if k >= c {
                    idx = j;
                }
            }
            let c0 = panels[idx].0;
            let c1 = panels.get(idx + 1).map_or(n, |p| p.0);
            (panels[idx].1, c0, c1)
        };
        for r in 0..rings.len() - 1 {
            for k in 0..n {
                if !keep(r, k) {
                    continue;
                }
                let (pid, c0, c1) = panel_of(k);
                // Material chart of this panel in this row pair: u from the centre line.
                let uv = |row: usize, col: usize| {
                    let (s, v) = &uv_rows[row];
                    let mid = 0.5 * (s[c0] + s[c1]);
                    Vec2::new(s[col] - mid, v[col])
                };
                let a = rings[r][k];
                let b = rings[r][(k + 1) % n];
                let c = rings[r + 1][(k + 1) % n];
                let d = rings[r + 1][k];
                let (ua, ub, uc, ud) = (uv(r, k), uv(r, k + 1), uv(r + 1, k + 1), uv(r + 1, k));
                // Alternate the diagonal so the mesh has no preferred shear direction.
                if (r + k) % 2 == 0 {
                    self.tri([a, b, c], [ua, ub, uc], pid);
                    self.tri([a, c, d], [ua, uc, ud], pid);
                } else {
                    self.tri([a, b, d], [ua, ub, ud], pid);
                    self.tri([b, c, d], [ub, uc, ud], pid);
                }
            }
        }
        first..self.g.triangles.len()
    }

    pub(super) fn tri(&mut self, t: [u32; 3], uv: [Vec2; 3], panel: u16) {
        self.g.triangles.push(t);
        self.g.tri_uv.push(uv);
        self.g.texture_uv.push(uv);
        self.g.tri_panel.push(panel);
    }

    /// Makes the triangles in `range` face away from the segment `axis` (outward), and
    /// their material charts counter-clockwise.
    pub(super) fn orient_outward(&mut self, range: std::ops::Range<usize>, axis: (Vec3, Vec3)) {
        let mut score = 0.0;
        for t in range.clone() {
            let [a, b, c] = self.g.triangles[t].map(|i| self.g.positions[i as usize]);
            let n = (b - a).cross(c - a);
            let ctr = (a + b + c) / 3.0;
            score += n.dot(ctr - closest_on_segment(ctr, axis.0, axis.1));
        }
        for t in range {
            if score < 0.0 {
                self.g.triangles[t].swap(1, 2);
                self.g.tri_uv[t].swap(1, 2);
                self.g.texture_uv[t].swap(1, 2);
            }
            // Mirror a chart: same rest shape, counter-clockwise orientation. The pattern
            // chart turns the same way over a whole panel, so it mirrors whole.
            for uv in [&mut self.g.tri_uv[t], &mut self.g.texture_uv[t]] {
                let [a, b, c] = *uv;
                if (b - a).perp_dot(c - a) < 0.0 {
                    *uv = [a, b, c].map(|p| Vec2::new(-p.x, p.y));
                }
            }
        }
    }

    /// Merges vertex `from` into `to` in every triangle.
    pub(super) fn weld(&mut self, pairs: &[(u32, u32)]) {
        let mut map: Vec<u32> = (0..self.g.positions.len() as u32).collect();
        for &(from, to) in pairs {
            map[from as usize] = to;
        }
        for t in &mut self.g.triangles {
            for i in t.iter_mut() {
                *i = map[*i as usize];
            }
        }
        for &(from, to) in pairs {
            let m = (self.g.positions[from as usize] + self.g.positions[to as usize]) * 0.5;
            self.g.positions[to as usize] = m;
        }
    }

    /// Boundary loops (edges used by one triangle), each as an ordered vertex list.
    pub(super) fn boundary_loops(&self) -> Vec<Vec<u32>> {
        let mut edges: Vec<(u32, u32)> = Vec::new();
        for t in &self.g.triangles {
            for k in 0..3 {
                edges.push((t[k], t[(k + 1) % 3]));
            }
        }
        let mut keyed: Vec<((u32, u32), usize)> = edges
            .iter()
            .enumerate()
            .map(|(i, &(a, b))| ((a.min(b), a.max(b)), i))
            .collect();
        keyed.sort_unstable();
        let mut next = vec![u32::MAX; self.g.positions.len()];
        let mut i = 0;
        while i < keyed.len() {
            let mut j = i + 1;
            while j < keyed.len() && keyed[j].0 == keyed[i].0 {
                j += 1;
            }
            if j - i == 1 {
                let (a, b) = edges[keyed[i].1];
                next[a as usize] = b;
            }
            i = j;
        }
        let mut seen = vec![false; next.len()];
        let mut loops = Vec::new();
        for s in 0..next.len() {
            if next[s] == u32::MAX || seen[s] {
                continue;
            }
            let mut lp = Vec::new();
            let mut c = s as u32;
            while !seen[c as usize] && next[c as usize] != u32::MAX {
                seen[c as usize] = true;
                lp.push(c);
                c = next[c as usize];
            }
            if lp.len() >= 3 {
                loops.push(lp);
            }
        }
        loops
    }
}

pub(crate) fn closest_on_segment(p: Vec3, a: Vec3, b: Vec3) -> Vec3 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    a + ab * t
}

/// Ellipse semi-axis a (x) for perimeter `p` and depth ratio k = b/a (Ramanujan).
pub(super) fn ellipse_a(p: f32, k: f32) -> f32 {
    p / (PI * (3.0 * (1.0 + k) - ((3.0 + k) * (1.0 + 3.0 * k)).sqrt()))
}

/// Ellipse semi-axis a for perimeter `p` and a given semi-axis b (bisection, Ramanujan).
pub(super) fn ellipse_a_for_b(p: f32, b: f32) -> f32 {
    let per = |a: f32| PI * (3.0 * (a + b) - ((3.0 * a + b) * (a + 3.0 * b)).max(0.0).sqrt());
    let (mut lo, mut hi) = (0.0f32, p * 0.5);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if per(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
