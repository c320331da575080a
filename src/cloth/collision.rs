//! Body collision (paper §5): the garment against the moving collision body.
//!
//! The body is given per frame as [`Colliders`]: tapered capsules (one per bone) and
//! optionally a decimated mesh with vertex normals. The solver keeps the previous
//! frame's colliders and interpolates both per substep, so every query knows where the
//! body surface was at the start of the substep (history) and where it is now.
//!
//! - Untangling pre-existing penetrations by the body's orientation: a cloth vertex on
//!   the inner side of a capsule (or behind a mesh vertex's normal plane) is moved out
//!   along the outward surface normal to the cloth thickness.
//! - Preventing impending ones (history-based): if a vertex was outside at the start of
//!   the substep and is now past the capsule's axis, it is pushed out on the side it came
//!   from, not through. Substeps adapt so the body moves less than half its thinnest
//!   radius per substep; a fast arm therefore cannot skip over a sleeve.
//! - Edges that stay pierced (long edges over thin capsules) are pushed out once per frame.
//! - Friction: positional Coulomb friction on the motion relative to the body surface.

use crate::geometry::{Capsule, TriMesh};
use glam::Vec3;

/// The collision body of one frame (what the avatar's collision body produces).
#[derive(Clone, Debug, Default)]
pub struct Colliders {
    pub capsules: Vec<Capsule>,
    /// A decimated body mesh and its unit vertex normals (same length as the positions).
    pub mesh: Option<(TriMesh, Vec<Vec3>)>,
}

impl Colliders {
    /// Copies `other` into `self` reusing the allocations.
    pub fn copy_from(&mut self, other: &Colliders) {
        self.capsules.clone_from(&other.capsules);
        match (&mut self.mesh, &other.mesh) {
            (Some((m, n)), Some((om, on))) => {
                m.positions.clone_from(&om.positions);
                m.triangles.clone_from(&om.triangles);
                n.clone_from(on);
            }
            (s, o) => *s = o.clone(),
        }
    }

    /// How deep `p` is inside the body (metres; 0 or less: outside): behind the tangent
    /// plane of the nearest mesh vertex when there is a mesh (the collider the solver uses
    /// then), else the deepest inside any capsule. A measure, not a solver query (brute
    /// force over the mesh).
    pub fn depth_inside(&self, p: Vec3) -> f32 {
        if let Some((m, n)) = &self.mesh {
            return self
                .nearest_mesh_vertex(p)
                .map_or(0.0, |j| -(p - m.positions[j]).dot(n[j]));
        }
        self.capsules
            .iter()
            .map(|k| {
                let (_, c, r) = CapsuleQ::new(k, 0.0).closest(p);
                r - (p - c).length()
            })
            .fold(0.0f32, f32::max)
    }

    /// The body-mesh vertex nearest `p` (None without a mesh). Brute force: a measure.
    pub fn nearest_mesh_vertex(&self, p: Vec3) -> Option<usize> {
        let (m, _) = self.mesh.as_ref()?;
        (0..m.positions.len()).min_by(|&a, &b| {
            m.positions[a]
                .distance_squared(p)
                .total_cmp(&m.positions[b].distance_squared(p))
        })
    }

    /// How far `p` is from the body (m): to the nearest mesh vertex when there is a mesh,
    /// else to the nearest capsule surface (0 inside). A measure (brute force).
    pub fn distance_from_body(&self, p: Vec3) -> f32 {
        if let Some((m, _)) = &self.mesh {
            return m
                .positions
                .iter()
                .map(|q| q.distance_squared(p))
                .fold(f32::MAX, f32::min)
                .sqrt();
        }
        self.capsules
            .iter()
            .map(|k| {
                let (_, c, r) = CapsuleQ::new(k, 0.0).closest(p);
                ((p - c).length() - r).max(0.0)
            })
            .fold(f32::MAX, f32::min)
    }

    /// True when every number is finite and every radius positive.
    pub fn is_valid(&self) -> bool {
        self.capsules.iter().all(|c| {
            c.a.is_finite()
                && c.b.is_finite()
                && c.ra.is_finite()
                && c.rb.is_finite()
                && c.ra >= 0.0
                && c.rb >= 0.0
        }) && self.mesh.as_ref().is_none_or(|(m, n)| {
            m.positions.len() == n.len()
                && m.positions.iter().all(|p| p.is_finite())
                && n.iter().all(|p| p.is_finite())
        })
    }
}

