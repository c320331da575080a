//! The moving body and the garment on it: the sim's stages, one function and one timer each.
//!
//! pose frame → `clean_pose` (optional: the capture process already cleans) → `retarget`
//! (onto the avatar's rest skeleton, `Measurements::rest_joints(A)`) → `blend_in` (the first
//! `blend_in_s` seconds go from the rest pose to the stream, so a garment that starts fitted
//! on the rest pose is not torn off by the first frame) → `skin_body` (`Skinner::pose_kinect`
//! and skinning of the collision vertices only) → `collision_body` (capsules + decimated
//! mesh with normals) → [`Colliders`] → `cloth_step` (+ `strain`).
//!
//! * [`AvatarDriver`]: pose → colliders (and the joint transforms the renderer skins with).
//! * [`AvatarMotion`]: a recording replayed through the driver as a [`BodyMotion`], so scenes,
//!   `tryon simulate`, `tryon snapshot` and `tryon bench sim` run on the walking avatar.
//! * [`SceneSim`]: the [`SimStages`] of the sim process: driver + cloth for a scene.
//!
//! A frame the cleaner drops (or a pose that is not finite) holds the last body: the cloth
//! never sees a NaN and nothing allocates per frame.

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{Quat, Vec2, Vec3};

use crate::avatar::collision::CollisionBody;
use crate::avatar::lbs::{JointPose, Skinner};
use crate::avatar::{body::build_parametric, Avatar};
use crate::clean::{CleanConfig, Cleaner};
use crate::cloth::collision::Colliders;
use crate::cloth::Cloth;
use crate::measurements::{Measurements, RestPose};
use crate::motion::BodyMotion;
use crate::payload::{BodyPayload, PosePayload};
use crate::pose::{JointSample, PoseFrame, TrackingState};
use crate::process::{GarmentLayout, SimStages, StepOutput};
use crate::scene::Scene;
use crate::skeleton::retarget::{RestSkeleton, RetargetOptions, Retargeter};
use crate::skeleton::{BodyPart, JOINT_COUNT};

/// Why the body or a scene's sim could not be built.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    #[error(transparent)]
    Avatar(#[from] crate::avatar::AvatarError),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    #[error("{path}: {why}")]
    Motion { path: PathBuf, why: String },
}

pub type Result<T> = std::result::Result<T, DriveError>;

/// Accumulated wall time of one stage.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct StageTime {
    pub seconds: f64,
    pub calls: u64,
}

impl StageTime {
    fn add(&mut self, since: Instant) {
        self.seconds += since.elapsed().as_secs_f64();
        self.calls += 1;
    }
    /// Mean milliseconds per call (0 when never called).
    pub fn mean_ms(&self) -> f64 {
        if self.calls == 0 {
            0.0
        } else {
            self.seconds * 1e3 / self.calls as f64
        }
    }
}

/// One timer per stage of the body and garment pipeline.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct DriveTimers {
    pub receive: StageTime,
    pub clean_pose: StageTime,
    pub retarget: StageTime,
    pub skin_body: StageTime,
    pub collision_body: StageTime,
    pub cloth_step: StageTime,
    pub strain: StageTime,
}

/// How the driver builds and moves the body.
#[derive(Debug, Clone, Copy)]
pub struct DriverOptions {
    /// Run the cleaner on every frame (off when the capture process already cleaned).
    pub clean: bool,
    /// Avatar mesh resolution.
    pub body_vertices: usize,
    /// Decimated collision mesh resolution.
    pub collision_vertices: usize,
    /// Give the cloth the decimated mesh as well as the capsules.
    pub mesh_collider: bool,
    /// Seconds (stream time) from the rest pose to the stream's pose at the start.
    pub blend_in_s: f32,
    /// Twist compensation from the sensor's joint orientations (Alg. 2); off: swing only
    /// (`--no-twist`, the paper's Fig. 12 without it).
    pub twist: bool,
}

impl Default for DriverOptions {
    fn default() -> Self {
        Self {
            clean: false,
            body_vertices: crate::avatar::body::DEFAULT_VERTICES,
            collision_vertices: 1200,
            mesh_collider: true,
            blend_in_s: 0.5,
            twist: true,
        }
    }
}

/// The parts a garment touches: the upper body, plus the legs when it reaches them.
pub fn parts_for(legs: bool) -> Vec<BodyPart> {
    let mut p = vec![BodyPart::Torso, BodyPart::LeftArm, BodyPart::RightArm];
    if legs {
        p.extend([BodyPart::LeftLeg, BodyPart::RightLeg]);
    }
    p
}

