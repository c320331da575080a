//! Ease: how a fixed-size garment's waistband compares with the body it is put on, before
//! anything is simulated. A band smaller than the body where it sits can only be worn
//! stretched: past the strain limit, or (the limit holding) cut into the body. The
//! Berkeley library's legwear is sized for a slimmer body than the standard one (waist
//! bands of 0.67-0.75 m against its 0.80 m waist): on the standard body its bands sank
//! 1-15 mm into the waist on every frame, and on the slim body (0.70 m) they held.

use crate::garment::Garment;
use crate::geometry::{boundary_loops, TriMesh};
use glam::{Vec2, Vec3};
use serde::Serialize;
use std::collections::HashMap;

/// A garment's waistband against the body where it sits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WaistEase {
    /// The band's rest length (the rest edges along the garment's top opening), m.
    pub band_m: f32,
    /// The body's girth where the band sits (the convex hull of its section, since a band
    /// bridges hollows), plus the cloth's thickness all round (2π·thickness), m.
    pub body_m: f32,
    /// Height of the band (mean of its vertices), m.
    pub height_m: f32,
    /// band / body − 1: negative where the band is smaller than the body.
    pub ease: f32,
}

impl WaistEase {
    /// Whether the band can go on without taking more than half of the stretch limit
    /// `hi` (η − 1, e.g. 0.1): the rest is the room that walking needs.
    pub fn fits(&self, hi: f32) -> bool {
        self.ease >= -0.5 * hi
    }
}

/// The ease of `g`'s top opening (the boundary loop highest on the body: the waistband of
/// legwear) on `body` (the rest body it was placed on), the body's section taken around
/// `axis` (x, z of the spine) at the band's height. `rest` is each triangle's rest corners
/// as the solver holds them (`cloth::build::sewable_rest`: a Berkeley waistband is
/// stretched in the library's own drape, 0.62 m of pattern at 0.75 m, and its rest with
/// it). `None` when the garment has no opening or the body no section there.
pub fn waist_ease(
    g: &Garment,
    rest: &[[Vec2; 3]],
    body: &TriMesh,
    axis: Vec2,
    thickness: f32,
) -> Option<WaistEase> {
    let loops = boundary_loops(&g.triangles);
    let mean_y = |l: &Vec<u32>| {
        l.iter().map(|&v| g.positions[v as usize].y).sum::<f32>() / l.len().max(1) as f32
    };
    let top = loops
        .iter()
        .filter(|l| l.len() >= 3)
        .max_by(|a, b| mean_y(a).total_cmp(&mean_y(b)))?;
    let band_m = rest_length(&g.triangles, rest, top)?;
    let height_m = mean_y(top);
    let section = crate::avatar::measure::body_loop(body, height_m, axis)?;
    let hull = convex_hull(&section);
    if hull.len() < 3 {
        return None;
    }
    let body_m =
        crate::avatar::measure::perimeter(&hull) + std::f32::consts::TAU * thickness.max(0.0);
    (band_m > 0.0 && body_m > 0.0).then(|| WaistEase {
        band_m,
        body_m,
        height_m,
        ease: band_m / body_m - 1.0,
    })
}

/// The rest length of a boundary loop: each edge measured in the rest corners of the one
/// triangle that has it.
fn rest_length(tris: &[[u32; 3]], rest: &[[Vec2; 3]], ring: &[u32]) -> Option<f32> {
    let mut edge: HashMap<(u32, u32), f32> = HashMap::new();
    for (t, uv) in tris.iter().zip(rest) {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edge.insert((a, b), uv[k].distance(uv[(k + 1) % 3]));
        }
    }
    let mut sum = 0.0;
    for i in 0..ring.len() {
        sum += edge.get(&(ring[i], ring[(i + 1) % ring.len()]))?;
    }
    Some(sum)
}

