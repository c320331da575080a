//! `tryon bench garments` (issue 28): every garment the project can load, on real and
//! synthetic motion, on the parametric and the MakeHuman bodies, each run judged by the
//! same [`RunMetrics`] as `tryon simulate` ([`crate::bench::body_measure`]).
//!
//! - Garments ([`catalogue`]): the procedural set at grade M, every Berkeley garment
//!   (`garments/berkeley/Garments/*/{isotropic,coarse}/`, the combined OBJ) and every
//!   MakeHuman garment (`garments/makehuman/*/*.mhclo`), at 2K simulated vertices and at the
//!   file's own resolution where that is more.
//! - Motions: the synthetic walk, turn, arm-swing, squat and cross-arms (their recordings),
//!   a noisy walk as a plain MCAP, the CMU BVH walks, the Kinect v2 CSVs and the KERAAL
//!   Kinect captures, imported on load.
//! - Bodies: the parametric standard and strong bodies, and the MakeHuman body.
//! - The default scene (T-shirt, walk) at 1, 2, 4 and 6 poses per cloth step, each against
//!   the every-pose run's last frame (`rms_vs_every_pose_mm`).
//!
//! Every run is a scene ([`Scene`]) run as `tryon simulate` runs it: settled on the rest
//! body ([`crate::drive::SETTLE_FRAMES`]), then stepped; only the step is timed. What the
//! assets folder lacks is skipped, with a line saying why.

mod sheet;

use super::body_measure::{rms_distance, RunMetrics};
use super::Result;
use crate::measurements::Preset;
use crate::progress::Progress;
use crate::scene::{AvatarKind, Scene};
use crate::simulate::Prepared;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Simulated vertices of the "2K" runs.
pub const VERTICES_2K: usize = 2000;

/// Poses per cloth step of the frame-rate runs (issue 28, item 3).
pub const POSES_PER_STEP: [usize; 4] = [1, 2, 4, 6];

/// One garment of the matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct GarmentCase {
    /// The procedural kind, or `berkeley/STEM`, `makehuman/STEM` for a file.
    pub name: String,
    /// procedural, berkeley or makehuman.
    pub source: &'static str,
    /// The procedural kind (tshirt, long-sleeve, pants, skirt), or the file.
    pub kind: Option<String>,
    pub file: Option<PathBuf>,
    /// Simulated vertices asked for (a file with more is downsampled to it).
    pub vertices: usize,
}

/// One motion of the matrix: what a scene's `[body] motion` says.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionCase {
    pub name: String,
    /// synthetic, mcap, bvh, kinect-csv or keraal.
    pub source: &'static str,
    pub value: String,
}

/// One body of the matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyCase {
    pub name: &'static str,
    pub preset: Preset,
    pub avatar: AvatarKind,
}

pub const STANDARD: BodyCase = BodyCase {
    name: "standard",
    preset: Preset::Standard,
    avatar: AvatarKind::Parametric,
};
pub const STRONG: BodyCase = BodyCase {
    name: "strong",
    preset: Preset::Strong,
    avatar: AvatarKind::Parametric,
};
/// A body a fixed-size garment too small for the standard one may be tried on instead
/// ([`sized_body`]).
pub const SLIM: BodyCase = BodyCase {
    name: "slim",
    preset: Preset::Slim,
    avatar: AvatarKind::Parametric,
};
pub const MAKEHUMAN: BodyCase = BodyCase {
    name: "makehuman",
    preset: Preset::Standard,
    avatar: AvatarKind::MakeHuman,
};

/// One run: a garment on a body moved by a motion, `motion_frames` frames of it at
/// `poses_per_step` per cloth step.
#[derive(Clone, Debug, PartialEq)]
pub struct RunCase {
    pub garment: GarmentCase,
    pub motion: MotionCase,
    pub body: BodyCase,
    pub poses_per_step: usize,
    pub motion_frames: usize,
}

