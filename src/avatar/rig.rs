//! Rigs (bones with rest heads and a hierarchy), skin weights, automatic weights, and the
//! one documented mapping from the 25 Kinect joints onto each supported rig.
//!
//! Convention shared with `lbs`: a bone is posed in the joint-frame convention: a point `p`
//! rigidly attached to bone `b` in the rest pose goes to `P_b + R_b (p - head_b)`.
//! A Kinect joint drives the bone whose head sits at that joint (Kinect `ShoulderLeft`
//! rotates the upper arm = cmu_mb `LeftArm` = game_engine `upperarm_l`). Bones with no
//! Kinect joint (clavicles, fingers, toes, extra spine bones) follow their parent rigidly.

use crate::skeleton::{BodyPart, Joint, JOINT_COUNT};
use glam::Vec3;

/// One bone of a rig.
#[derive(Clone, Debug, PartialEq)]
pub struct Bone {
    pub name: String,
    /// Index of the parent bone; parents come before children in `Rig::bones`.
    pub parent: Option<usize>,
    /// Rest position of the bone's head (its joint), metres.
    pub head: Vec3,
    /// Rest position of the tail: defines the bone axis for length / thickness scaling.
    pub tail: Vec3,
}

/// A rig: bones sorted parents-first, plus which bone each Kinect joint drives.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub bones: Vec<Bone>,
    /// `kinect[j]` = the bone driven by Kinect joint `j` (`None`: not in this rig).
    pub kinect: [Option<usize>; JOINT_COUNT],
}

/// Kinect joint → parametric body bone: the parametric body's bones *are* the Kinect joints,
/// bone `i` = `Joint::ALL[i]`, named after the SDK.
pub const KINECT_TO_PARAMETRIC: [Option<&str>; JOINT_COUNT] = {
    let mut t = [None; JOINT_COUNT];
    let mut i = 0;
    while i < JOINT_COUNT {
        t[i] = Some(crate::skeleton::JOINT_NAMES[i]);
        i += 1;
    }
    t
};

/// Kinect joint (index order) → MakeHuman / MPFB2 `cmu_mb` bone. Leaves (whose Kinect
/// orientation is undefined) are `None`: their bones follow the parent.
pub const KINECT_TO_CMU_MB: [Option<&str>; JOINT_COUNT] = [
    Some("Hips"),            // SpineBase
    Some("Spine"),           // SpineMid
    Some("Neck"),            // Neck
    Some("Head"),            // Head
    Some("LeftArm"),         // ShoulderLeft
    Some("LeftForeArm"),     // ElbowLeft
    Some("LeftHand"),        // WristLeft
    Some("LeftFingerBase"),  // HandLeft
    Some("RightArm"),        // ShoulderRight
    Some("RightForeArm"),    // ElbowRight
    Some("RightHand"),       // WristRight
    Some("RightFingerBase"), // HandRight
    Some("LeftUpLeg"),       // HipLeft
    Some("LeftLeg"),         // KneeLeft
    Some("LeftFoot"),        // AnkleLeft
    None,                    // FootLeft (leaf; LeftToeBase follows LeftFoot)
    Some("RightUpLeg"),      // HipRight
    Some("RightLeg"),        // KneeRight
    Some("RightFoot"),       // AnkleRight
    None,                    // FootRight
    Some("Spine1"),          // SpineShoulder
    None,                    // HandTipLeft
    None,                    // ThumbLeft
    None,                    // HandTipRight
    None,                    // ThumbRight
];

/// Kinect joint (index order) → MakeHuman / MPFB2 `game_engine` bone (Unreal naming).
pub const KINECT_TO_GAME_ENGINE: [Option<&str>; JOINT_COUNT] = [
    Some("pelvis"),      // SpineBase
    Some("spine_02"),    // SpineMid
    Some("neck_01"),     // Neck
    Some("head"),        // Head
    Some("upperarm_l"),  // ShoulderLeft
    Some("lowerarm_l"),  // ElbowLeft
    Some("hand_l"),      // WristLeft
    Some("middle_01_l"), // HandLeft
    Some("upperarm_r"),  // ShoulderRight
    Some("lowerarm_r"),  // ElbowRight
    Some("hand_r"),      // WristRight
    Some("middle_01_r"), // HandRight
    Some("thigh_l"),     // HipLeft
    Some("calf_l"),      // KneeLeft
    Some("foot_l"),      // AnkleLeft
    None,                // FootLeft
    Some("thigh_r"),     // HipRight
    Some("calf_r"),      // KneeRight
    Some("foot_r"),      // AnkleRight
    None,                // FootRight
    Some("spine_03"),    // SpineShoulder
    None,                // HandTipLeft
    None,                // ThumbLeft
    None,                // HandTipRight
    None,                // ThumbRight
];

