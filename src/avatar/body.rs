//! The parametric body: a closed, outward, self-intersection-free triangle mesh built from
//! [`Measurements`] around `Measurements::rest_joints` (the shared rest skeleton).
//!
//! Construction (each step keeps the surface closed and embedded):
//! 1. An implicit body: smooth union of a lofted elliptical torso (axes from the girths at
//!    the landmarks), tapered capsules for neck, shoulders, arms, hands, legs and feet, and an
//!    ellipsoid head, all placed on the rest skeleton.
//! 2. Marching tetrahedra on a regular grid (Kuhn split of each cell, conforming across
//!    cells): a closed 2-manifold with no self-intersections; small stray components dropped.
//!    The grid step is chosen so the mesh has about `target_vertices` vertices.
//! 3. Exact fit: y is rescaled so the feet are on y = 0 and the top of the head at the asked
//!    height; then each horizontal plane is scaled about the torso's section centroid by a
//!    factor interpolated between the landmarks, so each landmark's girth is exactly the
//!    asked one (a per-plane similarity is a bijection of space: nothing folds).
//!    Pass 1 measures how far the blended implicit is off; pass 2 rebuilds it corrected.
//! 4. Skin weights: each vertex starts on the bone of the primitive it is nearest to,
//!    then the labels are diffused over the surface (see [`super::rig::diffuse_weights`]).

use super::measure::{body_loop, centroid, closedness, components, perimeter, spine_z};
use super::rig::{diffuse_weights, Rig};
use super::{Avatar, AvatarError, Result};
use crate::geometry::TriMesh;
use crate::measurements::{Measurements, RestPose};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Vec2, Vec3};
use std::collections::HashMap;

/// The avatar mesh's default resolution (vertices asked of the parametric body): the
/// sim's, the renderer's and `tryon avatar`'s.
pub const DEFAULT_VERTICES: usize = 6000;

/// Smallest and largest resolution accepted (vertices).
pub const MIN_VERTICES: usize = 1000;
pub const MAX_VERTICES: usize = 60_000;

/// Builds the parametric avatar. `target_vertices` is approximate (within about 15%).
pub fn build_parametric(
    m: &Measurements,
    pose: RestPose,
    target_vertices: usize,
) -> Result<Avatar> {
    m.validate()?;
    if !(MIN_VERTICES..=MAX_VERTICES).contains(&target_vertices) {
        return Err(AvatarError::Parameter {
            field: "vertices",
            why: format!("{target_vertices} is outside {MIN_VERTICES}..{MAX_VERTICES}"),
        });
    }
    let rest = m.rest_joints(pose);
    let lm = m.landmarks();
    let axis = Vec2::new(0.0, spine_z(m));
    let targets = [
        (lm.hip_y, m.hip),
        (lm.waist_y, m.waist),
        (lm.chest_y, m.chest),
        (lm.neck_y, m.neck),
    ];
    // Pass 1 at a guessed grid step; pass 2 with the step and torso axes corrected.
    // Marching tetrahedra gives about 6.9 / step² vertices on a 1.7 m body.
    let mut step = (6.9 / target_vertices as f32).sqrt() * (m.height / 1.7);
    let mut correction = [1.0f32; 4];
    let mut result = None;
    for pass in 0..2 {
        let prims = primitives(m, &rest, correction, step);
        let (mut mesh, labels) = extract(&prims, step)?;
        fit_height(&mut mesh, m.height);
        let mut ratios = [1.0f32; 4];
        for (k, &(y, want)) in targets.iter().enumerate() {
            let l = body_loop(&mesh, y, axis)
                .ok_or_else(|| AvatarError::Build(format!("no cross-section at y = {y:.3} m")))?;
            ratios[k] = want / perimeter(&l);
        }
        if pass == 0 {
            for k in 0..4 {
                correction[k] *= ratios[k].clamp(0.6, 1.6);
            }
            let got = mesh.positions.len() as f32;
            step *= (got / target_vertices as f32).sqrt().clamp(0.33, 3.0);
        } else {
            // Vertices above and below a landmark get slightly different factors, so the
            // section moves a little: repeat until every girth is within 0.1%.
            for _ in 0..6 {
                if fit_girths(&mut mesh, &targets, axis, &rest)? < 1e-3 {
                    break;
                }
            }
            // Each pass moves vertices at other heights than its knots: repeat.
            for _ in 0..6 {
                if !fill_neck(&mut mesh, lm.neck_y, m.neck, axis, &rest) {
                    break;
                }
            }
            result = Some((mesh, labels));
        }
    }
    let (mesh, labels) = result.expect("two passes ran");
    let c = closedness(&mesh);
    if !c.watertight {
        return Err(AvatarError::Build(format!(
            "the extracted surface is not closed: {c:?}"
        )));
    }
    let rig = Rig::from_kinect_rest(&rest);
    // Labels are Kinect joints; bones of the Kinect rig are sorted parents-first.
    let bone_labels: Vec<u16> = labels
        .iter()
        .map(|&j| rig.kinect[j as usize].expect("every joint is a bone") as u16)
        .collect();
    let edge = mean_edge(&mesh);
    let iterations = ((0.05 / edge).powi(2) as usize).clamp(4, 60);
    let weights = diffuse_weights(rig.bones.len(), &mesh.triangles, &bone_labels, iterations);
    let avatar = Avatar {
        mesh,
        rig,
        weights,
        measurements: Some(*m),
    };
    avatar.check()?;
    Ok(avatar)
}

