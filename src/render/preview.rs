//! A scene built from the shared rest skeleton alone, so `tryon snapshot` and the headless
//! sequence show a real picture before the avatar and cloth stages are plugged in: a body of
//! lofted torso rings (girths from the measurements) and tapered capsules
//! ([`crate::geometry::Capsule`]) for head and limbs, and a tube top whose per-triangle
//! strain is computed (SVD of the 3×2 deformation gradient) between its cylindrical rest
//! state and its shape around the torso.

use super::{GarmentData, GarmentShading, MeshData, RenderFrame};
use crate::geometry::Capsule;
use crate::measurements::{Measurements, RestPose};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Mat3, Vec2, Vec3};
use std::f32::consts::{PI, TAU};

/// Depth / width of the torso's elliptic cross-sections.
const DEPTH_RATIO: f32 = 0.70;
/// The strain limit of the stress map (±10 %, paper §6).
pub const STRAIN_LIMIT: f32 = 0.10;

/// Ramanujan's perimeter of the ellipse with semi-axes 1 and `k`.
fn unit_perimeter(k: f32) -> f32 {
    PI * (3.0 * (1.0 + k) - ((3.0 + k) * (1.0 + 3.0 * k)).sqrt())
}

/// Semi-axes (x, z) of a torso cross-section of the given girth.
fn ellipse(girth: f32) -> Vec2 {
    let a = girth / unit_perimeter(DEPTH_RATIO);
    Vec2::new(a, a * DEPTH_RATIO)
}

/// The torso's cross-sections: (height, semi-axes, centre z), bottom to top.
fn torso_rings(m: &Measurements, j: &[Vec3; JOINT_COUNT]) -> Vec<(f32, Vec2, f32)> {
    let l = m.landmarks();
    let sh = j[Joint::ShoulderLeft.index()].y;
    let neck = Vec2::splat(m.neck / TAU);
    let z = |y: f32| {
        let (b, t) = (j[Joint::SpineBase.index()], j[Joint::SpineShoulder.index()]);
        b.z + (t.z - b.z) * ((y - b.y) / (t.y - b.y)).clamp(0.0, 1.0) + 0.01
    };
    let key = [
        (l.crotch_y, ellipse(m.hip * 0.90)),
        (l.hip_y, ellipse(m.hip)),
        (l.waist_y, ellipse(m.waist)),
        (l.chest_y, ellipse(m.chest)),
        (sh - 0.01, ellipse(m.chest * 0.97) * Vec2::new(1.08, 0.9)),
        (sh + 0.03, neck * 1.25),
        (l.neck_y, neck),
    ];
    // Smooth in between the key rings (smoothstep), so the silhouette has no kinks.
    let mut rings = Vec::new();
    for w in key.windows(2) {
        let ((y0, e0), (y1, e1)) = (w[0], w[1]);
        for s in 0..6 {
            let t = s as f32 / 6.0;
            let t = t * t * (3.0 - 2.0 * t);
            let y = y0 + (y1 - y0) * t;
            rings.push((y, e0.lerp(e1, t), z(y)));
        }
    }
    let (y, e) = key[key.len() - 1];
    rings.push((y, e, z(y)));
    rings
}

/// Adds a closed lofted surface through rings of `seg` points each.
fn loft(mesh: &mut MeshData, rings: &[Vec<Vec3>], cap_bottom: bool, cap_top: bool) {
    let seg = rings[0].len() as u32;
    let base = mesh.positions.len() as u32;
    for r in rings {
        mesh.positions.extend(r);
    }
    for k in 0..rings.len() as u32 - 1 {
        for i in 0..seg {
            let (a, b) = (base + k * seg + i, base + k * seg + (i + 1) % seg);
            let (c, d) = (a + seg, b + seg);
            mesh.triangles.push([a, c, b]);
            mesh.triangles.push([b, c, d]);
        }
    }
    for (cap, ring, flip) in [(cap_bottom, 0, true), (cap_top, rings.len() - 1, false)] {
        if !cap {
            continue;
        }
        let centre = rings[ring].iter().copied().sum::<Vec3>() / seg as f32;
        let c = mesh.positions.len() as u32;
        mesh.positions.push(centre);
        let r0 = base + ring as u32 * seg;
        for i in 0..seg {
            let (a, b) = (r0 + i, r0 + (i + 1) % seg);
            mesh.triangles
                .push(if flip { [c, a, b] } else { [c, b, a] });
        }
    }
}