impl Rig {
    /// Builds a rig from bones in any order (parents are given by name) and a mapping table.
    /// Bones are re-sorted parents-first. Errors on unknown parents or cycles.
    pub fn new(
        bones: Vec<(String, Option<String>, Vec3, Vec3)>,
        table: &[Option<&str>; JOINT_COUNT],
    ) -> Result<Rig, String> {
        let index = |name: &str| bones.iter().position(|b| b.0 == name);
        let mut placed = vec![usize::MAX; bones.len()];
        let mut out: Vec<Bone> = Vec::with_capacity(bones.len());
        while out.len() < bones.len() {
            let before = out.len();
            for (i, (name, parent, head, tail)) in bones.iter().enumerate() {
                if placed[i] != usize::MAX {
                    continue;
                }
                let p = match parent {
                    None => None,
                    Some(pn) => {
                        let pi =
                            index(pn).ok_or(format!("bone `{name}`: unknown parent `{pn}`"))?;
                        if placed[pi] == usize::MAX {
                            continue;
                        }
                        Some(placed[pi])
                    }
                };
                placed[i] = out.len();
                out.push(Bone {
                    name: name.clone(),
                    parent: p,
                    head: *head,
                    tail: *tail,
                });
            }
            if out.len() == before {
                return Err("the bone hierarchy has a cycle".into());
            }
        }
        let mut kinect = [None; JOINT_COUNT];
        for (j, name) in table.iter().enumerate() {
            if let Some(n) = name {
                kinect[j] = out.iter().position(|b| b.name == *n);
            }
        }
        Ok(Rig { bones: out, kinect })
    }

    /// The parametric body's rig: one bone per Kinect joint, at `rest` (bone order = parents
    /// first; use [`Rig::kinect`] to find a joint's bone).
    pub fn from_kinect_rest(rest: &[Vec3; JOINT_COUNT]) -> Rig {
        let bones = Joint::ALL
            .iter()
            .map(|&j| {
                let head = rest[j.index()];
                let tail = match j.children().next() {
                    Some(c) => rest[c.index()],
                    // Leaves: continue the parent's direction a little.
                    None => {
                        let p = rest[j.parent().unwrap().index()];
                        head + (head - p).normalize_or(Vec3::Y) * 0.05
                    }
                };
                (
                    j.name().to_string(),
                    j.parent().map(|p| p.name().to_string()),
                    head,
                    tail,
                )
            })
            .collect();
        Rig::new(bones, &KINECT_TO_PARAMETRIC).expect("the Kinect hierarchy is a tree")
    }

    /// Index of a bone by name.
    pub fn bone(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }

    /// The Kinect joint a bone is driven by, if any.
    pub fn joint_of(&self, bone: usize) -> Option<Joint> {
        self.kinect
            .iter()
            .position(|b| *b == Some(bone))
            .and_then(Joint::from_index)
    }

    /// Body part of a bone: that of the nearest ancestor (or itself) driven by a Kinect joint.
    pub fn body_part(&self, bone: usize) -> BodyPart {
        let mut b = Some(bone);
        while let Some(i) = b {
            if let Some(j) = self.joint_of(i) {
                return j.body_part();
            }
            b = self.bones[i].parent;
        }
        BodyPart::Torso
    }

    /// Rest positions of the Kinect joints on this rig (the skeleton a pose stream is
    /// retargeted onto): the mapped bone's head, or for unmapped leaves the tail of the
    /// parent joint's bone.
    pub fn kinect_rest_joints(&self) -> [Vec3; JOINT_COUNT] {
        let mut out = [Vec3::ZERO; JOINT_COUNT];
        for j in crate::skeleton::joints::topological_order() {
            out[j.index()] = match self.kinect[j.index()] {
                Some(b) => self.bones[b].head,
                None => match j.parent().and_then(|p| self.kinect[p.index()]) {
                    Some(pb) => self.bones[pb].tail,
                    None => j.parent().map(|p| out[p.index()]).unwrap_or(Vec3::ZERO),
                },
            };
        }
        out
    }
}

/// Per-vertex skin weights: at most 4 influences, non-negative, summing to 1, sorted
/// largest first (unused slots are zero and last: the skinner stops at the first zero).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkinWeights {
    /// Bone indices; unused slots have weight 0 (and bone 0).
    pub joints: Vec<[u16; 4]>,
    pub weights: Vec<[f32; 4]>,
}