impl RunCase {
    /// The scene this run is.
    pub fn scene(&self) -> Scene {
        let mut s = Scene {
            name: self.label(),
            frames: self.motion_frames,
            ..Default::default()
        };
        s.body.preset = self.body.preset;
        s.body.avatar = self.body.avatar;
        s.body.motion = self.motion.value.clone();
        s.garment.vertices = self.garment.vertices;
        s.garment.file = self.garment.file.clone();
        if let Some(k) = &self.garment.kind {
            s.garment.kind = k.clone();
        }
        s
    }

    /// `garment@vertices / motion / body (k poses per step)`.
    pub fn label(&self) -> String {
        let k = if self.poses_per_step > 1 {
            format!(" ({} poses/step)", self.poses_per_step)
        } else {
            String::new()
        };
        format!(
            "{}@{} / {} / {}{k}",
            self.garment.name, self.garment.vertices, self.motion.name, self.body.name
        )
    }
}

/// The parametric body a garment file is tried on: the standard one where its waistband
/// fits it ([`crate::fit::ease::WaistEase::fits`]), else the one of slim, standard and
/// strong that gives it the most ease (a garment of fixed size is tried on a body of its
/// size: on one it is too small for, it can only be over-stretched or cut in, whatever the
/// solver does). Tops, procedural garments (cut for the body) and garments that do not
/// load: standard.
pub fn sized_body(g: &GarmentCase, m: &MotionCase, frames: usize) -> BodyCase {
    if g.file.is_none() {
        return STANDARD;
    }
    let ease = |b: BodyCase| {
        let case = RunCase {
            garment: g.clone(),
            motion: m.clone(),
            body: b,
            poses_per_step: 1,
            motion_frames: frames,
        };
        let scene = case.scene();
        let e = scene.waist_ease_at_rest().ok().flatten()?;
        Some((e.fits(scene.solver.strain_limit[1]), e.ease))
    };
    match ease(STANDARD) {
        None | Some((true, _)) => STANDARD,
        Some((false, e0)) => {
            [SLIM, STRONG]
                .into_iter()
                .filter_map(|b| ease(b).map(|e| (b, e.1)))
                .fold(
                    (STANDARD, e0),
                    |best, c| if c.1 > best.1 { c } else { best },
                )
                .0
        }
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct GarmentsPlan {
    pub quick: bool,
    pub runs: Vec<RunCase>,
    /// What the assets folder lacked, each with why.
    pub skipped: Vec<String>,
    /// Where the contact sheets go (None: no pictures).
    pub pictures: Option<PathBuf>,
    /// Also run the peer solver (rapier-cloth-core) on the every-pose default scene, for
    /// the ratio of its time to ours.
    pub peer: bool,
}

/// Everything the matrix is made of.
#[derive(Clone, Debug, Default)]
pub struct Catalogue {
    pub garments: Vec<GarmentCase>,
    pub motions: Vec<MotionCase>,
    pub bodies: Vec<BodyCase>,
    pub skipped: Vec<String>,
}

fn sorted_files(dir: &Path, keep: impl Fn(&str) -> bool) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| keep(&n.to_string_lossy())))
        .collect();
    v.sort();
    v
}

fn sorted_dirs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    v.sort();
    v
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Vertices of a garment file as loaded (welded), or None when it does not load.
fn file_vertices(p: &Path) -> std::result::Result<usize, String> {
    crate::garment::load(p, None)
        .map(|g| g.vertex_count())
        .map_err(|e| e.to_string())
}

