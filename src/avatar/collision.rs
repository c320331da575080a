//! The collision body: what the cloth collides against each frame, built only for the body
//! parts the scene's garment can touch (a T-shirt: torso and arms; no leg colliders).
//!
//! Two representations, both updated from the skinned body in a few microseconds:
//! - per-bone tapered [`Capsule`]s fitted to the rest mesh (radius = mean distance of the
//!   bone's vertices to its axis near each end), moved by the bone transforms;
//! - a decimated [`TriMesh`] (vertex clustering on a grid; each cluster is represented by one
//!   body vertex, so updating is a gather of skinned positions) with per-vertex normals,
//!   or the body's own mesh when asked for at least its vertex count (the fit).

use super::lbs::{recompute_normals, Skinner};
use super::{Avatar, AvatarError, Result};
use crate::geometry::{Capsule, TriMesh};
use crate::skeleton::BodyPart;
use glam::{Vec3, Vec3A};
use std::collections::HashMap;

/// Capsules and a decimated mesh for a set of body parts.
#[derive(Clone, Debug)]
pub struct CollisionBody {
    pub parts: Vec<BodyPart>,
    /// Posed capsules (after the last update).
    pub capsules: Vec<Capsule>,
    /// Bone of each capsule.
    pub capsule_bones: Vec<usize>,
    rest_capsules: Vec<Capsule>,
    /// Posed decimated mesh.
    pub mesh: TriMesh,
    /// Unit vertex normals of `mesh`.
    pub normals: Vec<Vec3>,
    /// Body vertex each collision vertex follows.
    pub source: Vec<u32>,
}

impl CollisionBody {
    /// Builds the collision body of `parts` with about `target_vertices` mesh vertices.
    /// At or above the parts' own vertex count the mesh is the body's own (no clustering):
    /// clustering folds triangles over (at 3000 of a 4000-vertex body, faces 150-173°
    /// from their vertices' normals at the hips), and cloth resting there creeps.
    pub fn build(
        avatar: &Avatar,
        parts: &[BodyPart],
        target_vertices: usize,
    ) -> Result<CollisionBody> {
        if parts.is_empty() {
            return Err(AvatarError::Parameter {
                field: "parts",
                why: "no body part asked for".into(),
            });
        }
        let rig = &avatar.rig;
        let part_of: Vec<BodyPart> = (0..rig.bones.len()).map(|b| rig.body_part(b)).collect();
        let dominant = avatar.weights.dominant();
        let pos = &avatar.mesh.positions;
        let keep: Vec<bool> = dominant
            .iter()
            .map(|&b| parts.contains(&part_of[b as usize]))
            .collect();

        // Capsules per bone of the chosen parts.
        let mut rest_capsules = Vec::new();
        let mut capsule_bones = Vec::new();
        for (b, bone) in rig.bones.iter().enumerate() {
            if !parts.contains(&part_of[b]) {
                continue;
            }
            let (a, e) = (bone.head, bone.tail);
            let ab = e - a;
            if ab.length() < 0.01 {
                continue;
            }
            let (mut s, mut n) = ([0f32; 3], [0u32; 3]);
            for (v, p) in pos.iter().enumerate() {
                if dominant[v] as usize != b {
                    continue;
                }
                let t = (*p - a).dot(ab) / ab.length_squared();
                if !(-0.1..=1.1).contains(&t) {
                    continue;
                }
                let d = (*p - (a + ab * t.clamp(0.0, 1.0))).length();
                let k = if t < 0.33 {
                    0
                } else if t < 0.67 {
                    1
                } else {
                    2
                };
                s[k] += d;
                n[k] += 1;
            }
            let total = n.iter().sum::<u32>();
            if total < 4 {
                continue;
            }
            let mean = s.iter().sum::<f32>() / total as f32;
            let r = |k: usize| if n[k] > 0 { s[k] / n[k] as f32 } else { mean };
            rest_capsules.push(Capsule {
                a,
                b: e,
                ra: r(0),
                rb: r(2),
            });
            capsule_bones.push(b);
        }

        // Vertex clustering of the chosen parts' surface.
        let n_keep = keep.iter().filter(|&&k| k).count();
        if n_keep == 0 {
            return Err(AvatarError::Parameter {
                field: "parts",
                why: format!("no vertex of the body belongs to {parts:?}"),
            });
        }
        let (vc, source) = if target_vertices >= n_keep {
            // The body's own mesh: every kept vertex is its own cluster.
            let mut vc = vec![u32::MAX; pos.len()];
            let mut source = Vec::with_capacity(n_keep);
            for v in (0..pos.len()).filter(|&v| keep[v]) {
                vc[v] = source.len() as u32;
                source.push(v as u32);
            }
            (vc, source)
        } else {
            cluster(&avatar.mesh, &keep, target_vertices)
        };
        let mut seen = std::collections::HashSet::new();
        let mut triangles = Vec::new();
        for t in &avatar.mesh.triangles {
            if !t.iter().all(|&v| keep[v as usize]) {
                continue;
            }
            let c = t.map(|v| vc[v as usize]);
            if c[0] == c[1] || c[1] == c[2] || c[0] == c[2] {
                continue;
            }
            let mut key = c;
            key.sort();
            if seen.insert(key) {
                triangles.push(c);
            }
        }
        let mesh = TriMesh {
            positions: source.iter().map(|&v| pos[v as usize]).collect(),
            triangles,
        };
        let normals = mesh.vertex_normals();
        Ok(CollisionBody {
            parts: parts.to_vec(),
            capsules: rest_capsules.clone(),
            capsule_bones,
            rest_capsules,
            mesh,
            normals,
            source,
        })
    }

