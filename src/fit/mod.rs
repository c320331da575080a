//! Garment transfer with grade preservation (the paper's fitting pipeline, Fig. 2).
//!
//! A garment made for a reference body R (in R's pose) is put on a target body T of
//! another shape and pose without changing its size: the material (pattern) rest state is
//! never touched, only simulated. The stages, each a function with its own timer:
//!
//! 1. [`align`]: T's skeleton onto R's: swing + twist per joint, a length scale per bone
//!    → the tr-body by scaled LBS (T's shape, R's pose and bone lengths);
//! 2. [`slenderize`]: when the tr-body intersects itself or the garment deeply, thin it
//!    (thickness down to `avatar::lbs::MIN_THICKNESS` = 0.9, paper §4.4);
//! 3. [`untangle`]: simulate the garment on the static tr-body until the pre-existing
//!    penetrations are resolved and it has settled;
//! 4. [`restore`]: back to T over a number of steps (de-slenderize first, then SLERP of the
//!    stored local quaternions and bone scales back to 1), simulating all along;
//! 5. `drape`: simulate on the restored T until settled;
//! 6. `measure`: strain statistics, world area against material area, garment vertices
//!    inside T's skinned mesh ([`measure`]).
//!
//! Entry points: [`fit`] (one transfer), [`cases`] (the paper's experiments by name),
//! [`fit_default_scene`] (the fast path that puts the demo's garment on the user's
//! avatar before motion drives it), [`output`] (OBJ with material coordinates, PNG).

pub mod align;
pub mod cases;
pub mod ease;
pub mod measure;
pub mod output;
pub mod restore;
mod simulation;
pub mod sources;

pub use simulation::body_gravity;
use simulation::{BodyDriver, Simulation};

use crate::avatar::collision::CollisionBody;
use crate::avatar::lbs::{JointPose, Skinner, MIN_THICKNESS};
use crate::avatar::Avatar;
use crate::cloth::collision::{Colliders, MeshGrid};
use crate::cloth::{Cloth, SolverSettings};
use crate::garment::Garment;
use crate::geometry::TriMesh;
use crate::skeleton::{BodyPart, Joint, JOINT_COUNT};
use align::{Alignment, KinectPose};
use glam::{Mat3, Quat, Vec3};
use measure::{InsideProbe, PENETRATION_TOLERANCE};
use restore::{BodyState, RestoreSchedule};
use std::time::Instant;