fn mean_edge(mesh: &TriMesh) -> f32 {
    let s: f32 = mesh
        .triangles
        .iter()
        .map(|t| mesh.positions[t[0] as usize].distance(mesh.positions[t[1] as usize]))
        .sum();
    (s / mesh.triangles.len().max(1) as f32).max(1e-4)
}

/// Shapes of the implicit body; each carries the Kinect joint whose bone it moves with.
#[derive(Clone, Copy, Debug)]
enum Shape {
    Capsule { a: Vec3, b: Vec3, ra: f32, rb: f32 },
    Ellipsoid { c: Vec3, r: Vec3 },
    Torso,
}

struct Prims {
    list: Vec<(Shape, Joint)>,
    torso: Torso,
    /// Smooth-union radius.
    k: f32,
}

/// Lofted elliptical torso: semi-axes (a along x, b along z) per height.
struct Torso {
    y0: f32,
    hip: (f32, f32, f32),
    waist: (f32, f32, f32),
    chest: (f32, f32, f32),
    top: f32,
    /// Heights splitting the torso between SpineBase / SpineMid / SpineShoulder bones.
    mid_y: f32,
    upper_y: f32,
}

/// Semi-axis `a` of an ellipse with depth ratio `r` (b = r a) and perimeter `g` (Ramanujan).
fn ellipse_a(g: f32, r: f32) -> f32 {
    let p1 = std::f32::consts::PI * (3.0 * (1.0 + r) - ((3.0 + r) * (1.0 + 3.0 * r)).sqrt());
    g / p1
}

impl Torso {
    /// (a, b) at height y (clamped into the torso's range).
    fn axes(&self, y: f32) -> (f32, f32) {
        let lerp = |p: (f32, f32, f32), q: (f32, f32, f32), t: f32| {
            let t = t.clamp(0.0, 1.0);
            let t = t * t * (3.0 - 2.0 * t);
            (p.1 + (q.1 - p.1) * t, p.2 + (q.2 - p.2) * t)
        };
        if y < self.hip.0 {
            let u = ((self.hip.0 - y) / (self.hip.0 - self.y0)).clamp(0.0, 1.0) * 0.9;
            let f = (1.0 - u * u).sqrt();
            (self.hip.1 * f, self.hip.2 * f)
        } else if y < self.waist.0 {
            lerp(
                self.hip,
                self.waist,
                (y - self.hip.0) / (self.waist.0 - self.hip.0),
            )
        } else if y < self.chest.0 {
            lerp(
                self.waist,
                self.chest,
                (y - self.waist.0) / (self.chest.0 - self.waist.0),
            )
        } else {
            // Superelliptic cap: the width holds up to the shoulders, the depth rounds off.
            let u = ((y - self.chest.0) / (self.top - self.chest.0)).clamp(0.0, 1.0);
            let fa = (1.0 - u.powi(4)).powf(0.25).max(0.3);
            let fb = (1.0 - u * u).sqrt().max(0.3);
            (self.chest.1 * fa, self.chest.2 * fb)
        }
    }

