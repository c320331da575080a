//! Self-collision (optional per scene): vertex-vertex proximity on a spatial hash.
//!
//! Vertices closer than `radius` that are not mesh neighbours are pushed apart to
//! `radius`, split by inverse mass. Strain limiting keeps every edge above 90% of its rest
//! length, so with `radius` below ~0.6 of the shortest edge only non-neighbours can come
//! that close; the 1-ring is excluded anyway. History: a pair that was already closer than
//! `radius` at the start of the substep keeps its earlier side (the push uses the start
//! positions' direction), so layers that touched do not swap.
//!
//! Candidates come from a Verlet list: the pairs closer than `radius + margin`, found on
//! a spatial hash and kept until some vertex has moved more than `margin / 2` since (two
//! vertices then close in by at most `margin`, so no pair outside the list can be within
//! `radius`: the list finds exactly the pairs a fresh hash would). A walking shirt
//! rebuilds it every few substeps instead of every one.
//!
//! The hash is a dense table (counting sort of cell hashes), rebuilt without allocating;
//! no HashMap. Cells are 2·reach wide, so a vertex's neighbours within the reach lie in
//! the 2×2×2 block of cells nearest to it: 8 lookups instead of 27 with reach-wide cells
//! (on a surface most cells are empty, and the lookups were half of the self-collision
//! time: 2K shirt walking, 7.8 ms/frame).

use glam::Vec3;

/// The Verlet list's margin as a multiple of the radius. 2K shirt walking, 90 frames:
/// margin 0.5, 1, 2, 3 → 10, 6, 2.6, 1.6 rebuilds per frame, 18, 111, 2.8K, 12.9K pairs,
/// 2.8, 2.3, 1.5, 1.7 ms/frame (a hash per substep: 4.0).
const MARGIN: f32 = 2.0;

#[derive(Clone, Debug, Default)]
pub struct SelfCollision {
    pub radius: f32,
    /// Candidate pairs (i < j, not 1-ring neighbours) within `radius + margin` at `built`.
    pairs: Vec<[u32; 2]>,
    /// Positions when `pairs` was built (empty: never built).
    built: Vec<Vec3>,
    margin: f32,
    mask: u32,
    cell_of: Vec<u32>,
    start: Vec<u32>,
    cursor: Vec<u32>,
    items: Vec<u32>,
    /// CSR 1-ring adjacency (excluded pairs).
    adj_start: Vec<u32>,
    adj: Vec<u32>,
}

impl SelfCollision {
    pub fn new(n: usize, tris: &[[u32; 3]], radius: f32) -> SelfCollision {
        let table = (2 * n).next_power_of_two().max(64);
        let (mut adj_start, mut adj) = (Vec::new(), Vec::new());
        super::collision::vertex_adjacency(n, tris, &mut adj_start, &mut adj);
        SelfCollision {
            radius,
            pairs: Vec::new(),
            built: Vec::new(),
            margin: MARGIN * radius,
            mask: (table - 1) as u32,
            cell_of: vec![0; n],
            start: vec![0; table + 1],
            cursor: vec![0; table + 1],
            items: vec![0; n],
            adj_start,
            adj,
        }
    }

    #[inline(always)]
    fn hash(&self, c: [i32; 3]) -> u32 {
        ((c[0].wrapping_mul(73_856_093))
            ^ (c[1].wrapping_mul(19_349_663))
            ^ (c[2].wrapping_mul(83_492_791))) as u32
            & self.mask
    }

    /// The cell of `p` (cells `2 · reach` wide), shifted by `-shift` cells (0.5: the
    /// first of the 2×2×2 block around `p`).
    #[inline(always)]
    fn coords(&self, p: Vec3, reach: f32, shift: f32) -> [i32; 3] {
        let g = p / (2.0 * reach) - Vec3::splat(shift);
        [g.x.floor() as i32, g.y.floor() as i32, g.z.floor() as i32]
    }

    /// True when the list is missing or some vertex moved more than half the margin
    /// relative to the mean motion. A pair's separation changes by δi − δj = (δi − c) −
    /// (δj − c) for any common c, so the whole garment walking along costs no rebuild.
    fn stale(&self, x: &[Vec3]) -> bool {
        if self.built.len() != x.len() || x.is_empty() {
            return true;
        }
        let sum: Vec3 = x.iter().zip(&self.built).map(|(p, q)| *p - *q).sum();
        let c = sum / x.len() as f32;
        let m2 = 0.25 * self.margin * self.margin;
        x.iter()
            .zip(&self.built)
            .any(|(p, q)| (*p - *q - c).length_squared() > m2)
    }

    /// The candidate pairs: within `radius + margin` of each other, not 1-ring neighbours.
    fn rebuild(&mut self, x: &[Vec3]) {
        let n = x.len();
        let reach = self.radius + self.margin;
        self.start.fill(0);
        for (i, p) in x.iter().enumerate() {
            let h = self.hash(self.coords(*p, reach, 0.0));
            self.cell_of[i] = h;
            self.start[h as usize + 1] += 1;
        }
        for i in 0..self.start.len() - 1 {
            self.start[i + 1] += self.start[i];
        }
        self.cursor.copy_from_slice(&self.start);
        for i in 0..n {
            let h = self.cell_of[i] as usize;
            self.items[self.cursor[h] as usize] = i as u32;
            self.cursor[h] += 1;
        }
        let reach2 = reach * reach;
        self.pairs.clear();
        for i in 0..n {
            let c = self.coords(x[i], reach, 0.5);
            let nb = &self.adj[self.adj_start[i] as usize..self.adj_start[i + 1] as usize];
            for dz in 0..=1 {
                for dy in 0..=1 {
                    for dx in 0..=1 {
                        let h = self.hash([c[0] + dx, c[1] + dy, c[2] + dz]) as usize;
                        // A cell's items are in increasing index order (counting sort
                        // over i): from the end, stop at the first j <= i.
                        for k in (self.start[h]..self.start[h + 1]).rev() {
                            let j = self.items[k as usize];
                            if j as usize <= i {
                                break;
                            }
                            if x[i].distance_squared(x[j as usize]) < reach2 && !nb.contains(&j) {
                                self.pairs.push([i as u32, j]);
                            }
                        }
                    }
                }
            }
        }
        self.built.clear();
        self.built.extend_from_slice(x);
    }

