//! Measuring a mesh: is it closed and outward, and what are its girths.
//!
//! A girth is the perimeter of the horizontal cross-section (plane y = const) of the loop
//! that surrounds the body axis; other loops at the same height (arms) are not counted.

use crate::geometry::TriMesh;
use crate::measurements::Measurements;
use glam::{Vec2, Vec3};
use serde::Serialize;
use std::collections::HashMap;

/// Result of [`closedness`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Closedness {
    /// Every undirected edge is used by exactly two triangles, once in each direction.
    pub watertight: bool,
    /// Edges used by one triangle or by more than two.
    pub bad_edges: usize,
    /// Edges used twice in the same direction (inconsistent winding).
    pub flipped_edges: usize,
    /// Signed volume (m³); positive for an outward closed mesh.
    pub volume: f64,
}

/// Edge and orientation check plus signed volume.
pub fn closedness(mesh: &TriMesh) -> Closedness {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let (mut bad, mut flipped) = (0, 0);
    for (&(a, b), &n) in &directed {
        if n > 1 {
            flipped += 1;
        }
        if directed.get(&(b, a)).copied().unwrap_or(0) != 1 || n != 1 {
            bad += 1;
        }
    }
    let volume = signed_volume(mesh);
    Closedness {
        watertight: bad == 0 && flipped == 0 && !mesh.triangles.is_empty() && volume > 0.0,
        bad_edges: bad,
        flipped_edges: flipped,
        volume,
    }
}

/// Signed volume by the divergence theorem (f64 to keep it exact enough for tests).
pub fn signed_volume(mesh: &TriMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// Closed polylines of the section of `mesh` by the plane y = `y`, in (x, z).
pub fn cross_section(mesh: &TriMesh, y: f32) -> Vec<Vec<Vec2>> {
    // Nodes are crossing edges; each crossing triangle links its two crossing edges.
    let above = |i: u32| mesh.positions[i as usize].y >= y;
    let mut node_of: HashMap<(u32, u32), usize> = HashMap::new();
    let mut points: Vec<Vec2> = Vec::new();
    let mut links: Vec<[usize; 2]> = Vec::new();
    let mut node = |a: u32, b: u32, points: &mut Vec<Vec2>, links: &mut Vec<[usize; 2]>| {
        let key = (a.min(b), a.max(b));
        *node_of.entry(key).or_insert_with(|| {
            let (pa, pb) = (
                mesh.positions[key.0 as usize],
                mesh.positions[key.1 as usize],
            );
            let t = (y - pa.y) / (pb.y - pa.y);
            let p = pa + (pb - pa) * t;
            points.push(Vec2::new(p.x, p.z));
            links.push([usize::MAX; 2]);
            points.len() - 1
        })
    };
    for t in &mesh.triangles {
        let mut cross = Vec::with_capacity(2);
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if above(a) != above(b) {
                cross.push(node(a, b, &mut points, &mut links));
            }
        }
        if cross.len() == 2 {
            for (u, v) in [(cross[0], cross[1]), (cross[1], cross[0])] {
                let l = &mut links[u];
                if l[0] == usize::MAX {
                    l[0] = v;
                } else {
                    l[1] = v;
                }
            }
        }
    }
    let mut seen = vec![false; points.len()];
    let mut loops = Vec::new();
    for start in 0..points.len() {
        if seen[start] {
            continue;
        }
        let mut poly = Vec::new();
        let (mut prev, mut cur) = (usize::MAX, start);
        loop {
            seen[cur] = true;
            poly.push(points[cur]);
            let [a, b] = links[cur];
            let next = if a != prev { a } else { b };
            if next == usize::MAX || next == start || seen[next] {
                break;
            }
            prev = cur;
            cur = next;
        }
        if poly.len() >= 3 {
            loops.push(poly);
        }
    }
    loops
}

/// Perimeter of a closed polyline.
pub fn perimeter(poly: &[Vec2]) -> f32 {
    (0..poly.len())
        .map(|i| poly[i].distance(poly[(i + 1) % poly.len()]))
        .sum()
}