/// A capsule prepared for fast queries.
#[derive(Clone, Copy, Debug, Default)]
pub struct CapsuleQ {
    pub a: Vec3,
    pub ab: Vec3,
    pub inv_len2: f32,
    pub ra: f32,
    pub dr: f32,
    pub centre: Vec3,
    /// Squared radius of a sphere that contains the capsule grown by the thickness.
    pub bound2: f32,
}

impl CapsuleQ {
    pub fn new(c: &Capsule, thickness: f32) -> CapsuleQ {
        let ab = c.b - c.a;
        let l2 = ab.length_squared();
        let half = 0.5 * l2.sqrt();
        let br = half + c.ra.max(c.rb) + thickness;
        CapsuleQ {
            a: c.a,
            ab,
            inv_len2: if l2 > 1e-12 { 1.0 / l2 } else { 0.0 },
            ra: c.ra,
            dr: c.rb - c.ra,
            centre: c.a + ab * 0.5,
            bound2: br * br,
        }
    }
    /// Closest axis parameter, axis point and radius there.
    #[inline(always)]
    pub fn closest(&self, x: Vec3) -> (f32, Vec3, f32) {
        let t = ((x - self.a).dot(self.ab) * self.inv_len2).clamp(0.0, 1.0);
        (t, self.a + self.ab * t, self.ra + self.dr * t)
    }
    #[inline(always)]
    pub fn at(&self, t: f32) -> (Vec3, f32) {
        (self.a + self.ab * t, self.ra + self.dr * t)
    }
}

/// Interpolates capsule `i` between two frames (s = 0 → prev, 1 → cur).
pub fn lerp_capsule(p: &Capsule, c: &Capsule, s: f32) -> Capsule {
    Capsule {
        a: p.a.lerp(c.a, s),
        b: p.b.lerp(c.b, s),
        ra: p.ra + (c.ra - p.ra) * s,
        rb: p.rb + (c.rb - p.rb) * s,
    }
}

/// Counters of what collision handling did in one frame.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct CollisionCounts {
    /// Vertex pushes out of a capsule or the mesh.
    pub vertex_contacts: u64,
    /// Pushes that used the history side (the vertex had crossed the axis).
    pub history_saves: u64,
    /// Edges found piercing a capsule and pushed out.
    pub pierced_edges: u64,
    /// Self-collision pair corrections.
    pub self_contacts: u64,
    /// Winding-number queries: new contacts found behind their body triangle.
    pub winding_queries: u64,
    /// Vertex searches for the nearest body triangle skipped: the vertex was clear of
    /// the body by more than both could have moved since its last search.
    pub clear_skips: u64,
}

impl std::ops::AddAssign for CollisionCounts {
    fn add_assign(&mut self, o: CollisionCounts) {
        self.vertex_contacts += o.vertex_contacts;
        self.history_saves += o.history_saves;
        self.pierced_edges += o.pierced_edges;
        self.self_contacts += o.self_contacts;
        self.winding_queries += o.winding_queries;
        self.clear_skips += o.clear_skips;
    }
}

/// Pushes vertex `x` out of capsule `c1` (current) using `c0` (start of substep) and the
/// vertex's start position `x0` for the history side. Returns the push depth (0 if none)
/// and the surface displacement over the substep at the contact (for friction).
#[inline(always)]
pub fn push_out_capsule(
    x: &mut Vec3,
    x0: Vec3,
    c1: &CapsuleQ,
    c0: &CapsuleQ,
    thickness: f32,
    saves: &mut u64,
) -> Option<(f32, Vec3, Vec3)> {
    if (*x - c1.centre).length_squared() > c1.bound2 {
        return None;
    }
    let (t, p, r) = c1.closest(*x);
    let rr = r + thickness;
    let off = *x - p;
    let d2 = off.length_squared();
    if d2 >= rr * rr {
        return None;
    }
    // Where was this vertex relative to the same capsule at the start of the substep?
    let (p0, r0) = c0.at(t);
    let off0 = x0 - p0;
    let d = d2.sqrt();
    let mut n = if d > 1e-7 { off / d } else { Vec3::ZERO };
    let axis = c1.ab * c1.inv_len2.sqrt();
    let side0 = off0 - axis * off0.dot(axis);
    if off0.length_squared() > (r0 * 0.5) * (r0 * 0.5)
        && (n.dot(off0) < 0.0 || n == Vec3::ZERO)
        && side0.length_squared() > 1e-12
    {
        // It came from the other side: keep it there (no tunnelling through the body).
        n = side0.normalize();
        *saves += 1;
    }
    if n == Vec3::ZERO {
        n = axis.any_orthonormal_vector();
    }
    let depth = rr - n.dot(off).max(-rr);
    *x = p + n * rr;
    Some((depth, n, p - p0))
}

