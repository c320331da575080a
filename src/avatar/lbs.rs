//! Scaled linear blend skinning (paper §4.4, Eq. 3-6).
//!
//! Each bone b has a rest head J_b, an axis a_b (head → tail), a length scale c_b and a
//! thickness scale t_b. Its scale matrix is C_b = t_b I + (c_b − t_b) a_b a_bᵀ and its rest
//! transform the paper's T_b = [I J'_b][C_b][I −J_b], where the scaled rest joints J' follow
//! from the parent's: J'_b = J'_p + C_p (J_b − J_p). Posed with world rotation R_b (the
//! joint-frame convention: a point rigidly attached to bone b maps to P_b + R_b (p − J_b)):
//!
//!   M_b = [I P_b][R_b][C_b][I −J_b],   P_b = P_p + R_p C_p (J_b − J_p),   v' = Σ w_b M_b v.
//!
//! Joint positions are recomputed by forward kinematics from the rotations and the
//! avatar's own (scaled) bone lengths; only the root position is taken from the pose,
//! because sensor bone lengths jitter from frame to frame and the body must not stretch.
//! Slenderizing (t_b < 1) is limited to t_b ≥ 0.9 as in the paper; asking less clamps
//! and returns a warning. Normals are recomputed from the skinned triangles.

use super::{Avatar, AvatarError, Result};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Affine3A, Mat3A, Quat, Vec3, Vec3A};

/// Smallest thickness scale (the paper's slenderizing limit).
pub const MIN_THICKNESS: f32 = 0.9;
/// Range accepted for other scales; outside it they are clamped with a warning.
pub const SCALE_RANGE: (f32, f32) = (0.5, 2.0);

/// A pose of the 25 Kinect joints in the joint-frame convention (what
/// `skeleton::retarget::RetargetedPose` provides): a point rigidly attached to joint j's
/// frame in the rest pose maps to `world_positions[j] + world_rotations[j] * (p − rest[j])`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointPose {
    pub world_positions: [Vec3; JOINT_COUNT],
    pub world_rotations: [Quat; JOINT_COUNT],
}

impl JointPose {
    /// The rest pose of a skeleton.
    pub fn rest(rest: &[Vec3; JOINT_COUNT]) -> JointPose {
        JointPose {
            world_positions: *rest,
            world_rotations: [Quat::IDENTITY; JOINT_COUNT],
        }
    }

    /// A joint pose as the renderer receives it on the `body` topic.
    pub fn from_body(b: &crate::payload::BodyPayload) -> JointPose {
        JointPose {
            world_positions: std::array::from_fn(|j| b.position(j)),
            world_rotations: std::array::from_fn(|j| b.rotation(j)),
        }
    }
}

/// A scale that was outside its limits and was clamped.
#[derive(Clone, Debug, PartialEq)]
pub struct ScaleWarning {
    pub bone: String,
    pub what: &'static str,
    pub asked: f32,
    pub used: f32,
}

impl std::fmt::Display for ScaleWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "bone `{}`: {} scale {} clamped to {}",
            self.bone, self.what, self.asked, self.used
        )
    }
}

/// Skins one avatar; buffers are allocated once, [`Skinner::skin`] allocates nothing.
pub struct Skinner {
    rest: Vec<Vec3A>,
    joints: Vec<[u16; 4]>,
    weights: Vec<[f32; 4]>,
    triangles: Vec<[u32; 3]>,
    names: Vec<String>,
    parents: Vec<Option<usize>>,
    heads: Vec<Vec3A>,
    axes: Vec<Vec3A>,
    kinect: [Option<usize>; JOINT_COUNT],
    /// Kinect joint driving each bone (inverse of `kinect`).
    bone_joint: Vec<Option<u8>>,
    length: Vec<f32>,
    thickness: Vec<f32>,
    scale: Vec<Mat3A>,
    rotations: Vec<Quat>,
    world_heads: Vec<Vec3A>,
    mats: Vec<Affine3A>,
    /// Skinned positions of the last [`Skinner::skin`].
    pub positions: Vec<Vec3>,
    /// Unit normals of the skinned mesh.
    pub normals: Vec<Vec3>,
    scratch: Vec<Vec3A>,
    /// Pose inputs that were not finite or not rotations and were replaced (counted).
    pub rejected_inputs: u64,
}