/// The garments, motions and bodies there are: the built-in ones, and those of the assets
/// folder ([`crate::assets`]) where it has them.
pub fn catalogue() -> Catalogue {
    let mut c = Catalogue::default();
    for kind in ["tshirt", "long-sleeve", "pants", "skirt"] {
        c.garments.push(GarmentCase {
            name: kind.into(),
            source: "procedural",
            kind: Some(kind.into()),
            file: None,
            vertices: VERTICES_2K,
        });
    }
    let add_file = |c: &mut Catalogue, p: PathBuf, source: &'static str| match file_vertices(&p) {
        Ok(n) => {
            // 2K simulated (a coarse file refined, a fine one downsampled), and the file's
            // own resolution.
            for vertices in [VERTICES_2K, n] {
                if c.garments
                    .iter()
                    .any(|g| g.file.as_ref() == Some(&p) && g.vertices == vertices)
                {
                    continue;
                }
                c.garments.push(GarmentCase {
                    name: format!("{source}/{}", stem(&p)),
                    source,
                    kind: None,
                    file: Some(p.clone()),
                    vertices,
                });
            }
        }
        Err(e) => c.skipped.push(format!("garment {}: {e}", p.display())),
    };
    match crate::assets::find("garments/berkeley/Garments") {
        Some(dir) => {
            let kinds = sorted_dirs(&dir);
            for k in kinds {
                for res in ["isotropic", "coarse"] {
                    for f in sorted_files(&k.join(res), |n| {
                        n.ends_with(".obj") && !n.ends_with("-m.obj") && !n.ends_with("-w.obj")
                    }) {
                        add_file(&mut c, f, "berkeley");
                    }
                }
            }
        }
        None => c
            .skipped
            .push(skip("garments/berkeley/Garments", "Berkeley garments")),
    }
    match crate::assets::find("garments/makehuman") {
        Some(dir) => {
            let subs = sorted_dirs(&dir);
            for s in subs {
                for f in sorted_files(&s, |n| n.ends_with(".mhclo")) {
                    add_file(&mut c, f, "makehuman");
                }
            }
        }
        None => c
            .skipped
            .push(skip("garments/makehuman", "MakeHuman garments")),
    }
    for m in ["walk", "turn", "arm-swing", "squat", "cross-arms"] {
        c.motions.push(MotionCase {
            name: m.into(),
            source: "synthetic",
            value: m.into(),
        });
    }
    let noisy = crate::recording::builtin_recording("walk-noisy");
    if noisy.is_file() {
        c.motions.push(MotionCase {
            name: "walk-noisy".into(),
            source: "mcap",
            value: noisy.to_string_lossy().into_owned(),
        });
    }
    for (rel, source, keep) in [
        (
            "mocap/bvh/cmu",
            "bvh",
            (|n: &str| n.ends_with(".bvh")) as fn(&str) -> bool,
        ),
        ("mocap/kinect_v2/labanotation", "kinect-csv", |n: &str| {
            n.ends_with(".csv")
        }),
        ("mocap/kinect_v2/keraal", "keraal", |n: &str| {
            n.starts_with("G3-Kinect-") && n.ends_with(".txt")
        }),
    ] {
        match crate::assets::find(rel) {
            Some(dir) => {
                for f in sorted_files(&dir, keep) {
                    c.motions.push(MotionCase {
                        name: stem(&f),
                        source,
                        value: f.to_string_lossy().into_owned(),
                    });
                }
            }
            None => c.skipped.push(skip(rel, "captures")),
        }
    }
    c.bodies = vec![STANDARD, STRONG];
    match crate::assets::find("bodies/makehuman/rig.cmu_mb.json") {
        Some(_) => c.bodies.push(MAKEHUMAN),
        None => c
            .skipped
            .push(skip("bodies/makehuman", "the MakeHuman body")),
    }
    c
}

fn skip(rel: &str, what: &str) -> String {
    crate::assets::skip_reason(rel)
        .map(|why| format!("{what}: {why}"))
        .unwrap_or_else(|| format!("{what}: {rel} not found under the assets folder"))
}