/// Positional Coulomb friction: removes (static) or reduces (kinetic) the tangential
/// motion of the vertex relative to the surface over the substep.
#[inline(always)]
pub fn apply_friction(x: &mut Vec3, x0: Vec3, n: Vec3, surface_disp: Vec3, depth: f32, mu: f32) {
    let rel = (*x - x0) - surface_disp;
    let tan = rel - n * rel.dot(n);
    let tl = tan.length();
    if tl < 1e-9 {
        return;
    }
    let lim = mu * depth;
    if tl <= lim {
        *x -= tan;
    } else {
        *x -= tan * (lim / tl);
    }
}

/// The rigid motion that best maps points `p` onto `q` (same length): rotation R and
/// centroids, so that q ≈ R (p − cp) + cq. The rotation is the rotational part of the
/// cross-covariance (Müller et al. 2016, quaternion iteration), started from the identity
/// and from a half turn about Y (from the identity alone a 180° turn has no gradient).
pub fn rigid_fit(p: &[Vec3], q: &[Vec3]) -> Option<(glam::Quat, Vec3, Vec3)> {
    use glam::{Mat3, Quat};
    if p.len() != q.len() || p.len() < 3 {
        return None;
    }
    let n = p.len() as f32;
    let cp = p.iter().copied().sum::<Vec3>() / n;
    let cq = q.iter().copied().sum::<Vec3>() / n;
    let mut a = Mat3::ZERO;
    for (x, y) in p.iter().zip(q) {
        let (d0, d1) = (*x - cp, *y - cq);
        a += Mat3::from_cols(d1 * d0.x, d1 * d0.y, d1 * d0.z);
    }
    let fit = |mut r: Quat| {
        for _ in 0..40 {
            let m = Mat3::from_quat(r);
            let num =
                m.x_axis.cross(a.x_axis) + m.y_axis.cross(a.y_axis) + m.z_axis.cross(a.z_axis);
            let den = (m.x_axis.dot(a.x_axis) + m.y_axis.dot(a.y_axis) + m.z_axis.dot(a.z_axis))
                .abs()
                + 1e-9;
            let w = num / den;
            let l = w.length();
            if l.is_nan() || l <= 1e-9 {
                break;
            }
            r = (Quat::from_axis_angle(w / l, l) * r).normalize();
        }
        let m = Mat3::from_quat(r);
        (
            r,
            m.x_axis.dot(a.x_axis) + m.y_axis.dot(a.y_axis) + m.z_axis.dot(a.z_axis),
        )
    };
    let (r0, s0) = fit(Quat::IDENTITY);
    let (r1, s1) = fit(Quat::from_rotation_y(std::f32::consts::PI));
    let r = if s1 > s0 { r1 } else { r0 };
    (r.is_finite() && cp.is_finite() && cq.is_finite()).then_some((r, cp, cq))
}

