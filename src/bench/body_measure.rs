//! What a run of a garment on a moving body measured, in one place for `tryon simulate`,
//! `tryon bench garments` and `tryon bench stability`:
//!
//! - [`PinchTest`]: which garment vertices are inside the closed body mesh (winding
//!   number) and which of those the body pinches itself;
//! - [`strain_ok_fraction`]: the share of triangles within the strain limits;
//! - [`RunMeter`]: a run frame by frame, giving [`RunMetrics`]: whether the garment stayed
//!   on (its centroid relative to the body under it or its anchor joint, and its vertices' distance to the body
//!   against what they had at rest), the lowest share of triangles within the limits, the
//!   largest stretch, penetrating and pinched vertices on the last frame, and the median
//!   time per frame.
//!
//! Every function takes plain positions, strains and the body's [`Colliders`], so it
//! measures any solver's output. Brute force where it has to be: these are measures, not
//! solver stages.

use crate::avatar::lbs::JointPose;
use crate::cloth::collision::Colliders;
use crate::geometry::TriMesh;
use crate::skeleton::Joint;
use glam::Vec3;

/// How close a body surface facing the one under a garment vertex must come for the
/// vertex to count as pinched in a crevice (m): a gap of up to about twice this.
pub const PINCH_REACH: f32 = 0.02;

/// Vertices deeper than this inside the body count as penetrating (m).
pub const PENETRATION_TOLERANCE: f32 = 0.001;

/// `stayed_on` (a): the garment's centroid stays within this of where it sat on the first
/// frame, either relative to the body points under it or in its anchor joint's frame,
/// both turned with the anchor joint (m).
pub const CENTROID_DRIFT: f32 = 0.10;

/// `stayed_on` (b): a vertex is off the body when it is farther from it than it was at
/// rest by more than this (m)...
pub const OFF_BODY_MARGIN: f32 = 0.15;

/// ... and at most this share of the vertices may ever be.
pub const OFF_BODY_SHARE: f32 = 0.01;

/// The strain tolerance of "within the limits" (as `cloth::strain::measure`).
pub const STRAIN_TOLERANCE: f32 = 1e-3;

/// The body mesh of one frame, ready for the pinch test.
pub struct PinchTest {
    /// The collision mesh with its boundary loops capped (inside/outside defined).
    closed: TriMesh,
    /// Unit normal of each triangle of the body itself (the caps come after them).
    normals: Vec<Vec3>,
}

impl PinchTest {
    /// None when the body has no mesh (capsules cannot intersect themselves here).
    pub fn new(body: &Colliders) -> Option<Self> {
        let (m, _) = body.mesh.as_ref()?;
        let normals = m
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect();
        Some(PinchTest {
            closed: m.capped(),
            normals,
        })
    }

    /// True when `x` (a garment vertex inside the body) is pinched by the body, where no
    /// solver could keep cloth of thickness `th` outside it:
    /// - `x` lies where the body overlaps itself (winding number 2: a forearm sunk into
    ///   the chest);
    /// - or the body surface nearest `x` is buried in another part, or covered by one
    ///   within `th` (cloth on the chest under that forearm);
    /// - or another surface faces that one within [`PINCH_REACH`] of it: `x` is in a
    ///   crevice the body closes (the forearm resting on the chest).
    ///
    /// Brute force over the triangles: a measure.
    pub fn pinched(&self, x: Vec3, th: f32) -> bool {
        self.pinched_at(x, self.closed.winding_number(x), th)
    }