/// Whether `p` is inside the closed polyline `poly` (even-odd rule).
pub fn contains(poly: &[Vec2], p: Vec2) -> bool {
    let mut inside = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

/// Area centroid of a closed polyline.
pub fn centroid(poly: &[Vec2]) -> Vec2 {
    let (mut a, mut c) = (0.0f32, Vec2::ZERO);
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let w = p.perp_dot(q);
        a += w;
        c += (p + q) * w;
    }
    if a.abs() < 1e-12 {
        poly.iter().copied().sum::<Vec2>() / poly.len() as f32
    } else {
        c / (3.0 * a)
    }
}

/// The section loop at height `y` that surrounds `axis` (x, z), or the one nearest to it.
pub fn body_loop(mesh: &TriMesh, y: f32, axis: Vec2) -> Option<Vec<Vec2>> {
    let loops = cross_section(mesh, y);
    if let Some(i) = loops.iter().position(|l| contains(l, axis)) {
        return Some(loops[i].clone());
    }
    loops.into_iter().min_by(|a, b| {
        centroid(a)
            .distance(axis)
            .total_cmp(&centroid(b).distance(axis))
    })
}

/// Girth at height `y` around the body axis (x = 0, z = `axis_z`).
pub fn girth(mesh: &TriMesh, y: f32, axis_z: f32) -> Option<f32> {
    body_loop(mesh, y, Vec2::new(0.0, axis_z)).map(|l| perimeter(&l))
}

/// Height, girths at the landmarks of the asked measurements, measured on a mesh.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Measured {
    pub height: f32,
    pub chest: f32,
    pub waist: f32,
    pub hip: f32,
    pub neck: f32,
}

/// Measures `mesh` at `m.landmarks()`; the body axis is the spine of `m.rest_joints`.
pub fn measure(mesh: &TriMesh, m: &Measurements) -> Measured {
    let lm = m.landmarks();
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    let axis_z = spine_z(m);
    let g = |y: f32| girth(mesh, y, axis_z).unwrap_or(0.0);
    Measured {
        height: if mesh.positions.is_empty() {
            0.0
        } else {
            hi - lo
        },
        chest: g(lm.chest_y),
        waist: g(lm.waist_y),
        hip: g(lm.hip_y),
        neck: g(lm.neck_y),
    }
}

/// z of the body axis used for measuring (the spine's mean depth).
pub fn spine_z(m: &Measurements) -> f32 {
    use crate::skeleton::Joint;
    let j = m.rest_joints(crate::measurements::RestPose::A);
    (j[Joint::SpineBase.index()].z + j[Joint::SpineMid.index()].z + j[Joint::Neck.index()].z) / 3.0
}

/// Vertex-connected components, as a component id per vertex and the count.
pub fn components(mesh: &TriMesh) -> (Vec<u32>, usize) {
    let n = mesh.positions.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            p[i as usize] = p[p[i as usize] as usize];
            i = p[i as usize];
        }
        i
    }
    for t in &mesh.triangles {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
            if a != b {
                parent[a as usize] = b;
            }
        }
    }
    let mut id = vec![u32::MAX; n];
    let mut root_id: HashMap<u32, u32> = HashMap::new();
    for i in 0..n as u32 {
        let r = find(&mut parent, i);
        let k = root_id.len() as u32;
        id[i as usize] = *root_id.entry(r).or_insert(k);
    }
    let count = root_id.len();
    (id, count)
}

/// Segment p-q against triangle (a, b, c), Möller-Trumbore, strict interior (f64).
fn segment_hits_triangle(
    p: glam::DVec3,
    q: glam::DVec3,
    a: glam::DVec3,
    b: glam::DVec3,
    c: glam::DVec3,
) -> bool {
    let d = q - p;
    let (e1, e2) = (b - a, c - a);
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-18 {
        return false;
    }
    let s = p - a;
    let u = s.dot(h) / det;
    let qv = s.cross(e1);
    let v = d.dot(qv) / det;
    let t = e2.dot(qv) / det;
    let eps = 1e-9;
    u > eps && v > eps && u + v < 1.0 - eps && t > eps && t < 1.0 - eps
}

