//! Retargeting a pose stream onto an avatar's rest skeleton (paper §4.2 Alg. 1, §4.3 Alg. 2).
//!
//! Spaces. The stream is in Kinect camera space (`pose` module docs); the avatar's rest
//! skeleton is in its own space (Y up, feet on y = 0, facing +Z, left at +X). A person
//! facing the camera becomes the avatar facing +Z by a 180° turn about Y (`STREAM_TO_AVATAR`).
//! Root translation: the avatar's root is at its rest position plus the stream root's
//! displacement since the first retargeted frame (turned into avatar space); switch off
//! with `RetargetOptions::translate_root`.
//!
//! Joint-frame convention of the output: a point p rigidly attached to joint j's frame in
//! the rest pose maps to `world_positions[j] + world_rotations[j] * (p - rest[j])`.
//! `world_rotations[j]` carries j's outgoing bone(s) from their rest direction to the
//! posed direction; `local_rotations[j] = world_rotations[parent]⁻¹ · world_rotations[j]`
//! (the root's is its world rotation). Leaves take their parent's rotation. Bone lengths
//! are the rest skeleton's (the stream's are ignored).
//!
//! Algorithm 1 (swing): a joint with one child gets the shortest arc from its parent-carried
//! rest bone `W[parent]·d_rest` onto the stream's bone (a swing in the parent's frame, so
//! parent twist is inherited); a joint with several children (SpineBase, SpineShoulder,
//! wrists) gets the rotation of the similarity transform (Eq. 2) between its rest and
//! posed child directions: the least-squares rotation (Kabsch, SVD in nalgebra; lengths
//! are fixed, so the scale drops out).
//! Algorithm 2 (twist): for a one-child joint whose child carries a sensor orientation O
//! (Kinect: the orientation of the bone ending at the child), the twist of
//! `Δ = (W[j]·B)⁻¹·O·C⁻¹` about the bone's +Y axis (B: bind frame, +Y onto the rest bone)
//! is added about the rest bone axis: `Q = S·T`. Sensors disagree with our bind frames by
//! a constant rotation C per joint (Kinect's axes are not ours), so by default
//! (`calibrate_twist`) C is measured on the first frame that has that orientation, which
//! thereby counts as zero twist; without calibration C = identity (the `pose` convention,
//! which synthetic and BVH streams follow). A sample whose Δ is not close to a pure twist
//! (swing part above [`MAX_ORIENTATION_SWING`]) is not used and is counted. Twist is
//! skipped for frames without orientations.

use crate::pose::PoseFrame;
use crate::skeleton::joints::topological_order;
use crate::skeleton::swing_twist::{rotation_angle, swing_twist, twist_angle};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Quat, Vec3};

/// Largest disagreement (radians) between a sensor orientation's bone axis and the bone
/// of the positions for its twist to be used (sensor glitches otherwise spin the limb).
pub const MAX_ORIENTATION_SWING: f32 = 0.6;

/// Camera space → avatar space (a 180° turn about Y).
pub const STREAM_TO_AVATAR: Quat = Quat::from_xyzw(0.0, 1.0, 0.0, 0.0);

/// The avatar's rest skeleton (avatar space) with what retargeting precomputes from it.
#[derive(Clone, Debug)]
pub struct RestSkeleton {
    pub joints: [Vec3; JOINT_COUNT],
    /// Unit rest direction of the bone ending at each joint (root: zero).
    dir: [Vec3; JOINT_COUNT],
    /// Children of each joint (dense, no allocation per frame).
    children: [[u8; 3]; JOINT_COUNT],
    n_children: [u8; JOINT_COUNT],
    /// Bind frames: +Y onto the rest bone ending at the joint.
    bind: [Quat; JOINT_COUNT],
    order: [Joint; JOINT_COUNT],
}

impl RestSkeleton {
    pub fn new(joints: [Vec3; JOINT_COUNT]) -> RestSkeleton {
        let mut dir = [Vec3::ZERO; JOINT_COUNT];
        let mut children = [[0u8; 3]; JOINT_COUNT];
        let mut n_children = [0u8; JOINT_COUNT];
        let mut bind = [Quat::IDENTITY; JOINT_COUNT];
        for j in Joint::ALL {
            if let Some(p) = j.parent() {
                let d = (joints[j.index()] - joints[p.index()]).normalize_or_zero();
                dir[j.index()] = d;
                if d != Vec3::ZERO {
                    bind[j.index()] = arc(Vec3::Y, d);
                }
                let k = &mut n_children[p.index()];
                children[p.index()][*k as usize] = j as u8;
                *k += 1;
            }
        }
        RestSkeleton {
            joints,
            dir,
            children,
            n_children,
            bind,
            order: topological_order(),
        }
    }