    fn sdf(&self, p: Vec3) -> f32 {
        let (a, b) = self.axes(p.y.clamp(self.y0, self.top));
        let q = ((p.x / a).powi(2) + (p.z / b).powi(2)).sqrt();
        let d_rad = (q - 1.0) * a.min(b);
        let d_vert = (self.y0 - p.y).max(p.y - self.top);
        if d_vert > 0.0 && d_rad > 0.0 {
            (d_rad * d_rad + d_vert * d_vert).sqrt()
        } else {
            d_rad.max(d_vert)
        }
    }

    fn label(&self, y: f32) -> Joint {
        if y < self.mid_y {
            Joint::SpineBase
        } else if y < self.upper_y {
            Joint::SpineMid
        } else {
            Joint::SpineShoulder
        }
    }
}

fn capsule_sdf(p: Vec3, a: Vec3, b: Vec3, ra: f32, rb: f32) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    (p - (a + ab * t)).length() - (ra + (rb - ra) * t)
}

fn shape_sdf(s: &Shape, torso: &Torso, p: Vec3) -> f32 {
    match *s {
        Shape::Capsule { a, b, ra, rb } => capsule_sdf(p, a, b, ra, rb),
        Shape::Ellipsoid { c, r } => {
            let q = (p - c) / r;
            (q.length() - 1.0) * r.min_element()
        }
        Shape::Torso => torso.sdf(p),
    }
}

fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

impl Prims {
    fn field(&self, p: Vec3) -> f32 {
        let mut d = f32::MAX;
        for (s, _) in &self.list {
            let e = shape_sdf(s, &self.torso, p);
            d = if d == f32::MAX { e } else { smin(d, e, self.k) };
        }
        d
    }

    /// Kinect joint of the primitive nearest to p.
    fn label(&self, p: Vec3) -> Joint {
        let mut best = (f32::MAX, Joint::SpineBase);
        for (s, j) in &self.list {
            let e = shape_sdf(s, &self.torso, p);
            if e < best.0 {
                best = (
                    e,
                    if matches!(s, Shape::Torso) {
                        self.torso.label(p.y)
                    } else {
                        *j
                    },
                );
            }
        }
        best.1
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::MAX);
        let mut hi = Vec3::splat(f32::MIN);
        for (s, _) in &self.list {
            let (l, h) = match *s {
                Shape::Capsule { a, b, ra, rb } => {
                    let r = ra.max(rb);
                    (a.min(b) - r, a.max(b) + r)
                }
                Shape::Ellipsoid { c, r } => (c - r, c + r),
                Shape::Torso => {
                    let t = &self.torso;
                    let a = t.hip.1.max(t.waist.1).max(t.chest.1);
                    let b = t.hip.2.max(t.waist.2).max(t.chest.2);
                    (Vec3::new(-a, t.y0, -b), Vec3::new(a, t.top, b))
                }
            };
            lo = lo.min(l);
            hi = hi.max(h);
        }
        (lo, hi)
    }
}