    /// One proximity pass. `x0` are the substep's start positions. Returns corrections made.
    pub fn solve(&mut self, x: &mut [Vec3], x0: &[Vec3], w: &[f32]) -> u64 {
        if self.stale(x) {
            self.rebuild(x);
        }
        let r = self.radius;
        let r2 = r * r;
        let mut count = 0;
        for &[i, j] in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            let d = x[i] - x[j];
            let d2 = d.length_squared();
            if d2 >= r2 {
                continue;
            }
            let wsum = w[i] + w[j];
            if wsum <= 0.0 {
                continue;
            }
            // Direction: the start positions' (history), else the current one.
            let d_start = x0[i] - x0[j];
            let dir = if d_start.length_squared() > 1e-12 {
                d_start.normalize()
            } else if d2 > 1e-14 {
                d / d2.sqrt()
            } else {
                Vec3::Y
            };
            let sep = d.dot(dir);
            let push = r - sep;
            if push <= 0.0 {
                continue;
            }
            let corr = dir * (push / wsum);
            x[i] += corr * w[i];
            x[j] -= corr * w[j];
            count += 1;
        }
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_close_unconnected_vertices_are_pushed_to_the_radius() {
        let mut sc = SelfCollision::new(2, &[], 0.01);
        let mut x = vec![Vec3::ZERO, Vec3::new(0.0, 0.004, 0.0)];
        let x0 = x.clone();
        let n = sc.solve(&mut x, &x0, &[1.0, 1.0]);
        assert_eq!(n, 1);
        assert!((x[0].distance(x[1]) - 0.01).abs() < 1e-6);
    }

    #[test]
    fn close_pairs_across_cell_boundaries_and_corners_are_all_found() {
        // Isolated pairs 0.1 m apart, each straddling a cell boundary (cells are 2·radius
        // = 0.02 m) along one, two or three axes, at positive and negative coordinates.
        let r = 0.01;
        let offsets = [
            (Vec3::new(-0.003, 0.0, 0.0), Vec3::new(0.004, 0.0, 0.0)),
            (Vec3::new(0.0, -0.004, 0.0), Vec3::new(0.0, 0.005, 0.0)),
            (Vec3::new(-0.003, -0.003, 0.0), Vec3::new(0.003, 0.003, 0.0)),
            (Vec3::splat(-0.003), Vec3::splat(0.002)),
            (
                Vec3::new(0.001, 0.0, -0.0045),
                Vec3::new(0.001, 0.0, 0.0045),
            ),
        ];
        let mut x = Vec::new();
        for (k, &(a, b)) in offsets.iter().enumerate() {
            // Either vertex first: the search runs from the lower index.
            for (m, (a, b)) in [(a, b), (b, a)].into_iter().enumerate() {
                for base in [Vec3::new(0.02, 0.04, 0.06), Vec3::new(-0.02, -0.04, -0.06)] {
                    let at = base + Vec3::new(0.1 * (2 * k + m) as f32, 0.0, 0.0) * base.x.signum();
                    x.push(at + a);
                    x.push(at + b);
                }
            }
        }
        let pairs = x.len() / 2;
        let mut sc = SelfCollision::new(x.len(), &[], r);
        let x0 = x.clone();
        let w = vec![1.0; x.len()];
        assert_eq!(sc.solve(&mut x, &x0, &w), pairs as u64);
        for p in x.chunks(2) {
            assert!((p[0].distance(p[1]) - r).abs() < 1e-5, "{p:?}");
        }
    }

    #[test]
    fn a_vertex_that_creeps_in_from_outside_the_candidate_list_is_still_pushed_out() {
        // Starts 5 radii away (outside radius + margin), then approaches by 0.3 radius
        // per pass, with every position between passes, as a walking substep would.
        let r = 0.01;
        let mut sc = SelfCollision::new(2, &[], r);
        let w = [1.0, 1.0];
        let mut x = vec![Vec3::ZERO, Vec3::new(5.0 * r, 0.0, 0.0)];
        let mut pushed = 0;
        for _ in 0..40 {
            let x0 = x.clone();
            x[1].x -= 0.3 * r;
            pushed += sc.solve(&mut x, &x0, &w);
            assert!(x[0].distance(x[1]) > r - 1e-6, "{x:?}");
        }
        assert!(pushed > 0);
    }

    #[test]
    fn a_garment_moving_as_one_keeps_its_list_and_its_pushes() {
        let r = 0.01;
        let mut sc = SelfCollision::new(2, &[], r);
        let w = [1.0, 1.0];
        let mut x = vec![Vec3::ZERO, Vec3::new(0.5 * r, 0.0, 0.0)];
        for k in 0..20 {
            let x0 = x.clone();
            for p in &mut x {
                *p += Vec3::new(0.0, 0.0, 0.03);
            }
            x[1].x = x[0].x + 0.5 * r;
            assert_eq!(sc.solve(&mut x, &x0, &w), 1, "pass {k}");
            assert!((x[0].distance(x[1]) - r).abs() < 1e-5);
        }
    }
}
