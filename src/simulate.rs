//! `tryon simulate`: a scene's garment on its moving body, frame by frame, as fast as it
//! goes ([`Prepared`]), with what the run measured ([`run_scene`]).
//!
//! Output of a run into a folder: `garment.bin` ([`GarmentBin`]), `first.obj` and
//! `last.obj` (the garment at the start and after the last frame) and `summary.json`.

use crate::bench::body_measure::{RunMeter, RunMetrics};
use crate::cloth::collision::Colliders;
use crate::cloth::Cloth;
use crate::drive::{settle_on_body, step_on_body, Span};
use crate::garment::{fabric::Fabric, Garment};
use crate::measurements::{Measurements, Preset};
use crate::motion::source::MotionSpec;
use crate::motion::{BodyMotion, StaticMesh, WalkingCapsules};
use crate::render::{FrameSource, RenderError, RenderFrame, Renderer};
use crate::scene::{Scene, SceneError};
use crate::skeleton::Joint;
use glam::Vec3;
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a run could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Drive(#[from] crate::drive::DriveError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error("{path}: cannot {op}")]
    Io {
        path: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T> = std::result::Result<T, SimulateError>;

fn io(path: &Path, op: &'static str, source: std::io::Error) -> SimulateError {
    SimulateError::Io {
        path: path.to_path_buf(),
        op,
        source,
    }
}

/// The last frame `snapshot` simulates up to: every frame before it is stepped, so
/// 10,000 frames (5.5 minutes of motion at 30 Hz) already take minutes.
pub const MAX_SNAPSHOT_FRAME: usize = 10_000;

/// `garment.bin`: little-endian; header `b"TRYG"`, u32 version (1), u32 vertex count V,
/// u32 triangle count T, T×3 u32 indices; then per frame: u32 frame number, V×3 f32
/// positions (metres, Y up), T×2 f32 principal stretches (η1, η2).
pub struct GarmentBin {
    w: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
}

impl GarmentBin {
    pub fn create(path: &Path, tris: &[[u32; 3]], vertices: usize) -> Result<Self> {
        let f = std::fs::File::create(path).map_err(|e| io(path, "create", e))?;
        let mut b = GarmentBin {
            w: std::io::BufWriter::new(f),
            path: path.to_path_buf(),
        };
        b.put(b"TRYG")?;
        for v in [1u32, vertices as u32, tris.len() as u32] {
            b.put(&v.to_le_bytes())?;
        }
        for i in tris.iter().flatten() {
            b.put(&i.to_le_bytes())?;
        }
        Ok(b)
    }

    fn put(&mut self, bytes: &[u8]) -> Result<()> {
        self.w
            .write_all(bytes)
            .map_err(|e| io(&self.path, "write", e))
    }

    /// One frame: its number, the positions and the per-triangle (η1, η2).
    pub fn frame(&mut self, frame: u32, x: &[Vec3], eta: &[[f32; 2]]) -> Result<()> {
        self.put(&frame.to_le_bytes())?;
        for c in x.iter().flat_map(|q| q.to_array()) {
            self.put(&c.to_le_bytes())?;
        }
        for c in eta.iter().flatten() {
            self.put(&c.to_le_bytes())?;
        }
        Ok(())
    }

    pub fn finish(mut self) -> Result<()> {
        self.w.flush().map_err(|e| io(&self.path, "write", e))
    }
}

/// A scene ready to run frame by frame.
pub struct Prepared {
    pub garment: Garment,
    pub cloth: Cloth,
    pub motion: Box<dyn BodyMotion>,
    pub prev: Colliders,
    pub cur: Colliders,
    pub frame: usize,
    pub strain_map: bool,
    /// The motion's frame period (s): the scene's `dt`.
    pub frame_dt: f32,
    /// The body at the poses within a step of several.
    mids: Vec<Colliders>,
    /// The joint the garment hangs from, whose frame `stayed_on` is measured in.
    pub anchor: Joint,
    /// Legwear on an avatar: its waistband against the body where it sits (`None` for
    /// tops, and on the capsule or static bodies).
    pub waist_ease: Option<crate::fit::ease::WaistEase>,
}

impl Prepared {
    /// Everything a run of `scene` needs, built once: its garment on its body, moved by
    /// its motion (a built-in name or a recording file, [`crate::motion::source`]).
    pub fn new(scene: &Scene) -> crate::scene::Result<Prepared> {
        let fabric = scene.fabric()?;
        let spec = scene.motion()?;
        let legwear = scene.legwear()?;
        let motion: Box<dyn BodyMotion> = if let Some(f) = &scene.body.file {
            let mesh = crate::garment::obj::read_body_mesh(f)
                .map_err(|e| scene.field_error("body.file", e.to_string()))?;
            let normals = mesh.vertex_normals();
            Box::new(StaticMesh { mesh, normals })
        } else if !spec.on_avatar() {
            Box::new(WalkingCapsules::new(
                scene.measurements()?,
                scene.needs_legs(),
                spec == MotionSpec::WalkCapsules,
            ))
        } else {
            // The avatar retargeted from the motion's recording.
            let options = crate::drive::DriverOptions::default();
            let (avatar, rest) = scene.avatar(options.body_vertices)?;
            let g = scene.garment_on(&rest, Some(&avatar.mesh), scene.body.avatar)?;
            let ease = legwear
                .then(|| scene.waist_ease(&g, &rest, &avatar.mesh))
                .flatten();
            if let Some(e) = ease.filter(|e| !e.fits(scene.solver.strain_limit[1])) {
                eprintln!("warning: {}", scene.too_small(&e));
            }
            let parts = crate::drive::parts_for(scene.needs_legs());
            let mut driver = crate::drive::AvatarDriver::from_avatar(
                avatar,
                scene.measurements()?,
                &parts,
                options,
            )
            .map_err(|e| scene.field_error("body.avatar", e.to_string()))?;
            // The track is retargeted onto the avatar's own skeleton (the MakeHuman rig's
            // differs from the measurements' one).
            driver.rest = rest;
            driver.set_pose(&crate::avatar::lbs::JointPose::rest(&rest));
            let field = |e: String| scene.field_error("body.motion", e);
            let m = spec
                .with_recording(|path| crate::drive::AvatarMotion::new(driver, path))
                .map_err(|e| field(e.to_string()))?
                .ok_or_else(|| field("no recording".into()))?
                .map_err(|e| field(e.to_string()))?;
            let mut p = Self::with_motion(scene, g, &fabric, Box::new(m))?;
            p.anchor = crate::bench::body_measure::anchor_joint(legwear);
            p.waist_ease = ease;
            return Ok(p);
        };
        let g = scene.garment()?;
        let mut p = Self::with_motion(scene, g, &fabric, motion)?;
        p.anchor = crate::bench::body_measure::anchor_joint(legwear);
        Ok(p)
    }

    fn with_motion(
        scene: &Scene,
        g: Garment,
        fabric: &Fabric,
        motion: Box<dyn BodyMotion>,
    ) -> crate::scene::Result<Prepared> {
        let (g, cloth) = scene.cloth(g, fabric)?;
        Ok(Prepared::new_with(
            g,
            cloth,
            motion,
            scene.features.strain_map,
        ))
    }

    /// A run of `cloth` (showing `garment`) on `motion`, from the motion's time 0.
    pub fn new_with(
        garment: Garment,
        cloth: Cloth,
        motion: Box<dyn BodyMotion>,
        strain_map: bool,
    ) -> Prepared {
        let frame_dt = crate::process::sim::clamp_dt(cloth.settings.dt);
        Prepared {
            garment,
            cloth,
            motion,
            prev: Colliders::default(),
            cur: Colliders::default(),
            frame: 0,
            strain_map,
            frame_dt,
            mids: Vec::new(),
            anchor: Joint::SpineMid,
            waist_ease: None,
        }
    }

    /// `frames` quasi-static frames on the body at time 0, velocities zeroed after each:
    /// the garment settles onto the rest body as the real-time session's does before its
    /// first pose ([`crate::drive::SETTLE_FRAMES`]). Benchmarks start here: the cut
    /// garment, never settled, made the 2K shirt's walk look twice as cheap (5.1 against
    /// 10.4 ms/frame median with one settled frame, iterations 1).
    pub fn settle(&mut self, frames: usize) {
        self.motion.colliders_at(0.0, &mut self.cur);
        settle_on_body(&mut self.cloth, &mut self.prev, &self.cur, frames);
        self.cloth.timers = Default::default();
    }

    /// Starts measuring the run from here (after [`Prepared::settle`]: the settled first
    /// frame), [`crate::bench::body_measure::RunMeter`].
    pub fn start_meter(&self) -> RunMeter {
        let pose = self.motion.joint_pose();
        RunMeter::start(self.anchor, &self.cloth.x, &self.cur, pose.as_ref())
    }

    /// Measures the frame just stepped (it took `ms`); strains are measured here where the
    /// step did not (`strain_map` off).
    pub fn meter_frame(&mut self, meter: &mut RunMeter, ms: f64) {
        if !self.strain_map {
            self.cloth.measure_strain();
        }
        let pose = self.motion.joint_pose();
        meter.frame(
            &self.cloth.x,
            &self.cloth.eta,
            self.cloth.settings.strain_limit,
            &self.cur,
            pose.as_ref(),
            ms,
        );
    }

    /// The run's metrics, with the penetration of the last frame.
    pub fn finish_meter(&self, meter: RunMeter) -> RunMetrics {
        meter.finish(&self.cloth.x, &self.cur, self.cloth.settings.thickness)
    }

    /// Steps one frame (the body moves to time (frame + 1)·dt).
    pub fn step(&mut self) -> crate::cloth::FrameReport {
        self.step_poses(1)
    }

    /// The body (its collision mesh) and the garment coloured by strain as they are now,
    /// with `overlay` as the picture's text line.
    pub fn render_frame(&self, overlay: String) -> RenderFrame {
        use crate::render::{GarmentData, GarmentShading, MeshData};
        let body = self.cur.mesh.as_ref().map(|(m, n)| MeshData {
            positions: m.positions.clone(),
            normals: n.clone(),
            triangles: m.triangles.clone(),
        });
        let lim = self.cloth.settings.strain_limit;
        let limit = lim[1].max(-lim[0]);
        RenderFrame {
            body,
            garment: Some(GarmentData {
                positions: self.cloth.x.clone(),
                triangles: self.cloth.tris.clone(),
                shading: GarmentShading::Strain {
                    eta: self.cloth.eta.clone(),
                    limit: if limit > 0.0 { limit } else { 0.1 },
                },
            }),
            overlay,
            ..Default::default()
        }
    }

    /// Steps `k` frames of the motion in one cloth step, as a sim that skipped `k − 1`
    /// poses does (the body moves to time (frame + k)·dt; `frame` advances by `k`), with
    /// those poses on the body's path.
    pub fn step_poses(&mut self, k: usize) -> crate::cloth::FrameReport {
        self.step_frames(k, true)
    }

    /// As [`Prepared::step_poses`], with only the last pose: a sim whose stream dropped
    /// the poses in between (latest wins). The body moves linearly from the pose before
    /// to it over the `k` frames.
    pub fn step_latest_only(&mut self, k: usize) -> crate::cloth::FrameReport {
        self.step_frames(k, false)
    }

    fn step_frames(&mut self, k: usize, poses_between: bool) -> crate::cloth::FrameReport {
        let k = k.max(1);
        let frame_dt = self.frame_dt;
        let dt = crate::process::sim::clamp_dt(frame_dt * k as f32);
        if self.frame == 0 {
            self.motion.colliders_at(0.0, &mut self.cur);
        }
        let (poses, every) = if poses_between { (k, 1) } else { (1, k) };
        // Each pose at its frame's own time, (frame + i)·dt, whatever the step: the same
        // body as stepping pose by pose, to the last bit.
        let f0 = self.frame;
        self.frame += k;
        let motion = &mut self.motion;
        step_on_body(
            &mut self.cloth,
            &mut self.prev,
            &mut self.cur,
            &mut self.mids,
            Span { dt, poses },
            self.strain_map,
            |i, c| motion.colliders_at((f0 + i * every) as f32 * frame_dt, c),
        )
    }
}

/// The garment `g` at positions `x` as OBJ: with its pattern `vt` and panels
/// ([`crate::fit::output::write_obj`]) where the cloth is `g`'s own mesh, else (a coarse
/// or refined simulation mesh, which has no pattern of its own) positions and triangles.
pub fn write_garment_obj(path: &Path, g: &Garment, x: &[Vec3], tris: &[[u32; 3]]) -> Result<()> {
    if g.positions.len() != x.len() || g.triangles != tris {
        return write_obj(path, x, tris);
    }
    crate::fit::output::write_obj(&g.moved_to(x.to_vec()), path)
        .map_err(|e| io(path, "write", std::io::Error::other(e.to_string())))
}

/// The garment as a plain OBJ (positions and triangles only).
pub fn write_obj(path: &Path, x: &[Vec3], tris: &[[u32; 3]]) -> Result<()> {
    let mut s = String::with_capacity(x.len() * 40 + tris.len() * 24);
    for p in x {
        s.push_str(&format!("v {:.6} {:.6} {:.6}\n", p.x, p.y, p.z));
    }
    for t in tris {
        s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    std::fs::write(path, s).map_err(|e| io(path, "write", e))
}

/// Result of running a scene.
pub struct RunResult {
    pub summary: serde_json::Value,
    /// What `tryon bench garments` reports per run (also in `summary`).
    pub metrics: RunMetrics,
    pub frame_ms: Vec<f64>,
    pub max_strain: f32,
    pub min_strain: f32,
    pub substeps: Vec<u32>,
}

/// Runs `frames` frames of a prepared scene, optionally writing frames to `out`.
pub fn run_scene(
    scene: &Scene,
    p: &mut Prepared,
    frames: usize,
    out: Option<&Path>,
) -> Result<RunResult> {
    // Start as the real-time session does: settled on the rest body.
    p.settle(crate::drive::SETTLE_FRAMES);
    let mut bin = match out {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| io(dir, "create", e))?;
            write_garment_obj(
                &dir.join("first.obj"),
                &p.garment,
                &p.cloth.x,
                &p.cloth.tris,
            )?;
            Some(GarmentBin::create(
                &dir.join("garment.bin"),
                &p.cloth.tris,
                p.cloth.x.len(),
            )?)
        }
        None => None,
    };
    let mut frame_ms = Vec::with_capacity(frames);
    let mut per_frame = Vec::with_capacity(frames);
    let mut substeps = Vec::with_capacity(frames);
    let (mut max_s, mut min_s) = (f32::MIN, f32::MAX);
    let mut counts = crate::cloth::collision::CollisionCounts::default();
    let mut nan_detected = false;
    let bar = crate::progress::Progress::new(frames as u64, &format!("simulate {}", scene.name));
    let mut meter = p.start_meter();
    for f in 0..frames {
        let t = Instant::now();
        let r = p.step();
        let ms = t.elapsed().as_secs_f64() * 1e3;
        frame_ms.push(ms);
        p.meter_frame(&mut meter, ms);
        substeps.push(r.substeps);
        nan_detected |= r.nan_rollbacks > 0 || p.cloth.has_nan();
        counts += r.collisions;
        if p.strain_map {
            max_s = max_s.max(r.fit.max_stretch);
            min_s = min_s.min(r.fit.max_compression);
            per_frame.push(json!({
                "frame": f + 1, "ms": ms, "substeps": r.substeps,
                "max_stretch": r.fit.max_stretch, "max_compression": r.fit.max_compression,
                "area_over_limit": r.fit.area_over_limit,
                "area_over_stretch": r.fit.area_over_stretch,
                "area_over_compression": r.fit.area_over_compression,
                "mean_strain": r.fit.mean_strain,
            }));
        }
        if let Some(w) = bin.as_mut() {
            w.frame((f + 1) as u32, &p.cloth.x, &p.cloth.eta)?;
        }
        bar.inc();
        if frames >= 10 && (f + 1) % (frames / 10).max(1) == 0 {
            bar.println(format!("  frame {}/{frames}: {ms:.2} ms", f + 1));
        }
    }
    bar.finish();
    if p.cloth.nan_rollbacks > 0 {
        // Held, counted and said: the summary alone reads like a normal run.
        eprintln!(
            "warning: scene `{}`: {} solver steps went non-finite and were rolled back to the last good state",
            scene.name, p.cloth.nan_rollbacks
        );
    }
    if !p.strain_map {
        // Strain not tracked per frame: measure the final state once (reported honestly).
        let fit = p.cloth.measure_strain();
        max_s = fit.max_stretch;
        min_s = fit.max_compression;
    }
    if let Some(w) = bin {
        w.finish()?;
    }
    if let Some(dir) = out {
        write_garment_obj(&dir.join("last.obj"), &p.garment, &p.cloth.x, &p.cloth.tris)?;
    }
    let pen = p.cloth.penetrating_vertices(&p.cur, 0.001);
    let metrics = p.finish_meter(meter);
    let stage_ms: serde_json::Map<String, serde_json::Value> = p
        .cloth
        .timers
        .ran()
        .map(|(s, secs)| {
            (
                s.name().to_string(),
                json!(secs * 1e3 / frames.max(1) as f64),
            )
        })
        .collect();
    let mut sorted = frame_ms.clone();
    let summary = json!({
        "scene": scene.name,
        "garment": p.garment.name,
        "frames": frames,
        "settle_frames": crate::drive::SETTLE_FRAMES,
        // Legwear: the waistband's rest length against the body's girth where it sits.
        "waist_ease": p.waist_ease,
        "fits": p.waist_ease.map(|e| e.fits(p.cloth.settings.strain_limit[1])),
        "vertices": p.cloth.vertex_count(),
        "triangles": p.cloth.tris.len(),
        // Where the garment is shown refined on its simulation (`garment.refine`).
        "simulated_vertices": p.cloth.driver().map_or(p.cloth.vertex_count(), |d| d.vertices()),
        "median_ms_per_frame": crate::stats::midpoint_median(&mut sorted),
        "mean_ms_per_frame": frame_ms.iter().sum::<f64>() / frames.max(1) as f64,
        // `sorted` was sorted by the median: the frames a real-time loop must also fit in.
        "p95_ms_per_frame": crate::stats::quantile(&sorted, 0.95),
        "max_ms_per_frame": crate::stats::quantile(&sorted, 1.0),
        "max_strain": metrics.max_strain,
        "min_strain": min_s,
        "strain_limit": p.cloth.settings.strain_limit,
        // Behind the nearest body vertex's plane (the solver's own test); the winding
        // number's count is `penetrating_vertices_last`.
        "penetrating_vertices_last_frame": pen,
        "garment_source": scene.garment_source(),
        "motion": scene.motion().map(|m| m.name()).unwrap_or_default(),
        "motion_source": scene.motion().map(|m| m.source()).unwrap_or_default(),
        "run": &metrics,
        "nan_detected": nan_detected,
        "nan_rollbacks": p.cloth.nan_rollbacks,
        "stages": p.cloth.stage_names(),
        "stage_ms_per_frame": stage_ms,
        "self_collision": p.cloth.settings.self_collision,
        "capsules": p.cur.capsules.len(),
        "body_mesh": p.cur.mesh.is_some(),
        "dt": p.cloth.settings.dt,
        "substeps_min": substeps.iter().min(),
        "substeps_max": substeps.iter().max(),
        "iterations": p.cloth.settings.iterations,
        "collisions": counts,
        "clamped_settings": p.cloth.clamped_settings,
        "bad_collider_frames": p.cloth.bad_collider_frames,
        "speed_clamps": p.cloth.speed_clamps,
        "per_frame": per_frame,
    });
    let mut summary = summary;
    // The fields `tryon bench garments` reports per run, at the top level too.
    for k in [
        "stayed_on",
        "within_limits_fraction",
        "penetrating_vertices_last",
        "pinched_vertices_last",
    ] {
        summary[k] = summary["run"][k].clone();
    }
    Ok(RunResult {
        summary,
        metrics,
        frame_ms,
        max_strain: max_s,
        min_strain: min_s,
        substeps,
    })
}

/// Frame `k` of a scene (built-in name or TOML file): its garment simulated for `k`
/// frames (after settling on the rest pose) on the parametric avatar moved by the scene's
/// motion (a built-in motion's recording or a recording file through retargeting and
/// skinning; `static`, `walk-capsules`: the rest pose), drawn with its stress map.
pub fn scene_frame(scene: &str, body: Option<Preset>, k: usize) -> Result<RenderFrame> {
    use crate::drive::{DriverOptions, PoseTrack, SceneSim};
    let sc = Scene::resolve(scene)?;
    let mut sim = SceneSim::new(
        &sc,
        body.map(Measurements::preset),
        DriverOptions::default(),
    )?;
    let (rest, blend) = (sim.driver.rest, sim.driver.options.blend_in_s);
    let track = sc
        .motion()?
        .with_recording(|path| PoseTrack::load(path, rest, blend))
        .map_err(|e| sc.field_error("body.motion", e.to_string()))?
        .transpose()?;
    let dt = sim.cloth.settings.dt;
    for i in 0..k {
        if let Some(t) = &track {
            let p = t.pose_at((i + 1) as f32 * dt);
            sim.driver.set_pose(&p);
        }
        sim.step_cloth(dt);
    }
    let strain: Vec<[f32; 2]> = sim.strain().iter().map(|e| e.to_array()).collect();
    let garment = crate::render::GarmentData {
        positions: sim.positions().to_vec(),
        triangles: sim.cloth.tris.clone(),
        shading: crate::render::GarmentShading::Strain {
            eta: strain,
            limit: sim.strain_limit,
        },
    };
    let skeleton = sim.driver.pose.world_positions;
    let (p, n, t) = sim.driver.skin_all();
    Ok(RenderFrame {
        body: Some(crate::render::MeshData {
            positions: p.to_vec(),
            normals: n.to_vec(),
            triangles: t.to_vec(),
        }),
        garment: Some(garment),
        skeleton: Some(skeleton),
        overlay: String::new(),
        acknowledgment: sc
            .garment
            .file
            .as_deref()
            .and_then(crate::render::acknowledgment_for),
        captured_unix_ns: None,
    })
}

/// What `tryon snapshot` draws.
#[derive(Debug, Clone)]
pub struct SnapshotOptions {
    /// A scene name or TOML file (`None`: the default scene); `preview` is the stand-in
    /// preview body.
    pub scene: Option<String>,
    /// Which frame of the scene's motion.
    pub frame: usize,
    pub out: PathBuf,
    pub width: u32,
    pub height: u32,
    /// Body measurements preset (default: the scene's).
    pub body: Option<Preset>,
    pub stress_map: bool,
    pub skeleton: bool,
}

/// What `tryon snapshot` wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Snapshot {
    pub out: PathBuf,
    pub width: u32,
    pub height: u32,
    pub adapter: String,
    pub distinct_colours: usize,
    pub foreground_share: f64,
}