/// The avatar moved by a pose stream: pose frame → collision body.
pub struct AvatarDriver {
    pub measurements: Measurements,
    pub avatar: Avatar,
    pub rest: [Vec3; JOINT_COUNT],
    pub options: DriverOptions,
    cleaner: Cleaner,
    retargeter: Retargeter,
    pub skinner: Skinner,
    pub collision: CollisionBody,
    /// The joint transforms of the last frame (what the renderer skins with).
    pub pose: JointPose,
    pub timers: DriveTimers,
    /// Frames the cleaner dropped or that were not finite (the last body was held).
    pub held_frames: u64,
    first_ns: Option<u64>,
}

impl AvatarDriver {
    /// The parametric avatar of `m` (rest pose A), colliding with `parts`.
    pub fn new(m: &Measurements, parts: &[BodyPart], options: DriverOptions) -> Result<Self> {
        let avatar = build_parametric(m, RestPose::A, options.body_vertices)?;
        Self::from_avatar(avatar, *m, parts, options)
    }

    /// An avatar built elsewhere whose rest skeleton is `m.rest_joints(A)`.
    pub fn from_avatar(
        avatar: Avatar,
        m: Measurements,
        parts: &[BodyPart],
        options: DriverOptions,
    ) -> Result<Self> {
        let rest = m.rest_joints(RestPose::A);
        let skinner = Skinner::new(&avatar)?;
        let collision = CollisionBody::build(&avatar, parts, options.collision_vertices)?;
        let mut d = AvatarDriver {
            measurements: m,
            avatar,
            rest,
            options,
            cleaner: Cleaner::new(CleanConfig::default()),
            retargeter: Retargeter::new(
                RestSkeleton::new(rest),
                RetargetOptions {
                    twist: options.twist,
                    ..RetargetOptions::default()
                },
            ),
            skinner,
            collision,
            pose: JointPose::rest(&rest),
            timers: DriveTimers::default(),
            held_frames: 0,
            first_ns: None,
        };
        d.set_pose(&JointPose::rest(&rest));
        Ok(d)
    }

    /// Twist compensation on or off from the next frame ([`DriverOptions::twist`]).
    pub fn set_twist(&mut self, on: bool) {
        self.options.twist = on;
        self.retargeter.options.twist = on;
    }

    /// Starts the stream over (root reference, twist calibration, blend-in, filters).
    pub fn reset(&mut self) {
        self.retargeter.reset();
        self.cleaner = Cleaner::new(self.cleaner.config);
        self.first_ns = None;
        let rest = JointPose::rest(&self.rest);
        self.set_pose(&rest);
    }

    /// Stage `clean_pose`: `None` when the cleaner drops the frame.
    pub fn clean_pose(&mut self, frame: PoseFrame) -> Option<PoseFrame> {
        if !self.options.clean {
            return Some(frame);
        }
        let t = Instant::now();
        let r = self.cleaner.clean(frame);
        self.timers.clean_pose.add(t);
        r
    }

    /// Stage `retarget`: the frame onto the avatar's rest skeleton.
    pub fn retarget(&mut self, frame: &PoseFrame) -> JointPose {
        let t = Instant::now();
        let r = self.retargeter.retarget(frame);
        self.timers.retarget.add(t);
        JointPose {
            world_positions: r.world_positions,
            world_rotations: r.world_rotations,
        }
    }

    /// Stage `blend_in`: from the rest pose to `pose` over the first `blend_in_s` seconds.
    pub fn blend_in(&mut self, pose: JointPose, time_ns: u64) -> JointPose {
        let t0 = *self.first_ns.get_or_insert(time_ns);
        let s = time_ns.saturating_sub(t0) as f32 * 1e-9;
        let w = if self.options.blend_in_s > 0.0 {
            (s / self.options.blend_in_s).clamp(0.0, 1.0)
        } else {
            1.0
        };
        blend_from_rest(&self.rest, &pose, w * w * (3.0 - 2.0 * w))
    }

    /// Stages `skin_body` + `collision_body` for a ready joint pose.
    pub fn set_pose(&mut self, pose: &JointPose) {
        let t = Instant::now();
        self.skinner.pose_kinect(pose);
        self.timers.skin_body.add(t);
        let t = Instant::now();
        self.collision.update_from_pose(&self.skinner);
        self.timers.collision_body.add(t);
        self.pose = *pose;
    }