impl GarmentsPlan {
    /// `quick`: every garment once (at 2K or its own, smaller, size), the motions taken in
    /// turn so that every motion source is in it, 45 frames, each on the standard body or
    /// the one its waistband fits ([`sized_body`]), and one on the strong and one on the
    /// MakeHuman body; full: every garment at every resolution on every motion on that
    /// body (90 frames or the motion's length), and every garment on the walk on the
    /// strong and MakeHuman bodies (where it may not fit: `fits` says). Both run
    /// the default scene at 1, 2, 4 and 6 poses per step (48 frames quick, 96 full).
    pub fn new(quick: bool, frames: Option<usize>) -> GarmentsPlan {
        let c = catalogue();
        let frames_each = frames.unwrap_or(if quick { 45 } else { 90 });
        let mut runs = Vec::new();
        let walk = c.motions[0].clone();
        let tshirt = c.garments[0].clone();
        let pose_frames = frames.map_or(if quick { 48 } else { 96 }, |f| f.div_ceil(12) * 12);
        for k in POSES_PER_STEP {
            runs.push(RunCase {
                garment: tshirt.clone(),
                motion: walk.clone(),
                body: STANDARD,
                poses_per_step: k,
                motion_frames: pose_frames,
            });
        }
        let run = |g: &GarmentCase, m: &MotionCase, b: BodyCase| RunCase {
            garment: g.clone(),
            motion: m.clone(),
            body: b,
            poses_per_step: 1,
            motion_frames: frames_each,
        };
        if quick {
            // One garment per row, the motions in turn (real captures first, so the four
            // real sources are all in even with few garments).
            let mut order: Vec<&MotionCase> = Vec::new();
            for src in ["bvh", "kinect-csv", "keraal", "mcap", "synthetic"] {
                order.extend(c.motions.iter().filter(|m| m.source == src).take(1));
            }
            let rest: Vec<&MotionCase> = c.motions.iter().filter(|m| !order.contains(m)).collect();
            order.extend(rest);
            // Each garment once: its first (2K or smaller) resolution.
            let mut garments: Vec<&GarmentCase> = Vec::new();
            for g in &c.garments {
                if !garments
                    .iter()
                    .any(|h| h.name == g.name && h.source == g.source)
                {
                    garments.push(g);
                }
            }
            for (i, g) in garments.iter().enumerate() {
                // The T-shirt walks in the frame-rate runs already: it takes the first
                // recording that is not synthetic.
                let m = order[i % order.len()];
                runs.push(run(g, m, sized_body(g, m, frames_each)));
            }
            runs.push(run(&tshirt, &walk, STRONG));
            if c.bodies.contains(&MAKEHUMAN) {
                let g = c
                    .garments
                    .iter()
                    .find(|g| g.source == "makehuman")
                    .unwrap_or(&tshirt);
                runs.push(run(g, &walk, MAKEHUMAN));
            }
        } else {
            for g in &c.garments {
                let own = sized_body(g, &walk, frames_each);
                for m in &c.motions {
                    runs.push(run(g, m, own));
                }
            }
            for b in c.bodies.iter().filter(|b| **b != STANDARD) {
                for g in &c.garments {
                    runs.push(run(g, &walk, *b));
                }
            }
        }
        GarmentsPlan {
            quick,
            runs,
            skipped: c.skipped,
            pictures: None,
            peer: true,
        }
    }
}

/// One finished run.
struct Done {
    case: RunCase,
    metrics: RunMetrics,
    simulated_vertices: usize,
    x_last: Vec<glam::Vec3>,
    rms_mm: Option<f32>,
    /// Legwear: its waistband against the body, and whether it fits it.
    waist_ease: Option<crate::fit::ease::WaistEase>,
    fits: Option<bool>,
    seconds: f64,
    picture: Option<crate::render::RenderFrame>,
}