    /// [`PinchTest::pinched`] with the body's winding number `w` at `x` already known.
    fn pinched_at(&self, x: Vec3, w: f32, th: f32) -> bool {
        if w >= 1.5 {
            return true;
        }
        let p = &self.closed.positions;
        let near: Vec<(f32, Vec3, Vec3)> = self.closed.triangles[..self.normals.len()]
            .iter()
            .zip(&self.normals)
            .map(|(t, &n)| {
                let [a, b, c] = t.map(|i| p[i as usize]);
                let s = crate::fit::measure::closest_on_triangle(x, a, b, c);
                (s.distance(x), s, n)
            })
            .collect();
        let Some(&(_, s1, n1)) = near.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
            return false;
        };
        if self.closed.winding_number(s1 + n1 * th) >= 0.5 {
            return true;
        }
        near.iter().any(|&(_, s, n)| {
            s.distance(s1) < PINCH_REACH
                && n.dot(n1) < -0.3
                && (s - s1).dot(n1) > -th
                && (s1 - s).dot(n) > -th
        })
    }

    /// How many of `x` are deeper than `tol` inside `body`, and how many of those are
    /// pinched (see [`PinchTest::pinched`]).
    pub fn count(body: &Colliders, x: &[Vec3], tol: f32, th: f32) -> (usize, usize) {
        let candidates: Vec<Vec3> = x
            .iter()
            .copied()
            .filter(|&q| body.depth_inside(q) > tol)
            .collect();
        let Some(t) = (!candidates.is_empty())
            .then(|| PinchTest::new(body))
            .flatten()
        else {
            return (candidates.len(), 0);
        };
        // The nearest-vertex plane can place a point in a concave fold (where a forearm
        // meets the chest) inside when it is not: keep only those inside the closed body.
        let (mut inside, mut pinched) = (0, 0);
        for q in candidates {
            let w = t.closed.winding_number(q);
            if w >= 0.5 {
                inside += 1;
                pinched += t.pinched_at(q, w, th) as usize;
            }
        }
        (inside, pinched)
    }
}

/// Share of triangles whose (η1, η2) are inside `limits` = [lo, hi] (η − 1, e.g.
/// [−0.1, 0.1]) with the [`STRAIN_TOLERANCE`]; a non-finite strain is outside.
pub fn within_limits(eta: &[[f32; 2]], limits: [f32; 2]) -> f32 {
    let [lo, hi] = limits;
    let ok = eta
        .iter()
        .filter(|e| e[0] - 1.0 <= hi + STRAIN_TOLERANCE && e[1] - 1.0 >= lo - STRAIN_TOLERANCE)
        .count();
    ok as f32 / eta.len().max(1) as f32
}

/// Share of the cloth's triangles inside its strain limits (its last measured strains).
pub fn strain_ok_fraction(cloth: &crate::cloth::Cloth) -> f32 {
    within_limits(&cloth.eta, cloth.settings.strain_limit)
}

/// The largest η1 − 1 (stretch) of `eta`; infinite when a strain is not finite.
pub fn max_stretch(eta: &[[f32; 2]]) -> f32 {
    eta.iter().fold(f32::MIN, |m, e| {
        if e[0].is_finite() {
            m.max(e[0] - 1.0)
        } else {
            f32::INFINITY
        }
    })
}

/// The joint a garment hangs from: SpineMid for tops and dresses, SpineBase for legwear.
pub fn anchor_joint(legwear: bool) -> Joint {
    if legwear {
        Joint::SpineBase
    } else {
        Joint::SpineMid
    }
}

/// `p` in the frame of joint `j` of `pose` (its position and rotation rest → posed); in
/// the world frame without a pose.
fn in_joint_frame(p: Vec3, pose: Option<&JointPose>, j: Joint) -> Vec3 {
    match pose {
        Some(q) => q.world_rotations[j.index()].inverse() * (p - q.world_positions[j.index()]),
        None => p,
    }
}

/// The garment's centroid relative to the centroid of the body points under it (`under`),
/// turned into the anchor joint's frame; without a body mesh, the centroid itself in that
/// frame. Relative to the body under it, a squat's thighs swinging forward do not move
/// pants that stay on them, and pants sliding down the legs do.
fn carried_offset(
    x: &[Vec3],
    under: &[u32],
    body: &Colliders,
    pose: Option<&JointPose>,
    anchor: Joint,
) -> Vec3 {
    let c = centroid(x);
    let base = match &body.mesh {
        Some((m, _)) if under.len() == x.len() && !under.is_empty() => {
            let s: Vec3 = under
                .iter()
                .map(|&i| m.positions.get(i as usize).copied().unwrap_or(Vec3::NAN))
                .sum();
            s / under.len() as f32
        }
        _ => return in_joint_frame(c, pose, anchor),
    };
    match pose {
        Some(q) => q.world_rotations[anchor.index()].inverse() * (c - base),
        None => c - base,
    }
}

fn centroid(x: &[Vec3]) -> Vec3 {
    x.iter().copied().sum::<Vec3>() / x.len().max(1) as f32
}