    /// The whole body pipeline for one frame. `false`: the frame was dropped or not
    /// finite, the last body is held (counted in `held_frames`).
    pub fn drive(&mut self, frame: PoseFrame) -> bool {
        let time_ns = frame.timestamp_ns;
        let Some(frame) = self.clean_pose(frame) else {
            self.held_frames += 1;
            return false;
        };
        let pose = self.retarget(&frame);
        let pose = self.blend_in(pose, time_ns);
        let finite = pose.world_positions.iter().all(|p| p.is_finite())
            && pose.world_rotations.iter().all(|q| q.is_finite());
        if !finite {
            self.held_frames += 1;
            return false;
        }
        self.set_pose(&pose);
        true
    }

    /// Copies the current collision body into `out`, reusing its buffers.
    pub fn colliders_into(&self, out: &mut Colliders) {
        out.capsules.clone_from(&self.collision.capsules);
        if !self.options.mesh_collider {
            out.mesh = None;
            return;
        }
        match &mut out.mesh {
            Some((m, n)) if m.positions.len() == self.collision.mesh.positions.len() => {
                m.positions.copy_from_slice(&self.collision.mesh.positions);
                n.copy_from_slice(&self.collision.normals);
            }
            slot => {
                *slot = Some((self.collision.mesh.clone(), self.collision.normals.clone()));
            }
        }
    }

    /// The whole body skinned at the current pose (for drawing; the sim skins only the
    /// collision vertices).
    pub fn skin_all(&mut self) -> (&[Vec3], &[Vec3], &[[u32; 3]]) {
        self.skinner.skin();
        (
            &self.skinner.positions,
            &self.skinner.normals,
            self.skinner.triangles(),
        )
    }

    /// The current pose as the `body` topic carries it.
    pub fn body_payload(&self, body_id: u64) -> BodyPayload {
        BodyPayload::from_joints(
            body_id,
            &self.pose.world_positions,
            &self.pose.world_rotations,
        )
    }
}

/// `w` = 0: the rest pose, 1: `pose`; rotations slerped, positions lerped.
pub fn blend_from_rest(rest: &[Vec3; JOINT_COUNT], pose: &JointPose, w: f32) -> JointPose {
    if w >= 1.0 {
        return *pose;
    }
    let mut out = *pose;
    for (j, r) in rest.iter().enumerate() {
        out.world_positions[j] = r.lerp(pose.world_positions[j], w);
        out.world_rotations[j] = Quat::IDENTITY.slerp(pose.world_rotations[j], w).normalize();
    }
    out
}

/// A received pose as the retargeter reads it.
pub fn pose_frame_from_payload(p: &PosePayload, seq: u64, time_ns: u64) -> PoseFrame {
    let mut f = PoseFrame {
        seq,
        timestamp_ns: time_ns,
        body_id: p.body_id,
        ..PoseFrame::default()
    };
    for (j, s) in f.joints.iter_mut().enumerate() {
        *s = JointSample {
            position: p.position(j),
            orientation: p.orientation(j),
            state: match p.tracking[j] {
                0 => TrackingState::NotTracked,
                1 => TrackingState::Inferred,
                _ => TrackingState::Tracked,
            },
        };
    }
    f
}

/// A recording cleaned and retargeted onto a rest skeleton once, so any time can be asked
/// for, in any order: `pose_at(t)` interpolates the two nearest frames (lerp positions,
/// slerp rotations), blends in from the rest pose over `blend_in_s` and holds the last
/// frame after the end.
#[derive(Debug, Clone)]
pub struct PoseTrack {
    /// Joint poses and their times (s from the first frame).
    poses: Vec<(f32, JointPose)>,
    rest: [Vec3; JOINT_COUNT],
    pub blend_in_s: f32,
    pub path: PathBuf,
}

