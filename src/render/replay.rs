//! `tryon render --replay FILE.mcap`: the steps a sim recorded
//! ([`crate::recording::sim_output`]) as frames, the avatar skinned from the recorded
//! joint transforms.

use super::sink::AvatarSkinner;
use super::{FrameSource, GarmentData, GarmentShading, MeshData, RenderFrame, Result};
use crate::payload::AvatarDescriptor;
use crate::recording::sim_output::{read_avatar, read_steps, RecordedStep};
use std::path::{Path, PathBuf};

/// `tryon render --replay FILE.mcap`: the recorded steps as frames, the avatar skinned
/// from the recorded joint transforms.
pub struct ReplayFrames {
    steps: Vec<RecordedStep>,
    next: usize,
    skinners: AvatarSkinner,
    pub avatar: AvatarDescriptor,
    pub path: PathBuf,
}

impl ReplayFrames {
    /// The file's steps; the avatar is the file's own (its `tryon.avatar` metadata), else
    /// `fallback`'s (a file written before the metadata was), else the standard body.
    pub fn open(path: &Path, fallback: Option<&AvatarDescriptor>) -> Result<Self> {
        let steps = read_steps(path)?;
        let avatar = match read_avatar(path)? {
            Some(a) => a,
            None => {
                let a = fallback.copied().unwrap_or_default();
                eprintln!(
                    "render: {} names no avatar; drawing the body of {:?}",
                    path.display(),
                    a.measurements()
                );
                a
            }
        };
        let mut skinners = AvatarSkinner::default();
        skinners.for_avatar(&avatar)?;
        Ok(Self {
            steps,
            next: 0,
            skinners,
            avatar,
            path: path.to_path_buf(),
        })
    }

    pub fn len(&self) -> usize {
        self.steps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }
}

impl FrameSource for ReplayFrames {
    fn next_frame(&mut self) -> Result<Option<RenderFrame>> {
        let Some(s) = self.steps.get(self.next) else {
            return Ok(None);
        };
        let k = self.next;
        self.next += 1;
        let body = match s.joints {
            None => None,
            Some((p, q)) => {
                let skinner = self.skinners.for_avatar(&self.avatar)?;
                skinner.skin_kinect(&crate::avatar::lbs::JointPose {
                    world_positions: p,
                    world_rotations: q,
                });
                Some(MeshData {
                    positions: skinner.positions.clone(),
                    normals: skinner.normals.clone(),
                    triangles: skinner.triangles().to_vec(),
                })
            }
        };
        let shading = if s.eta.len() == s.triangles.len() {
            GarmentShading::Strain {
                eta: s.eta.clone(),
                limit: s.limit,
            }
        } else {
            GarmentShading::Fabric([0.55, 0.6, 0.7])
        };
        Ok(Some(RenderFrame {
            body,
            garment: Some(GarmentData {
                positions: s.positions.clone(),
                triangles: s.triangles.clone(),
                shading,
            }),
            skeleton: s.joints.map(|(p, _)| p),
            overlay: format!(
                "Replay {}  frame {k}  t {:.2} s",
                self.path
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                s.time_ns as f64 * 1e-9
            ),
            acknowledgment: None,
            captured_unix_ns: None,
        }))
    }

    fn rewind(&mut self) {
        self.next = 0;
    }
}