/// Vertex adjacency of a triangle mesh as CSR (`start[v]..start[v + 1]` into `adj`).
pub fn vertex_adjacency(n: usize, tris: &[[u32; 3]], start: &mut Vec<u32>, adj: &mut Vec<u32>) {
    let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(tris.len() * 6);
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            pairs.push((a, b));
            pairs.push((b, a));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    start.clear();
    start.resize(n + 1, 0);
    for &(a, _) in &pairs {
        start[a as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    adj.clear();
    adj.extend(pairs.iter().map(|&(_, b)| b));
}

/// Closest points between segments p0-p1 and q0-q1: (s, t) parameters.
#[inline]
pub fn segment_segment(p0: Vec3, p1: Vec3, q0: Vec3, q1: Vec3) -> (f32, f32) {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(r);
    if a <= 1e-12 && e <= 1e-12 {
        return (0.0, 0.0);
    }
    if a <= 1e-12 {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(r);
    if e <= 1e-12 {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(d2);
    let den = a * e - b * b;
    let mut s = if den > 1e-12 {
        ((b * f - c * e) / den).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

/// A uniform grid over the body mesh's vertices (counting sort into dense arrays; rebuilt
/// per frame without allocating once warm). Nearest-vertex queries give the outward
/// normal that decides the inner side.
#[derive(Clone, Debug, Default)]
pub struct MeshGrid {
    pub cell: f32,
    origin: Vec3,
    dims: [u32; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl MeshGrid {
    /// Rebuilds over `p` with cells of `cell` metres (about the search radius).
    pub fn rebuild(&mut self, p: &[Vec3], cell: f32) {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for q in p {
            lo = lo.min(*q);
            hi = hi.max(*q);
        }
        if p.is_empty() {
            lo = Vec3::ZERO;
            hi = Vec3::ZERO;
        }
        self.cell = cell.max(1e-3);
        self.origin = lo - Vec3::splat(self.cell);
        let ext = (hi - self.origin) / self.cell + Vec3::splat(2.0);
        self.dims = [
            (ext.x as u32).clamp(1, 512),
            (ext.y as u32).clamp(1, 512),
            (ext.z as u32).clamp(1, 512),
        ];
        let nc = (self.dims[0] * self.dims[1] * self.dims[2]) as usize;
        self.start.clear();
        self.start.resize(nc + 1, 0);
        for q in p {
            let c = self.cell_of(*q);
            self.start[c + 1] += 1;
        }
        for i in 0..nc {
            self.start[i + 1] += self.start[i];
        }
        self.items.clear();
        self.items.resize(p.len(), 0);
        let mut fill = self.start.clone();
        for (i, q) in p.iter().enumerate() {
            let c = self.cell_of(*q);
            self.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
    }
    fn coords(&self, q: Vec3) -> [i32; 3] {
        let g = (q - self.origin) / self.cell;
        [g.x as i32, g.y as i32, g.z as i32]
    }
    fn cell_of(&self, q: Vec3) -> usize {
        let [x, y, z] = self.coords(q);
        let x = x.clamp(0, self.dims[0] as i32 - 1) as usize;
        let y = y.clamp(0, self.dims[1] as i32 - 1) as usize;
        let z = z.clamp(0, self.dims[2] as i32 - 1) as usize;
        (z * self.dims[1] as usize + y) * self.dims[0] as usize + x
    }
    /// Nearest mesh vertex within one cell's distance, if any.
    pub fn nearest(&self, p: &[Vec3], q: Vec3) -> Option<u32> {
        let [cx, cy, cz] = self.coords(q);
        let mut best = (f32::MAX, u32::MAX);
        // The three cells along x of a row are contiguous in `start`: one item range per
        // row, 9 instead of 27.
        let x0 = (cx - 1).max(0) as usize;
        let x1 = (cx + 1).min(self.dims[0] as i32 - 1);
        if x1 < x0 as i32 {
            return None;
        }
        let x1 = x1 as usize;
        for dz in -1..=1 {
            let z = cz + dz;
            if z < 0 || z >= self.dims[2] as i32 {
                continue;
            }
            for dy in -1..=1 {
                let y = cy + dy;
                if y < 0 || y >= self.dims[1] as i32 {
                    continue;
                }
                let row = (z as usize * self.dims[1] as usize + y as usize) * self.dims[0] as usize;
                let (a, b) = (
                    self.start[row + x0] as usize,
                    self.start[row + x1 + 1] as usize,
                );
                for &i in &self.items[a..b] {
                    let d = p[i as usize].distance_squared(q);
                    if d < best.0 {
                        best = (d, i);
                    }
                }
            }
        }
        (best.1 != u32::MAX && best.0 <= self.cell * self.cell).then_some(best.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mesh_grid_finds_the_same_nearest_vertex_as_brute_force() {
        // A lattice-free cloud (golden-ratio sequence) and queries in and around it.
        let frac = |x: f32| x - x.floor();
        let p: Vec<Vec3> = (0..2000)
            .map(|i| {
                let i = i as f32;
                Vec3::new(
                    frac(i * 0.618_034),
                    frac(i * 0.754_877),
                    frac(i * 0.569_840),
                ) * 0.5
            })
            .collect();
        let mut g = MeshGrid::default();
        g.rebuild(&p, 0.03);
        let mut found = 0;
        for k in 0..3000 {
            let k = k as f32;
            let q = Vec3::new(
                frac(k * 0.381_966),
                frac(k * 0.245_122),
                frac(k * 0.430_159),
            ) * 0.7
                - Vec3::splat(0.1);
            let brute = (0..p.len())
                .min_by(|&a, &b| {
                    p[a].distance_squared(q)
                        .total_cmp(&p[b].distance_squared(q))
                })
                .unwrap();
            let within = p[brute].distance(q) <= 0.03;
            match g.nearest(&p, q) {
                Some(j) => {
                    assert!(within, "{q} found {j} farther than a cell");
                    assert_eq!(p[j as usize].distance(q), p[brute].distance(q), "{q}");
                    found += 1;
                }
                None => assert!(!within, "{q}: missed {brute}"),
            }
        }
        assert!(found > 1000, "{found}");
    }

    #[test]
    fn a_vertex_inside_a_capsule_is_pushed_out_along_the_surface_normal() {
        let c = Capsule {
            a: Vec3::ZERO,
            b: Vec3::Y,
            ra: 0.1,
            rb: 0.1,
        };
        let q = CapsuleQ::new(&c, 0.005);
        let mut x = Vec3::new(0.05, 0.5, 0.0);
        let mut saves = 0;
        let x0 = x;
        push_out_capsule(&mut x, x0, &q, &q, 0.005, &mut saves).unwrap();
        assert!((x - Vec3::new(0.105, 0.5, 0.0)).length() < 1e-5, "{x}");
    }

    #[test]
    fn a_vertex_that_crossed_the_axis_goes_back_to_the_side_it_came_from() {
        let c0 = Capsule {
            a: Vec3::new(0.0, 0.0, 0.0),
            b: Vec3::new(0.0, 1.0, 0.0),
            ra: 0.1,
            rb: 0.1,
        };
        // The capsule moved +x by 0.18: the vertex at x = 0.15 was outside (+x side),
        // and is now at -0.03 relative to the axis.
        let mut c1 = c0;
        c1.a.x += 0.18;
        c1.b.x += 0.18;
        let (q0, q1) = (CapsuleQ::new(&c0, 0.0), CapsuleQ::new(&c1, 0.0));
        let x0 = Vec3::new(0.15, 0.5, 0.0);
        let mut x = x0;
        let mut saves = 0;
        push_out_capsule(&mut x, x0, &q1, &q0, 0.0, &mut saves).unwrap();
        assert_eq!(saves, 1);
        assert!(x.x > 0.18 + 0.099, "pushed through instead of back: {x}");
    }

    #[test]
    fn the_rigid_fit_recovers_a_half_turn_and_a_jump() {
        let p: Vec<Vec3> = (0..20)
            .map(|i| {
                Vec3::new(
                    (i as f32 * 0.37).sin(),
                    i as f32 * 0.1,
                    (i as f32 * 0.71).cos() * 0.3,
                )
            })
            .collect();
        let r = glam::Quat::from_rotation_y(3.1);
        let t = Vec3::new(1.0, 0.2, -0.5);
        let q: Vec<Vec3> = p.iter().map(|&x| r * x + t).collect();
        let (rf, cp, cq) = rigid_fit(&p, &q).unwrap();
        for (x, y) in p.iter().zip(&q) {
            assert!((rf * (*x - cp) + cq - *y).length() < 1e-4);
        }
    }

    #[test]
    fn segment_closest_points_of_crossing_segments_meet_in_the_middle() {
        let (s, t) = segment_segment(
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        );
        assert!((s - 0.5).abs() < 1e-6 && (t - 0.5).abs() < 1e-6);
    }
}