impl PoseTrack {
    pub fn load(path: &Path, rest: [Vec3; JOINT_COUNT], blend_in_s: f32) -> Result<Self> {
        let (frames, _) = crate::recording::read_recording(path)?;
        let mut cleaner = Cleaner::new(CleanConfig::default());
        let mut retargeter = Retargeter::new(RestSkeleton::new(rest), RetargetOptions::default());
        let mut poses = Vec::with_capacity(frames.len());
        let mut t0 = None;
        for f in frames {
            let Some(f) = cleaner.clean(f) else { continue };
            let t = *t0.get_or_insert(f.timestamp_ns);
            let r = retargeter.retarget(&f);
            let p = JointPose {
                world_positions: r.world_positions,
                world_rotations: r.world_rotations,
            };
            let finite = p.world_positions.iter().all(|v| v.is_finite())
                && p.world_rotations.iter().all(|q| q.is_finite());
            if finite {
                poses.push(((f.timestamp_ns - t) as f32 * 1e-9, p));
            }
        }
        if poses.is_empty() {
            return Err(DriveError::Motion {
                path: path.to_path_buf(),
                why: "no usable pose frame after cleaning".into(),
            });
        }
        Ok(PoseTrack {
            poses,
            rest,
            blend_in_s,
            path: path.to_path_buf(),
        })
    }

    /// Seconds of motion in the recording.
    pub fn duration(&self) -> f32 {
        self.poses.last().map_or(0.0, |p| p.0)
    }

    /// The joint pose at time `t` (s), blended in from the rest pose.
    pub fn pose_at(&self, t: f32) -> JointPose {
        let t = if t.is_finite() { t.max(0.0) } else { 0.0 };
        let k = self.poses.partition_point(|p| p.0 <= t);
        let pose = if k == 0 {
            self.poses[0].1
        } else if k >= self.poses.len() {
            self.poses[self.poses.len() - 1].1
        } else {
            let (ta, a) = &self.poses[k - 1];
            let (tb, b) = &self.poses[k];
            let s = ((t - ta) / (tb - ta).max(1e-6)).clamp(0.0, 1.0);
            let mut p = *a;
            for j in 0..JOINT_COUNT {
                p.world_positions[j] = a.world_positions[j].lerp(b.world_positions[j], s);
                p.world_rotations[j] = a.world_rotations[j].slerp(b.world_rotations[j], s);
            }
            p
        };
        let w = if self.blend_in_s > 0.0 {
            (t / self.blend_in_s).clamp(0.0, 1.0)
        } else {
            1.0
        };
        blend_from_rest(&self.rest, &pose, w * w * (3.0 - 2.0 * w))
    }
}

/// A recording replayed through an [`AvatarDriver`] as a scene's [`BodyMotion`]: at each
/// time the avatar takes the track's pose and the collision body follows.
pub struct AvatarMotion {
    pub driver: AvatarDriver,
    pub track: PoseTrack,
}

impl AvatarMotion {
    pub fn new(driver: AvatarDriver, path: &Path) -> Result<Self> {
        let track = PoseTrack::load(path, driver.rest, driver.options.blend_in_s)?;
        Ok(AvatarMotion { driver, track })
    }

    /// The walking avatar of `m` for a garment that does (not) reach the legs, moved by the
    /// default recording.
    pub fn walking(m: &Measurements, legs: bool) -> Result<Self> {
        let d = AvatarDriver::new(m, &parts_for(legs), DriverOptions::default())?;
        Self::new(d, &crate::recording::default_recording())
    }
}

impl BodyMotion for AvatarMotion {
    fn colliders_at(&mut self, t: f32, out: &mut Colliders) {
        let p = self.track.pose_at(t);
        self.driver.set_pose(&p);
        self.driver.colliders_into(out);
    }

    fn joint_pose(&self) -> Option<JointPose> {
        Some(self.driver.pose)
    }
}

/// Frames of cloth simulated on the rest pose before the first pose: the procedural
/// garment is cut slightly outside the rest body; this lets it settle onto it.
pub const SETTLE_FRAMES: usize = 10;

/// The one settle loop of every run (live [`SceneSim`], offline
/// [`crate::simulate::Prepared`]): `frames` quasi-static frames of `cloth` on the body
/// `cur`, which is also the frame's start body `prev` from then on.
pub fn settle_on_body(cloth: &mut Cloth, prev: &mut Colliders, cur: &Colliders, frames: usize) {
    prev.copy_from(cur);
    cloth.settle_on(cur, frames);
}

/// What one step covers: `dt` seconds over `poses` poses (the last one the step's end).
#[derive(Clone, Copy, Debug)]
pub struct Span {
    pub dt: f32,
    pub poses: usize,
}