    /// Rest direction of the bone ending at `j` (unit; zero for the root).
    pub fn bone_dir(&self, j: Joint) -> Vec3 {
        self.dir[j.index()]
    }
}

/// Switches of the retargeter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RetargetOptions {
    /// Algorithm 2 twist compensation (off automatically for frames without orientations).
    pub twist: bool,
    /// Take the first oriented frame's twist as zero (sensor bind frames differ).
    pub calibrate_twist: bool,
    /// Move the root with the stream (relative to the first frame).
    pub translate_root: bool,
}

impl Default for RetargetOptions {
    fn default() -> Self {
        RetargetOptions {
            twist: true,
            calibrate_twist: true,
            translate_root: true,
        }
    }
}

/// Output of one frame, avatar space (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RetargetedPose {
    pub local_rotations: [Quat; JOINT_COUNT],
    pub world_rotations: [Quat; JOINT_COUNT],
    pub world_positions: [Vec3; JOINT_COUNT],
    /// Whether twist compensation ran on this frame.
    pub twist_applied: bool,
}

/// What the retargeter had to work around, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RetargetStats {
    pub frames: u64,
    pub frames_with_twist: u64,
    /// Bones whose stream direction was zero-length or not finite (parent rotation kept).
    pub degenerate_bones: u64,
    /// Orientations that were not finite/unit and were ignored.
    pub bad_orientations: u64,
    /// Orientations whose bone axis was more than [`MAX_ORIENTATION_SWING`] off the
    /// positions' bone (after calibration); their twist was not used.
    pub inconsistent_orientations: u64,
}

/// Stateful retargeter (root reference and twist calibration live here).
pub struct Retargeter {
    rest: RestSkeleton,
    pub options: RetargetOptions,
    root_ref: Option<Vec3>,
    twist_ref: [Option<Quat>; JOINT_COUNT],
    pub stats: RetargetStats,
}

/// Shortest-arc rotation from unit `a` to unit `b`. Unlike `Quat::from_rotation_arc` it
/// does not snap angles below ~7e-4 rad to identity (that would break 1e-4 accuracy).
pub fn arc(a: Vec3, b: Vec3) -> Quat {
    let d = a.dot(b);
    if d < -1.0 + 1e-6 {
        return Quat::from_axis_angle(a.any_orthonormal_vector(), std::f32::consts::PI);
    }
    let c = a.cross(b);
    Quat::from_xyzw(c.x, c.y, c.z, 1.0 + d).normalize()
}

/// Kabsch: the rotation R minimising Σ |R·u_i − v_i|² (f64 SVD).
fn best_rotation(u: &[Vec3], v: &[Vec3]) -> Option<Quat> {
    use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
    let mut h = Matrix3::<f64>::zeros();
    for (a, b) in u.iter().zip(v) {
        let a = Vector3::new(a.x as f64, a.y as f64, a.z as f64);
        let b = Vector3::new(b.x as f64, b.y as f64, b.z as f64);
        h += b * a.transpose();
    }
    let svd = h.svd(true, true);
    let (uu, vt) = (svd.u?, svd.v_t?);
    let d = (uu * vt).determinant().signum();
    let r = uu * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let q = Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize();
    q.is_finite().then_some(q)
}

impl Retargeter {
    pub fn new(rest: RestSkeleton, options: RetargetOptions) -> Retargeter {
        Retargeter {
            rest,
            options,
            root_ref: None,
            twist_ref: [None; JOINT_COUNT],
            stats: RetargetStats::default(),
        }
    }

    pub fn rest(&self) -> &RestSkeleton {
        &self.rest
    }

    /// Forget the root reference and twist calibration (a new stream begins).
    pub fn reset(&mut self) {
        self.root_ref = None;
        self.twist_ref = [None; JOINT_COUNT];
    }