impl Skinner {
    pub fn new(avatar: &Avatar) -> Result<Skinner> {
        avatar.check()?;
        let rig = &avatar.rig;
        let nb = rig.bones.len();
        let axes = rig
            .bones
            .iter()
            .map(|b| Vec3A::from((b.tail - b.head).normalize_or(Vec3::Y)))
            .collect();
        let mut s = Skinner {
            rest: avatar.mesh.positions.iter().map(|&p| p.into()).collect(),
            joints: avatar.weights.joints.clone(),
            weights: avatar.weights.weights.clone(),
            triangles: avatar.mesh.triangles.clone(),
            names: rig.bones.iter().map(|b| b.name.clone()).collect(),
            parents: rig.bones.iter().map(|b| b.parent).collect(),
            heads: rig.bones.iter().map(|b| b.head.into()).collect(),
            axes,
            kinect: rig.kinect,
            bone_joint: (0..nb)
                .map(|b| {
                    rig.kinect
                        .iter()
                        .position(|k| *k == Some(b))
                        .map(|j| j as u8)
                })
                .collect(),
            length: vec![1.0; nb],
            thickness: vec![1.0; nb],
            scale: vec![Mat3A::IDENTITY; nb],
            rotations: vec![Quat::IDENTITY; nb],
            world_heads: rig.bones.iter().map(|b| b.head.into()).collect(),
            mats: vec![Affine3A::IDENTITY; nb],
            positions: avatar.mesh.positions.clone(),
            normals: avatar.mesh.vertex_normals(),
            scratch: vec![Vec3A::ZERO; avatar.mesh.positions.len()],
            rejected_inputs: 0,
        };
        s.pose_bones(Vec3::from(s.heads[0]), None);
        Ok(s)
    }

    pub fn bone_count(&self) -> usize {
        self.heads.len()
    }

    pub fn vertex_count(&self) -> usize {
        self.rest.len()
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The bone driven by a Kinect joint.
    pub fn bone_of(&self, j: Joint) -> Option<usize> {
        self.kinect[j.index()]
    }

    /// Sets one bone's length and thickness scales (clamped; warnings returned and printed
    /// to stderr). Takes effect at the next pose.
    pub fn set_bone_scale(
        &mut self,
        bone: usize,
        length: f32,
        thickness: f32,
    ) -> Vec<ScaleWarning> {
        let mut warnings = Vec::new();
        let mut clamp = |what: &'static str, asked: f32, lo: f32, hi: f32| {
            let used = if asked.is_finite() {
                asked.clamp(lo, hi)
            } else {
                1.0
            };
            if used != asked {
                let w = ScaleWarning {
                    bone: self.names[bone].clone(),
                    what,
                    asked,
                    used,
                };
                eprintln!("warning: {w}");
                warnings.push(w);
            }
            used
        };
        let c = clamp("length", length, SCALE_RANGE.0, SCALE_RANGE.1);
        let t = clamp("thickness", thickness, MIN_THICKNESS, SCALE_RANGE.1);
        self.length[bone] = c;
        self.thickness[bone] = t;
        let a = self.axes[bone];
        // C = t I + (c − t) a aᵀ
        let outer = Mat3A::from_cols(a * a.x, a * a.y, a * a.z);
        self.scale[bone] = Mat3A::from_diagonal(Vec3::splat(t)) + outer * (c - t);
        warnings
    }

    /// (length, thickness) scale of a bone.
    pub fn bone_scale(&self, bone: usize) -> (f32, f32) {
        (self.length[bone], self.thickness[bone])
    }

    /// Rest joints after bone scaling (J' of the paper), per bone.
    pub fn scaled_rest_heads(&self) -> Vec<Vec3> {
        let mut out: Vec<Vec3A> = self.heads.clone();
        for b in 0..out.len() {
            if let Some(p) = self.parents[b] {
                out[b] = out[p] + self.scale[p] * (self.heads[b] - self.heads[p]);
            }
        }
        out.into_iter().map(Vec3::from).collect()
    }

    /// Poses from per-bone world rotations (`None`: rest) with the root head at `root`.
    pub fn pose_bones(&mut self, root: Vec3, rotations: Option<&[Quat]>) {
        for b in 0..self.rotations.len() {
            self.rotations[b] = match rotations.and_then(|r| r.get(b)) {
                Some(q) => self.checked(*q, b),
                None => Quat::IDENTITY,
            };
        }
        self.forward(root.into());
    }

    fn checked(&mut self, q: Quat, bone: usize) -> Quat {
        let len = q.length();
        if q.is_finite() && (0.5..2.0).contains(&len) {
            q / len
        } else {
            self.rejected_inputs += 1;
            self.parents[bone].map_or(Quat::IDENTITY, |p| self.rotations[p])
        }
    }

    /// Poses from a Kinect joint pose: mapped bones take their joint's world rotation,
    /// unmapped bones follow their parent, and the root is placed so that the bone of
    /// `SpineBase` sits at `world_positions[SpineBase]`.
    pub fn pose_kinect(&mut self, pose: &JointPose) {
        for b in 0..self.rotations.len() {
            let q = match self.bone_joint[b] {
                Some(j) => pose.world_rotations[j as usize],
                None => self.parents[b].map_or(Quat::IDENTITY, |p| self.rotations[p]),
            };
            self.rotations[b] = self.checked(q, b);
        }
        self.forward(self.heads[0]);
        if let Some(k0) = self.kinect[0] {
            let target = pose.world_positions[0];
            if target.is_finite() {
                let d = Vec3A::from(target) - self.world_heads[k0];
                for b in 0..self.mats.len() {
                    self.world_heads[b] += d;
                    self.mats[b].translation += d;
                }
            } else {
                self.rejected_inputs += 1;
            }
        }
    }