/// The one step loop of every run: the body moves from `cur` (now the step's start,
/// `prev`) through `poses` poses that `body` fills in (`body(i, out)` for i = 1..=poses,
/// the last into `cur`; the ones between into `mids`), and the cloth follows over `dt`
/// (clamped by [`crate::process::sim::clamp_dt`]) along that path: a step that covers
/// skipped poses moves the body through them within its substeps.
pub fn step_on_body(
    cloth: &mut Cloth,
    prev: &mut Colliders,
    cur: &mut Colliders,
    mids: &mut Vec<Colliders>,
    Span { dt, poses }: Span,
    measure: bool,
    mut body: impl FnMut(usize, &mut Colliders),
) -> crate::cloth::FrameReport {
    let poses = poses.max(1);
    std::mem::swap(prev, cur);
    mids.resize_with(poses - 1, Colliders::default);
    for (i, m) in mids.iter_mut().enumerate() {
        body(i + 1, m);
    }
    body(poses, cur);
    let mut path: Vec<&Colliders> = Vec::with_capacity(poses + 1);
    path.push(prev);
    path.extend(mids.iter());
    path.push(cur);
    cloth.advance(&path, crate::process::sim::clamp_dt(dt), measure)
}

/// The sim process's stages for a scene: the avatar driven by the received poses and the
/// scene's garment simulated on it.
pub struct SceneSim {
    pub driver: AvatarDriver,
    pub cloth: Cloth,
    pub garment_name: String,
    prev: Colliders,
    cur: Colliders,
    /// The body at the poses within a step of several.
    mids: Vec<Colliders>,
    strain: Vec<Vec2>,
    measure: bool,
    /// The strain limit (η − 1) the stress map is drawn against.
    pub strain_limit: f32,
    sequence: u64,
    /// Stream time of the next pose (sum of the steps' dt), seconds.
    clock_s: f64,
}

impl SceneSim {
    /// Builds avatar and garment of `scene` (measurements `m` override the scene's) and
    /// settles the garment on the rest pose.
    pub fn new(scene: &Scene, m: Option<Measurements>, options: DriverOptions) -> Result<Self> {
        let mut scene = scene.clone();
        if let Some(m) = m {
            scene.body.measurements = Some(m);
        }
        let m = scene.measurements()?;
        let driver = AvatarDriver::new(&m, &parts_for(scene.needs_legs()), options)?;
        let garment = if scene.fits_default_garment(&m) {
            Self::fitted_garment(&scene, &driver)?
        } else {
            scene.garment()?
        };
        let fabric = scene.fabric()?;
        let (garment, cloth) = scene.cloth(garment, &fabric)?;
        let mut s = SceneSim {
            driver,
            strain_limit: cloth.settings.strain_limit[1],
            cloth,
            garment_name: garment.name.clone(),
            prev: Colliders::default(),
            cur: Colliders::default(),
            mids: Vec::new(),
            strain: Vec::new(),
            measure: scene.features.strain_map,
            sequence: 0,
            clock_s: 0.0,
        };
        s.settle(SETTLE_FRAMES);
        // The stream's stage timers start with its first pose.
        s.cloth.timers = Default::default();
        s.driver.timers = DriveTimers::default();
        Ok(s)
    }

    /// The standard body's grade-M T-shirt fitted onto the driver's avatar (rest pose); a
    /// fit that fails falls back to the garment cut for the avatar, and says so.
    fn fitted_garment(scene: &Scene, driver: &AvatarDriver) -> Result<crate::garment::Garment> {
        let t = Instant::now();
        match crate::fit::fit_default_scene(&driver.avatar, "user", scene.garment.vertices) {
            Ok(f) => {
                eprintln!(
                    "sim: fitted the standard grade-M T-shirt onto the avatar in {:.1} s \
                     (stretched {:+.4} on the body, {} penetrating vertices)",
                    t.elapsed().as_secs_f64(),
                    f.report.world_area_change,
                    f.report.penetrating_vertices
                );
                Ok(f.garment)
            }
            Err(e) => {
                eprintln!("sim: the fit failed ({e}); using the garment cut for the avatar");
                Ok(scene.garment()?)
            }
        }
    }

    /// `frames` quasi-static cloth frames on the current (rest) body
    /// ([`Cloth::settle_on`]), then one measured frame for the first strain map.
    pub fn settle(&mut self, frames: usize) {
        self.driver.colliders_into(&mut self.cur);
        settle_on_body(&mut self.cloth, &mut self.prev, &self.cur, frames);
        self.cloth.step(&self.prev, &self.cur, true);
        self.copy_strain();
    }