/// Why a fit could not be set up (a fit that runs but does not fit is a report, not an error).
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("{field}: {what}")]
    Input { field: &'static str, what: String },
    #[error(transparent)]
    Avatar(#[from] crate::avatar::AvatarError),
    #[error(transparent)]
    Measurements(#[from] crate::measurements::MeasurementError),
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    #[error(transparent)]
    Garment(#[from] crate::garment::GarmentError),
    #[error(transparent)]
    Import(#[from] crate::import::ImportError),
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    #[error("unknown fit case `{0}` (see `tryon fit --list-cases`)")]
    UnknownCase(String),
    #[error("case `{case}` needs {what}")]
    MissingData { case: String, what: String },
    #[error("{path}: {what}")]
    Output { path: String, what: String },
}

pub type Result<T> = std::result::Result<T, FitError>;

/// A body in a pose: the avatar, its Kinect rest skeleton and the pose.
#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    pub avatar: Avatar,
    /// Rest positions of the 25 Kinect joints on the avatar's rig.
    pub rest: [Vec3; JOINT_COUNT],
    pub pose: KinectPose,
}

impl Body {
    /// `avatar` in its rest pose.
    pub fn at_rest(name: &str, avatar: Avatar) -> Body {
        let rest = avatar.rig.kinect_rest_joints();
        Body {
            name: name.into(),
            pose: KinectPose::rest(&rest),
            rest,
            avatar,
        }
    }

    /// The same body in another pose.
    pub fn posed(mut self, pose: KinectPose) -> Body {
        self.pose = pose;
        self
    }
}

/// How a fit runs.
#[derive(Clone, Debug)]
pub struct FitOptions {
    pub settings: SolverSettings,
    /// Fabric density, kg/m².
    pub density: f32,
    /// Pose steps of the restore stage (None: from the largest joint rotation and scale
    /// change, [`RESTORE_DEGREES_PER_STEP`] or 1% per step, 15..120).
    pub restore_steps: Option<usize>,
    /// Cloth frames simulated per restore step.
    pub frames_per_restore_step: usize,
    /// Frame bounds of the untangle and drape stages.
    pub untangle_frames: (usize, usize),
    pub drape_frames: (usize, usize),
    /// Settled: RMS vertex speed below this (m/s).
    pub settle_speed: f32,
    /// Try thinning the tr-body when it needs it.
    pub slenderize: bool,
    /// Vertices of the collision mesh: the body is decimated to about this; at or above
    /// the body's own count (the default) the solver collides with the body's own mesh.
    pub collision_vertices: usize,
    /// Before each cloth step, move garment vertices inside the full skinned body out
    /// through the nearest skin (the paper's orientation-based untangling, done on the
    /// full mesh; the solver's own collision may see a decimated one).
    pub untangle_by_orientation: bool,
    /// Coulomb friction against the body while it is restored (the drape and the
    /// untangle use `settings.friction`). See the default for why 0.
    pub restore_friction: f32,
    /// After every frame, take out the garment's rigid slip over the skin that a
    /// left-right mirror would flip (sideways shift, turn about the body's vertical axis,
    /// roll about its forward axis): see [`Simulation::hold_mirror_slip`].
    pub hold_mirror_slip: bool,
    /// Twist compensation in the alignment (Alg. 2); off: swing only (`--no-twist`).
    pub twist: bool,
    /// Print stage progress to stderr.
    pub progress: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            // The fit's preset: 24 substeps of six sweeps, quasi-static damping (see
            // `Preset::Fit` and docs/fitting.md for what was measured).
            settings: SolverSettings::preset(crate::cloth::SolverPreset::Fit),
            density: 0.15,
            restore_steps: None,
            // Measured on the MakeHuman gym pose (arms overhead, 59 steps): one frame
            // per step left 98.4% of the triangles within the limits and 28 vertices off
            // the body, two 99.7% and none.
            frames_per_restore_step: 2,
            // The solver creeps under a garment's weight (the strain limit gives a
            // little every frame): long settles lose more than they gain.
            untangle_frames: (10, 45),
            drape_frames: (10, 30),
            settle_speed: 0.02,
            slenderize: true,
            // The body's own mesh, not 3000 clustered vertices: clustering folds faces
            // over (150-173° at the hips of the standard body), and the shirt resting
            // there crept 1.9 mm per refit onto the same body (0.06 mm on the body's own
            // mesh, with the damping above).
            collision_vertices: usize::MAX,
            // Measured harmful with the present solver (a vertex moved to the skin gets
            // pulled back by the strain limit and drags its neighbours): off.
            untangle_by_orientation: false,
            // The restore is the pipeline's device for getting back to T without
            // tangling, not a motion the garment lived through: with friction the skin
            // dragged the garment along as it stretched (the strong body grows 5% taller
            // in its restore), and back on a smaller body nothing dragged it home. Together
            // with the hold below, the loop case came back 3.5 and 2.8 mm off (medians
            // over two sets of 9 sizes) against 5.9 and 5.7; the strong body's shirt is
            // stretched +0.83% instead of +1.46%; every other case still fits.
            restore_friction: 0.0,
            // Without it the frictionless restore let the shirt wander 1-2.5 cm sideways
            // (left or right by size: numerical asymmetry along a mode nothing opposes),
            // and the loop came back 5.4 and 6.7 mm off; holding the sideways shift alone
            // 3.5 and 2.8, the shirt still turned or rolled by up to 1.4°; holding turn
            // and roll too, 2.3 and 1.3. Holding the forward
            // tilt as well took the loop's rigid misses out but the gym pose's and the
            // child's shirts came off: it is mirror-even, and bodies push it.
            hold_mirror_slip: true,
            twist: true,
            progress: false,
        }
    }
}

/// Seconds per stage (the paper's Table 3).
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct StageTimes {
    pub align: f64,
    pub slenderize: f64,
    pub untangle: f64,
    pub restore: f64,
    pub drape: f64,
    pub measure: f64,
}

/// What the slenderize stage found and did.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct SlenderizeReport {
    /// Thickness scale used for the tr-body (1 = not slenderized).
    pub thickness: f32,
    /// Intersecting triangle pairs of T's rest mesh and of the tr-body before thinning.
    pub target_self_intersections: usize,
    pub tr_body_self_intersections: usize,
    /// ... and after thinning.
    pub tr_body_self_intersections_after: usize,
    /// Garment vertices inside the tr-body deeper than 1 cm, before and after thinning.
    pub deep_garment_vertices: usize,
    pub deep_garment_vertices_after: usize,
}