/// Frame `frame` of a scene drawn to one PNG, without starting processes.
pub fn snapshot(o: &SnapshotOptions) -> Result<Snapshot> {
    if o.frame > MAX_SNAPSHOT_FRAME {
        return Err(SimulateError::Invalid(format!(
            "frame {} is past the last frame a snapshot simulates to, {MAX_SNAPSHOT_FRAME}",
            o.frame
        )));
    }
    let mut frame = match o.scene.as_deref() {
        Some("preview") => {
            let mut src = crate::render::sequence::preview_source(
                Some("preview"),
                o.body.unwrap_or(Preset::Standard),
                None,
            )
            .map_err(|e| SimulateError::Render(RenderError::Blank(e)))?;
            src.next = o.frame;
            src.next_frame()?
                .ok_or_else(|| RenderError::Blank("the scene has no frames".into()))?
        }
        name => scene_frame(name.unwrap_or("tshirt"), o.body, o.frame)?,
    };
    frame.overlay = format!("tryon snapshot  frame {}", o.frame);
    let mut r = Renderer::new_headless(o.width, o.height)?;
    eprintln!("adapter: {}", r.adapter_name());
    r.options.stress_map = o.stress_map;
    r.options.skeleton = o.skeleton;
    r.update(&frame);
    let img = r
        .render()?
        .ok_or_else(|| RenderError::Readback("off-screen render returned no image".into()))?;
    let stats = crate::render::check_picture(&img)?;
    crate::render::write_png(&o.out, &img)?;
    Ok(Snapshot {
        out: o.out.clone(),
        width: img.width,
        height: img.height,
        adapter: r.adapter_name(),
        distinct_colours: stats.distinct_colours,
        foreground_share: stats.foreground_share as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refined_scene_shows_the_garment_refined_and_an_absurd_refinement_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.toml");
        let text = "name = 'x'\n[body]\nmotion = 'static'\n[garment]\nvertices = 300\nrefine = ";
        std::fs::write(&p, format!("{text}2\n")).unwrap();
        let s = Scene::from_file(&p).unwrap();
        let run = Prepared::new(&s).unwrap();
        let simulated = run.cloth.driver().unwrap().vertices();
        assert_eq!(run.garment.vertex_count(), run.cloth.vertex_count());
        assert!(run.cloth.vertex_count() > 3 * simulated, "{simulated}");
        std::fs::write(&p, format!("{text}50\n")).unwrap();
        let e = Prepared::new(&Scene::from_file(&p).unwrap())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("garment.refine") && e.contains("50"), "{e}");
    }

    #[test]
    fn a_tshirt_scene_has_no_leg_capsules_and_pants_have_them() {
        let t = Scene::builtin("tshirt-walk").unwrap();
        let p = Scene::builtin("pants-walk").unwrap();
        assert!(!t.needs_legs() && p.needs_legs());
        let mut w = WalkingCapsules::new(t.measurements().unwrap(), false, true);
        let mut c = Colliders::default();
        w.colliders_at(0.3, &mut c);
        let n_t = c.capsules.len();
        let mut w = WalkingCapsules::new(t.measurements().unwrap(), true, true);
        w.colliders_at(0.3, &mut c);
        assert_eq!(c.capsules.len(), n_t + 4);
    }
}
