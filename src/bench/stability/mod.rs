//! `tryon bench stability`: named stiff and extreme cases, each judged by the same five
//! criteria (issue 8):
//!
//! 1. no NaN or Inf, ever (positions, velocities; solver rollbacks are counted too);
//! 2. vertex speeds stay bounded: the per-frame speed |Δx|/dt of every vertex stays below
//!    `2 × (fastest body point that frame) + 5 m/s`;
//! 3. kinetic energy returns near its baseline within one second (30 frames) after the
//!    event ends: KE ≤ 2·baseline + ½·M·(0.1 m/s)², baseline = median KE of the 10 frames
//!    before the event (0 when the event is the start);
//! 4. penetrating vertices fall below 1% within 30 frames after the event ends and are
//!    below 1% on the last frame: vertices deeper than 1 mm inside the body (behind the
//!    nearest body vertex's tangent plane, and inside the closed body mesh by its winding
//!    number; inside a capsule without a mesh), not counting those the body pinches
//!    itself ([`PinchTest`]: where it overlaps or closes a crevice on the cloth, no
//!    place outside it exists), which are reported apart;
//! 5. on the last frame at least 99% of the triangles are inside the strain limits
//!    (1e-3 tolerance, as `cloth::strain::measure`);
//! 6. the garment is still on the body on the last frame: at most 2% of its vertices are
//!    farther than [`OFF_BODY`] from it (a shirt that slid off and fell meets 1 to 5).
//!
//! Every case runs the same timeline: the body stands in the A pose (`settle`), the event
//! happens, then the body holds its last pose for the recovery window. Bodies come from
//! joint trajectories through the cleaner and the retargeter ([`super::body`]).

use super::body::{self, aim_arm, rotate_subtree, Joints, PoseDriven, StreamStats};
use crate::cloth::collision::{CapsuleQ, Colliders};
use crate::cloth::{Cloth, SolverSettings};
use crate::garment::procedural::{build, GarmentKind};
use crate::garment::{Garment, Grade};
use crate::measurements::{Measurements, Preset, RestPose};
use crate::motion::WalkingCapsules;
use crate::progress::Progress;
use crate::simulate::Prepared;
use crate::skeleton::Joint;
use crate::stats::median;
use glam::{Quat, Vec2, Vec3};
use serde_json::{json, Value};
use std::time::Instant;

mod cases;
pub use cases::cases;

/// Frame rate of every case (the sensor's).
pub const RATE_HZ: f32 = 30.0;
/// Recovery window after an event, frames (one second).
pub const RECOVERY_FRAMES: usize = 30;
/// A garment vertex farther than this from the body is off it (m).
pub const OFF_BODY: f32 = 0.15;

pub use super::body_measure::{strain_ok_fraction, PinchTest, PINCH_REACH};

/// Sizes of a stability run.
#[derive(Clone, Debug)]
pub struct StabilityPlan {
    pub vertices: usize,
    /// Frames standing still before the event.
    pub settle: usize,
    /// Frames of walking (walk-based cases).
    pub walk: usize,
    /// Frames of a pose transition (crossed arms, squat, arms overhead).
    pub transition: usize,
    /// The skinned avatar instead of the capsule stand-in; both run the built-in scenes'
    /// settings (`SolverSettings::on_avatar`).
    pub avatar: bool,
    /// Run only the cases whose name contains one of these (empty: every case).
    pub only: Vec<String>,
    /// Draw each case's last frame (body and strain-coloured garment) as
    /// `<dir>/<case>.png`.
    pub pictures: Option<std::path::PathBuf>,
}

impl StabilityPlan {
    /// Whether the plan runs the case `name`.
    pub fn runs(&self, name: &str) -> bool {
        self.only.is_empty() || self.only.iter().any(|o| name.contains(o.as_str()))
    }

    pub fn quick() -> Self {
        StabilityPlan {
            vertices: 500,
            settle: 15,
            walk: 20,
            transition: 15,
            avatar: true,
            only: Vec::new(),
            pictures: None,
        }
    }
    pub fn full() -> Self {
        StabilityPlan {
            vertices: 2000,
            settle: 30,
            walk: 60,
            transition: 30,
            avatar: true,
            only: Vec::new(),
            pictures: None,
        }
    }
}

