//! Geometric primitives shared by the avatar (which produces them) and the cloth solver
//! (which collides against them). Metres, right-handed, Y up.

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

/// An indexed triangle mesh with counter-clockwise (outward) winding.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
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
}