/// Number of pairs of triangles that share no vertex and intersect (0 for an embedded
/// surface). Uniform grid over triangle bounds; meant for tests and checks.
pub fn self_intersections(mesh: &TriMesh) -> usize {
    let tris = &mesh.triangles;
    if tris.is_empty() {
        return 0;
    }
    let (lo, hi) = bounds(&mesh.positions);
    let cell = ((hi - lo).max_element() / (tris.len() as f32).cbrt()).max(1e-6) * 1.5;
    let key = |p: Vec3| ((p - lo) / cell).floor().as_ivec3();
    let mut grid: HashMap<(i32, i32, i32), Vec<u32>> = HashMap::new();
    for (ti, t) in tris.iter().enumerate() {
        let ps = t.map(|i| mesh.positions[i as usize]);
        let (a, b) = (
            key(ps[0].min(ps[1]).min(ps[2])),
            key(ps[0].max(ps[1]).max(ps[2])),
        );
        for x in a.x..=b.x {
            for y in a.y..=b.y {
                for z in a.z..=b.z {
                    grid.entry((x, y, z)).or_default().push(ti as u32);
                }
            }
        }
    }
    let mut hits = std::collections::HashSet::new();
    for list in grid.values() {
        for (i, &ta) in list.iter().enumerate() {
            for &tb in &list[i + 1..] {
                let (ia, ib) = (tris[ta as usize], tris[tb as usize]);
                if ia.iter().any(|v| ib.contains(v)) {
                    continue;
                }
                let pa = ia.map(|v| mesh.positions[v as usize].as_dvec3());
                let pb = ib.map(|v| mesh.positions[v as usize].as_dvec3());
                let edge_hits = |x: &[glam::DVec3; 3], y: &[glam::DVec3; 3]| {
                    (0..3).any(|k| segment_hits_triangle(x[k], x[(k + 1) % 3], y[0], y[1], y[2]))
                };
                if edge_hits(&pa, &pb) || edge_hits(&pb, &pa) {
                    hits.insert((ta.min(tb), ta.max(tb)));
                }
            }
        }
    }
    hits.len()
}

/// Axis-aligned bounds of a point set.
pub fn bounds(p: &[Vec3]) -> (Vec3, Vec3) {
    p.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), q| (lo.min(*q), hi.max(*q)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> TriMesh {
        let positions = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
            .collect();
        // Outward quads of the unit cube, split into triangles.
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriMesh {
            positions,
            triangles,
        }
    }

    #[test]
    fn a_unit_cube_is_watertight_with_volume_one_and_girth_four() {
        let c = cube();
        let k = closedness(&c);
        assert!(k.watertight, "{k:?}");
        assert!((k.volume - 1.0).abs() < 1e-9);
        let l = body_loop(&c, 0.5, Vec2::new(0.5, 0.5)).unwrap();
        assert!((perimeter(&l) - 4.0).abs() < 1e-5);
    }

    #[test]
    fn a_cube_missing_a_triangle_or_with_one_flipped_is_not_watertight() {
        let mut c = cube();
        c.triangles.pop();
        assert!(!closedness(&c).watertight);
        let mut c = cube();
        c.triangles[0].swap(1, 2);
        assert!(!closedness(&c).watertight);
    }

    #[test]
    fn two_crossing_triangles_are_one_self_intersection_and_a_cube_has_none() {
        let m = TriMesh {
            positions: vec![
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, -1.0),
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(0.0, -1.0, 0.0),
                Vec3::new(0.2, 1.0, 0.0),
                Vec3::new(-0.2, 1.0, 0.1),
            ],
            triangles: vec![[0, 1, 2], [3, 4, 5]],
        };
        assert_eq!(self_intersections(&m), 1);
        assert_eq!(self_intersections(&cube()), 0);
    }
}