/// The names of the cases, in run order.
pub const CASES: [&str; 13] = [
    "control-standing-still",
    "inextensible-1pct",
    "very-stiff-bending",
    "one-substep-per-frame",
    "arm-swing-4x-speed",
    "body-jumps-1m-in-one-frame",
    "turn-180-in-one-frame",
    "crossed-arms-pinch",
    "deep-squat",
    "arms-overhead",
    "garment-starts-3cm-inside",
    "degenerate-triangles",
    "bad-stream-nan-zero-quat-1s-lost",
];

/// One case, ready to run.
pub struct Case {
    pub name: &'static str,
    pub what: &'static str,
    pub settings: SolverSettings,
    pub garment: Garment,
    /// The skinned avatar (mesh collider) instead of the capsule body.
    pub avatar: bool,
    /// Retargeted poses per frame (index = frame, time = index / RATE_HZ).
    pub poses: Vec<crate::avatar::lbs::JointPose>,
    pub stream: StreamStats,
    /// Event frames [start, end).
    pub event: (usize, usize),
    /// Start the garment this deep inside the body's skin (m; 0: as built). On the
    /// avatar it is applied against its mesh at the first frame, see [`sink_into_mesh`].
    pub start_inside: f32,
    pub frames: usize,
}

/// The garment moved so that every vertex near the body sits `depth` inside its nearest
/// capsule surface (the body of the rest pose).
pub fn inside_body(g: &Garment, m: &Measurements, rest: &Joints, depth: f32) -> Garment {
    let mut caps = Vec::new();
    let mut tmp = Vec::new();
    body::body_capsules(m, rest, rest, false, &mut tmp, &mut caps);
    let qs: Vec<CapsuleQ> = caps.iter().map(|c| CapsuleQ::new(c, 0.0)).collect();
    let mut out = g.clone();
    for p in &mut out.positions {
        let best = qs
            .iter()
            .map(|q| {
                let (_, c, r) = q.closest(*p);
                ((*p - c).length() - r, c, r)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((d, c, r)) = best {
            let n = (*p - c).normalize_or_zero();
            if d < 0.05 && n != Vec3::ZERO {
                *p = c + n * (r - depth).max(0.005);
            }
        }
    }
    out
}

/// Moves every garment vertex within 5 cm of the skin to `depth` inside it, along the
/// normal of its nearest body vertex (the mesh collider's own notion of inside).
pub fn sink_into_mesh(x: &mut [Vec3], body: &Colliders, depth: f32) {
    let Some((m, n)) = &body.mesh else { return };
    for p in x {
        let near = m.positions.iter().enumerate().min_by(|a, b| {
            a.1.distance_squared(*p)
                .total_cmp(&b.1.distance_squared(*p))
        });
        if let Some((j, q)) = near {
            let sd = (*p - *q).dot(n[j]);
            if sd < 0.05 {
                *p -= n[j] * (sd + depth);
            }
        }
    }
}

/// Splits every `every`-th triangle into three around a point `eps` of the way from its
/// first edge to the opposite corner: one near-zero-area sliver (area ratio `eps`) and two
/// ordinary triangles, rest and world shapes consistent (no T-junctions).
pub fn with_slivers(g: &Garment, every: usize, eps: f32) -> Garment {
    let mut out = g.clone();
    out.triangles.clear();
    out.tri_uv.clear();
    out.tri_panel.clear();
    let w = [(1.0 - eps) * 0.5, (1.0 - eps) * 0.5, eps];
    for (t, &[a, b, c]) in g.triangles.iter().enumerate() {
        let uv = g.tri_uv[t];
        let pan = g.tri_panel[t];
        if t % every.max(1) != every.max(1) / 2 {
            out.triangles.push([a, b, c]);
            out.tri_uv.push(uv);
            out.tri_panel.push(pan);
            continue;
        }
        let p = g.positions[a as usize] * w[0]
            + g.positions[b as usize] * w[1]
            + g.positions[c as usize] * w[2];
        out.positions.push(p);
        let d = (out.positions.len() - 1) as u32;
        let ud: Vec2 = uv[0] * w[0] + uv[1] * w[1] + uv[2] * w[2];
        for (tri, tuv) in [
            ([a, b, d], [uv[0], uv[1], ud]),
            ([b, c, d], [uv[1], uv[2], ud]),
            ([c, a, d], [uv[2], uv[0], ud]),
        ] {
            out.triangles.push(tri);
            out.tri_uv.push(tuv);
            out.tri_panel.push(pan);
        }
    }
    out
}

/// Largest speed of a capsule end point between two frames, m/s.
fn body_speed(prev: &Colliders, cur: &Colliders, dt: f32) -> f32 {
    prev.capsules
        .iter()
        .zip(&cur.capsules)
        .map(|(p, c)| p.a.distance(c.a).max(p.b.distance(c.b)) / dt)
        .fold(0.0, f32::max)
}

/// Stage names with their milliseconds per frame and share of the solver time.
pub fn stage_report(cloth: &Cloth, frames: usize) -> Value {
    let total = cloth.timers.total();
    let v: Vec<Value> = cloth
        .timers
        .ran()
        .map(|(s, secs)| {
            json!({
                "stage": s.name(),
                "ms_per_frame": secs * 1e3 / frames.max(1) as f64,
                "share": if total > 0.0 { secs / total } else { 0.0 },
            })
        })
        .collect();
    Value::Array(v)
}

/// Runs one case and judges it; returns the case's JSON object. `standing_ke` is the
/// control case's kinetic energy standing still (J): the baseline of a case whose event
/// is at its start (no frames before it to measure one).
pub fn run_case(c: Case, standing_ke: Option<f64>, picture: Option<&std::path::Path>) -> Value {
    let dt = 1.0 / RATE_HZ;
    let m = Measurements::preset(Preset::Standard);
    let settings = SolverSettings { dt, ..c.settings };
    let cloth = Cloth::new(&c.garment, 0.15, settings);
    let motion: Box<dyn crate::motion::BodyMotion> = if c.avatar {
        match PoseDriven::on_avatar(m, c.poses, dt, false) {
            Ok(d) => Box::new(d),
            Err(e) => {
                return json!({ "name": c.name, "what": c.what, "passed": false,
                    "failures": [format!("the avatar could not be built: {e}")] })
            }
        }
    } else {
        Box::new(PoseDriven::new(m, c.poses, dt, false))
    };
    let mut p = Prepared::new_with(c.garment, cloth, motion, true);
    let n = p.cloth.vertex_count();
    let mut start_inside = 0;
    if c.start_inside > 0.0 {
        let mut body = Colliders::default();
        p.motion.colliders_at(0.0, &mut body);
        sink_into_mesh(&mut p.cloth.x, &body, c.start_inside);
        start_inside = p.cloth.penetrating_vertices(&body, 0.001);
    }
    let mass: Vec<f32> = p
        .cloth
        .w
        .iter()
        .map(|&w| if w > 0.0 { 1.0 / w } else { 0.0 })
        .collect();
    let total_mass: f32 = mass.iter().sum();
    let eps = 0.5 * total_mass * 0.1 * 0.1;
    let mut last = p.cloth.x.clone();
    let mut ke = Vec::with_capacity(c.frames);
    let mut speeds = Vec::with_capacity(c.frames);
    let mut pen = Vec::with_capacity(c.frames);
    // Penetrating vertices that are not pinched by the body: what the criterion judges.
    let mut free = Vec::with_capacity(c.frames);
    let (mut inside_last, mut pinched_last) = (0, 0);
    let th = p.cloth.settings.thickness;
    let mut ms = Vec::with_capacity(c.frames);
    let (mut nan, mut rollbacks, mut max_sub) = (false, 0u32, 0u32);
    let (mut vmax, mut over_speed_frames, mut worst_ratio) = (0.0f32, 0usize, 0.0f32);
    let (mut worst_speed, mut bound_at_worst) = (0.0f32, 0.0f32);
    for _ in 0..c.frames {
        let t = Instant::now();
        let r = p.step();
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        rollbacks += r.nan_rollbacks;
        max_sub = max_sub.max(r.substeps);
        nan |= p.cloth.has_nan() || !r.fit.max_stretch.is_finite();
        let bound = 2.0 * body_speed(&p.prev, &p.cur, dt) + 5.0;
        let mut e = 0.0f64;
        let mut fmax = 0.0f32;
        for i in 0..n {
            let v = (p.cloth.x[i] - last[i]).length() / dt;
            fmax = fmax.max(if v.is_finite() { v } else { f32::INFINITY });
            e += 0.5 * (mass[i] * v * v) as f64;
        }
        vmax = vmax.max(fmax);
        speeds.push(fmax);
        if fmax / bound > worst_ratio {
            worst_ratio = fmax / bound;
            worst_speed = fmax;
            bound_at_worst = bound;
        }
        if fmax > bound {
            over_speed_frames += 1;
        }
        last.copy_from_slice(&p.cloth.x);
        ke.push(e);
        (inside_last, pinched_last) = PinchTest::count(&p.cur, &p.cloth.x, 0.001, th);
        pen.push(inside_last as f32 / n.max(1) as f32);
        free.push((inside_last - pinched_last) as f32 / n.max(1) as f32);
    }
    let (s, e) = c.event;
    // Frame f of the loop above is the state after f + 1 steps, at time (f + 1)·dt.
    let (baseline, baseline_from) = if s >= 10 {
        (median(&ke[s - 10..s]), "the 10 frames before the event")
    } else {
        (standing_ke.unwrap_or(0.0), CASES[0])
    };
    let ke_threshold = 2.0 * baseline + eps as f64;
    let window = e..(e + RECOVERY_FRAMES).min(ke.len());
    let ke_recovered = window
        .clone()
        .find(|&f| ke[f] <= ke_threshold)
        .map(|f| f + 1 - e);
    let pen_recovered = window.clone().find(|&f| free[f] < 0.01).map(|f| f + 1 - e);
    let pen_last = *pen.last().unwrap_or(&0.0);
    let free_last = *free.last().unwrap_or(&0.0);
    let fit = p.cloth.measure_strain();
    // Where the fast vertices of the last frame are (diagnostics for the solver).
    let fast: Vec<usize> = (0..n).filter(|&i| p.cloth.v[i].length() > 2.0).collect();
    let lowest_y = p.cloth.x.iter().map(|q| q.y).fold(f32::MAX, f32::min);
    let ok_frac = strain_ok_fraction(&p.cloth);
    let off_body = p
        .cloth
        .x
        .iter()
        .filter(|&&q| p.cur.distance_from_body(q) > OFF_BODY)
        .count();
    let mut failures = Vec::new();
    if nan || rollbacks > 0 {
        failures.push(format!("non-finite values (rollbacks {rollbacks})"));
    }
    if over_speed_frames > 0 {
        failures.push(format!(
            "vertex speed {worst_speed:.1} m/s over its bound {bound_at_worst:.1} m/s ({over_speed_frames} frames over)"
        ));
    }
    if ke_recovered.is_none() {
        failures.push(format!(
            "kinetic energy not back under {:.2e} J within 30 frames (lowest {:.2e} J)",
            ke_threshold,
            window.clone().map(|f| ke[f]).fold(f64::MAX, f64::min)
        ));
    }
    if pen_recovered.is_none() || free_last >= 0.01 {
        failures.push(format!(
            "penetrating vertices not pinched by the body {:.1}% (last frame {:.1}%; \
             all penetrating {:.1}%, {pinched_last} of its {inside_last} pinched)",
            100.0 * window.clone().map(|f| free[f]).fold(f32::MAX, f32::min),
            100.0 * free_last,
            100.0 * pen_last
        ));
    }
    if ok_frac < 0.99 {
        failures.push(format!(
            "{:.1}% of triangles inside the strain limits (need 99%)",
            100.0 * ok_frac
        ));
    }
    if off_body * 50 > n {
        failures.push(format!(
            "the garment came off the body ({off_body} of {n} vertices end more than {:.0} cm from it)",
            100.0 * OFF_BODY
        ));
    }
    let mut drawn = None;
    if let Some(path) = picture {
        let line = if failures.is_empty() {
            format!("{}: passed", c.name)
        } else {
            format!("{}: {}", c.name, failures.join("; "))
        };
        match draw_last_frame(&p, &line, path) {
            Ok(()) => drawn = path.file_name().map(|f| f.to_string_lossy().to_string()),
            Err(e) => crate::progress::log(format!("  {}: no picture: {e:#}", c.name)),
        }
    }
    let mut out = json!({
        "name": c.name,
        "what": c.what,
        "passed": failures.is_empty(),
        "picture": drawn,
        "off_body_vertices_last": off_body,
        "penetrating_vertices_at_start": start_inside,
        "failures": failures,
        "vertices": n,
        "triangles": p.cloth.tris.len(),
        "frames": c.frames,
        "event_frames": [s, e],
        "strain_limit": p.cloth.settings.strain_limit,
        "nan_or_inf": nan,
        "nan_rollbacks": rollbacks,
        "speed_clamps": p.cloth.speed_clamps,
        "degenerate_triangles_left_out": p.cloth.degenerate_triangles,
        "rigid_jumps_followed": p.cloth.rigid_jumps,
        "max_vertex_speed_m_s": vmax,
        "speed_at_worst_frame_m_s": worst_speed,
        "speed_bound_m_s": bound_at_worst,
        "worst_speed_to_bound": worst_ratio,
        "baseline_ke_j": baseline,
        "baseline_from": baseline_from,
        "ke_threshold_j": ke_threshold,
        "peak_ke_j": ke.iter().cloned().fold(0.0, f64::max),
        "ke_recovered_after_frames": ke_recovered,
        "peak_penetrating_fraction": pen.iter().cloned().fold(0.0, f32::max),
        "penetration_below_1pct_after_frames": pen_recovered,
        "penetrating_fraction_last": pen_last,
        "strain_ok_fraction_last": ok_frac,
        "max_stretch_last": fit.max_stretch,
        "max_compression_last": fit.max_compression,
        "median_ms_per_frame": median(&ms),
        "substeps_max": max_sub,
        "stages": stage_report(&p.cloth, c.frames),
        "stream": c.stream,
        "ke_per_frame_j": ke,
        "max_speed_per_frame_m_s": speeds,
        "fast_vertices_last": fast.len(),
        "fast_vertex_sample": fast.iter().take(5).map(|&i| (i, p.cloth.x[i].to_array(), p.cloth.v[i].to_array())).collect::<Vec<_>>(),
        "lowest_vertex_y_last": lowest_y,
    });
    // Apart from the macro above, which is at its recursion limit.
    out["penetrating_vertices_last"] = json!(inside_last);
    out["pinched_vertices_last"] = json!(pinched_last);
    out["unpinched_penetrating_fraction_last"] = json!(free_last);
    out["garment_mass_kg"] = json!(total_mass);
    out
}

/// The body (its collision mesh) and the garment coloured by strain, headless, to `path`.
fn draw_last_frame(p: &Prepared, line: &str, path: &std::path::Path) -> super::Result<()> {
    let frame = p.render_frame(line.to_string());
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| super::BenchError::Io {
            path: dir.to_path_buf(),
            op: "create",
            source,
        })?;
    }
    crate::render::write_frame_png(&frame, 400, path)?;
    Ok(())
}