    /// Follows the skinner's last pose and skinned positions. No allocation.
    pub fn update(&mut self, skinner: &Skinner) {
        self.update_from(&skinner.positions, skinner);
    }

    /// Follows the skinner's last pose (`Skinner::pose_kinect`) without needing the whole
    /// body skinned: only the collision vertices are skinned. No allocation.
    pub fn update_from_pose(&mut self, skinner: &Skinner) {
        skinner.skin_vertices(&self.source, &mut self.mesh.positions);
        recompute_normals(
            &self.mesh.positions,
            &self.mesh.triangles,
            &mut self.normals,
        );
        self.update_capsules(skinner);
    }

    /// Like [`CollisionBody::update`] but with skinned positions from elsewhere (e.g. a GPU).
    pub fn update_from(&mut self, skinned_positions: &[Vec3], skinner: &Skinner) {
        for (dst, &v) in self.mesh.positions.iter_mut().zip(&self.source) {
            *dst = skinned_positions[v as usize];
        }
        recompute_normals(
            &self.mesh.positions,
            &self.mesh.triangles,
            &mut self.normals,
        );
        self.update_capsules(skinner);
    }

    /// Moves the capsules with the skinner's last pose (bone transforms and thickness).
    pub fn update_capsules(&mut self, skinner: &Skinner) {
        let mats = skinner.bone_transforms();
        for ((dst, rest), &b) in self
            .capsules
            .iter_mut()
            .zip(&self.rest_capsules)
            .zip(&self.capsule_bones)
        {
            let m = &mats[b];
            let (_, t) = skinner.bone_scale(b);
            *dst = Capsule {
                a: Vec3::from(m.transform_point3a(Vec3A::from(rest.a))),
                b: Vec3::from(m.transform_point3a(Vec3A::from(rest.b))),
                ra: rest.ra * t,
                rb: rest.rb * t,
            };
        }
    }
}

/// The parts a garment kind touches (T-shirt: torso and arms; trousers: torso and legs).
pub fn parts_for_upper_body() -> Vec<BodyPart> {
    vec![BodyPart::Torso, BodyPart::LeftArm, BodyPart::RightArm]
}

/// Vertex clustering of the kept vertices on a grid whose cells hold about one of
/// `target_vertices` each: per body vertex its cluster (MAX: not kept), and per cluster
/// the member nearest the cluster's mean.
fn cluster(mesh: &TriMesh, keep: &[bool], target_vertices: usize) -> (Vec<u32>, Vec<u32>) {
    let pos = &mesh.positions;
    let area: f32 = mesh
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&v| keep[v as usize]))
        .map(|t| {
            let [a, b, c] = t.map(|v| pos[v as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    let cell = (area / target_vertices.max(16) as f32).sqrt().max(1e-3);
    let mut cluster_of: HashMap<(i32, i32, i32), u32> = HashMap::new();
    let mut members: Vec<Vec<u32>> = Vec::new();
    let mut vc = vec![u32::MAX; pos.len()];
    for (v, p) in pos.iter().enumerate() {
        if !keep[v] {
            continue;
        }
        let key = (
            (p.x / cell).floor() as i32,
            (p.y / cell).floor() as i32,
            (p.z / cell).floor() as i32,
        );
        let c = *cluster_of.entry(key).or_insert_with(|| {
            members.push(Vec::new());
            (members.len() - 1) as u32
        });
        members[c as usize].push(v as u32);
        vc[v] = c;
    }
    let source: Vec<u32> = members
        .iter()
        .map(|m| {
            let mean = m.iter().map(|&v| pos[v as usize]).sum::<Vec3>() / m.len() as f32;
            *m.iter()
                .min_by(|&&a, &&b| {
                    pos[a as usize]
                        .distance(mean)
                        .total_cmp(&pos[b as usize].distance(mean))
                })
                .expect("clusters are not empty")
        })
        .collect();
    (vc, source)
}