impl SkinWeights {
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// Keeps the 4 largest of (bone, weight) pairs and renormalises them; a vertex with no
    /// positive weight gets `fallback` with weight 1.
    pub fn push_top4(&mut self, influences: &mut [(u16, f32)], fallback: u16) {
        influences.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut j = [0u16; 4];
        let mut w = [0f32; 4];
        for (k, &(b, x)) in influences.iter().take(4).enumerate() {
            if x.is_finite() && x > 0.0 {
                j[k] = b;
                w[k] = x;
            }
        }
        let s: f32 = w.iter().sum();
        if s > 0.0 {
            w.iter_mut().for_each(|x| *x /= s);
        } else {
            j = [fallback, 0, 0, 0];
            w = [1.0, 0.0, 0.0, 0.0];
        }
        self.joints.push(j);
        self.weights.push(w);
    }

    /// The bone with the largest weight of each vertex.
    pub fn dominant(&self) -> Vec<u16> {
        self.joints
            .iter()
            .zip(&self.weights)
            .map(|(j, w)| {
                let k = (0..4).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap_or(0);
                j[k]
            })
            .collect()
    }
}

/// Automatic weights: start from a hard assignment (`label[v]` = bone) and diffuse it over the
/// mesh surface (`iterations` Jacobi steps of the umbrella Laplacian), which blends across
/// joints smoothly without ever leaking across a gap (the legs only meet at the crotch),
/// then keep the 4 largest per vertex and renormalise.
pub fn diffuse_weights(
    n_bones: usize,
    triangles: &[[u32; 3]],
    label: &[u16],
    iterations: usize,
) -> SkinWeights {
    let n = label.len();
    // Vertex adjacency as CSR (built once; dense indices).
    let mut deg = vec![0u32; n + 1];
    for t in triangles {
        for k in 0..3 {
            deg[t[k] as usize] += 2;
        }
    }
    let mut start = vec![0usize; n + 1];
    for i in 0..n {
        start[i + 1] = start[i] + deg[i] as usize;
    }
    let mut fill = start.clone();
    let mut adj = vec![0u32; start[n]];
    for t in triangles {
        for k in 0..3 {
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            adj[fill[a as usize]] = b;
            adj[fill[a as usize] + 1] = c;
            fill[a as usize] += 2;
        }
    }
    let mut w = vec![0f32; n * n_bones];
    for (v, &l) in label.iter().enumerate() {
        w[v * n_bones + l as usize] = 1.0;
    }
    let mut next = w.clone();
    for _ in 0..iterations {
        for v in 0..n {
            let nb = &adj[start[v]..start[v + 1]];
            let dst = &mut next[v * n_bones..(v + 1) * n_bones];
            if nb.is_empty() {
                dst.copy_from_slice(&w[v * n_bones..(v + 1) * n_bones]);
                continue;
            }
            let k = 0.5 / nb.len() as f32;
            for (b, d) in dst.iter_mut().enumerate() {
                let mut s = 0.0;
                for &u in nb {
                    s += w[u as usize * n_bones + b];
                }
                *d = 0.5 * w[v * n_bones + b] + k * s;
            }
        }
        std::mem::swap(&mut w, &mut next);
    }
    let mut out = SkinWeights::default();
    let mut inf: Vec<(u16, f32)> = Vec::with_capacity(n_bones);
    for v in 0..n {
        inf.clear();
        inf.extend(
            (0..n_bones)
                .map(|b| (b as u16, w[v * n_bones + b]))
                .filter(|x| x.1 > 1e-4),
        );
        out.push_top4(&mut inf, label[v]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurements::{Measurements, Preset, RestPose};

    #[test]
    fn the_kinect_rig_sorts_parents_first_and_maps_every_joint_to_its_own_bone() {
        let rest = Measurements::preset(Preset::Standard).rest_joints(RestPose::A);
        let rig = Rig::from_kinect_rest(&rest);
        for (i, b) in rig.bones.iter().enumerate() {
            if let Some(p) = b.parent {
                assert!(p < i);
            }
        }
        for j in Joint::ALL {
            let b = rig.kinect[j.index()].unwrap();
            assert_eq!(rig.bones[b].name, j.name());
            assert_eq!(rig.bones[b].head, rest[j.index()]);
        }
        assert_eq!(rig.kinect_rest_joints(), rest);
    }

    #[test]
    fn top4_keeps_the_largest_and_renormalises() {
        let mut w = SkinWeights::default();
        w.push_top4(&mut [(0, 0.1), (1, 0.4), (2, 0.2), (3, 0.2), (4, 0.1)], 9);
        let s: f32 = w.weights[0].iter().sum();
        assert!((s - 1.0).abs() < 1e-6);
        assert_eq!(w.joints[0][0], 1);
        w.push_top4(&mut [], 9);
        assert_eq!((w.joints[1][0], w.weights[1][0]), (9, 1.0));
    }
}
