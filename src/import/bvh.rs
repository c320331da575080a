//! BVH: hierarchy + motion, forward kinematics to world positions and rotations, mapped
//! onto the 25 Kinect joints by name ([`JOINT_MAP`]), resampled to a chosen rate.
//!
//! Conventions: BVH rotations are in degrees, applied in the order the CHANNELS line
//! lists them (R = R_first · R_second · R_third, intrinsic), Y up, the character facing +Z
//! with its left at +X (CMU, MakeHuman). Units are guessed from the rest skeleton's height
//! (see [`guess_unit`]) unless given. The body is placed in Kinect camera space like the
//! synthetic motions: turned 180° about Y to face the camera, the first frame's lowest
//! foot on y = −1 m, and the whole motion in view ([`Placement`]). Joints are found by
//! name in one of the namings exporters use ([`NAMINGS`]: CMU/3ds Max, MotionBuilder/ASF,
//! Mixamo, Blender/Rigify, MakeHuman). Orientations follow the
//! `pose` convention (bone ending at the joint, +Y along it): `G(parent) · B` with G the BVH
//! joint's world rotation relative to its rest pose and B the bind frame of the rest bone.

use super::{parse_finite, read_text, ImportError, Imported, Result};
use crate::pose::{JointSample, PoseFrame, TrackingState};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Quat, Vec3};
use std::path::Path;

use super::bvh_naming::bare;
pub use super::bvh_naming::{Naming, NAMINGS};

/// Where an imported motion is put in Kinect camera space.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Placement {
    /// The whole motion in front of the sensor: its path centred on x = 0 and z = 2.5 m,
    /// pushed back until every joint of every frame is at least 1 m away.
    #[default]
    InView,
    /// The first frame's root at x = 0, z = 2.5 m, the rest following it (a walk may
    /// leave the view, even pass behind the sensor).
    FirstFrame,
}

/// How to import a BVH file.
#[derive(Clone, Copy, Debug)]
pub struct BvhOptions {
    /// Output rate, Hz.
    pub rate_hz: f32,
    /// Metres per file unit (None: guessed).
    pub unit: Option<f32>,
    pub placement: Placement,
}

/// An imported BVH file and the joint naming that matched ([`NAMINGS`]).
pub struct BvhImport {
    pub imported: Imported,
    pub naming: &'static str,
}

#[derive(Clone, Copy, Debug)]
enum Channel {
    Pos(usize),
    Rot(Vec3),
}

#[derive(Clone, Debug)]
struct BvhJoint {
    name: String,
    parent: Option<usize>,
    offset: Vec3,
    channels: Vec<Channel>,
    /// Offset of the end site, if the joint has one.
    end: Option<Vec3>,
}

/// Parsed BVH file.
#[derive(Clone, Debug)]
pub struct Bvh {
    joints: Vec<BvhJoint>,
    frame_time: f32,
    /// Per frame, all channel values in file order.
    motion: Vec<Vec<f32>>,
    /// The file line of each motion row (for errors found after parsing).
    motion_lines: Vec<usize>,
    /// What was accepted with a remark (a `Frames:` count that disagrees).
    warnings: Vec<String>,
}

/// Shortest and longest `Frame Time:` accepted (s): 10 kHz down to 1 Hz. Outside them the
/// file is taken as broken: 10000 s per frame resampled to 30 Hz would ask for gigabytes.
pub const FRAME_TIME_RANGE: (f32, f32) = (1e-4, 1.0);

/// Metres per file unit, guessed from the rest leg length `leg` (hip → knee → ankle, file
/// units): the candidate unit (m, dm, CMU's 1/0.45 inch, inch, cm, mm) that makes the leg
/// closest to 0.8 m (on a log scale).
pub fn guess_unit(leg: f32) -> f32 {
    const UNITS: [f32; 6] = [1.0, 0.1, 0.0254 / 0.45, 0.0254, 0.01, 0.001];
    UNITS
        .into_iter()
        .min_by(|a, b| {
            let e = |u: f32| (leg * u / 0.8).ln().abs();
            e(*a).total_cmp(&e(*b))
        })
        .unwrap_or(1.0)
}

