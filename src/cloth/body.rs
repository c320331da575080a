//! The body surface the cloth collides with during one frame: the collision mesh's
//! triangles along the body's path over the frame (two or more poses, linear between
//! consecutive ones), with
//! - the nearest triangle to a point, found through the nearest body vertex (a grid of
//!   the mesh's vertices) and its incident triangles, then by walking across edges;
//! - the closest point on a triangle at any fraction of the frame, with the smooth
//!   (interpolated vertex) normal there;
//! - the generalized winding number (Jacobson et al. 2013), which says which side of the
//!   closed surface a point is on without trusting any one triangle's normal: ≈ 1 inside,
//!   ≈ 0 outside, ½ on the surface; on a body mesh cut open at a part boundary it still
//!   reads ≈ 1 deep inside a limb and ≈ 0 away from it.

use super::collision::MeshGrid;
use crate::geometry::{closest_on_triangle, solid_angle, TriMesh};
use glam::Vec3;

/// No triangle.
pub const NONE: u32 = u32::MAX;

/// The body's mesh along its path over one frame.
#[derive(Clone, Debug, Default)]
pub struct BodySurface {
    /// Vertex positions at each pose of the path (`path[0]` the frame's start).
    path: Vec<Vec<Vec3>>,
    /// Unit vertex normals at each pose.
    normals: Vec<Vec<Vec3>>,
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, the triangle across each edge (edge k = corners k, k+1).
    adjacent: Vec<[u32; 3]>,
    /// The mesh's boundary loops (vertex rings running with its winding).
    boundary_loops: Vec<Vec<u32>>,
    /// Per vertex, its triangles (CSR).
    vert_start: Vec<u32>,
    vert_tris: Vec<u32>,
    /// The vertices at the frame's end, for the nearest-vertex search.
    grid: MeshGrid,
    /// Mean edge length (m).
    pub mean_edge: f32,
    /// The surface at one substep, computed once for all queries of that substep:
    /// positions and normals at `now_s`, positions at `before_s` (the substep's start).
    now_s: f32,
    now: Vec<Vec3>,
    now_n: Vec<Vec3>,
    before_s: f32,
    before: Vec<Vec3>,
    /// How far the body has travelled (m): the sum over substeps of the largest vertex
    /// displacement. Never reset, so differences bound the motion between two substeps
    /// of the same frame (frames may jump: a frame's first substep searches afresh).
    travel: f64,
}

/// The closest point of a triangle to a query point at some fraction of the frame.
#[derive(Clone, Copy, Debug)]
pub struct Closest {
    pub point: Vec3,
    /// The smooth outward normal there (vertex normals interpolated).
    pub normal: Vec3,
    /// Barycentric coordinates of `point`.
    pub bary: Vec3,
    /// Squared distance to the query.
    pub d2: f32,
    /// 0..=2: the point lies on edge k (corners k, k+1) or past it; 3: inside the face.
    pub region: u8,
}

impl BodySurface {
    /// The surface of `poses` (one mesh per pose of the body's path over the frame, all
    /// with the same triangles; their vertex normals with them). Topology-dependent
    /// tables are kept from the last call when the triangles are the same.
    pub fn set_path(&mut self, poses: &[(&TriMesh, &[Vec3])]) {
        self.now_s = f32::NAN;
        self.before_s = f32::NAN;
        let Some(&(first, _)) = poses.first() else {
            self.path.clear();
            self.normals.clear();
            self.triangles.clear();
            return;
        };
        if self.triangles != first.triangles {
            self.triangles.clone_from(&first.triangles);
            self.build_topology(first.positions.len());
        }
        let k = poses.len();
        self.path.resize_with(k, Vec::new);
        self.normals.resize_with(k, Vec::new);
        for (i, (m, n)) in poses.iter().enumerate() {
            self.path[i].clone_from(&m.positions);
            self.normals[i].clear();
            self.normals[i].extend_from_slice(n);
        }
        let end = &self.path[k - 1];
        let mut e = 0.0;
        let mut cnt = 0;
        for t in self.triangles.iter().take(2000) {
            e += end[t[0] as usize].distance(end[t[1] as usize]);
            cnt += 1;
        }
        self.mean_edge = if cnt > 0 { e / cnt as f32 } else { 0.02 };
        // Cells of two body edges: the nearest vertex is then within one cell of any
        // point near the surface.
        self.grid.rebuild(end, (2.0 * self.mean_edge).max(0.01));
    }