/// The fit report (`--json` prints it).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FitReport {
    pub garment: String,
    pub reference: String,
    pub target: String,
    /// No penetrating vertex, ≥ 99% of triangles within the strain limits, area within
    /// 1%, and the garment still on the body (≤ 2% of its vertices off it).
    pub fitted: bool,
    /// Why not, when not.
    pub failure: Option<String>,
    pub stages: StageTimes,
    pub frames_untangle: usize,
    pub frames_restore: usize,
    pub frames_drape: usize,
    pub restore_steps: usize,
    /// Share of triangles whose η1, η2 are within the strain limits (1e-3 tolerance).
    pub within_limits_fraction: f32,
    pub strain_limit: [f32; 2],
    /// Largest η1 − 1 and smallest η2 − 1.
    pub max_stretch: f32,
    pub max_compression: f32,
    /// Area-weighted mean dominant |η − 1|.
    pub mean_strain: f32,
    /// Material-space (pattern) area of the fitted garment against the garment given:
    /// the grade kept (the "material-space area change", within 1%). The fit
    /// never re-cuts the garment, so anything but 0 here is a bug.
    pub area_change: f32,
    /// (world area − material area) / material area at the end: how much the garment
    /// is stretched on T overall (a tight grade shows here and in the strain map).
    pub world_area_change: f32,
    /// The same for the garment as given (on R).
    pub initial_area_change: f32,
    pub material_area_m2: f64,
    pub world_area_m2: f64,
    /// Garment vertices inside T's skinned mesh deeper than `penetration_tolerance_m`.
    pub penetrating_vertices: usize,
    pub ambiguous_vertices: usize,
    pub penetration_tolerance_m: f32,
    /// Garment vertices farther than [`OFF_BODY`] from T's skin at the end.
    pub off_body_vertices: usize,
    /// Garment vertices inside the tr-body before untangling and after it.
    pub penetrating_before_untangle: usize,
    pub penetrating_after_untangle: usize,
    pub slenderize: SlenderizeReport,
    /// RMS distance of the tr-body's joints to R's (m).
    pub align_joint_rms_m: f32,
    pub garment_vertices: usize,
    pub garment_triangles: usize,
    pub body_vertices: usize,
    pub nan_rollbacks: u64,
    /// Garment vertices moved out of the body by the untangling before a step (total).
    pub untangled_vertices: u64,
    /// Vertices still inside the full skin after the drape, moved out through it.
    pub finish_pushed_vertices: usize,
    pub clamped_settings: Vec<&'static str>,
}

/// The result of a fit: the garment on T (positions changed, rest state untouched), its
/// per-triangle strain (garment triangle order), T's skinned mesh, and the report.
pub struct FitOutcome {
    pub garment: Garment,
    pub eta: Vec<[f32; 2]>,
    pub body: TriMesh,
    pub body_normals: Vec<Vec3>,
    pub report: FitReport,
}