    fn copy_strain(&mut self) {
        self.strain.clear();
        self.strain
            .extend(self.cloth.eta.iter().map(|e| Vec2::from_array(*e)));
        self.strain.resize(self.cloth.tris.len(), Vec2::ONE);
    }

    /// Garment vertex positions now.
    pub fn positions(&self) -> &[Vec3] {
        &self.cloth.x
    }

    /// Per-triangle (η1, η2), in `layout().triangles` order.
    pub fn strain(&self) -> &[Vec2] {
        &self.strain
    }

    /// Stages `cloth_step` and `strain` with the body at the driver's current pose.
    pub fn step_cloth(&mut self, dt: f32) {
        let t = Instant::now();
        let driver = &self.driver;
        step_on_body(
            &mut self.cloth,
            &mut self.prev,
            &mut self.cur,
            &mut self.mids,
            Span { dt, poses: 1 },
            self.measure,
            |_, c| driver.colliders_into(c),
        );
        self.driver.timers.cloth_step.add(t);
        let t = Instant::now();
        if self.measure {
            self.copy_strain();
        }
        self.driver.timers.strain.add(t);
    }
}

impl SimStages for SceneSim {
    fn layout(&self) -> GarmentLayout {
        GarmentLayout {
            vertex_count: self.cloth.x.len(),
            triangles: self.cloth.tris.clone(),
            avatar: crate::payload::AvatarDescriptor::new(
                &self.driver.measurements,
                self.driver.options.body_vertices,
                RestPose::A,
                self.cloth.settings.strain_limit,
            ),
        }
    }

    fn step(&mut self, pose: &PosePayload, dt: f32) -> StepOutput<'_> {
        self.step_poses(std::slice::from_ref(pose), dt)
    }

    /// The body driven through each pose in turn (the ones a busy sim skipped, oldest
    /// first, then the newest), `dt` seconds in all at equal intervals; the cloth follows
    /// it along that path within its substeps.
    fn step_poses(&mut self, poses: &[PosePayload], dt: f32) -> StepOutput<'_> {
        let Some(last) = poses.last() else {
            return StepOutput {
                body: self.driver.body_payload(0),
                positions: &self.cloth.x,
                strain: &self.strain,
            };
        };
        let k = poses.len();
        let each = dt.max(0.0) as f64 / k as f64;
        let t = Instant::now();
        let (driver, clock, sequence) = (&mut self.driver, &mut self.clock_s, &mut self.sequence);
        step_on_body(
            &mut self.cloth,
            &mut self.prev,
            &mut self.cur,
            &mut self.mids,
            Span { dt, poses: k },
            self.measure,
            |i, c| {
                // The sim's dt is the stream's own clock; the blend-in runs on it too.
                if *sequence > 0 {
                    *clock += each;
                }
                let time_ns = (*clock * 1e9) as u64;
                let frame = pose_frame_from_payload(&poses[i - 1], *sequence, time_ns);
                *sequence += 1;
                driver.drive(frame);
                driver.colliders_into(c);
            },
        );
        self.driver.timers.cloth_step.add(t);
        let t = Instant::now();
        if self.measure {
            self.copy_strain();
        }
        self.driver.timers.strain.add(t);
        StepOutput {
            body: self.driver.body_payload(last.body_id),
            positions: &self.cloth.x,
            strain: &self.strain,
        }
    }

    fn nan_rollbacks(&self) -> u64 {
        self.cloth.nan_rollbacks
    }

    fn stage_ms(&self) -> Vec<(String, f64)> {
        let t = &self.driver.timers;
        let steps = t.receive.calls.max(1) as f64;
        let per_step = |s: &StageTime| s.seconds * 1e3 / steps;
        let mut out: Vec<(String, f64)> = [
            ("receive", &t.receive),
            ("clean_pose", &t.clean_pose),
            ("retarget", &t.retarget),
            ("skin_body", &t.skin_body),
            ("collision_body", &t.collision_body),
        ]
        .into_iter()
        .filter(|(_, s)| s.calls > 0)
        .map(|(n, s)| (n.to_string(), per_step(s)))
        .collect();
        // The cloth step by its own stages (their sum is the `cloth_step` timer).
        let c = &self.cloth;
        out.extend(
            c.timers
                .ran()
                .map(|(s, secs)| (format!("cloth.{}", s.name()), secs * 1e3 / steps)),
        );
        if t.strain.calls > 0 && self.measure {
            out.push(("strain".into(), per_step(&t.strain)));
        }
        out
    }
}