/// What a run measured (see the module's description and [`RunMeter`]).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RunMetrics {
    /// The garment stayed on: its centroid within [`CENTROID_DRIFT`] of its start on every
    /// frame (relative to the body under it or to its anchor joint), and at most
    /// [`OFF_BODY_SHARE`] of its vertices ever farther than [`OFF_BODY_MARGIN`] beyond
    /// their distance at rest.
    pub stayed_on: bool,
    /// `SpineMid` or `SpineBase`.
    pub anchor_joint: String,
    /// The largest distance of the centroid from its start, the nearer of the two frames
    /// (m).
    pub centroid_drift_max_m: f32,
    /// Vertices that were ever off the body, and their share.
    pub off_body_vertices: usize,
    pub off_body_fraction: f32,
    /// The first frame (1-based) on which the garment was no longer on.
    pub first_frame_off: Option<usize>,
    /// The lowest share over the frames of triangles within the strain limits.
    pub within_limits_fraction: f32,
    /// The largest η1 − 1 over the frames.
    pub max_strain: f32,
    pub penetrating_vertices_last: usize,
    pub pinched_vertices_last: usize,
    pub median_ms_per_frame: f64,
    pub frames: usize,
}

/// A run measured frame by frame. Start it on the settled first frame, call
/// [`RunMeter::frame`] after every step, and [`RunMeter::finish`] after the last.
pub struct RunMeter {
    anchor: Joint,
    start: Vec3,
    /// The body mesh vertex nearest each garment vertex on the first frame: the body
    /// points the garment sits on, which carry it (empty without a body mesh).
    under: Vec<u32>,
    /// The centroid in the anchor joint's frame on the first frame.
    start_joint: Vec3,
    rest_distance: Vec<f32>,
    /// Per garment vertex, the body mesh vertex last found nearest: its distance bounds
    /// the distance from the body, so most frames need no search.
    near: Vec<u32>,
    off: Vec<bool>,
    off_count: usize,
    drift_max: f32,
    first_off: Option<usize>,
    within_min: f32,
    max_strain: f32,
    frame_ms: Vec<f64>,
}

impl RunMeter {
    /// On the first frame: the garment at `x` on `body`, whose joints are `pose`.
    pub fn start(anchor: Joint, x: &[Vec3], body: &Colliders, pose: Option<&JointPose>) -> Self {
        let under: Vec<u32> = x
            .iter()
            .map_while(|&q| body.nearest_mesh_vertex(q).map(|v| v as u32))
            .collect();
        let start = carried_offset(x, &under, body, pose, anchor);
        RunMeter {
            anchor,
            start,
            start_joint: in_joint_frame(centroid(x), pose, anchor),
            near: under.clone(),
            under,
            rest_distance: x.iter().map(|&q| body.distance_from_body(q)).collect(),
            off: vec![false; x.len()],
            off_count: 0,
            drift_max: 0.0,
            first_off: None,
            within_min: 1.0,
            max_strain: f32::MIN,
            frame_ms: Vec::new(),
        }
    }

    /// One frame: positions `x`, per-triangle strains `eta` against `limits`, on `body`
    /// with joints `pose`; the step took `ms`.
    pub fn frame(
        &mut self,
        x: &[Vec3],
        eta: &[[f32; 2]],
        limits: [f32; 2],
        body: &Colliders,
        pose: Option<&JointPose>,
        ms: f64,
    ) {
        self.frame_ms.push(ms);
        // Off when neither the body under the garment nor its anchor joint explains where
        // it went: pants on a squat move with the thighs (away from the pelvis), a sleeve
        // hanging by the torso in the A pose rises with the arm (away from the torso
        // points under it); pants sliding down move away from both.
        let carried = carried_offset(x, &self.under, body, pose, self.anchor);
        let joint = in_joint_frame(centroid(x), pose, self.anchor);
        let drift = carried
            .distance(self.start)
            .min(joint.distance(self.start_joint));
        // A non-finite centroid (NaN garment) is as far as it gets.
        self.drift_max = if drift.is_finite() {
            self.drift_max.max(drift)
        } else {
            f32::INFINITY
        };
        let mesh = body.mesh.as_ref().map(|(m, _)| &m.positions);
        for (i, &q) in x.iter().enumerate() {
            if self.off[i] {
                continue;
            }
            let rest = self.rest_distance.get(i).copied().unwrap_or(0.0);
            // Near enough the body vertex it was nearest last time: on (the distance
            // from the body is at most that); else the brute-force distance decides.
            if let (Some(p), Some(&j)) = (mesh, self.near.get(i)) {
                if p.get(j as usize)
                    .is_some_and(|b| b.distance(q) <= rest + OFF_BODY_MARGIN)
                {
                    continue;
                }
            }
            // One brute-force search both decides and renews the hint.
            let d = match (mesh, body.nearest_mesh_vertex(q)) {
                (Some(p), Some(k)) => {
                    if let Some(n) = self.near.get_mut(i) {
                        *n = k as u32;
                    }
                    p[k].distance(q)
                }
                _ => body.distance_from_body(q),
            };
            // A non-finite distance (NaN vertex) is off.
            if d.is_nan() || d > rest + OFF_BODY_MARGIN {
                self.off[i] = true;
                self.off_count += 1;
            }
        }
        if self.first_off.is_none() && !self.on_so_far(x.len()) {
            self.first_off = Some(self.frame_ms.len());
        }
        self.within_min = self.within_min.min(within_limits(eta, limits));
        self.max_strain = self.max_strain.max(max_stretch(eta));
    }