    fn build_topology(&mut self, n: usize) {
        let t = &self.triangles;
        self.vert_start.clear();
        self.vert_start.resize(n + 1, 0);
        for tri in t {
            for &v in tri {
                if (v as usize) < n {
                    self.vert_start[v as usize + 1] += 1;
                }
            }
        }
        for i in 0..n {
            self.vert_start[i + 1] += self.vert_start[i];
        }
        self.vert_tris.clear();
        self.vert_tris.resize(self.vert_start[n] as usize, 0);
        let mut fill = self.vert_start.clone();
        for (k, tri) in t.iter().enumerate() {
            for &v in tri {
                if (v as usize) < n {
                    self.vert_tris[fill[v as usize] as usize] = k as u32;
                    fill[v as usize] += 1;
                }
            }
        }
        let mut edges: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(3 * t.len());
        for (k, tri) in t.iter().enumerate() {
            for e in 0..3u8 {
                let (a, b) = (tri[e as usize], tri[(e as usize + 1) % 3]);
                edges.push((a.min(b), a.max(b), k as u32, e));
            }
        }
        self.boundary_loops = crate::geometry::boundary_loops(t);
        self.boundary_loops.retain(|ring| ring.len() >= 3);
        edges.sort_unstable();
        self.adjacent = vec![[NONE; 3]; t.len()];
        for w in edges.windows(2) {
            if (w[0].0, w[0].1) == (w[1].0, w[1].1) {
                self.adjacent[w[0].2 as usize][w[0].3 as usize] = w[1].2;
                self.adjacent[w[1].2 as usize][w[1].3 as usize] = w[0].2;
            }
        }
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty() || self.path.is_empty()
    }

    /// Computes the surface at the substep from `s0` to `s1` once, for the queries at
    /// those fractions (a substep's start is usually the last one's end: kept).
    pub fn set_substep(&mut self, s0: f32, s1: f32) {
        if self.path.is_empty() {
            return;
        }
        if self.now_s == s0 {
            std::mem::swap(&mut self.before, &mut self.now);
            self.before_s = s0;
        } else if self.before_s != s0 {
            let n = self.path[0].len();
            let mut b = std::mem::take(&mut self.before);
            b.clear();
            b.extend((0..n as u32).map(|v| self.vertex_on_path(v, s0)));
            self.before = b;
            self.before_s = s0;
        }
        let n = self.path[0].len();
        let (mut p, mut q) = (
            std::mem::take(&mut self.now),
            std::mem::take(&mut self.now_n),
        );
        p.clear();
        q.clear();
        p.extend((0..n as u32).map(|v| self.vertex_on_path(v, s1)));
        q.extend((0..n as u32).map(|v| self.normal_on_path(v, s1)));
        (self.now, self.now_n) = (p, q);
        self.now_s = s1;
        let step = self
            .now
            .iter()
            .zip(&self.before)
            .map(|(a, b)| a.distance_squared(*b))
            .fold(0.0f32, f32::max)
            .sqrt();
        self.travel += step as f64;
    }

    /// How far the body has travelled so far (see the field).
    pub fn travel(&self) -> f64 {
        self.travel
    }

    /// Vertex `v` at fraction `s` of the frame (0 = start, 1 = end).
    #[inline(always)]
    pub fn vertex(&self, v: u32, s: f32) -> Vec3 {
        if s == self.now_s {
            return self.now[v as usize];
        }
        if s == self.before_s {
            return self.before[v as usize];
        }
        self.vertex_on_path(v, s)
    }

    #[inline(always)]
    fn vertex_on_path(&self, v: u32, s: f32) -> Vec3 {
        on_path(&self.path, v, s)
    }

    #[inline(always)]
    fn normal(&self, v: u32, s: f32) -> Vec3 {
        if s == self.now_s {
            return self.now_n[v as usize];
        }
        self.normal_on_path(v, s)
    }

    #[inline(always)]
    fn normal_on_path(&self, v: u32, s: f32) -> Vec3 {
        on_path(&self.normals, v, s)
    }