/// The convex hull of a polygon's points, counter-clockwise (Andrew's monotone chain).
fn convex_hull(points: &[Vec2]) -> Vec<Vec2> {
    let mut p: Vec<Vec2> = points.iter().copied().filter(|q| q.is_finite()).collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut hull = Vec::with_capacity(2 * p.len());
    half_hull(p.iter().copied(), &mut hull);
    half_hull(p.iter().rev().copied(), &mut hull);
    hull
}

/// Appends one half of the hull (the lower one for points sorted left to right), without
/// its last point, which starts the other half.
fn half_hull(points: impl Iterator<Item = Vec2>, hull: &mut Vec<Vec2>) {
    let start = hull.len();
    for q in points {
        while hull.len() >= start + 2 {
            let (o, a) = (hull[hull.len() - 2], hull[hull.len() - 1]);
            if (a - o).perp_dot(q - o) > 0.0 {
                break;
            }
            hull.pop();
        }
        hull.push(q);
    }
    hull.pop();
}

/// The spine's (x, z) at SpineBase of a rest skeleton: the axis the waist section is
/// taken around.
pub fn spine_axis(rest: &[Vec3; crate::skeleton::JOINT_COUNT]) -> Vec2 {
    let p = rest[crate::skeleton::Joint::SpineBase.index()];
    Vec2::new(p.x, p.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tube of radius `r` from y = 0 to 0.3 (open at both ends), with material
    /// coordinates `scale` times its 3D size.
    fn tube(r: f32, scale: f32) -> Garment {
        let (n, m) = (32u32, 6u32);
        let mut p = Vec::new();
        for j in 0..=m {
            for i in 0..n {
                let a = i as f32 / n as f32 * std::f32::consts::TAU;
                p.push(Vec3::new(
                    r * a.cos(),
                    0.3 * j as f32 / m as f32,
                    r * a.sin(),
                ));
            }
        }
        let mut t = Vec::new();
        for j in 0..m {
            for i in 0..n {
                let (a, b) = (j * n + i, j * n + (i + 1) % n);
                t.push([a, b + n, b]);
                t.push([a, a + n, b + n]);
            }
        }
        let mut g = Garment::from_rest_shape("tube", p, t);
        for uv in g.tri_uv.iter_mut() {
            for c in uv.iter_mut() {
                *c *= scale;
            }
        }
        g
    }

    #[test]
    fn a_band_smaller_than_the_body_has_negative_ease_and_does_not_fit() {
        let body = TriMesh::uv_sphere(Vec3::new(0.0, 0.3, 0.0), 0.15, 48, 96);
        // The top of the tube sits at the sphere's equator (y = 0.3).
        let small = {
            let g = tube(0.15, 0.9);
            waist_ease(&g, &g.tri_uv, &body, Vec2::ZERO, 0.0)
        }
        .unwrap();
        let large = {
            let g = tube(0.15, 1.1);
            waist_ease(&g, &g.tri_uv, &body, Vec2::ZERO, 0.0)
        }
        .unwrap();
        assert!((small.height_m - 0.3).abs() < 1e-4);
        let girth = std::f32::consts::TAU * 0.15;
        assert!((small.body_m - girth).abs() < 0.01 * girth, "{small:?}");
        assert!((small.ease + 0.1).abs() < 0.01, "{small:?}");
        assert!((large.ease - 0.1).abs() < 0.01, "{large:?}");
        assert!(!small.fits(0.1) && large.fits(0.1));
        // The cloth's thickness makes the body that much larger.
        let thick = {
            let g = tube(0.15, 1.0);
            waist_ease(&g, &g.tri_uv, &body, Vec2::ZERO, 0.01)
        }
        .unwrap();
        assert!((thick.body_m - girth - std::f32::consts::TAU * 0.01).abs() < 0.01 * girth);
        assert!(thick.ease < -0.05);
    }

    #[test]
    fn the_hull_of_a_hollow_section_is_its_outline_without_the_hollow() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.5, 0.4), // a notch
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        let h = convex_hull(&sq);
        assert_eq!(h.len(), 4);
        assert!((crate::avatar::measure::perimeter(&h) - 4.0).abs() < 1e-5);
    }
}