/// A garment vertex farther than this from T's skin (m) is off the body; more than 2% of
/// them means the garment slid or was pushed off (a fit that cannot be judged by strain).
pub const OFF_BODY: f32 = 0.15;

/// Depth (m) past which a garment vertex inside the tr-body asks for slenderizing.
const DEEP: f32 = 0.01;

fn say(opts: &FitOptions, msg: impl FnOnce() -> String) {
    if opts.progress {
        crate::progress::log(format!("fit: {}", msg()));
    }
}

/// Stage 2: thins the tr-body (thickness 0.95, then 0.9) when it intersects itself more
/// than T's rest mesh does or more than 0.5% of the garment's vertices are deep inside it.
fn slenderize(
    driver: &mut BodyDriver,
    alignment: &Alignment,
    garment: &[Vec3],
    target_rest_intersections: usize,
    enabled: bool,
) -> SlenderizeReport {
    let state = |t: f32| BodyState {
        pose: alignment.pose,
        length: alignment.length,
        thickness: t,
    };
    let measure = |driver: &mut BodyDriver, t: f32| {
        driver.apply(&state(t));
        let mesh = driver.mesh();
        let si = crate::avatar::measure::self_intersections(&mesh);
        let deep = InsideProbe::new(&mesh).count(garment, DEEP).penetrating;
        (si, deep)
    };
    let (si0, deep0) = measure(driver, 1.0);
    let limit = garment.len() / 200;
    let needs = |si: usize, deep: usize| si > target_rest_intersections || deep > limit;
    let mut r = SlenderizeReport {
        thickness: 1.0,
        target_self_intersections: target_rest_intersections,
        tr_body_self_intersections: si0,
        tr_body_self_intersections_after: si0,
        deep_garment_vertices: deep0,
        deep_garment_vertices_after: deep0,
    };
    if enabled && needs(si0, deep0) {
        for t in [0.95, MIN_THICKNESS] {
            let (si, deep) = measure(driver, t);
            r.thickness = t;
            r.tr_body_self_intersections_after = si;
            r.deep_garment_vertices_after = deep;
            if !needs(si, deep) {
                break;
            }
        }
    }
    driver.apply(&state(r.thickness));
    r
}

/// Joint rotation per restore step (degrees). Measured on the MakeHuman gym pose (arms
/// from the T-pose to overhead) at 7 garment sizes, 1000..2000 vertices: at 3° three of
/// the seven fits failed (a sleeve passed through its arm and the shirt came off, or
/// 98.7% of the triangles within the limits), at 2° one (a vertex inside the body).
pub const RESTORE_DEGREES_PER_STEP: f32 = 2.0;

/// The most restore steps a fit takes when asked (`--restore-steps`): 25× the automatic
/// schedule's 120, 1° per step over a full turn and then some; beyond it a fit would run
/// for hours rather than fit better.
pub const MAX_RESTORE_STEPS: usize = 3000;

/// Restore steps from the largest change: [`RESTORE_DEGREES_PER_STEP`] of joint rotation
/// or 1% of bone length per step, 15..120.
fn auto_restore_steps(from: &Alignment, to: &KinectPose) -> usize {
    let ang = from
        .pose
        .local
        .iter()
        .zip(&to.local)
        .map(|(a, b)| a.angle_between(*b))
        .fold(0.0f32, f32::max);
    let dl = from
        .length
        .iter()
        .map(|c| (c - 1.0).abs())
        .fold(0.0f32, f32::max);
    let root = from.pose.root.distance(to.root);
    let n = (ang.to_degrees() / RESTORE_DEGREES_PER_STEP)
        .max(dl / 0.01)
        .max(root / 0.01)
        .ceil();
    (n as usize).clamp(15, 120)
}