fn run_one(case: &RunCase, draw: bool) -> Result<Done> {
    let t0 = Instant::now();
    let scene = case.scene();
    let mut p = Prepared::new(&scene)?;
    p.settle(crate::drive::SETTLE_FRAMES);
    let mut meter = p.start_meter();
    let k = case.poses_per_step.max(1);
    let steps = case.motion_frames.div_ceil(k).max(1);
    for _ in 0..steps {
        let t = Instant::now();
        p.step_poses(k);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        p.meter_frame(&mut meter, ms);
    }
    let metrics = p.finish_meter(meter);
    let simulated_vertices = p
        .cloth
        .driver()
        .map_or(p.cloth.vertex_count(), |d| d.vertices());
    let picture = draw.then(|| sheet::frame_of(&p, case, &metrics));
    let hi = p.cloth.settings.strain_limit[1];
    Ok(Done {
        case: case.clone(),
        metrics,
        simulated_vertices,
        x_last: p.cloth.x.clone(),
        rms_mm: None,
        waist_ease: p.waist_ease,
        fits: p.waist_ease.map(|e| e.fits(hi)),
        seconds: t0.elapsed().as_secs_f64(),
        picture,
    })
}

fn run_json(d: &Done, picture: Option<(String, usize)>) -> Value {
    let m = &d.metrics;
    let mut v = json!({
        "garment": d.case.garment.name,
        "garment_source": d.case.garment.source,
        "garment_file": d.case.garment.file,
        "motion": d.case.motion.name,
        "motion_source": d.case.motion.source,
        "body": d.case.body.name,
        "simulated_vertices": d.simulated_vertices,
        "poses_per_step": d.case.poses_per_step,
        "stayed_on": m.stayed_on,
        "within_limits_fraction": m.within_limits_fraction,
        "max_strain": m.max_strain,
        "penetrating_vertices_last": m.penetrating_vertices_last,
        "pinched_vertices_last": m.pinched_vertices_last,
        "median_ms_per_frame": m.median_ms_per_frame,
        "motion_frames": d.case.motion_frames,
        "steps": m.frames,
        "anchor_joint": m.anchor_joint,
        "centroid_drift_max_m": m.centroid_drift_max_m,
        "off_body_fraction": m.off_body_fraction,
        "first_frame_off": m.first_frame_off,
        "waist_ease": d.waist_ease,
        "fits": d.fits,
        "seconds": d.seconds,
    });
    if d.case.poses_per_step > 1 {
        v["rms_vs_every_pose_mm"] = json!(d.rms_mm);
    }
    if let Some((sheet, index)) = picture {
        v["picture"] = json!({ "sheet": sheet, "index": index });
    }
    v
}

/// Whether a run meets issue 28's targets: stays on, ≥ 99.9% of the triangles within the
/// limits on every frame, no penetrating vertex that is not pinched.
pub fn meets_targets(v: &Value) -> bool {
    v["stayed_on"] == true
        && v["within_limits_fraction"].as_f64().unwrap_or(0.0) >= 0.999
        && v["penetrating_vertices_last"].as_u64().unwrap_or(u64::MAX)
            <= v["pinched_vertices_last"].as_u64().unwrap_or(0)
}

