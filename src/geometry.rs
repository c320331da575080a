//! Geometric primitives shared by the avatar (which produces them) and the cloth solver
//! (which collides against them). Metres, right-handed, Y up.

/// MakeHuman's units (decimetres) to metres: its base mesh, proxies and clothes.
pub const MAKEHUMAN_TO_METRES: f32 = 0.1;

use glam::Vec3;

/// A tapered capsule: the set of points within a linearly interpolated radius of segment a-b.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    pub a: Vec3,
    pub b: Vec3,
    /// Radius at `a`.
    pub ra: f32,
    /// Radius at `b`.
    pub rb: f32,
}

/// The signed solid angle (steradians) that triangle (a, b, c), given relative to the
/// viewpoint, subtends there (Van Oosterom and Strackee): positive when the triangle winds
/// counter-clockwise seen from the viewpoint's side its normal faces away from.
#[inline]
pub fn solid_angle(a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let num = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    2.0 * (num as f64).atan2(den as f64)
}

/// An indexed triangle mesh with counter-clockwise (outward) winding.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// A closed UV sphere (outward winding): `rings` bands from pole to pole, `segments`
    /// around. For test bodies.
    pub fn uv_sphere(centre: Vec3, r: f32, rings: u32, segments: u32) -> TriMesh {
        let (rings, segments) = (rings.max(2), segments.max(3));
        let mut positions = vec![centre + Vec3::Y * r];
        for i in 1..rings {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..segments {
                let ph = std::f32::consts::TAU * j as f32 / segments as f32;
                let d = Vec3::new(th.sin() * ph.cos(), th.cos(), -th.sin() * ph.sin());
                positions.push(centre + d * r);
            }
        }
        positions.push(centre - Vec3::Y * r);
        let ring = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
        let south = positions.len() as u32 - 1;
        let mut triangles = Vec::new();
        for j in 0..segments {
            triangles.push([0, ring(1, j), ring(1, j + 1)]);
            triangles.push([south, ring(rings - 1, j + 1), ring(rings - 1, j)]);
            for i in 1..rings - 1 {
                let (a, b) = (ring(i, j), ring(i, j + 1));
                let (c, d) = (ring(i + 1, j), ring(i + 1, j + 1));
                triangles.push([a, c, d]);
                triangles.push([a, d, b]);
            }
        }
        TriMesh {
            positions,
            triangles,
        }
    }

    /// Area-weighted vertex normals (unit length; zero for isolated vertices).
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut n = vec![Vec3::ZERO; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            let fn_ = (b - a).cross(c - a);
            for &i in t {
                n[i as usize] += fn_;
            }
        }
        n.iter_mut().for_each(|v| *v = v.normalize_or_zero());
        n
    }

    /// Adds `other`'s vertices and triangles to this mesh (one body of several parts).
    pub fn append(&mut self, other: &TriMesh) {
        let n = self.positions.len() as u32;
        self.positions.extend(&other.positions);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + n)));
    }

    /// The mesh with every boundary loop closed by a fan to the loop's centroid (one new
    /// vertex per loop), so that inside and outside are defined for a mesh cut open (a
    /// collision body of the upper parts only). Closed meshes come back unchanged.
    pub fn capped(&self) -> TriMesh {
        let mut out = self.clone();
        for ring in boundary_loops(&self.triangles) {
            let c = ring
                .iter()
                .map(|&i| self.positions[i as usize])
                .sum::<Vec3>()
                / ring.len() as f32;
            let ci = out.positions.len() as u32;
            out.positions.push(c);
            // The boundary runs with the mesh's winding, so the cap runs against it.
            for k in 0..ring.len() {
                out.triangles
                    .push([ring[(k + 1) % ring.len()], ring[k], ci]);
            }
        }
        out
    }

    /// Generalized winding number of the mesh at `p` (Jacobson et al. 2013): the solid
    /// angle the triangles subtend at `p` over 4π, by Van Oosterom and Strackee's formula.
    /// About 1 inside a closed outward mesh, 0 outside, 2 where the surface passes over
    /// itself twice (a body intersecting itself). Brute force: a measure.
    pub fn winding_number(&self, p: Vec3) -> f32 {
        let omega: f64 = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize] - p);
                solid_angle(a, b, c)
            })
            .sum();
        (omega / (4.0 * std::f64::consts::PI)) as f32
    }
}