/// The implicit body around the rest skeleton. `corr` scales the torso / neck sections at
/// (hip, waist, chest, neck) to compensate what blending adds; `step` is the grid step
/// (no capsule thinner than the grid can resolve).
fn primitives(m: &Measurements, j: &[Vec3; JOINT_COUNT], corr: [f32; 4], step: f32) -> Prims {
    use Joint::*;
    let p = |x: Joint| j[x.index()];
    let h = m.height;
    let lm = m.landmarks();
    let rmin = 0.8 * step;
    let r = |x: f32| x.max(rmin);
    let sec = |g: f32, ratio: f32, c: f32| {
        let a = ellipse_a(g * c, ratio);
        (a, a * ratio)
    };
    let (ha, hb) = sec(m.hip, 0.74, corr[0]);
    let (wa, wb) = sec(m.waist, 0.72, corr[1]);
    let (ca, cb) = sec(m.chest, 0.68, corr[2]);
    let torso = Torso {
        y0: lm.crotch_y - 0.004 * h,
        hip: (lm.hip_y, ha, hb),
        waist: (lm.waist_y, wa, wb),
        chest: (lm.chest_y, ca, cb),
        top: p(ShoulderLeft).y + 0.012 * h,
        mid_y: p(SpineMid).y,
        upper_y: 0.5 * (lm.chest_y + p(SpineShoulder).y),
    };
    let mut list: Vec<(Shape, Joint)> = vec![(Shape::Torso, SpineBase)];
    let mut cap = |a: Vec3, b: Vec3, ra: f32, rb: f32, jt: Joint| {
        list.push((
            Shape::Capsule {
                a,
                b,
                ra: r(ra),
                rb: r(rb),
            },
            jt,
        ))
    };
    // Neck and head.
    let neck_r = m.neck * corr[3] / std::f32::consts::TAU;
    let ss = p(SpineShoulder);
    cap(
        ss - Vec3::Y * 0.02 * h,
        p(Neck),
        neck_r * 1.05,
        neck_r,
        SpineShoulder,
    );
    cap(
        p(Neck),
        p(Head) - Vec3::Y * 0.03 * h,
        neck_r,
        neck_r * 1.05,
        Neck,
    );
    let head_r = Vec3::new(0.046 * h, 0.066 * h, 0.056 * h);
    list.push((
        Shape::Ellipsoid {
            c: Vec3::new(0.0, h - head_r.y, p(Head).z + 0.005 * h),
            r: head_r,
        },
        Neck,
    ));
    let mut cap = |a: Vec3, b: Vec3, ra: f32, rb: f32, jt: Joint| {
        list.push((
            Shape::Capsule {
                a,
                b,
                ra: r(ra),
                rb: r(rb),
            },
            jt,
        ))
    };
    let arm_k = (m.chest / 0.92).sqrt() * (h / 1.7).sqrt();
    for (sh, el, wr, ha_, tip) in [
        (ShoulderLeft, ElbowLeft, WristLeft, HandLeft, HandTipLeft),
        (
            ShoulderRight,
            ElbowRight,
            WristRight,
            HandRight,
            HandTipRight,
        ),
    ] {
        // Shoulder: from the spine out to the shoulder joint, sloping like the trapezius.
        // Kept low enough that the shoulders never reach the neck landmark's section.
        let inner = Vec3::new(p(sh).x * 0.35, p(sh).y - 0.02 * h, p(sh).z);
        let outer = p(sh) - Vec3::Y * 0.01 * h;
        cap(inner, outer, 0.035 * arm_k, 0.045 * arm_k, SpineShoulder);
        cap(p(sh), p(el), 0.046 * arm_k, 0.037 * arm_k, sh);
        cap(p(el), p(wr), 0.037 * arm_k, 0.026 * arm_k, el);
        cap(p(wr), p(ha_), 0.026 * arm_k, 0.028 * arm_k, wr);
        let tip_in = p(ha_) + (p(tip) - p(ha_)) * 0.8;
        cap(p(ha_), tip_in, 0.028 * arm_k, 0.020 * arm_k, ha_);
    }
    let hip_dx = p(HipLeft).x.abs();
    let leg_k = (m.hip / 0.95).sqrt() * (h / 1.7).sqrt();
    for (hip, knee, ankle, foot) in [
        (HipLeft, KneeLeft, AnkleLeft, FootLeft),
        (HipRight, KneeRight, AnkleRight, FootRight),
    ] {
        // Thighs stay clear of each other (crotch gap) at any girth.
        let thigh = (0.075 * leg_k).min(hip_dx * 0.78);
        let knee_r = (0.050 * leg_k).min(p(knee).x.abs() * 0.75);
        cap(p(hip), p(knee), thigh, knee_r, hip);
        cap(p(knee), p(ankle), knee_r * 0.95, 0.032 * leg_k, knee);
        let sole = 0.012 * h;
        let toe = Vec3::new(p(foot).x, sole, p(foot).z);
        let heel = Vec3::new(p(ankle).x, 0.022 * h, p(ankle).z - 0.02 * h);
        cap(heel, toe, 0.022 * h, sole, ankle);
        cap(p(ankle), heel, 0.034 * leg_k, 0.022 * h, ankle);
    }
    Prims {
        list,
        torso,
        k: 0.022 * (h / 1.7),
    }
}