/// Adds a tessellated tapered capsule (spheres of radius ra, rb at the ends).
pub fn add_capsule(mesh: &mut MeshData, c: &Capsule, seg: usize) {
    let axis = c.b - c.a;
    let len = axis.length();
    let d = if len > 1e-6 { axis / len } else { Vec3::Y };
    let u = d.any_orthonormal_vector();
    let v = d.cross(u);
    // Rings: hemisphere at a, hemisphere at b; angle φ from the axis.
    let mut rings = Vec::new();
    let steps = 5;
    for s in 0..=steps {
        let phi = PI - s as f32 / steps as f32 * PI / 2.0;
        rings.push((c.a, c.ra, phi));
    }
    for s in 0..=steps {
        let phi = PI / 2.0 - s as f32 / steps as f32 * PI / 2.0;
        rings.push((c.b, c.rb, phi));
    }
    let ring_pts: Vec<Vec<Vec3>> = rings
        .iter()
        .map(|&(centre, r, phi)| {
            let (s, cz) = (phi.sin().max(1e-3), phi.cos());
            (0..seg)
                .map(|i| {
                    let t = i as f32 / seg as f32 * TAU;
                    centre + d * (r * cz) + (u * t.cos() + v * t.sin()) * (r * s)
                })
                .collect()
        })
        .collect();
    loft(mesh, &ring_pts, false, false);
}

/// The capsules of head and limbs, sized from the measurements.
pub fn limb_capsules(m: &Measurements, j: &[Vec3; JOINT_COUNT]) -> Vec<Capsule> {
    use Joint::*;
    let p = |jt: Joint| j[jt.index()];
    let s = m.height / 1.70;
    let thigh = m.hip * 0.105;
    let neck = m.neck / TAU;
    let mut caps = vec![
        Capsule {
            a: p(Neck) - Vec3::Y * 0.03,
            b: p(Head) - Vec3::Y * 0.05 * s,
            ra: neck,
            rb: neck,
        },
        Capsule {
            a: p(Head) - Vec3::Y * 0.035 * s,
            b: p(Head) + Vec3::Y * 0.035 * s,
            ra: 0.085 * s,
            rb: 0.09 * s,
        },
    ];
    for (sh, el, wr, tip, hip, kn, an, ft) in [
        (
            ShoulderLeft,
            ElbowLeft,
            WristLeft,
            HandTipLeft,
            HipLeft,
            KneeLeft,
            AnkleLeft,
            FootLeft,
        ),
        (
            ShoulderRight,
            ElbowRight,
            WristRight,
            HandTipRight,
            HipRight,
            KneeRight,
            AnkleRight,
            FootRight,
        ),
    ] {
        caps.extend([
            Capsule {
                a: p(sh),
                b: p(el),
                ra: 0.050 * s,
                rb: 0.040 * s,
            },
            Capsule {
                a: p(el),
                b: p(wr),
                ra: 0.040 * s,
                rb: 0.028 * s,
            },
            Capsule {
                a: p(wr),
                b: p(tip) - (p(tip) - p(wr)) * 0.2,
                ra: 0.030 * s,
                rb: 0.022 * s,
            },
            Capsule {
                a: p(hip) - Vec3::Y * 0.02,
                b: p(kn),
                ra: thigh,
                rb: 0.050 * s,
            },
            Capsule {
                a: p(kn),
                b: p(an),
                ra: 0.048 * s,
                rb: 0.032 * s,
            },
            Capsule {
                a: p(an),
                b: p(ft),
                ra: 0.032 * s,
                rb: 0.028 * s,
            },
        ]);
    }
    caps
}

/// The stand-in body: lofted torso plus capsules for head and limbs.
pub fn body(m: &Measurements, j: &[Vec3; JOINT_COUNT]) -> MeshData {
    let seg = 48;
    let rings: Vec<Vec<Vec3>> = torso_rings(m, j)
        .iter()
        .map(|&(y, e, z)| {
            (0..seg)
                .map(|i| {
                    let t = i as f32 / seg as f32 * TAU;
                    Vec3::new(e.x * t.cos(), y, z + e.y * t.sin())
                })
                .collect()
        })
        .collect();
    let mut mesh = MeshData::default();
    loft(&mut mesh, &rings, true, true);
    for c in limb_capsules(m, j) {
        add_capsule(&mut mesh, &c, 24);
    }
    mesh.normals = crate::geometry::TriMesh {
        positions: mesh.positions.clone(),
        triangles: mesh.triangles.clone(),
    }
    .vertex_normals();
    mesh
}