/// Rotation taking the file's axes to the avatar convention (Y up, facing +Z, left at +X),
/// from the rest skeleton: up = root → head, left = right hip → left hip.
fn axis_fix(rest: &[Vec3]) -> Quat {
    let up = (rest[Joint::Head.index()] - rest[Joint::SpineBase.index()]).normalize_or_zero();
    let left0 = rest[Joint::HipLeft.index()] - rest[Joint::HipRight.index()];
    let left = (left0 - up * left0.dot(up)).normalize_or_zero();
    if up == Vec3::ZERO || left == Vec3::ZERO {
        return Quat::IDENTITY;
    }
    let fwd = left.cross(up);
    // Columns: where the file's left/up/forward are; we want them at X/Y/Z.
    let m = glam::Mat3::from_cols(left, up, fwd);
    Quat::from_mat3(&m.transpose()).normalize()
}

fn parse(path: &Path, text: &str) -> Result<Bvh> {
    let err = |line: usize, what: String| ImportError::Parse {
        path: path.to_owned(),
        line,
        what,
    };
    let mut joints: Vec<BvhJoint> = Vec::new();
    let mut stack: Vec<Option<usize>> = Vec::new(); // None = end site block
    let mut pending_end = false;
    let mut lines = text.lines().enumerate();
    let mut n_channels = 0usize;
    // `Joint.Xrotation` per channel, to name a bad motion value.
    let mut labels: Vec<String> = Vec::new();
    let mut motion_line = None;
    for (ln, raw) in lines.by_ref() {
        let l = ln + 1;
        let toks: Vec<&str> = raw.split_whitespace().collect();
        let Some(&head) = toks.first() else { continue };
        match head {
            "HIERARCHY" => {}
            "ROOT" | "JOINT" => {
                let name = toks
                    .get(1)
                    .ok_or_else(|| err(l, "joint without a name".into()))?;
                let parent = stack.last().copied().flatten();
                if head == "JOINT" && parent.is_none() {
                    return Err(err(l, format!("JOINT {name} outside a ROOT")));
                }
                if head == "ROOT" && !stack.is_empty() {
                    return Err(err(
                        l,
                        format!("ROOT {name} inside another joint's block (a `}}` missing above?)"),
                    ));
                }
                joints.push(BvhJoint {
                    name: name.to_string(),
                    parent,
                    offset: Vec3::ZERO,
                    channels: Vec::new(),
                    end: None,
                });
            }
            "End" => pending_end = true,
            "{" => {
                if pending_end {
                    stack.push(None);
                    pending_end = false;
                } else {
                    stack.push(Some(
                        joints
                            .len()
                            .checked_sub(1)
                            .ok_or_else(|| err(l, "`{` before any joint".into()))?,
                    ));
                }
            }
            "}" => {
                stack.pop().ok_or_else(|| err(l, "unbalanced `}`".into()))?;
            }
            "OFFSET" => {
                if toks.len() != 4 {
                    return Err(err(l, "OFFSET needs 3 numbers".into()));
                }
                let v = Vec3::new(
                    parse_finite(path, l, "OFFSET x", toks[1])?,
                    parse_finite(path, l, "OFFSET y", toks[2])?,
                    parse_finite(path, l, "OFFSET z", toks[3])?,
                );
                match stack.last() {
                    Some(Some(i)) => joints[*i].offset = v,
                    Some(None) => {
                        // End site of the joint owning the enclosing block.
                        let owner = stack.iter().rev().find_map(|s| *s);
                        if let Some(i) = owner {
                            joints[i].end = Some(v);
                        }
                    }
                    None => return Err(err(l, "OFFSET outside a joint".into())),
                }
            }
            "CHANNELS" => {
                let Some(Some(i)) = stack.last().copied() else {
                    return Err(err(l, "CHANNELS outside a joint".into()));
                };
                let n: usize = toks
                    .get(1)
                    .and_then(|t| t.parse().ok())
                    .ok_or_else(|| err(l, "CHANNELS needs a count".into()))?;
                if toks.len() != n + 2 {
                    return Err(err(
                        l,
                        format!("CHANNELS {n} lists {} names", toks.len() - 2),
                    ));
                }
                for t in &toks[2..] {
                    let c = match *t {
                        "Xposition" => Channel::Pos(0),
                        "Yposition" => Channel::Pos(1),
                        "Zposition" => Channel::Pos(2),
                        "Xrotation" => Channel::Rot(Vec3::X),
                        "Yrotation" => Channel::Rot(Vec3::Y),
                        "Zrotation" => Channel::Rot(Vec3::Z),
                        other => return Err(err(l, format!("unknown channel `{other}`"))),
                    };
                    joints[i].channels.push(c);
                    labels.push(format!("{}.{t}", joints[i].name));
                }
                n_channels += n;
            }
            "MOTION" => {
                if let Some(open) = stack.iter().rev().find_map(|s| *s) {
                    return Err(err(
                        l,
                        format!(
                            "MOTION with {} block(s) still open (innermost: {}): the hierarchy's braces do not balance",
                            stack.len(),
                            joints[open].name
                        ),
                    ));
                }
                motion_line = Some(l);
                break;
            }
            other => return Err(err(l, format!("unexpected `{other}` in HIERARCHY"))),
        }
    }
    if joints.is_empty() {
        return Err(err(1, "no HIERARCHY joints".into()));
    }
    let Some(motion_line) = motion_line else {
        return Err(err(text.lines().count(), "no MOTION section".into()));
    };
    let mut frames_decl = None;
    let mut frame_time = None;
    let mut motion = Vec::new();
    let mut motion_lines = Vec::new();
    for (ln, raw) in lines {
        let l = ln + 1;
        let s = raw.trim();
        if s.is_empty() {
            continue;
        }
        if let Some(v) = s.strip_prefix("Frames:") {
            frames_decl = Some(
                v.trim()
                    .parse::<usize>()
                    .map_err(|_| err(l, format!("Frames: `{}` is not a count", v.trim())))?,
            );
            continue;
        }
        if let Some(v) = s.strip_prefix("Frame Time:") {
            let t = parse_finite(path, l, "Frame Time", v)?;
            let (lo, hi) = FRAME_TIME_RANGE;
            if !(lo..=hi).contains(&t) {
                return Err(err(
                    l,
                    format!("Frame Time: {t} s is outside {lo}..={hi} s (10 kHz to 1 Hz)"),
                ));
            }
            frame_time = Some(t);
            continue;
        }
        let vals: Vec<f32> = s
            .split_whitespace()
            .enumerate()
            .map(|(k, t)| {
                let name = labels
                    .get(k)
                    .map_or_else(|| format!("channel {k}"), |n| n.clone());
                parse_finite(path, l, &name, t)
            })
            .collect::<Result<_>>()?;
        if vals.len() != n_channels {
            return Err(err(
                l,
                format!(
                    "{} channel values, the hierarchy declares {n_channels}",
                    vals.len()
                ),
            ));
        }
        motion.push(vals);
        motion_lines.push(l);
    }
    let frame_time =
        frame_time.ok_or_else(|| err(motion_line, "MOTION without a `Frame Time:` line".into()))?;
    if motion.is_empty() {
        return Err(ImportError::Empty {
            path: path.to_owned(),
        });
    }
    let mut warnings = Vec::new();
    if let Some(n) = frames_decl {
        if n != motion.len() {
            warnings.push(format!(
                "{}: header says {n} frames, found {}",
                path.display(),
                motion.len()
            ));
        }
    }
    Ok(Bvh {
        joints,
        frame_time,
        motion,
        motion_lines,
        warnings,
    })
}