/// Runs the plan; returns the report object (`runs`, `errors`, `skipped`, `summary`).
pub fn run(plan: &GarmentsPlan) -> Result<Value> {
    let t0 = Instant::now();
    for s in &plan.skipped {
        crate::progress::log(format!("bench garments: skipped {s}"));
    }
    let bar = Progress::new(plan.runs.len() as u64, "bench garments");
    let mut done: Vec<Done> = Vec::new();
    let mut errors = Vec::new();
    for case in &plan.runs {
        bar.set_message(case.label());
        match run_one(case, plan.pictures.is_some()) {
            Ok(mut d) => {
                if d.case.poses_per_step > 1 {
                    d.rms_mm = done
                        .iter()
                        .find(|e| {
                            e.case.poses_per_step == 1
                                && e.case.garment == d.case.garment
                                && e.case.motion == d.case.motion
                                && e.case.body == d.case.body
                                && e.case.motion_frames == d.case.motion_frames
                        })
                        .map(|e| 1e3 * rms_distance(&e.x_last, &d.x_last));
                }
                let m = &d.metrics;
                bar.println(format!(
                    "  {}: {} · within {:.1}% · max strain {:.3} · {} penetrating ({} pinched) · {:.1} ms/frame{}{}",
                    case.label(),
                    if m.stayed_on { "stayed on" } else { "CAME OFF" },
                    100.0 * m.within_limits_fraction,
                    m.max_strain,
                    m.penetrating_vertices_last,
                    m.pinched_vertices_last,
                    m.median_ms_per_frame,
                    d.rms_mm.map_or(String::new(), |r| format!(" · {r:.1} mm from every pose")),
                    match (d.fits, d.waist_ease) {
                        (Some(false), Some(e)) => format!(
                            " · waistband {:.0}% too small for this body",
                            -100.0 * e.ease
                        ),
                        _ => String::new(),
                    },
                ));
                done.push(d);
            }
            Err(e) => {
                bar.println(format!("  {}: FAILED to run: {e}", case.label()));
                errors.push(json!({ "run": case.label(), "error": e.to_string() }));
            }
        }
        bar.inc();
    }
    bar.finish();
    let mut pictures = vec![None; done.len()];
    let mut sheets = Vec::new();
    if let Some(dir) = &plan.pictures {
        match sheet::write_sheets(dir, &done) {
            Ok((files, at)) => {
                sheets = files;
                pictures = at;
            }
            Err(e) => crate::progress::log(format!("bench garments: no contact sheet: {e}")),
        }
    }
    let runs: Vec<Value> = done
        .iter()
        .zip(pictures)
        .map(|(d, p)| run_json(d, p))
        .collect();
    let peer = if plan.peer {
        peer_ratio(&done).unwrap_or_else(|e| json!({ "error": e.to_string() }))
    } else {
        Value::Null
    };
    Ok(json!({
        "bench": "garments",
        "quick": plan.quick,
        "seconds": t0.elapsed().as_secs_f64(),
        "summary": summary(&runs, errors.len()),
        "peer": peer,
        "targets": {
            "stayed_on": "centroid within 10 cm of its start in the anchor joint's frame (SpineMid: tops and dresses, SpineBase: legwear); at most 1% of the vertices ever more than 15 cm farther from the body than at rest",
            "within_limits": ">= 99.9% of the triangles within [-10%, +10%] (1e-3 tolerance) on every frame",
            "penetration": "no vertex inside the closed body mesh (winding number) that the body does not pinch",
            "speed": "median <= 5 ms per frame at 2K vertices, one core",
            "poses_per_step": "each stays on, last frame within 20 mm RMS of the every-pose run",
        },
        "skipped": plan.skipped,
        "errors": errors,
        "contact_sheets": sheets,
        "runs": runs,
    }))
}

/// The peer solver (rapier-cloth-core, 8 iterations, our substeps and contact) on the
/// first every-pose procedural T-shirt run's scene, unsettled as in `bench sim`: its
/// median ms per frame and the ratio to ours on that run.
fn peer_ratio(done: &[Done]) -> Result<Value> {
    let Some(d) = done
        .iter()
        .find(|d| d.case.poses_per_step == 1 && d.case.garment.source == "procedural")
    else {
        return Ok(Value::Null);
    };
    let scene = d.case.scene();
    let p = Prepared::new(&scene)?;
    let density = scene.fabric()?.density;
    let s = p.cloth.settings;
    let mut motion = p.motion;
    let frames = d.case.motion_frames;
    let r = crate::bench::peer::run(
        &p.garment,
        motion.as_mut(),
        &s,
        density,
        frames,
        s.substeps,
        8,
        &[],
    )?;
    let mut ms = r.frame_ms.clone();
    let peer_ms = crate::stats::midpoint_median(&mut ms);
    let ours = d.metrics.median_ms_per_frame;
    Ok(json!({
        "solver": "rapier-cloth-core",
        "run": d.case.label(),
        "frames": frames,
        "median_ms_per_frame": peer_ms,
        "ours_median_ms_per_frame": ours,
        "peer_to_ours": if ours > 0.0 { peer_ms / ours } else { f64::NAN },
        "failed_substeps": r.failed_substeps,
    }))
}