/// Marching tetrahedra of `field < 0` on a grid of step `h`; keeps the largest component.
/// Returns the mesh and each vertex's label (Kinect joint index).
fn extract(prims: &Prims, h: f32) -> Result<(TriMesh, Vec<u8>)> {
    let (lo, hi) = prims.bounds();
    let lo = lo - Vec3::splat(2.0 * h);
    let dims = ((hi + Vec3::splat(2.0 * h) - lo) / h).ceil().as_uvec3() + 1;
    let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
    if nx * ny * nz > 40_000_000 {
        return Err(AvatarError::Build(format!("grid {nx}x{ny}x{nz} too large")));
    }
    let node = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    // Body-centred cubic lattice: grid nodes plus cell centres (ids after the nodes). Its
    // tetrahedra (two adjacent centres + the edge of their shared face) are symmetric under
    // the axis mirrors, so left and right limbs come out alike.
    let n_nodes = nx * ny * nz;
    let (cx, cy, cz) = (nx - 1, ny - 1, nz - 1);
    let center = |i: usize, j: usize, k: usize| n_nodes + i + cx * (j + cy * k);
    let pos = |n: usize| {
        if n < n_nodes {
            let (i, j, k) = (n % nx, (n / nx) % ny, n / (nx * ny));
            lo + Vec3::new(i as f32, j as f32, k as f32) * h
        } else {
            let c = n - n_nodes;
            let (i, j, k) = (c % cx, (c / cx) % cy, c / (cx * cy));
            lo + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * h
        }
    };
    let mut f = vec![0f32; n_nodes + cx * cy * cz];
    for (n, v) in f.iter_mut().enumerate() {
        let mut x = prims.field(pos(n));
        // No value exactly on the surface: keeps every edge crossing well defined.
        if x.abs() < 1e-7 {
            x = 1e-7;
        }
        *v = x;
    }
    let mut positions: Vec<Vec3> = Vec::new();
    let mut edge_vertex: HashMap<u64, u32> = HashMap::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut vert = |a: usize, b: usize, positions: &mut Vec<Vec3>| -> u32 {
        let (a, b) = (a.min(b), a.max(b));
        *edge_vertex
            .entry(((a as u64) << 32) | b as u64)
            .or_insert_with(|| {
                let t = (f[a] / (f[a] - f[b])).clamp(0.01, 0.99);
                positions.push(pos(a).lerp(pos(b), t));
                (positions.len() - 1) as u32
            })
    };
    let mut tet = |tet: [usize; 4], positions: &mut Vec<Vec3>, triangles: &mut Vec<[u32; 3]>| {
        let (ins, outs): (Vec<usize>, Vec<usize>) = tet.iter().partition(|&&n| f[n] < 0.0);
        if ins.is_empty() || outs.is_empty() {
            return;
        }
        let cen = |s: &[usize]| s.iter().map(|&n| pos(n)).sum::<Vec3>() / s.len() as f32;
        let out_dir = cen(&outs) - cen(&ins);
        if ins.len() == 2 {
            let (a, b, c_, d) = (ins[0], ins[1], outs[0], outs[1]);
            let q = [
                vert(a, c_, positions),
                vert(a, d, positions),
                vert(b, d, positions),
                vert(b, c_, positions),
            ];
            let qp = q.map(|v| positions[v as usize]);
            let n = (qp[1] - qp[0]).cross(qp[2] - qp[0]) + (qp[2] - qp[0]).cross(qp[3] - qp[0]);
            if n.dot(out_dir) >= 0.0 {
                triangles.push([q[0], q[1], q[2]]);
                triangles.push([q[0], q[2], q[3]]);
            } else {
                triangles.push([q[0], q[2], q[1]]);
                triangles.push([q[0], q[3], q[2]]);
            }
        } else {
            let (s, others) = if ins.len() == 1 {
                (ins[0], &outs)
            } else {
                (outs[0], &ins)
            };
            let mut t = [
                vert(s, others[0], positions),
                vert(s, others[1], positions),
                vert(s, others[2], positions),
            ];
            let [a, b, c] = t.map(|v| positions[v as usize]);
            if (b - a).cross(c - a).dot(out_dir) < 0.0 {
                t.swap(1, 2);
            }
            triangles.push(t);
        }
    };
    for k in 0..cz {
        for j in 0..cy {
            for i in 0..cx {
                let c0 = center(i, j, k);
                // The +x, +y, +z neighbour centres and the 4 corners of the shared face.
                let faces: [(bool, usize, [usize; 4]); 3] = [
                    (
                        i + 1 < cx,
                        0,
                        [
                            node(i + 1, j, k),
                            node(i + 1, j + 1, k),
                            node(i + 1, j + 1, k + 1),
                            node(i + 1, j, k + 1),
                        ],
                    ),
                    (
                        j + 1 < cy,
                        1,
                        [
                            node(i, j + 1, k),
                            node(i + 1, j + 1, k),
                            node(i + 1, j + 1, k + 1),
                            node(i, j + 1, k + 1),
                        ],
                    ),
                    (
                        k + 1 < cz,
                        2,
                        [
                            node(i, j, k + 1),
                            node(i + 1, j, k + 1),
                            node(i + 1, j + 1, k + 1),
                            node(i, j + 1, k + 1),
                        ],
                    ),
                ];
                for (ok, axis, q) in faces {
                    if !ok {
                        continue;
                    }
                    let c1 = match axis {
                        0 => center(i + 1, j, k),
                        1 => center(i, j + 1, k),
                        _ => center(i, j, k + 1),
                    };
                    let s0 = f[c0] < 0.0;
                    if q.iter().all(|&n| (f[n] < 0.0) == s0) && (f[c1] < 0.0) == s0 {
                        continue;
                    }
                    for m in 0..4 {
                        tet(
                            [c0, c1, q[m], q[(m + 1) % 4]],
                            &mut positions,
                            &mut triangles,
                        );
                    }
                }
            }
        }
    }
    let mut mesh = largest_component(TriMesh {
        positions,
        triangles,
    });
    taubin(&mut mesh, 12);
    if mesh.triangles.is_empty() {
        return Err(AvatarError::Build("the implicit body is empty".into()));
    }
    let labels = mesh
        .positions
        .iter()
        .map(|&p| prims.label(p) as u8)
        .collect();
    Ok((mesh, labels))
}