    /// Where the point with barycentric coordinates `bary` on triangle `t` is at `s`.
    #[inline(always)]
    pub fn point(&self, t: u32, bary: Vec3, s: f32) -> Vec3 {
        let [a, b, c] = self.triangles[t as usize];
        self.vertex(a, s) * bary.x + self.vertex(b, s) * bary.y + self.vertex(c, s) * bary.z
    }

    /// The closest point of triangle `t` at fraction `s` to `q`.
    #[inline(always)]
    pub fn closest(&self, t: u32, q: Vec3, s: f32) -> Closest {
        let [ia, ib, ic] = self.triangles[t as usize];
        let (a, b, c) = (self.vertex(ia, s), self.vertex(ib, s), self.vertex(ic, s));
        let (bary, region) = closest_on_triangle(q, a, b, c);
        let point = a * bary.x + b * bary.y + c * bary.z;
        let n =
            self.normal(ia, s) * bary.x + self.normal(ib, s) * bary.y + self.normal(ic, s) * bary.z;
        let face = (b - a).cross(c - a);
        // The smooth normal where it agrees with the face (a fold-over or degenerate
        // triangle's vertex normals can point anywhere); else the face normal.
        let normal = if n.dot(face) > 0.0 {
            n.normalize_or_zero()
        } else {
            face.normalize_or_zero()
        };
        Closest {
            point,
            normal,
            bary,
            d2: point.distance_squared(q),
            region,
        }
    }

    /// The triangle nearest `q` at the frame's end: among the triangles of the nearest
    /// body vertex (within about two body edges of the surface), then walked; `NONE` when
    /// no body vertex is that near.
    pub fn nearest(&self, q: Vec3) -> u32 {
        let Some(v) = self.grid.nearest(&self.path[self.path.len() - 1], q) else {
            return NONE;
        };
        let (s0, s1) = (self.vert_start[v as usize], self.vert_start[v as usize + 1]);
        let mut best = (f32::MAX, NONE);
        for &t in &self.vert_tris[s0 as usize..s1 as usize] {
            let c = self.closest(t, q, 1.0);
            if c.d2 < best.0 {
                best = (c.d2, t);
            }
        }
        if best.1 == NONE {
            return NONE;
        }
        self.walk(best.1, q, 1.0).0
    }

    /// From triangle `t`, steps across the edge the closest point lies on while the
    /// triangle there is nearer (at most 8 steps): the nearest triangle in the
    /// neighbourhood, with its closest point.
    pub fn walk(&self, mut t: u32, q: Vec3, s: f32) -> (u32, Closest) {
        let mut c = self.closest(t, q, s);
        for _ in 0..8 {
            if c.region == 3 {
                break;
            }
            let next = self.adjacent[t as usize][c.region as usize];
            if next == NONE {
                break;
            }
            let cn = self.closest(next, q, s);
            if cn.d2 + 1e-12 < c.d2 {
                t = next;
                c = cn;
            } else {
                break;
            }
        }
        (t, c)
    }

    /// True when triangles `a` and `b` share an edge (or are the same).
    pub fn are_neighbours(&self, a: u32, b: u32) -> bool {
        a == b || (a != NONE && b != NONE && self.adjacent[a as usize].contains(&b))
    }

    /// The generalized winding number of the surface at fraction `s` around `q`: the sum
    /// of the triangles' signed solid angles over 4π, each boundary loop (a mesh of some
    /// body parts is cut open) capped by a fan to its centroid, as
    /// [`TriMesh::capped`] does. ≈ 1 inside, ≈ 0 outside, 2 where the body overlaps itself.
    pub fn winding_number(&self, q: Vec3, s: f32) -> f32 {
        let mut sum: f64 = self
            .triangles
            .iter()
            .map(|&[a, b, c]| {
                solid_angle(
                    self.vertex(a, s) - q,
                    self.vertex(b, s) - q,
                    self.vertex(c, s) - q,
                )
            })
            .sum();
        for ring in &self.boundary_loops {
            let c = ring.iter().map(|&v| self.vertex(v, s)).sum::<Vec3>() / ring.len() as f32 - q;
            for k in 0..ring.len() {
                let (a, b) = (ring[(k + 1) % ring.len()], ring[k]);
                sum += solid_angle(self.vertex(a, s) - q, self.vertex(b, s) - q, c);
            }
        }
        (sum / (4.0 * std::f64::consts::PI)) as f32
    }
}

