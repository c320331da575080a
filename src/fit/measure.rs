//! Fit measures: garment vertices inside a closed body mesh, and world against material
//! area (the grade: a garment that kept its size has the world area of its pattern).
//!
//! Inside test: ray parity along +Z and −Z through a 2D grid of the body's triangles over
//! (x, y); a vertex counts as penetrating only when both rays say inside and no body
//! triangle is within the tolerance (a vertex lying on the skin is touching, not inside).
//! When the two rays disagree (a ray grazing an edge, an open spot in the mesh) the point
//! is nudged and tried again; what stays ambiguous is counted, not guessed.

use crate::geometry::TriMesh;
use glam::{Vec2, Vec3};

/// Depth (m) below which a garment vertex inside the body counts as touching the skin.
/// The collider is a vertex-plane approximation of the skin: concave spots (armpits) may
/// sit a millimetre or two outside it.
pub const PENETRATION_TOLERANCE: f32 = 0.002;

/// A closed body mesh prepared for inside queries. Built per query batch (cheap: one
/// pass over the triangles).
pub struct InsideProbe<'a> {
    mesh: &'a TriMesh,
    lo: Vec2,
    cell: f32,
    nx: usize,
    ny: usize,
    /// CSR: triangles per (x, y) cell.
    start: Vec<u32>,
    items: Vec<u32>,
}

/// Result of one batch of inside queries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Penetration {
    /// Points inside deeper than the tolerance.
    pub penetrating: usize,
    /// Points whose rays never agreed (counted as outside).
    pub ambiguous: usize,
}

