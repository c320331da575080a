//! Where bodies and poses come from: the parametric body (preset or measurements), the
//! MakeHuman body, a skinned glTF; the rest pose, a T-pose, a BVH pose or a recording frame.

use super::align::KinectPose;
use super::{FitError, Result};
use crate::avatar::{self, Avatar};
use crate::measurements::{Measurements, Preset, RestPose};
use crate::pose::PoseFrame;
use crate::skeleton::retarget::{RestSkeleton, RetargetOptions, Retargeter};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Quat, Vec3};
use std::path::PathBuf;

/// A body to fit on or from.
#[derive(Clone, Debug, PartialEq)]
pub enum BodySpec {
    /// The parametric body of a preset or of measurements (A rest pose).
    Parametric(Measurements),
    /// The MakeHuman base mesh with its `cmu_mb` rig, from a folder.
    MakeHuman(PathBuf),
    /// A skinned glTF (`.glb` / `.gltf`).
    Gltf(PathBuf),
}

impl BodySpec {
    /// `slim|standard|strong|child`, `measurements:height=1.7,chest=0.92,...` (fields not
    /// named keep the standard body's), `makehuman[:DIR]`, or a `.glb`/`.gltf` path.
    pub fn parse(s: &str) -> Result<BodySpec> {
        let bad = |what: String| FitError::Input {
            field: "body",
            what,
        };
        if let Ok(p) = <Preset as clap::ValueEnum>::from_str(s, true) {
            return Ok(BodySpec::Parametric(Measurements::preset(p)));
        }
        if let Some(rest) = s.strip_prefix("measurements:") {
            let m = Measurements::parse(rest)?;
            return Ok(BodySpec::Parametric(m));
        }
        if s == "makehuman" {
            return Ok(BodySpec::MakeHuman(avatar::makehuman::default_dir()?));
        }
        if let Some(dir) = s.strip_prefix("makehuman:") {
            return Ok(BodySpec::MakeHuman(dir.into()));
        }
        let lower = s.to_ascii_lowercase();
        if lower.ends_with(".glb") || lower.ends_with(".gltf") {
            return Ok(BodySpec::Gltf(s.into()));
        }
        Err(bad(format!(
            "`{s}` is not slim, standard, strong, child, measurements:..., makehuman[:DIR] or a .glb/.gltf file"
        )))
    }

    /// Builds or loads the avatar (`vertices`: parametric resolution).
    pub fn build(&self, vertices: usize) -> Result<Avatar> {
        Ok(match self {
            BodySpec::Parametric(m) => avatar::body::build_parametric(m, RestPose::A, vertices)?,
            BodySpec::MakeHuman(d) => {
                avatar::makehuman::load(d, avatar::makehuman::MakeHumanRig::CmuMb)?
            }
            BodySpec::Gltf(p) => avatar::io::load(p)?,
        })
    }

    /// A short name for reports.
    pub fn name(&self) -> String {
        match self {
            BodySpec::Parametric(m) => {
                for p in [
                    Preset::Slim,
                    Preset::Standard,
                    Preset::Strong,
                    Preset::Child,
                ] {
                    if Measurements::preset(p) == *m {
                        return format!("{p:?}").to_lowercase();
                    }
                }
                format!(
                    "measurements(height {:.2} m, chest {:.2} m)",
                    m.height, m.chest
                )
            }
            BodySpec::MakeHuman(_) => "makehuman".into(),
            BodySpec::Gltf(p) => p.display().to_string(),
        }
    }
}

/// The pose a body takes.
#[derive(Clone, Debug, PartialEq)]
pub enum PoseSpec {
    /// The body's own rest pose (the parametric body's A pose).
    Rest,
    /// Arms straight out sideways.
    TPose,
    /// One frame of a BVH file (e.g. MakeHuman's `mocap/bvh/makehuman_poses/*.bvh` in the assets folder).
    Bvh { path: PathBuf, frame: usize },
    /// One frame of an MCAP pose recording.
    Recording { path: PathBuf, frame: usize },
}

impl PoseSpec {
    /// `rest`, `tpose`, `FILE.bvh[@FRAME]`, `FILE.mcap[@FRAME]`.
    pub fn parse(s: &str) -> Result<PoseSpec> {
        match s {
            "rest" | "a" | "a-pose" => return Ok(PoseSpec::Rest),
            "tpose" | "t-pose" | "t" => return Ok(PoseSpec::TPose),
            _ => {}
        }
        let (path, frame) = match s.rsplit_once('@') {
            Some((p, f)) => (
                p,
                f.parse().map_err(|_| FitError::Input {
                    field: "pose",
                    what: format!("`{f}` in `{s}` is not a frame number"),
                })?,
            ),
            None => (s, 0),
        };
        let lower = path.to_ascii_lowercase();
        if lower.ends_with(".bvh") {
            Ok(PoseSpec::Bvh {
                path: path.into(),
                frame,
            })
        } else if lower.ends_with(".mcap") {
            Ok(PoseSpec::Recording {
                path: path.into(),
                frame,
            })
        } else {
            Err(FitError::Input {
                field: "pose",
                what: format!("`{s}` is not rest, tpose, FILE.bvh[@FRAME] or FILE.mcap[@FRAME]"),
            })
        }
    }