/// Vertex `v` of the per-pose arrays `poses` at fraction `s` of the path: linear between
/// the two poses around it.
#[inline(always)]
fn on_path(poses: &[Vec<Vec3>], v: u32, s: f32) -> Vec3 {
    let v = v as usize;
    let k = poses.len();
    if k == 1 {
        return poses[0][v];
    }
    let f = (s.clamp(0.0, 1.0)) * (k - 1) as f32;
    let i = (f as usize).min(k - 2);
    let t = f - i as f32;
    poses[i][v].lerp(poses[i + 1][v], t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed, outward-wound cube of side 2 centred at the origin.
    fn cube() -> (TriMesh, Vec<Vec3>) {
        let p: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { -1.0 } else { 1.0 },
                    if i & 2 == 0 { -1.0 } else { 1.0 },
                    if i & 4 == 0 { -1.0 } else { 1.0 },
                )
            })
            .collect();
        let quads = [
            [0, 2, 3, 1], // z = -1
            [4, 5, 7, 6], // z = +1
            [0, 1, 5, 4], // y = -1
            [2, 6, 7, 3], // y = +1
            [0, 4, 6, 2], // x = -1
            [1, 3, 7, 5], // x = +1
        ];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        let n: Vec<Vec3> = p.iter().map(|v| v.normalize()).collect();
        (
            TriMesh {
                positions: p,
                triangles: t,
            },
            n,
        )
    }

    #[test]
    fn the_winding_number_is_one_inside_a_closed_surface_and_zero_outside() {
        let (m, n) = cube();
        let mut b = BodySurface::default();
        b.set_path(&[(&m, &n)]);
        assert!((b.winding_number(Vec3::new(0.3, -0.2, 0.5), 0.0) - 1.0).abs() < 1e-4);
        assert!(b.winding_number(Vec3::new(2.5, 0.1, 0.0), 0.0).abs() < 1e-4);
        assert!(b.winding_number(Vec3::new(0.0, 0.0, -1.05), 0.0).abs() < 1e-3);
    }

    #[test]
    fn a_surface_cut_open_is_capped_so_the_winding_number_still_tells_inside() {
        let (mut m, n) = cube();
        m.triangles.truncate(10); // the x = +1 face removed
        let mut b = BodySurface::default();
        b.set_path(&[(&m, &n)]);
        assert!((b.winding_number(Vec3::new(0.5, 0.0, 0.0), 0.0) - 1.0).abs() < 1e-3);
        assert!(b.winding_number(Vec3::new(1.5, 0.0, 0.0), 0.0).abs() < 1e-3);
    }

    #[test]
    fn the_nearest_triangle_and_its_closest_point_lie_on_the_face_under_the_point() {
        let (m, n) = cube();
        let mut b = BodySurface::default();
        b.set_path(&[(&m, &n)]);
        let q = Vec3::new(0.2, 1.3, -0.4);
        let t = b.nearest(q);
        assert_ne!(t, NONE);
        let c = b.closest(t, q, 1.0);
        assert!(
            (c.point - Vec3::new(0.2, 1.0, -0.4)).length() < 1e-5,
            "{:?}",
            c.point
        );
        assert!((c.d2 - 0.09).abs() < 1e-5);
    }

    #[test]
    fn a_moving_surface_is_interpolated_between_the_poses_of_its_path() {
        let (m, n) = cube();
        let mut moved = m.clone();
        moved.positions.iter_mut().for_each(|p| *p += Vec3::X);
        let mut b = BodySurface::default();
        b.set_path(&[(&m, &n), (&moved, &n)]);
        let v0 = b.vertex(0, 0.0);
        assert!((b.vertex(0, 0.5) - (v0 + 0.5 * Vec3::X)).length() < 1e-6);
        assert!((b.vertex(0, 1.0) - (v0 + Vec3::X)).length() < 1e-6);
    }

    #[test]
    fn a_walk_from_a_neighbouring_face_reaches_the_face_under_the_point() {
        let (m, n) = cube();
        let mut b = BodySurface::default();
        b.set_path(&[(&m, &n)]);
        let q = Vec3::new(0.5, 1.2, 0.1); // above the y = +1 face
        let (t, c) = b.walk(10, q, 0.0); // from an x = +1 triangle
        assert!(
            (c.point - Vec3::new(0.5, 1.0, 0.1)).length() < 1e-5,
            "{t} {:?}",
            c.point
        );
    }
}