/// Taubin λ|μ smoothing: removes the grid's staircase without shrinking the body (the
/// exact height / girth fit comes after). Topology is untouched.
fn taubin(mesh: &mut TriMesh, iterations: usize) {
    let n = mesh.positions.len();
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if !nbrs[a as usize].contains(&b) {
                nbrs[a as usize].push(b);
            }
            if !nbrs[b as usize].contains(&a) {
                nbrs[b as usize].push(a);
            }
        }
    }
    let mut next = mesh.positions.clone();
    for it in 0..iterations * 2 {
        let f = if it % 2 == 0 { 0.5 } else { -0.53 };
        for v in 0..n {
            let nb = &nbrs[v];
            if nb.is_empty() {
                continue;
            }
            let c = nb.iter().map(|&u| mesh.positions[u as usize]).sum::<Vec3>() / nb.len() as f32;
            next[v] = mesh.positions[v] + (c - mesh.positions[v]) * f;
        }
        std::mem::swap(&mut mesh.positions, &mut next);
    }
}

fn largest_component(mesh: TriMesh) -> TriMesh {
    let (id, count) = components(&mesh);
    if count <= 1 {
        return mesh;
    }
    let mut size = vec![0usize; count];
    id.iter().for_each(|&c| size[c as usize] += 1);
    let keep = (0..count).max_by_key(|&c| size[c]).unwrap_or(0) as u32;
    let mut remap = vec![u32::MAX; mesh.positions.len()];
    let mut positions = Vec::new();
    for (v, &c) in id.iter().enumerate() {
        if c == keep {
            remap[v] = positions.len() as u32;
            positions.push(mesh.positions[v]);
        }
    }
    let triangles = mesh
        .triangles
        .iter()
        .filter(|t| id[t[0] as usize] == keep)
        .map(|t| t.map(|v| remap[v as usize]))
        .collect();
    TriMesh {
        positions,
        triangles,
    }
}

/// Feet on y = 0 and the top of the head at `height`.
fn fit_height(mesh: &mut TriMesh, height: f32) {
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), p| (l.min(p.y), h.max(p.y)));
    let s = height / (hi - lo);
    mesh.positions.iter_mut().for_each(|p| p.y = (p.y - lo) * s);
}