    fn forward(&mut self, root: Vec3A) {
        for b in 0..self.heads.len() {
            let rc = Mat3A::from_quat(self.rotations[b]) * self.scale[b];
            let p = match self.parents[b] {
                None => root,
                Some(pa) => {
                    let rcp = self.mats[pa].matrix3;
                    self.world_heads[pa] + rcp * (self.heads[b] - self.heads[pa])
                }
            };
            self.world_heads[b] = p;
            self.mats[b] = Affine3A {
                matrix3: rc,
                translation: p - rc * self.heads[b],
            };
        }
    }

    /// Posed head position of each bone (after the last pose).
    pub fn world_heads(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.world_heads.iter().map(|&p| Vec3::from(p))
    }

    /// Bone transforms M_b of the last pose (rest → world).
    pub fn bone_transforms(&self) -> &[Affine3A] {
        &self.mats
    }

    /// Skins every vertex with the last pose and recomputes the normals. No allocation.
    pub fn skin(&mut self) {
        let mats = &self.mats;
        // Σ_k w_k (M_k v): transforming then blending costs less than blending matrices,
        // and most vertices have one or two influences (weights are sorted, largest first).
        for ((out, r), (j, w)) in self
            .positions
            .iter_mut()
            .zip(&self.rest)
            .zip(self.joints.iter().zip(&self.weights))
        {
            let mut p = mats[j[0] as usize].transform_point3a(*r) * w[0];
            if w[1] != 0.0 {
                p += mats[j[1] as usize].transform_point3a(*r) * w[1];
                if w[2] != 0.0 {
                    p += mats[j[2] as usize].transform_point3a(*r) * w[2];
                    if w[3] != 0.0 {
                        p += mats[j[3] as usize].transform_point3a(*r) * w[3];
                    }
                }
            }
            *out = Vec3::from(p);
        }
        recompute_normals_a(
            &self.positions,
            &self.triangles,
            &mut self.scratch,
            &mut self.normals,
        );
    }

    /// Skins only the vertices `ids` with the last pose into `out` (e.g. the collision
    /// body's vertices when the full body is skinned elsewhere, on the GPU).
    pub fn skin_vertices(&self, ids: &[u32], out: &mut [Vec3]) {
        for (o, &v) in out.iter_mut().zip(ids) {
            let (r, j, w) = (
                self.rest[v as usize],
                self.joints[v as usize],
                self.weights[v as usize],
            );
            let mut p = Vec3A::ZERO;
            for k in 0..4 {
                if w[k] == 0.0 {
                    break;
                }
                p += self.mats[j[k] as usize].transform_point3a(r) * w[k];
            }
            *o = Vec3::from(p);
        }
    }

    /// Poses from a Kinect joint pose and skins.
    pub fn skin_kinect(&mut self, pose: &JointPose) {
        self.pose_kinect(pose);
        self.skin();
    }
}

/// Area-weighted unit normals into `out` (same length as `positions`).
pub fn recompute_normals(positions: &[Vec3], triangles: &[[u32; 3]], out: &mut [Vec3]) {
    out.iter_mut().for_each(|n| *n = Vec3::ZERO);
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            out[i as usize] += n;
        }
    }
    out.iter_mut().for_each(|n| *n = n.normalize_or_zero());
}

/// [`recompute_normals`] with a SIMD accumulation buffer (no allocation).
fn recompute_normals_a(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    acc: &mut [Vec3A],
    out: &mut [Vec3],
) {
    acc.iter_mut().for_each(|n| *n = Vec3A::ZERO);
    for t in triangles {
        let [a, b, c] = t.map(|i| Vec3A::from(positions[i as usize]));
        let n = (b - a).cross(c - a);
        for &i in t {
            acc[i as usize] += n;
        }
    }
    for (o, n) in out.iter_mut().zip(acc.iter()) {
        *o = Vec3::from(n.normalize_or_zero());
    }
}

/// Rejects a pose that cannot be used at all (for callers who prefer an error to holding).
pub fn validate_pose(pose: &JointPose) -> Result<()> {
    for j in 0..JOINT_COUNT {
        if !pose.world_positions[j].is_finite() || !pose.world_rotations[j].is_finite() {
            return Err(AvatarError::Parameter {
                field: "pose",
                why: format!("joint {} is not finite", crate::skeleton::JOINT_NAMES[j]),
            });
        }
    }
    Ok(())
}