/// Fits `garment` (world positions on `reference` in its pose) onto `target` in its pose.
pub fn fit(
    garment: &Garment,
    reference: &Body,
    target: &Body,
    opts: &FitOptions,
) -> Result<FitOutcome> {
    garment.validate()?;
    let mut times = StageTimes::default();
    let mut report = FitReport {
        garment: garment.name.clone(),
        reference: reference.name.clone(),
        target: target.name.clone(),
        penetration_tolerance_m: PENETRATION_TOLERANCE,
        garment_vertices: garment.vertex_count(),
        garment_triangles: garment.triangles.len(),
        body_vertices: target.avatar.mesh.positions.len(),
        ..Default::default()
    };
    if !target.pose.is_finite() || !reference.pose.is_finite() {
        return Err(FitError::Input {
            field: "pose",
            what: "a body pose is not finite".into(),
        });
    }
    if let Some(n) = opts
        .restore_steps
        .filter(|n| !(1..=MAX_RESTORE_STEPS).contains(n))
    {
        return Err(FitError::Input {
            field: "restore_steps",
            what: format!("{n} is outside 1..={MAX_RESTORE_STEPS}"),
        });
    }
    if !(opts.restore_friction.is_finite() && opts.restore_friction >= 0.0) {
        return Err(FitError::Input {
            field: "restore_friction",
            what: format!(
                "{} is not a friction coefficient (≥ 0)",
                opts.restore_friction
            ),
        });
    }
    let material_area: f64 = garment.material_area() as f64;
    report.material_area_m2 = material_area;
    report.initial_area_change =
        (measure::world_area(&garment.positions, &garment.triangles) / material_area - 1.0) as f32;

    // 1. align
    let t0 = Instant::now();
    let alignment = align::align_with(&target.rest, &reference.rest, &reference.pose, opts.twist);
    report.align_joint_rms_m = alignment.joint_rms;
    let mut driver = BodyDriver::new(target, opts.collision_vertices)?;
    times.align = t0.elapsed().as_secs_f64();
    say(opts, || {
        format!(
            "align {} onto {}: joints within {:.1} mm RMS ({:.2} s)",
            target.name,
            reference.name,
            alignment.joint_rms * 1e3,
            times.align
        )
    });

    // 2. slenderize
    let t0 = Instant::now();
    let rest_si = crate::avatar::measure::self_intersections(&target.avatar.mesh);
    report.slenderize = slenderize(
        &mut driver,
        &alignment,
        &garment.positions,
        rest_si,
        opts.slenderize,
    );
    times.slenderize = t0.elapsed().as_secs_f64();
    say(opts, || {
        format!(
            "slenderize: thickness {:.2} (deep garment vertices {} → {}, tr-body self-intersections {} → {}) ({:.2} s)",
            report.slenderize.thickness,
            report.slenderize.deep_garment_vertices,
            report.slenderize.deep_garment_vertices_after,
            report.slenderize.tr_body_self_intersections,
            report.slenderize.tr_body_self_intersections_after,
            times.slenderize
        )
    });

    // 3. untangle on the static tr-body
    let t0 = Instant::now();
    let mut cloth = Cloth::new(garment, opts.density, opts.settings);
    report.clamped_settings = cloth.clamped_settings.clone();
    if !cloth.clamped_settings.is_empty() {
        eprintln!(
            "warning: fit: solver settings {} out of their safe range, reset to the defaults",
            cloth.clamped_settings.join(", ")
        );
    }
    cloth.v.fill(Vec3::ZERO);
    let mut sim = Simulation {
        cloth,
        driver,
        prev: Colliders::default(),
        cur: Colliders::default(),
        push_out: opts.untangle_by_orientation,
        pushed: 0,
        gravity: Vec3::from(opts.settings.gravity),
        hold_mirror: opts.hold_mirror_slip,
        frame: Quat::IDENTITY,
        skin_at: Vec::new(),
        skin_d: Vec::new(),
        grid: MeshGrid::default(),
        body_before: Vec::new(),
        x_before: Vec::new(),
    };
    sim.face(&alignment.pose);
    sim.driver.colliders(&mut sim.cur);
    sim.prev.copy_from(&sim.cur);
    report.penetrating_before_untangle = sim.penetrating();
    let (frames, _) = sim.settle(opts.untangle_frames, opts.settle_speed, true);
    report.frames_untangle = frames;
    report.penetrating_after_untangle = sim.penetrating();
    times.untangle = t0.elapsed().as_secs_f64();
    say(opts, || {
        format!(
            "untangle: {} → {} penetrating vertices in {frames} frames ({:.2} s)",
            report.penetrating_before_untangle, report.penetrating_after_untangle, times.untangle
        )
    });
    let stuck = report.penetrating_after_untangle > garment.vertex_count() / 100;

    // 4. restore T
    let t0 = Instant::now();
    if !stuck {
        let steps = opts
            .restore_steps
            .unwrap_or_else(|| auto_restore_steps(&alignment, &target.pose));
        let schedule =
            RestoreSchedule::new(alignment, report.slenderize.thickness, target.pose, steps);
        report.restore_steps = schedule.len();
        let per = opts.frames_per_restore_step.max(1);
        sim.cloth.settings.friction = opts.restore_friction;
        for k in 1..=schedule.len() {
            let st = schedule.state(k);
            sim.step_to(&st);
            for _ in 1..per {
                sim.step_static();
            }
            report.frames_restore += per;
        }
    }
    times.restore = t0.elapsed().as_secs_f64();
    say(opts, || {
        format!(
            "restore: {} steps, {} frames ({:.2} s)",
            report.restore_steps, report.frames_restore, times.restore
        )
    });

    // 5. drape on T
    let t0 = Instant::now();
    sim.cloth.settings.friction = opts.settings.friction;
    if !stuck {
        let (frames, _) = sim.settle(opts.drape_frames, opts.settle_speed, true);
        report.frames_drape = frames;
        // The solver's contact is a plane at the nearest body vertex and frames end on
        // the strain limit; what is left inside the full skin
        // (a few vertices at small features such as a hand against the hem, a few mm
        // deep) goes out through the nearest skin, the paper's orientation untangling.
        let mesh = sim.driver.mesh();
        let th = sim.cloth.settings.thickness;
        let probe = InsideProbe::new(&mesh);
        let push = |sim: &mut Simulation| {
            probe.push_out(
                &mut sim.cloth.x,
                &mut sim.cloth.v,
                PENETRATION_TOLERANCE * 0.5,
                th,
            )
        };
        report.finish_pushed_vertices = push(&mut sim);
        // A pushed vertex moved alone, its triangles stretched (gym pose: max stretch 0.38
        // out of a raised arm buried in the shoulder); one frame lets its neighbours follow,
        // then what that frame left inside goes out again.
        if report.finish_pushed_vertices > 0 {
            sim.step_static();
            report.finish_pushed_vertices += push(&mut sim);
        }
    }
    times.drape = t0.elapsed().as_secs_f64();
    say(opts, || {
        format!(
            "drape: {} frames ({:.2} s)",
            report.frames_drape, times.drape
        )
    });

    // 6. measure
    let t0 = Instant::now();
    let fit = sim.cloth.measure_strain();
    let lim = sim.cloth.settings.strain_limit;
    report.strain_limit = lim;
    report.max_stretch = fit.max_stretch;
    report.max_compression = fit.max_compression;
    report.mean_strain = fit.mean_strain;
    let mut eta = vec![[1.0f32; 2]; garment.triangles.len()];
    let mut inside = 0usize;
    for (k, e) in sim.cloth.eta.iter().enumerate() {
        eta[sim.cloth.tri_source[k] as usize] = *e;
        if e[0] - 1.0 <= lim[1] + 1e-3 && e[1] - 1.0 >= lim[0] - 1e-3 {
            inside += 1;
        }
    }
    report.within_limits_fraction = inside as f32 / sim.cloth.eta.len().max(1) as f32;
    let world = measure::world_area(&sim.cloth.x, &garment.triangles);
    report.world_area_m2 = world;
    report.world_area_change = (world / material_area - 1.0) as f32;
    let out = garment.moved_to(sim.cloth.x.clone());
    report.area_change = (out.material_area() as f64 / material_area - 1.0) as f32;
    let body = sim.driver.mesh();
    let pen = InsideProbe::new(&body).count(&sim.cloth.x, PENETRATION_TOLERANCE);
    report.penetrating_vertices = pen.penetrating;
    report.ambiguous_vertices = pen.ambiguous;
    let probe = InsideProbe::new(&body);
    report.off_body_vertices = sim
        .cloth
        .x
        .iter()
        .filter(|&&p| {
            probe
                .closest(p)
                .is_none_or(|(c, _)| c.distance(p) > OFF_BODY)
        })
        .count();
    report.nan_rollbacks = sim.cloth.nan_rollbacks;
    report.untangled_vertices = sim.pushed;
    times.measure = t0.elapsed().as_secs_f64();
    report.stages = times;

    let mut why = Vec::new();
    if stuck {
        why.push(format!(
            "untangling left {} of {} garment vertices inside the tr-body after {} frames: the garment is too small for this body",
            report.penetrating_after_untangle,
            garment.vertex_count(),
            report.frames_untangle
        ));
    }
    if report.off_body_vertices > garment.vertex_count() / 50 {
        why.push(format!(
            "the garment came off the body ({} of {} vertices end more than {:.0} cm from the skin)",
            report.off_body_vertices,
            garment.vertex_count(),
            OFF_BODY * 100.0
        ));
    }
    if report.penetrating_vertices > 0 {
        why.push(format!(
            "{} garment vertices end inside the body",
            report.penetrating_vertices
        ));
    }
    if report.within_limits_fraction < 0.99 {
        why.push(format!(
            "only {:.1}% of the triangles are within the strain limits",
            100.0 * report.within_limits_fraction
        ));
    }
    if report.area_change.abs() > 0.01 {
        why.push(format!(
            "the garment's material-space area (its grade) changed by {:+.1}%",
            100.0 * report.area_change
        ));
    }
    report.fitted = why.is_empty();
    report.failure = (!why.is_empty()).then(|| why.join("; "));
    say(opts, || {
        match &report.failure {
        None => format!(
            "fitted: grade kept (material area {:+.2}%), stretched {:+.2}% on the body, {:.1}% within limits, no penetration",
            100.0 * report.area_change,
            100.0 * report.world_area_change,
            100.0 * report.within_limits_fraction
        ),
        Some(f) => format!("not fitted: {f}"),
    }
    });

    Ok(FitOutcome {
        garment: out,
        eta,
        body_normals: sim.driver.skinner.normals.clone(),
        body,
        report,
    })
}

/// The demo's fast path: the default scene's garment (a T-shirt, grade M, made for the
/// standard body) fitted onto the user's avatar in its rest pose before motion drives
/// it. `garment_vertices` sets the resolution (the demo's cloth). Returns the fitted
/// garment (rest state = the M pattern, positions on `user`) and the report.
pub fn fit_default_scene(
    user: &Avatar,
    user_name: &str,
    garment_vertices: usize,
) -> Result<FitOutcome> {
    let standard = crate::measurements::Measurements::preset(crate::measurements::Preset::Standard);
    let reference = Body::at_rest(
        "standard",
        crate::avatar::body::build_parametric(&standard, crate::measurements::RestPose::A, 4000)?,
    );
    let garment = crate::garment::procedural::build(
        crate::garment::procedural::GarmentKind::Tshirt,
        crate::garment::Grade::M,
        &standard,
        garment_vertices,
    )?;
    let target = Body::at_rest(user_name, user.clone());
    let opts = FitOptions {
        restore_steps: Some(20),
        untangle_frames: (10, 60),
        drape_frames: (10, 60),
        ..FitOptions::default()
    };
    fit(&garment, &reference, &target, &opts)
}