impl Bvh {
    /// World positions and rotations of every joint (and end sites), file units.
    fn fk(&self, values: Option<&[f32]>) -> (Vec<Vec3>, Vec<Quat>, Vec<Option<Vec3>>) {
        let n = self.joints.len();
        let mut pos = vec![Vec3::ZERO; n];
        let mut rot = vec![Quat::IDENTITY; n];
        let mut ends = vec![None; n];
        let mut k = 0;
        for (i, j) in self.joints.iter().enumerate() {
            let mut t = j.offset;
            let mut r = Quat::IDENTITY;
            for c in &j.channels {
                let v = values.map(|v| v[k]).unwrap_or(0.0);
                k += 1;
                match c {
                    Channel::Pos(a) => {
                        if values.is_some() {
                            t[*a] = v;
                            if j.parent.is_some() {
                                // Joints with position channels: offset + channel (MakeHuman).
                                t[*a] += j.offset[*a];
                            }
                        }
                    }
                    Channel::Rot(axis) => r *= Quat::from_axis_angle(*axis, v.to_radians()),
                }
            }
            let (pp, pr) = match j.parent {
                Some(p) => (pos[p], rot[p]),
                None => (Vec3::ZERO, Quat::IDENTITY),
            };
            pos[i] = pp + pr * t;
            rot[i] = (pr * r).normalize();
            ends[i] = j.end.map(|e| pos[i] + rot[i] * e);
        }
        (pos, rot, ends)
    }
}