    /// Retargets one frame (cleaned or not: non-finite input is guarded and counted).
    pub fn retarget(&mut self, frame: &PoseFrame) -> RetargetedPose {
        let Retargeter {
            rest,
            options,
            root_ref,
            twist_ref,
            stats,
        } = self;
        let rest = &*rest;
        stats.frames += 1;
        let pos: [Vec3; JOINT_COUNT] = frame.joints.map(|s| STREAM_TO_AVATAR * s.position);
        let use_twist = options.twist && frame.has_orientations();
        if use_twist {
            stats.frames_with_twist += 1;
        }
        let mut w = [Quat::IDENTITY; JOINT_COUNT];
        let bone = |from: usize, to: usize| -> Option<Vec3> {
            let d = pos[to] - pos[from];
            let l = d.length();
            (l.is_finite() && l > 1e-6).then(|| d / l)
        };
        for j in rest.order {
            let i = j.index();
            let wp = j.parent().map(|p| w[p.index()]).unwrap_or(Quat::IDENTITY);
            let n = rest.n_children[i] as usize;
            let kids = &rest.children[i][..n];
            w[i] = match n {
                0 => wp,
                1 => {
                    let c = kids[0] as usize;
                    match bone(i, c) {
                        Some(d) => {
                            let from = wp * rest.dir[c];
                            let mut q = (arc(from, d) * wp).normalize();
                            if use_twist {
                                q = twist(rest, options, twist_ref, stats, q, c, frame);
                            }
                            q
                        }
                        None => {
                            stats.degenerate_bones += 1;
                            wp
                        }
                    }
                }
                _ => {
                    let mut u = [Vec3::ZERO; 3];
                    let mut v = [Vec3::ZERO; 3];
                    let mut m = 0;
                    for &c in kids {
                        if let Some(d) = bone(i, c as usize) {
                            u[m] = rest.dir[c as usize];
                            v[m] = d;
                            m += 1;
                        } else {
                            stats.degenerate_bones += 1;
                        }
                    }
                    match m {
                        0 => wp,
                        1 => (arc(wp * u[0], v[0]) * wp).normalize(),
                        _ => best_rotation(&u[..m], &v[..m]).unwrap_or(wp),
                    }
                }
            };
        }
        // Forward kinematics with the rest bone lengths.
        let root = Joint::SpineBase.index();
        let stream_root = pos[root];
        let mut wpos = rest.joints;
        if options.translate_root && stream_root.is_finite() {
            let r0 = *root_ref.get_or_insert(stream_root);
            wpos[root] = rest.joints[root] + (stream_root - r0);
        }
        let mut local = [Quat::IDENTITY; JOINT_COUNT];
        for j in rest.order {
            let i = j.index();
            if let Some(p) = j.parent() {
                let pi = p.index();
                wpos[i] = wpos[pi] + w[pi] * (rest.joints[i] - rest.joints[pi]);
                local[i] = (w[pi].conjugate() * w[i]).normalize();
            } else {
                local[i] = w[i];
            }
        }
        RetargetedPose {
            local_rotations: local,
            world_rotations: w,
            world_positions: wpos,
            twist_applied: use_twist,
        }
    }
}

/// Algorithm 2 for the bone from the joint whose swing is `swing` to its child `c`.
fn twist(
    rest: &RestSkeleton,
    options: &RetargetOptions,
    twist_ref: &mut [Option<Quat>; JOINT_COUNT],
    stats: &mut RetargetStats,
    swing: Quat,
    c: usize,
    frame: &PoseFrame,
) -> Quat {
    let Some(o) = frame.joints[c].orientation else {
        return swing;
    };
    let len2 = o.length_squared();
    if !(o.is_finite() && (len2 - 1.0).abs() < 0.01) {
        stats.bad_orientations += 1;
        return swing;
    }
    let o = STREAM_TO_AVATAR * o.normalize();
    let f = swing * rest.bind[c];
    // O = F · Δ · C: F our swing frame, C the sensor's constant offset from our bind frame
    // (identity for streams in the `pose` convention), Δ the residual, ideally a twist.
    let mut delta = f.conjugate() * o;
    if options.calibrate_twist {
        let offset = *twist_ref[c].get_or_insert(delta);
        delta *= offset.conjugate();
    }
    let (sw, _) = swing_twist(delta, Vec3::Y);
    if rotation_angle(sw) > MAX_ORIENTATION_SWING {
        // The sensor's bone axis disagrees with the positions: no twist from this sample.
        stats.inconsistent_orientations += 1;
        return swing;
    }
    let ang = twist_angle(delta, Vec3::Y);
    (swing * Quat::from_axis_angle(rest.dir[c], ang)).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rest_skeleton_knows_three_children_of_the_spine_base() {
        let r = RestSkeleton::new(crate::synth::rest_skeleton());
        assert_eq!(r.n_children[Joint::SpineBase.index()], 3);
        assert_eq!(r.n_children[Joint::WristLeft.index()], 2);
    }
}