    fn on_so_far(&self, n: usize) -> bool {
        self.drift_max <= CENTROID_DRIFT && self.off_count as f32 <= OFF_BODY_SHARE * n as f32
    }

    /// The metrics, with the penetration of the last frame (`x` on `body`, cloth thickness
    /// `thickness`).
    pub fn finish(self, x: &[Vec3], body: &Colliders, thickness: f32) -> RunMetrics {
        let (pen, pinched) = PinchTest::count(body, x, PENETRATION_TOLERANCE, thickness);
        let mut ms = self.frame_ms.clone();
        RunMetrics {
            stayed_on: self.on_so_far(x.len()),
            anchor_joint: self.anchor.name().to_string(),
            centroid_drift_max_m: self.drift_max,
            off_body_vertices: self.off_count,
            off_body_fraction: self.off_count as f32 / x.len().max(1) as f32,
            first_frame_off: self.first_off,
            within_limits_fraction: self.within_min,
            max_strain: if self.frame_ms.is_empty() {
                0.0
            } else {
                self.max_strain
            },
            penetrating_vertices_last: pen,
            pinched_vertices_last: pinched,
            median_ms_per_frame: crate::stats::midpoint_median(&mut ms),
            frames: self.frame_ms.len(),
        }
    }
}

/// RMS distance (m) between two position sets of the same garment (0 when they differ in
/// length: nothing to compare).
pub fn rms_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    if a.len() != b.len() || a.is_empty() {
        return 0.0;
    }
    (a.iter()
        .zip(b)
        .map(|(p, q)| p.distance_squared(*q))
        .sum::<f32>()
        / a.len() as f32)
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Capsule;
    use glam::Quat;

    /// Two spheres of radius 0.1 on the x axis (the second's centre at `dx`) as one body
    /// mesh, as the avatar's collision body gives it.
    fn two_spheres(dx: f32) -> Colliders {
        let mut m = TriMesh::uv_sphere(Vec3::ZERO, 0.1, 24, 32);
        m.append(&TriMesh::uv_sphere(Vec3::X * dx, 0.1, 24, 32));
        let normals = m.vertex_normals();
        Colliders {
            mesh: Some((m, normals)),
            ..Colliders::default()
        }
    }

    #[test]
    fn cloth_where_two_body_parts_overlap_or_close_a_crevice_is_pinched_and_inside_one_part_alone_is_not(
    ) {
        let th = 0.004;
        // 1 cm overlap: the midpoint is inside both.
        let body = two_spheres(0.19);
        let t = PinchTest::new(&body).expect("a mesh");
        let between = Vec3::X * 0.095;
        assert!(body.depth_inside(between) > 0.001);
        assert!(t.pinched(between, th));
        let alone = Vec3::X * -0.095;
        assert!(body.depth_inside(alone) > 0.001);
        assert!(!t.pinched(alone, th));
        // 3 mm inside the first, facing the second across a 1.5 cm crevice: pinched; across
        // a 6 cm gap, not.
        let inside = Vec3::X * 0.097;
        for (dx, want) in [(0.215, true), (0.26, false)] {
            let body = two_spheres(dx);
            assert!(body.depth_inside(inside) > 0.002);
            let t = PinchTest::new(&body).expect("a mesh");
            assert_eq!(t.pinched(inside, th), want, "gap {:.3} m", dx - 0.2);
        }
        // Counted: the two inside, one of them pinched; the one outside, not at all.
        let x = [between, alone, Vec3::X * -0.15];
        assert_eq!(PinchTest::count(&body, &x, 0.001, th), (2, 1));
    }

    /// A vertical capsule "torso" at height `y`, and a pose whose SpineMid is on it.
    fn torso(y: f32, turn: f32) -> (Colliders, JointPose) {
        let body = Colliders {
            capsules: vec![Capsule {
                a: Vec3::new(0.0, y - 0.3, 0.0),
                b: Vec3::new(0.0, y + 0.3, 0.0),
                ra: 0.15,
                rb: 0.15,
            }],
            ..Colliders::default()
        };
        let mut pose = JointPose::rest(&[Vec3::ZERO; crate::skeleton::JOINT_COUNT]);
        pose.world_positions[Joint::SpineMid.index()] = Vec3::new(0.0, y, 0.0);
        pose.world_rotations[Joint::SpineMid.index()] = Quat::from_rotation_y(turn);
        (body, pose)
    }

    /// A ring of cloth 1 cm outside the torso at height `y`, turned by `turn`.
    fn ring(y: f32, turn: f32) -> Vec<Vec3> {
        (0..40)
            .map(|k| {
                let a = k as f32 / 40.0 * std::f32::consts::TAU;
                let p = Vec3::new(0.16 * a.cos(), 0.05 * (2.0 * a).sin(), 0.16 * a.sin());
                Quat::from_rotation_y(turn) * p + Vec3::Y * y
            })
            .collect()
    }

    #[test]
    fn a_garment_that_moves_with_its_anchor_stays_on_and_one_that_falls_does_not() {
        let eta = vec![[1.0, 1.0]; 10];
        let lim = [-0.1, 0.1];
        // Carried along: the body walks up 0.5 m and turns 90°, the ring with it.
        let (b0, p0) = torso(1.2, 0.0);
        let mut on = RunMeter::start(Joint::SpineMid, &ring(1.2, 0.0), &b0, Some(&p0));
        for f in 1..=10 {
            let (y, turn) = (1.2 + 0.05 * f as f32, 0.157 * f as f32);
            let (b, p) = torso(y, turn);
            on.frame(&ring(y, turn), &eta, lim, &b, Some(&p), 1.0);
        }
        let (b, _) = torso(1.7, 1.57);
        let m = on.finish(&ring(1.7, 1.57), &b, 0.004);
        assert!(m.stayed_on, "{m:?}");
        assert!(
            m.centroid_drift_max_m < 1e-4 && m.first_frame_off.is_none(),
            "{m:?}"
        );
        // Falls: the body stands still, the ring drops 6 cm a frame.
        let mut off = RunMeter::start(Joint::SpineMid, &ring(1.2, 0.0), &b0, Some(&p0));
        for f in 1..=10 {
            off.frame(
                &ring(1.2 - 0.06 * f as f32, 0.0),
                &eta,
                lim,
                &b0,
                Some(&p0),
                1.0,
            );
        }
        let m = off.finish(&ring(0.6, 0.0), &b0, 0.004);
        assert!(!m.stayed_on, "{m:?}");
        assert_eq!(m.first_frame_off, Some(2), "{m:?}");
        assert!(m.off_body_fraction > 0.5, "{m:?}");
    }

    #[test]
    fn the_lowest_share_within_the_limits_and_the_largest_stretch_are_kept_over_the_frames() {
        let (b, p) = torso(1.2, 0.0);
        let x = ring(1.2, 0.0);
        let mut m = RunMeter::start(Joint::SpineMid, &x, &b, Some(&p));
        let lim = [-0.1, 0.1];
        m.frame(&x, &[[1.3, 1.0], [1.0, 1.0]], lim, &b, Some(&p), 2.0);
        m.frame(&x, &[[1.1005, 1.0], [1.0, 0.8]], lim, &b, Some(&p), 4.0);
        m.frame(&x, &[[1.0, 1.0], [1.0, 1.0]], lim, &b, Some(&p), 3.0);
        let r = m.finish(&x, &b, 0.004);
        assert_eq!(r.within_limits_fraction, 0.5);
        assert!((r.max_strain - 0.3).abs() < 1e-6, "{r:?}");
        assert_eq!(r.median_ms_per_frame, 3.0);
        assert_eq!(r.frames, 3);
        assert_eq!(within_limits(&[[f32::NAN, 1.0]], lim), 0.0);
        assert_eq!(max_stretch(&[[f32::NAN, 1.0]]), f32::INFINITY);
    }

    #[test]
    fn the_rms_distance_of_a_run_to_itself_is_zero() {
        let x = ring(1.0, 0.3);
        assert_eq!(rms_distance(&x, &x), 0.0);
        let y: Vec<Vec3> = x.iter().map(|p| *p + Vec3::X * 0.02).collect();
        assert!((rms_distance(&x, &y) - 0.02).abs() < 1e-6);
    }
}