/// Principal stretches (η1 ≥ η2) of a triangle: singular values of the deformation
/// gradient F = Ds·Dm⁻¹ (3×2) from its rest (2-D) to its world (3-D) shape. A degenerate
/// rest triangle gives (1, 1).
pub fn principal_stretches(rest: [Vec2; 3], world: [Vec3; 3]) -> (f32, f32) {
    let dm = nalgebra::Matrix2::new(
        rest[1].x - rest[0].x,
        rest[2].x - rest[0].x,
        rest[1].y - rest[0].y,
        rest[2].y - rest[0].y,
    );
    let Some(dm_inv) = dm.try_inverse() else {
        return (1.0, 1.0);
    };
    let (e1, e2) = (world[1] - world[0], world[2] - world[0]);
    let ds = nalgebra::Matrix3x2::new(e1.x, e2.x, e1.y, e2.y, e1.z, e2.z);
    let sv = (ds * dm_inv).singular_values();
    (sv[0].max(sv[1]), sv[0].min(sv[1]))
}

/// Angles that split the ellipse with semi-axes `e` into `n` arcs of equal length.
fn equal_arc_angles(e: Vec2, n: usize) -> Vec<f32> {
    const FINE: usize = 512;
    let pt = |t: f32| Vec2::new(e.x * t.cos(), e.y * t.sin());
    let mut cum = vec![0.0f32; FINE + 1];
    for k in 1..=FINE {
        let (a, b) = (
            (k - 1) as f32 / FINE as f32 * TAU,
            k as f32 / FINE as f32 * TAU,
        );
        cum[k] = cum[k - 1] + pt(a).distance(pt(b));
    }
    (0..n)
        .map(|i| {
            let s = cum[FINE] * i as f32 / n as f32;
            let k = cum.partition_point(|&c| c < s).clamp(1, FINE);
            let f = (s - cum[k - 1]) / (cum[k] - cum[k - 1]).max(1e-9);
            (k as f32 - 1.0 + f) / FINE as f32 * TAU
        })
        .collect()
}

/// The stand-in garment: a tube top cut as a cylinder of the hip girth, worn around the
/// torso. It hangs straight from chest to hip (it does not follow the waist in), its hem is
/// pushed up a little so the lower part bunches into folds; strain per triangle is measured
/// against the rest cylinder.
pub fn garment(m: &Measurements, j: &[Vec3; JOINT_COUNT]) -> GarmentData {
    let l = m.landmarks();
    let rings = torso_rings(m, j);
    let at = |y: f32| -> (Vec2, f32) {
        let k = rings.partition_point(|r| r.0 < y).clamp(1, rings.len() - 1);
        let (a, b) = (rings[k - 1], rings[k]);
        let t = ((y - a.0) / (b.0 - a.0).max(1e-6)).clamp(0.0, 1.0);
        (a.1.lerp(b.1, t), a.2 + (b.2 - a.2) * t)
    };
    let (nu, nv) = (72usize, 28usize);
    let (y_hem, y_top) = (l.hip_y - 0.06, l.chest_y + 0.05);
    let height = y_top - y_hem;
    let rest_girth = 1.0 * m.hip;
    let (hip_e, chest_e) = (at(l.hip_y).0, at(l.chest_y).0);
    let mut positions = Vec::with_capacity(nu * (nv + 1));
    for r in 0..=nv {
        let t = r as f32 / nv as f32; // 0 at the hem
        let y = y_top - height * (1.0 - t) * (1.0 - 0.05 * (1.0 - t).powi(2));
        let (body_e, z) = at(y);
        let hull = hip_e.lerp(
            chest_e,
            ((y - l.hip_y) / (l.chest_y - l.hip_y)).clamp(0.0, 1.0),
        );
        let e = body_e.max(hull) + Vec2::splat(0.008);
        for (i, th) in equal_arc_angles(e, nu).into_iter().enumerate() {
            // Folds that fade out towards the chest.
            let fold = 0.007
                * (1.0 - t).powi(2)
                * (7.0 * TAU * i as f32 / nu as f32 + 1.3 * (1.0 - t)).sin();
            positions.push(Vec3::new(
                (e.x + fold) * th.cos(),
                y,
                z + (e.y + fold) * th.sin(),
            ));
        }
    }
    let rest = |i: usize, r: usize| {
        Vec2::new(
            rest_girth * i as f32 / nu as f32,
            height * r as f32 / nv as f32,
        )
    };
    let mut triangles = Vec::new();
    let mut eta = Vec::new();
    for r in 0..nv {
        for i in 0..nu {
            let idx = |i: usize, r: usize| (r * nu + i % nu) as u32;
            for t in [
                [(i, r), (i + 1, r), (i, r + 1)],
                [(i + 1, r), (i + 1, r + 1), (i, r + 1)],
            ] {
                let world = t.map(|(i, r)| positions[idx(i, r) as usize]);
                let (e1, e2) = principal_stretches(t.map(|(i, r)| rest(i, r)), world);
                eta.push([e1, e2]);
                // Outward winding: the rest grid runs +u around, +v up.
                triangles.push([
                    idx(t[0].0, t[0].1),
                    idx(t[2].0, t[2].1),
                    idx(t[1].0, t[1].1),
                ]);
            }
        }
    }
    GarmentData {
        positions,
        triangles,
        shading: GarmentShading::Strain {
            eta,
            limit: STRAIN_LIMIT,
        },
    }
}