/// Runs every case of the plan (a progress bar on a terminal, one line per case on
/// stderr); returns the report object.
pub fn run(plan: &StabilityPlan) -> super::Result<Value> {
    let t = Instant::now();
    let mut out = Vec::new();
    let all = cases(plan)?;
    // The control's standing kinetic energy, for the cases whose event is at frame 0
    // (the garment started inside the body): not zero, the garment is never quite still.
    let needs_standing = all.iter().any(|c| plan.runs(c.name) && c.event.0 < 10);
    let wanted = |c: &Case| plan.runs(c.name) || (c.name == CASES[0] && needs_standing);
    let progress = Progress::new(
        all.iter().filter(|c| wanted(c)).count() as u64,
        "bench stability",
    );
    let mut standing_ke = None;
    for c in all.into_iter() {
        let control = c.name == CASES[0];
        if !wanted(&c) {
            continue;
        }
        let name = c.name;
        progress.set_message(name);
        let png = plan
            .pictures
            .as_ref()
            .map(|d| d.join(format!("{}.png", c.name)));
        let r = run_case(c, standing_ke, png.as_deref());
        progress.inc();
        if control {
            standing_ke = r["baseline_ke_j"].as_f64();
            if !plan.runs(name) {
                continue;
            }
        }
        progress.println(format!(
            "  {name}: {} {}",
            if r["passed"].as_bool() == Some(true) {
                "passed"
            } else {
                "FAILED"
            },
            r["failures"]
        ));
        out.push(r);
    }
    progress.finish();
    let passed = out.iter().filter(|c| c["passed"] == true).count();
    Ok(json!({
        "bench": "stability",
        "vertices": plan.vertices,
        "body": if plan.avatar { "skinned avatar (mesh collider), SolverSettings::on_avatar" } else { "capsule stand-in, SolverSettings::on_avatar" },
        "rate_hz": RATE_HZ,
        "cases_passed": passed,
        "cases_total": out.len(),
        "seconds": t.elapsed().as_secs_f64(),
        "criteria": {
            "speed_bound": "2 x fastest body point + 5 m/s, every frame",
            "ke": "<= 2 x baseline + KE of the garment at 0.1 m/s, within 30 frames after the event",
            "penetration": "< 1% of vertices deeper than 1 mm within 30 frames and on the last frame, not counting those pinched by the body itself (reported apart)",
            "strain": ">= 99% of triangles inside the limits (1e-3 tolerance) on the last frame",
            "on_body": "<= 2% of the vertices farther than 15 cm from the body on the last frame",
        },
        "cases": out,
    }))
}