/// Counts over the runs: how many, how many stayed on, within the limits, met every
/// target; the median ms per frame of the 2K runs.
fn summary(runs: &[Value], errors: usize) -> Value {
    let count = |f: &dyn Fn(&Value) -> bool| runs.iter().filter(|r| f(r)).count();
    let mut ms_2k: Vec<f64> = runs
        .iter()
        .filter(|r| {
            (1500..=2500).contains(&r["simulated_vertices"].as_u64().unwrap_or(0))
                && r["poses_per_step"] == 1
        })
        .filter_map(|r| r["median_ms_per_frame"].as_f64())
        .collect();
    let rms: Vec<f64> = runs
        .iter()
        .filter_map(|r| r["rms_vs_every_pose_mm"].as_f64())
        .collect();
    json!({
        "runs": runs.len(),
        "errors": errors,
        "stayed_on": count(&|r| r["stayed_on"] == true),
        "within_limits": count(&|r| r["within_limits_fraction"].as_f64().unwrap_or(0.0) >= 0.999),
        "no_unpinched_penetration": count(&|r| {
            r["penetrating_vertices_last"].as_u64() <= r["pinched_vertices_last"].as_u64()
        }),
        "met_all_targets": count(&|r| meets_targets(r)),
        "median_ms_per_frame_2k": crate::stats::midpoint_median(&mut ms_2k),
        "rms_vs_every_pose_mm_max": rms.iter().cloned().fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v)))),
        "garment_sources": distinct(runs, "garment_source"),
        "motion_sources": distinct(runs, "motion_source"),
        "bodies": distinct(runs, "body"),
    })
}

fn distinct(runs: &[Value], key: &str) -> Vec<String> {
    let mut v: Vec<String> = runs
        .iter()
        .filter_map(|r| r[key].as_str().map(String::from))
        .collect();
    v.sort();
    v.dedup();
    v
}

/// The report as lines of text (what the command prints without `--json`).
pub fn table(report: &Value) -> String {
    let mut s = String::new();
    for r in report["runs"].as_array().into_iter().flatten() {
        s.push_str(&format!(
            "{:<22} {:<10} {:<24} {:<10} {:<10} {:>5} {:>2} {:<4} {:>6.1}% {:>7.3} {:>4}/{:<4} {:>8.1} ms{}\n",
            r["garment"].as_str().unwrap_or("?"),
            r["garment_source"].as_str().unwrap_or("?"),
            r["motion"].as_str().unwrap_or("?"),
            r["motion_source"].as_str().unwrap_or("?"),
            r["body"].as_str().unwrap_or("?"),
            r["simulated_vertices"],
            r["poses_per_step"],
            if r["stayed_on"] == true { "on" } else { "OFF" },
            100.0 * r["within_limits_fraction"].as_f64().unwrap_or(0.0),
            r["max_strain"].as_f64().unwrap_or(f64::NAN),
            r["penetrating_vertices_last"],
            r["pinched_vertices_last"],
            r["median_ms_per_frame"].as_f64().unwrap_or(f64::NAN),
            r["rms_vs_every_pose_mm"]
                .as_f64()
                .map_or(String::new(), |v| format!("  {v:.1} mm vs every pose")),
        ));
    }
    let sm = &report["summary"];
    s.push_str(&format!(
        "{} runs ({} errors): {} stayed on, {} within the limits, {} met every target; 2K median {:.1} ms/frame; {:.0} s\n",
        sm["runs"], sm["errors"], sm["stayed_on"], sm["within_limits"], sm["met_all_targets"],
        sm["median_ms_per_frame_2k"].as_f64().unwrap_or(f64::NAN),
        report["seconds"].as_f64().unwrap_or(0.0)
    ));
    for f in report["contact_sheets"].as_array().into_iter().flatten() {
        s.push_str(&format!("contact sheet: {}\n", f.as_str().unwrap_or("?")));
    }
    s
}