/// Scales each horizontal plane about the torso centroid so the landmark girths are exact;
/// returns the largest relative girth error found before scaling.
fn fit_girths(
    mesh: &mut TriMesh,
    targets: &[(f32, f32); 4],
    axis: Vec2,
    rest: &[Vec3; JOINT_COUNT],
) -> Result<f32> {
    let mut knots: Vec<(f32, f32, Vec2)> = Vec::new();
    let mut worst = 0.0f32;
    for &(y, want) in targets {
        let l = body_loop(mesh, y, axis)
            .ok_or_else(|| AvatarError::Build(format!("no cross-section at y = {y:.3} m")))?;
        let s = want / perimeter(&l);
        worst = worst.max((s - 1.0).abs());
        knots.push((y, s, centroid(&l)));
    }
    let knee = rest[Joint::KneeLeft.index()].y;
    let head = rest[Joint::Head.index()].y;
    knots.insert(0, (knee, 1.0, knots[0].2));
    knots.push((head, 1.0, knots[knots.len() - 1].2));
    let at = |y: f32| -> (f32, Vec2) {
        if y <= knots[0].0 || y >= knots[knots.len() - 1].0 {
            return (1.0, Vec2::ZERO);
        }
        let i = knots.iter().rposition(|k| k.0 <= y).unwrap_or(0);
        let (a, b) = (knots[i], knots[(i + 1).min(knots.len() - 1)]);
        let t = if b.0 > a.0 {
            (y - a.0) / (b.0 - a.0)
        } else {
            0.0
        };
        (a.1 + (b.1 - a.1) * t, a.2.lerp(b.2, t))
    };
    for p in &mut mesh.positions {
        let (s, c) = at(p.y);
        p.x = c.x + s * (p.x - c.x);
        p.z = c.y + s * (p.z - c.y);
    }
    Ok(worst)
}

/// The neck is its narrowest girth between the landmark and the chin (a third of the way
/// to the head joint), not only the one at the landmark. On a coarse grid the neck's
/// capsule comes out thinner above its blend with the shoulders (measured at 2,000
/// vertices: 0.30 m a few centimetres above the standard body's 0.37 m landmark; from
/// 6,000 vertices up it is not). Where a section of the band is thinner than `want`, its
/// neck is widened radially about the section's centre, fully within 1.2 neck radii and
/// fading to nothing at 2.5 (a monotone map of the radius for widenings up to 30%: nothing
/// folds, and the shoulders beside it stay where they are). A section is widened only when
/// it is more than [`NECK_TOLERANCE`] too thin, so a body within it is left exactly as it
/// was (every preset from 4,000 vertices up). Returns whether anything moved.
/// How much thinner than asked a neck section may be before [`fill_neck`] widens it: the
/// 2% to which the builder promises its girths.
const NECK_TOLERANCE: f32 = 0.02;

fn fill_neck(
    mesh: &mut TriMesh,
    neck_y: f32,
    want: f32,
    axis: Vec2,
    rest: &[Vec3; JOINT_COUNT],
) -> bool {
    let head = rest[Joint::Head.index()].y;
    let chin = neck_y + (head - neck_y) / 3.0;
    // Factors at 5 mm knots over the band; 1 at both ends.
    let dy = 0.005;
    let n = ((chin - neck_y) / dy).ceil() as usize;
    let mut knots: Vec<(f32, Vec2)> = vec![(1.0, axis); n + 1];
    for (k, knot) in knots.iter_mut().enumerate().take(n).skip(1) {
        if let Some(l) = body_loop(mesh, neck_y + k as f32 * dy, axis) {
            let s = want / perimeter(&l);
            if s > 1.0 + NECK_TOLERANCE {
                *knot = (s.min(1.3), centroid(&l));
            }
        }
    }
    if knots.iter().all(|k| k.0 == 1.0) {
        return false;
    }
    let r0 = want / std::f32::consts::TAU;
    for p in &mut mesh.positions {
        let t = (p.y - neck_y) / dy;
        if t <= 0.0 || t >= n as f32 {
            continue;
        }
        let i = t as usize;
        let f = t - i as f32;
        let (a, b) = (knots[i], knots[i + 1]);
        let s = a.0 + (b.0 - a.0) * f;
        if s == 1.0 {
            continue;
        }
        let c = a.1.lerp(b.1, f);
        let d = Vec2::new(p.x, p.z) - c;
        let r = d.length();
        let u = ((r / r0 - 1.2) / 1.3).clamp(0.0, 1.0);
        let w = 1.0 - u * u * (3.0 - 2.0 * u);
        let q = c + d * (1.0 + (s - 1.0) * w);
        p.x = q.x;
        p.z = q.y;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_axes_reproduce_the_perimeter_of_a_circle() {
        let a = ellipse_a(1.0, 1.0);
        assert!((a - 1.0 / std::f32::consts::TAU).abs() < 1e-6);
    }
}