/// Imports a BVH file, resampled to `rate_hz`; `unit` = metres per file unit (None: guess).
pub fn import(path: &Path, rate_hz: f32, unit: Option<f32>) -> Result<Imported> {
    let o = BvhOptions {
        rate_hz,
        unit,
        placement: Placement::default(),
    };
    Ok(import_with(path, &o)?.imported)
}

/// Imports `path` (module docs), trying each of [`NAMINGS`].
pub fn import_with(path: &Path, o: &BvhOptions) -> Result<BvhImport> {
    let (rate_hz, unit) = (o.rate_hz, o.unit);
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 1000.0) {
        return Err(ImportError::Invalid {
            path: path.to_owned(),
            what: format!("rate {rate_hz} Hz is outside 0..1000"),
        });
    }
    let text = read_text(path)?;
    let bvh = parse(path, &text)?;
    // Resolve the mapping: the first naming that has every joint; else the error lists
    // what the closest one lacks.
    let find = |names: &[&str]| {
        names.iter().find_map(|n| {
            bvh.joints
                .iter()
                .position(|j| bare(&j.name).eq_ignore_ascii_case(n))
        })
    };
    let mut best: Option<(usize, &Naming, Vec<&str>)> = None;
    let mut chosen = None;
    for nm in &NAMINGS {
        let mut map = [(0usize, false); JOINT_COUNT];
        let mut missing = Vec::new();
        for (kj, names, use_end) in nm.joints {
            match find(names) {
                Some(i) => map[kj.index()] = (i, use_end),
                None => missing.push(kj.name()),
            }
        }
        if missing.is_empty() {
            chosen = Some((map, nm.name));
            break;
        }
        if best.as_ref().is_none_or(|b| missing.len() < b.0) {
            best = Some((missing.len(), nm, missing));
        }
    }
    let Some((mut map, naming)) = chosen else {
        let (_, nm, missing) = best.expect("at least one naming");
        let found: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).collect();
        return Err(ImportError::MissingJoints {
            path: path.to_owned(),
            missing: format!(
                "{} (closest naming: {}; also tried {})",
                missing.join(", "),
                nm.name,
                NAMINGS
                    .iter()
                    .filter(|n| n.name != nm.name)
                    .map(|n| n.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            found: found.join(", "),
        });
    };
    // A joint that sits on its Kinect parent's joint (CMU's `lhand` is on the wrist) stands
    // for nothing of its own: take its first child instead.
    let (rp, rr, re) = bvh.fk(None);
    for kj in crate::skeleton::joints::topological_order() {
        let (Some(kp), (mut i, false)) = (kj.parent(), map[kj.index()]) else {
            continue;
        };
        let parent_pos = rp[map[kp.index()].0];
        while rp[i].distance(parent_pos) < 1e-6 {
            match bvh.joints.iter().position(|j| j.parent == Some(i)) {
                Some(c) => i = c,
                None => break,
            }
        }
        map[kj.index()].0 = i;
    }
    let pick = |pos: &[Vec3], ends: &[Option<Vec3>], kj: usize| {
        let (i, use_end) = map[kj];
        match (use_end, ends[i]) {
            (true, Some(e)) if kj == Joint::Head.index() => (pos[i] + e) * 0.5,
            (true, Some(e)) => e,
            _ => pos[i],
        }
    };
    // Rest pose (offsets only): unit guess and bind frames.
    let rest: Vec<Vec3> = (0..JOINT_COUNT).map(|k| pick(&rp, &re, k)).collect();
    let leg = rest[Joint::HipLeft.index()].distance(rest[Joint::KneeLeft.index()])
        + rest[Joint::KneeLeft.index()].distance(rest[Joint::AnkleLeft.index()]);
    let unit = unit.unwrap_or_else(|| guess_unit(leg));
    let fix = axis_fix(&rest);
    let rest: Vec<Vec3> = rest.iter().map(|p| fix * *p).collect();
    if !(unit.is_finite() && unit > 0.0) {
        return Err(ImportError::Invalid {
            path: path.to_owned(),
            what: format!("unit {unit} m is not a positive number"),
        });
    }
    let binds: Vec<Quat> = Joint::ALL
        .iter()
        .map(|j| match j.parent() {
            Some(p) => {
                let d = (rest[j.index()] - rest[p.index()]).normalize_or_zero();
                if d == Vec3::ZERO {
                    Quat::IDENTITY
                } else {
                    crate::skeleton::retarget::arc(Vec3::Y, d)
                }
            }
            None => Quat::IDENTITY,
        })
        .collect();
    // Source frames mapped to Kinect joints (BVH space, file units).
    let src: Vec<([Vec3; JOINT_COUNT], [Quat; JOINT_COUNT])> = bvh
        .motion
        .iter()
        .zip(&bvh.motion_lines)
        .map(|(v, &line)| {
            let (p, r, e) = bvh.fk(Some(v));
            let pos: [Vec3; JOINT_COUNT] = std::array::from_fn(|k| fix * pick(&p, &e, k));
            let ori: [Quat; JOINT_COUNT] = std::array::from_fn(|k| {
                let j = Joint::ALL[k];
                let owner = j.parent().map(|pj| map[pj.index()].0).unwrap_or(map[k].0);
                // World rotation relative to the rest pose, times the bind frame.
                (fix * r[owner] * rr[owner].conjugate() * fix.conjugate() * binds[k]).normalize()
            });
            // Finite but absurd channel values (1e30) overflow in the forward kinematics.
            if pos.iter().any(|p| !p.is_finite()) || ori.iter().any(|q| !q.is_finite()) {
                return Err(ImportError::Parse {
                    path: path.to_owned(),
                    line,
                    what: "the channel values give a non-finite joint position or rotation".into(),
                });
            }
            Ok((pos, ori))
        })
        .collect::<Result<_>>()?;
    // Placement in camera space: turned to face the camera, the first frame's lowest foot
    // on the floor, then by `o.placement`.
    let turn = Quat::from_rotation_y(std::f32::consts::PI);
    let first = &src[0].0;
    let floor = [
        Joint::FootLeft,
        Joint::FootRight,
        Joint::AnkleLeft,
        Joint::AnkleRight,
    ]
    .iter()
    .map(|j| first[j.index()].y)
    .fold(f32::MAX, f32::min);
    let root0 = first[0];
    let turned = |p: Vec3| turn * ((p - Vec3::new(root0.x, floor, root0.z)) * unit);
    let shift = match o.placement {
        Placement::FirstFrame => Vec3::ZERO,
        Placement::InView => {
            let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            for p in src.iter().flat_map(|f| f.0.iter()) {
                let q = turned(*p);
                lo = lo.min(q);
                hi = hi.max(q);
            }
            let centre = 0.5 * (lo + hi);
            let mut d = Vec3::new(-centre.x, 0.0, -centre.z);
            // Kinect sees from 0.5 m; 1 m keeps a margin for every joint.
            let near = lo.z + d.z + crate::synth::CAMERA_OFFSET.z;
            if near < 1.0 {
                d.z += 1.0 - near;
            }
            d
        }
    };
    let place = |p: Vec3| turned(p) + shift + crate::synth::CAMERA_OFFSET;
    let duration = (src.len() - 1) as f64 * bvh.frame_time as f64;
    let n_out = (duration * rate_hz as f64).floor() + 1.0;
    if n_out > super::MAX_FRAMES as f64 {
        return Err(ImportError::TooManyFrames {
            path: path.to_owned(),
            frames: n_out as usize,
        });
    }
    let n_out = n_out as usize;
    let frames = (0..n_out)
        .map(|i| {
            let t = i as f32 / rate_hz;
            let x = (t / bvh.frame_time).min((src.len() - 1) as f32);
            let a = x.floor() as usize;
            let b = (a + 1).min(src.len() - 1);
            let w = x - a as f32;
            let mut f = PoseFrame {
                seq: i as u64,
                timestamp_ns: (i as f64 * 1e9 / rate_hz as f64).round() as u64,
                body_id: 0,
                ..PoseFrame::default()
            };
            for (k, j) in Joint::ALL.iter().enumerate() {
                let p = src[a].0[k].lerp(src[b].0[k], w);
                let q = src[a].1[k].slerp(src[b].1[k], w);
                f.joints[k] = JointSample {
                    position: place(p),
                    orientation: (!j.is_leaf()).then(|| (turn * q).normalize()),
                    state: TrackingState::Tracked,
                };
            }
            f
        })
        .collect();
    Ok(BvhImport {
        imported: Imported::checked(path, frames, rate_hz, bvh.warnings)?,
        naming,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bvh_with_unbalanced_braces_or_short_motion_lines_is_rejected_with_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.bvh");
        std::fs::write(
            &p,
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1 2\n",
        )
        .unwrap();
        let e = import(&p, 30.0, None).unwrap_err().to_string();
        assert!(e.contains("bad.bvh:10"), "{e}");
    }
}