/// The boundary loops of a triangle mesh, each in the mesh's winding: directed edges
/// whose reverse is not in the mesh, chained, the loop with the lowest vertex first.
pub fn boundary_loops(triangles: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut directed: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .collect();
    directed.sort_unstable();
    let has = |e: (u32, u32)| directed.binary_search(&e).is_ok();
    let mut next: std::collections::BTreeMap<u32, u32> = directed
        .iter()
        .copied()
        .filter(|&(a, b)| !has((b, a)))
        .collect();
    let mut loops = Vec::new();
    while let Some((&start, _)) = next.iter().next() {
        let mut ring = vec![start];
        let mut v = start;
        while let Some(w) = next.remove(&v) {
            if w == start {
                break;
            }
            ring.push(w);
            v = w;
        }
        loops.push(ring);
    }
    loops
}

/// Barycentric coordinates of the point of triangle (a, b, c) closest to `p` (Ericson,
/// Real-Time Collision Detection, 5.1.5), and where it lies: 0..=2 on (or past) edge k,
/// from corner k to corner k + 1; 3 inside the face.
#[inline(always)]
pub fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, u8) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (Vec3::X, 2); // corner a: edges 0 and 2 meet there
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (Vec3::Y, 0);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (Vec3::new(1.0 - v, v, 0.0), 0);
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (Vec3::Z, 1);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (Vec3::new(1.0 - w, 0.0, w), 2);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (Vec3::new(0.0, 1.0 - w, w), 1);
    }
    let den = va + vb + vc;
    if den.abs() < 1e-30 {
        return (Vec3::X, 2);
    }
    let inv = 1.0 / den;
    let v = vb * inv;
    let w = vc * inv;
    (Vec3::new(1.0 - v - w, v, w), 3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_winding_number_is_one_inside_a_closed_mesh_zero_outside_and_two_where_it_overlaps_itself(
    ) {
        let a = TriMesh::uv_sphere(Vec3::ZERO, 0.1, 12, 16);
        assert!((a.winding_number(Vec3::new(0.02, 0.03, -0.01)) - 1.0).abs() < 1e-3);
        assert!(a.winding_number(Vec3::new(0.15, 0.0, 0.0)).abs() < 1e-3);
        // Two spheres in one mesh, 2 cm of overlap on the x axis.
        let mut both = a.clone();
        both.append(&TriMesh::uv_sphere(Vec3::X * 0.18, 0.1, 12, 16));
        assert!((both.winding_number(Vec3::X * 0.09) - 2.0).abs() < 1e-3);
        assert!((both.winding_number(Vec3::X * -0.05) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn a_mesh_cut_open_is_capped_so_inside_and_outside_are_defined_again() {
        let s = TriMesh::uv_sphere(Vec3::ZERO, 0.1, 12, 16);
        assert_eq!(s.capped(), s, "a closed mesh comes back unchanged");
        // Cut the top off (every triangle touching the pole's first two rings).
        let open = TriMesh {
            positions: s.positions.clone(),
            triangles: s
                .triangles
                .iter()
                .copied()
                .filter(|t| t.iter().all(|&i| s.positions[i as usize].y < 0.08))
                .collect(),
        };
        let inside = Vec3::new(0.0, 0.05, 0.0);
        assert!(open.winding_number(inside) < 0.9, "the hole leaks");
        let closed = open.capped();
        assert_eq!(
            closed.positions.len(),
            s.positions.len() + 1,
            "one loop, one cap"
        );
        assert!((closed.winding_number(inside) - 1.0).abs() < 1e-3);
        assert!(closed.winding_number(Vec3::new(0.0, 0.2, 0.0)).abs() < 1e-3);
    }
}