    /// The pose on a skeleton with rest joints `rest`.
    pub fn resolve(&self, rest: &[Vec3; JOINT_COUNT]) -> Result<KinectPose> {
        self.resolve_with(rest, true)
    }

    /// [`PoseSpec::resolve`], a BVH pose with its joint frames' twist or, `twist` off,
    /// by swing alone.
    pub fn resolve_with(&self, rest: &[Vec3; JOINT_COUNT], twist: bool) -> Result<KinectPose> {
        let frame = |path: &PathBuf, frames: Vec<PoseFrame>, k: usize| {
            let n = frames.len();
            let f = frames.into_iter().nth(k).ok_or_else(|| FitError::Input {
                field: "pose",
                what: format!("{}: frame {k} asked, the file has {n}", path.display()),
            })?;
            // Retargeting an unusable frame yields the rest pose: a fit that looks fine
            // and is not of the pose asked for.
            match f.unusable() {
                Some(why) => Err(FitError::Input {
                    field: "pose",
                    what: format!("{}: frame {k} is not a usable pose: {why}", path.display()),
                }),
                None => Ok(f),
            }
        };
        match self {
            PoseSpec::Rest => Ok(KinectPose::rest(rest)),
            PoseSpec::TPose => Ok(t_pose(rest)),
            PoseSpec::Bvh { path, frame: k } => {
                let imp = crate::import::bvh::import(path, 30.0, None)?;
                let f = frame(path, imp.frames, *k)?;
                // BVH joint frames follow the `pose` convention: no calibration needed.
                Ok(retarget_one(rest, &f, twist))
            }
            PoseSpec::Recording { path, frame: k } => {
                let (frames, _) = crate::recording::read_recording(path)?;
                let f = frame(path, frames, *k)?;
                // One sensor frame cannot calibrate the sensor's bind frames: swing only.
                Ok(retarget_one(rest, &f, false))
            }
        }
    }
}

/// Retargets one frame onto `rest` (root kept at the rest position).
fn retarget_one(rest: &[Vec3; JOINT_COUNT], f: &PoseFrame, twist: bool) -> KinectPose {
    let mut rt = Retargeter::new(
        RestSkeleton::new(*rest),
        RetargetOptions {
            twist,
            calibrate_twist: false,
            translate_root: false,
        },
    );
    let out = rt.retarget(f);
    KinectPose::from_world(&out.world_rotations, rest[Joint::SpineBase.index()])
}

/// The T-pose of a skeleton: each arm (upper arm, forearm, hand) straight out along ±X
/// from the shoulder, everything else at rest.
pub fn t_pose(rest: &[Vec3; JOINT_COUNT]) -> KinectPose {
    let mut world = [Quat::IDENTITY; JOINT_COUNT];
    for (side, chain) in [
        (
            1.0f32,
            [
                Joint::ShoulderLeft,
                Joint::ElbowLeft,
                Joint::WristLeft,
                Joint::HandLeft,
            ],
        ),
        (
            -1.0,
            [
                Joint::ShoulderRight,
                Joint::ElbowRight,
                Joint::WristRight,
                Joint::HandRight,
            ],
        ),
    ] {
        for w in chain.windows(2) {
            let d = (rest[w[1].index()] - rest[w[0].index()]).normalize_or(Vec3::X * side);
            world[w[0].index()] = crate::skeleton::retarget::arc(d, Vec3::X * side);
        }
        // Hand tip and thumb follow the hand.
        let h = world[chain[2].index()];
        world[chain[3].index()] = h;
    }
    for j in Joint::ALL {
        if j.is_leaf() {
            if let Some(p) = j.parent() {
                world[j.index()] = world[p.index()];
            }
        }
    }
    KinectPose::from_world(&world, rest[Joint::SpineBase.index()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_and_pose_names_parse_and_bad_ones_are_named() {
        assert_eq!(
            BodySpec::parse("slim").unwrap(),
            BodySpec::Parametric(Measurements::preset(Preset::Slim))
        );
        let BodySpec::Parametric(m) = BodySpec::parse("measurements:height=1.6,chest=0.9").unwrap()
        else {
            panic!()
        };
        assert_eq!((m.height, m.chest), (1.6, 0.9));
        let e = BodySpec::parse("measurements:height=abc")
            .unwrap_err()
            .to_string();
        assert!(e.contains("abc"), "{e}");
        assert!(BodySpec::parse("giant").is_err());
        assert_eq!(
            PoseSpec::parse("x/fight01.bvh@3").unwrap(),
            PoseSpec::Bvh {
                path: "x/fight01.bvh".into(),
                frame: 3
            }
        );
        assert!(PoseSpec::parse("x.bvh@z").is_err());
    }

    #[test]
    fn the_t_pose_puts_both_arms_level() {
        let rest = Measurements::preset(Preset::Standard).rest_joints(RestPose::A);
        let tp = t_pose(&rest).joint_positions(&rest, &[1.0; JOINT_COUNT]);
        let want = Measurements::preset(Preset::Standard).rest_joints(RestPose::T);
        for j in [Joint::WristLeft, Joint::WristRight, Joint::ElbowLeft] {
            assert!(
                (tp[j.index()].y - tp[Joint::ShoulderLeft.index()].y).abs() < 1e-4,
                "{j:?}"
            );
            assert!(tp[j.index()].distance(want[j.index()]) < 0.02, "{j:?}");
        }
    }
}