impl<'a> InsideProbe<'a> {
    pub fn new(mesh: &'a TriMesh) -> InsideProbe<'a> {
        let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
        for p in &mesh.positions {
            lo = lo.min(p.truncate());
            hi = hi.max(p.truncate());
        }
        if mesh.positions.is_empty() || !lo.is_finite() || !hi.is_finite() {
            lo = Vec2::ZERO;
            hi = Vec2::ONE;
        }
        // About four triangles per occupied cell.
        let area = (hi - lo).x.max(1e-3) * (hi - lo).y.max(1e-3);
        let cell = (area / (mesh.triangles.len().max(1) as f32 / 4.0))
            .sqrt()
            .clamp(0.005, 0.2);
        let nx = (((hi.x - lo.x) / cell) as usize + 1).min(4096);
        let ny = (((hi.y - lo.y) / cell) as usize + 1).min(4096);
        let cell_range = |t: &[u32; 3]| {
            let ps = t.map(|i| mesh.positions[i as usize].truncate());
            let a = ((ps[0].min(ps[1]).min(ps[2]) - lo) / cell).floor();
            let b = ((ps[0].max(ps[1]).max(ps[2]) - lo) / cell).floor();
            let cl = |v: f32, n: usize| (v.max(0.0) as usize).min(n - 1);
            (cl(a.x, nx), cl(b.x, nx), cl(a.y, ny), cl(b.y, ny))
        };
        let mut count = vec![0u32; nx * ny + 1];
        for t in &mesh.triangles {
            let (x0, x1, y0, y1) = cell_range(t);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    count[y * nx + x + 1] += 1;
                }
            }
        }
        for i in 0..nx * ny {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[nx * ny] as usize];
        for (ti, t) in mesh.triangles.iter().enumerate() {
            let (x0, x1, y0, y1) = cell_range(t);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    items[fill[c] as usize] = ti as u32;
                    fill[c] += 1;
                }
            }
        }
        InsideProbe {
            mesh,
            lo,
            cell,
            nx,
            ny,
            start: count,
            items,
        }
    }

    fn cell_of(&self, p: Vec2) -> Option<usize> {
        let c = ((p - self.lo) / self.cell).floor();
        (c.x >= 0.0 && c.y >= 0.0 && (c.x as usize) < self.nx && (c.y as usize) < self.ny)
            .then(|| c.y as usize * self.nx + c.x as usize)
    }

    fn tri(&self, t: u32) -> [Vec3; 3] {
        self.mesh.triangles[t as usize].map(|i| self.mesh.positions[i as usize])
    }

    /// Parity of the vertical ray from `q` (up: +Z, else −Z), true = odd = inside.
    fn parity(&self, q: Vec3, up: bool) -> bool {
        let Some(c) = self.cell_of(q.truncate()) else {
            return false;
        };
        let mut odd = false;
        for &t in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
            let [a, b, cc] = self.tri(t);
            if let Some(z) = vertical_hit(a, b, cc, q.truncate()) {
                if (z > q.z) == up {
                    odd = !odd;
                }
            }
        }
        odd
    }

    /// Parities of the +Z and −Z rays, cast a hair apart so that a symmetric mesh cannot
    /// make both graze matching edges.
    fn parities(&self, q: Vec3) -> (bool, bool) {
        (
            self.parity(q + Vec3::new(3.1e-6, 1.3e-6, 0.0), true),
            self.parity(q - Vec3::new(1.7e-6, 2.9e-6, 0.0), false),
        )
    }

    /// Whether some body triangle is within `r` of `q`.
    fn near_surface(&self, q: Vec3, r: f32) -> bool {
        let a = ((q.truncate() - Vec2::splat(r) - self.lo) / self.cell).floor();
        let b = ((q.truncate() + Vec2::splat(r) - self.lo) / self.cell).floor();
        let cl = |v: f32, n: usize| (v.max(0.0) as usize).min(n - 1);
        for y in cl(a.y, self.ny)..=cl(b.y, self.ny) {
            for x in cl(a.x, self.nx)..=cl(b.x, self.nx) {
                let c = y * self.nx + x;
                for &t in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                    let [p0, p1, p2] = self.tri(t);
                    if closest_on_triangle(q, p0, p1, p2).distance_squared(q) <= r * r {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Inside (deeper than `tol`)? None when the rays never agreed.
    pub fn inside(&self, q: Vec3, tol: f32) -> Option<bool> {
        if !q.is_finite() {
            return None;
        }
        const NUDGE: [Vec2; 4] = [
            Vec2::ZERO,
            Vec2::new(1.7e-5, 0.9e-5),
            Vec2::new(-1.1e-5, 2.3e-5),
            Vec2::new(2.9e-5, -1.9e-5),
        ];
        for n in NUDGE {
            let (up, down) = self.parities(q + n.extend(0.0));
            if up == down {
                return Some(up && !self.near_surface(q, tol));
            }
        }
        None
    }

    /// Counts the points inside the body deeper than `tol`.
    pub fn count(&self, points: &[Vec3], tol: f32) -> Penetration {
        let mut p = Penetration::default();
        for &q in points {
            match self.inside(q, tol) {
                Some(true) => p.penetrating += 1,
                Some(false) => {}
                None => p.ambiguous += 1,
            }
        }
        p
    }

    /// Closest point on the mesh to `q` and that triangle's unit outward normal: rings of
    /// cells around q's cell until no nearer triangle can exist (at most 32 rings).
    pub fn closest(&self, q: Vec3) -> Option<(Vec3, Vec3)> {
        self.closest_where(q, |_, _| true)
    }

    /// Unit outward normal of triangle `t`.
    fn normal(&self, t: u32) -> Vec3 {
        let [a, b, c] = self.tri(t);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// [`Self::closest`] among the surface points that `accept` (point, its triangle).
    fn closest_where(&self, q: Vec3, accept: impl Fn(Vec3, u32) -> bool) -> Option<(Vec3, Vec3)> {
        let c = ((q.truncate() - self.lo) / self.cell).floor();
        let (cx, cy) = (c.x as i64, c.y as i64);
        let mut best: Option<(f32, Vec3, u32)> = None;
        for r in 0..32i64 {
            for y in (cy - r)..=(cy + r) {
                for x in (cx - r)..=(cx + r) {
                    if (y - cy).abs() != r && (x - cx).abs() != r {
                        continue; // inner cells were done in earlier rings
                    }
                    if x < 0 || y < 0 || x >= self.nx as i64 || y >= self.ny as i64 {
                        continue;
                    }
                    let cell = y as usize * self.nx + x as usize;
                    for &t in &self.items[self.start[cell] as usize..self.start[cell + 1] as usize]
                    {
                        let [a, b, cc] = self.tri(t);
                        let p = closest_on_triangle(q, a, b, cc);
                        let d = p.distance_squared(q);
                        if best.is_none_or(|bb| d < bb.0) && accept(p, t) {
                            best = Some((d, p, t));
                        }
                    }
                }
            }
            // Anything in ring r + 1 is at least r · cell away in (x, y).
            if let Some((d, _, _)) = best {
                let reach = r as f32 * self.cell;
                if d <= reach * reach {
                    break;
                }
            }
        }
        best.map(|(_, p, t)| (p, self.normal(t)))
    }

    /// Untangling by orientation (paper §5): every point inside the mesh deeper than `tol`
    /// goes to its closest surface point plus `offset` along the outward normal, and loses
    /// the inward part of its velocity. Returns how many were moved.
    pub fn push_out(&self, x: &mut [Vec3], v: &mut [Vec3], tol: f32, offset: f32) -> usize {
        let mut moved = 0;
        for (p, vel) in x.iter_mut().zip(v.iter_mut()) {
            if self.inside(*p, tol) != Some(true) {
                continue;
            }
            if let Some((mut c, mut n)) = self.closest(*p) {
                if n == Vec3::ZERO {
                    continue;
                }
                // Where two parts of the posed body overlap (an arm raised into the
                // shoulder), the nearest skin can be buried in the other part: then the
                // nearest skin that has the outside in front of it.
                if self.inside(c + n * offset, tol) == Some(true) {
                    let outer = |s: Vec3, t: u32| {
                        let m = self.normal(t);
                        m != Vec3::ZERO && self.inside(s + m * offset, tol) == Some(false)
                    };
                    if let Some(o) = self.closest_where(*p, outer) {
                        (c, n) = o;
                    }
                }
                *p = c + n * offset;
                let vn = vel.dot(n);
                if vn < 0.0 {
                    *vel -= n * vn;
                }
                moved += 1;
            }
        }
        moved
    }

    /// The points inside deeper than `tol` (indices).
    pub fn penetrating(&self, points: &[Vec3], tol: f32) -> Vec<u32> {
        (0..points.len() as u32)
            .filter(|&i| self.inside(points[i as usize], tol) == Some(true))
            .collect()
    }
}

/// z where the vertical line through `q` (x, y) crosses triangle abc, if it does.
/// Half-open edge rule on the barycentrics so a line through a shared edge counts once.
fn vertical_hit(a: Vec3, b: Vec3, c: Vec3, q: Vec2) -> Option<f32> {
    let (a2, b2, c2) = (a.truncate(), b.truncate(), c.truncate());
    let d = (b2 - a2).perp_dot(c2 - a2);
    if d.abs() < 1e-14 {
        return None; // the triangle is edge-on to the ray
    }
    let w0 = (b2 - q).perp_dot(c2 - q) / d;
    let w1 = (c2 - q).perp_dot(a2 - q) / d;
    let w2 = 1.0 - w0 - w1;
    (w0 >= 0.0 && w1 >= 0.0 && w2 > 0.0).then_some(w0 * a.z + w1 * b.z + w2 * c.z)
}

/// Closest point to `p` on triangle abc ([`crate::geometry::closest_on_triangle`]).
pub fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (w, _) = crate::geometry::closest_on_triangle(p, a, b, c);
    a * w.x + b * w.y + c * w.z
}

/// Total world area of triangles over positions `x`, m².
pub fn world_area(x: &[Vec3], tris: &[[u32; 3]]) -> f64 {
    tris.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| x[i as usize]);
            0.5 * (b - a).cross(c - a).length() as f64
        })
        .sum()
}