/// The rest skeleton with the arms swung by `angle` (radians) about the shoulders'
/// front-back axis and the hips swayed sideways a little: a stand-in motion.
pub fn swing(j: &[Vec3; JOINT_COUNT], angle: f32) -> [Vec3; JOINT_COUNT] {
    use Joint::*;
    let mut out = *j;
    let arms = [
        (
            ShoulderLeft,
            [ElbowLeft, WristLeft, HandLeft, HandTipLeft, ThumbLeft],
            1.0,
        ),
        (
            ShoulderRight,
            [ElbowRight, WristRight, HandRight, HandTipRight, ThumbRight],
            -1.0,
        ),
    ];
    for (sh, chain, side) in arms {
        let pivot = j[sh.index()];
        let rot = Mat3::from_rotation_z(side * angle);
        for c in chain {
            out[c.index()] = pivot + rot * (j[c.index()] - pivot);
        }
    }
    out
}

/// Frame `k` of the stand-in sequence (the rest body at k = 0, arms lifting and lowering).
pub fn frame(m: &Measurements, k: usize) -> RenderFrame {
    let rest = m.rest_joints(RestPose::A);
    let angle = 0.35 * (k as f32 * 0.35).sin();
    let joints = swing(&rest, angle);
    RenderFrame {
        body: Some(body(m, &joints)),
        garment: Some(garment(m, &joints)),
        skeleton: Some(joints),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurements::Preset;

    #[test]
    fn a_rest_triangle_has_unit_stretches_and_a_stretched_one_does_not() {
        let rest = [Vec2::ZERO, Vec2::X, Vec2::Y];
        let w = [Vec3::ZERO, Vec3::X, Vec3::Z];
        let (a, b) = principal_stretches(rest, w);
        assert!((a - 1.0).abs() < 1e-5 && (b - 1.0).abs() < 1e-5);
        let (a, b) = principal_stretches(rest, [Vec3::ZERO, Vec3::X * 1.2, Vec3::Z * 0.9]);
        assert!((a - 1.2).abs() < 1e-5 && (b - 0.9).abs() < 1e-5);
    }

    #[test]
    fn the_stand_in_tube_is_stretched_at_the_hips_and_bunched_at_the_hem() {
        let m = Measurements::preset(Preset::Standard);
        let g = garment(&m, &m.rest_joints(RestPose::A));
        let GarmentShading::Strain { eta, .. } = &g.shading else {
            panic!()
        };
        let max = eta.iter().map(|e| e[0]).fold(0.0, f32::max);
        let min = eta.iter().map(|e| e[1]).fold(9.0, f32::min);
        assert!(max > 1.02 && min < 0.95, "{max} {min}");
        assert!(eta.iter().all(|e| e[0].is_finite() && e[1].is_finite()));
    }
}