/// Root-mean-square distance between two equally long point sets, metres.
pub fn rms_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    if a.is_empty() || a.len() != b.len() {
        return f32::INFINITY;
    }
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| p.distance_squared(*q) as f64)
        .sum();
    (s / a.len() as f64).sqrt() as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(h: f32) -> TriMesh {
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * h;
        let positions = vec![
            p(-1., -1., -1.),
            p(1., -1., -1.),
            p(1., 1., -1.),
            p(-1., 1., -1.),
            p(-1., -1., 1.),
            p(1., -1., 1.),
            p(1., 1., 1.),
            p(-1., 1., 1.),
        ];
        let triangles = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [3, 7, 6],
            [3, 6, 2],
            [0, 4, 7],
            [0, 7, 3],
            [1, 2, 6],
            [1, 6, 5],
        ];
        TriMesh {
            positions,
            triangles,
        }
    }

    #[test]
    fn points_inside_a_cube_count_and_points_on_its_skin_do_not() {
        let m = cube(0.1);
        let probe = InsideProbe::new(&m);
        let pts = [
            Vec3::ZERO,                    // deep inside
            Vec3::new(0.0999, 0.0, 0.0),   // inside by 0.1 mm: touching
            Vec3::new(0.2, 0.0, 0.0),      // outside
            Vec3::new(0.03, 0.03, 0.0),    // rays through the diagonal edges of the caps
            Vec3::new(0.05, 0.05, -0.099), // near a face, inside by 1 mm
        ];
        let inside: Vec<_> = pts.iter().map(|&q| probe.inside(q, 0.002)).collect();
        assert_eq!(
            inside,
            vec![
                Some(true),
                Some(false),
                Some(false),
                Some(true),
                Some(false)
            ]
        );
        assert_eq!(probe.count(&pts, 0.0).penetrating, 4);
    }

    #[test]
    fn a_point_inside_is_pushed_out_through_the_nearest_face() {
        let m = cube(0.1);
        let probe = InsideProbe::new(&m);
        let mut x = vec![Vec3::new(0.0, 0.09, 0.02), Vec3::new(0.3, 0.0, 0.0)];
        let mut v = vec![Vec3::new(0.0, -1.0, 0.5), Vec3::ZERO];
        assert_eq!(probe.push_out(&mut x, &mut v, 0.0, 0.004), 1);
        assert!(
            x[0].distance(Vec3::new(0.0, 0.104, 0.02)) < 1e-5,
            "{}",
            x[0]
        );
        assert_eq!(v[0], Vec3::new(0.0, 0.0, 0.5));
        assert_eq!(x[1], Vec3::new(0.3, 0.0, 0.0));
    }

    #[test]
    fn a_point_behind_skin_buried_in_an_overlapping_part_is_pushed_out_of_both() {
        // Two cubes overlapping as a raised arm does a shoulder: the point is inside the
        // second only, nearest to the first's face, which lies inside the second.
        let mut m = cube(0.1);
        let b = cube(0.1);
        let n = m.positions.len() as u32;
        m.positions
            .extend(b.positions.iter().map(|p| *p + Vec3::new(0.15, 0.0, 0.0)));
        m.triangles
            .extend(b.triangles.iter().map(|t| t.map(|i| i + n)));
        let probe = InsideProbe::new(&m);
        let mut x = vec![Vec3::new(0.105, 0.0, 0.01)];
        let mut v = vec![Vec3::ZERO];
        assert_eq!(probe.inside(x[0], 0.0), Some(true));
        assert_eq!(probe.push_out(&mut x, &mut v, 0.0, 0.004), 1);
        assert_eq!(
            probe.inside(x[0], 0.0),
            Some(false),
            "still inside at {}",
            x[0]
        );
        // Out through the second cube's nearest face (y or z = ±0.1), not its far end.
        assert!(
            x[0].distance(Vec3::new(0.105, 0.0, 0.01)) < 0.11,
            "{}",
            x[0]
        );
    }

    #[test]
    fn the_closest_point_of_a_triangle_is_its_vertex_edge_or_inside() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        assert_eq!(closest_on_triangle(Vec3::new(-1., -1., 0.), a, b, c), a);
        assert_eq!(
            closest_on_triangle(Vec3::new(0.5, -1., 0.3), a, b, c),
            Vec3::new(0.5, 0., 0.)
        );
        let p = closest_on_triangle(Vec3::new(0.2, 0.2, 0.7), a, b, c);
        assert!(p.distance(Vec3::new(0.2, 0.2, 0.)) < 1e-6, "{p}");
    }
}
