//! `tryon bench accuracy`: error against run time on the default scene (the T-shirt on the
//! walking body), sweeping garment resolution, substeps, iterations, self-collision and
//! leg colliders, for our solver and the peer (rapier-cloth-core).
//!
//! **Reference**: the finest resolution with ≥ 4× the default substeps and converged
//! iterations. **Correspondence**: every resolution is re-cut from the same pattern and
//! placed on the same rest body, so the built placement is a shared map from material
//! space to the world; each reference vertex is located on the run's built mesh (nearest
//! triangle + barycentrics, [`Embedding`]) and that point is followed through the run.
//! (The per-triangle charts cannot be used directly: the shoulder yoke and sleeve caps
//! take their placed shape as rest, a chart per triangle.) Errors: RMS and max distance
//! over the sampled frames, mm; strain violations: share of triangles outside the limits
//! over the sampled frames; penetrating vertices and depth on the last frame.

use super::stability::stage_report;
use crate::cloth::collision::Colliders;
use crate::cloth::Cloth;
use crate::garment::resample::Embedding;
use crate::garment::Garment;
use crate::motion::WalkingCapsules;
use crate::progress::Progress;
use crate::scene::Scene;
use crate::simulate::Prepared;
use crate::stats::median;
use glam::Vec3;
use serde_json::{json, Value};
use std::time::Instant;

/// Which solver a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    Tryon,
    RapierClothCore,
}

/// One configuration of the sweep.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunConfig {
    pub label: String,
    pub solver: Solver,
    /// Target vertex count of the re-cut garment.
    pub vertices: usize,
    pub substeps: u32,
    pub iterations: u32,
    pub self_collision: bool,
    pub legs: bool,
    /// Shown refined ([`crate::scene::GarmentSpec::refine`]; 1: as simulated).
    pub refine: u32,
}

impl RunConfig {
    pub fn ours(label: &str, vertices: usize, substeps: u32, iterations: u32) -> RunConfig {
        RunConfig {
            label: label.into(),
            solver: Solver::Tryon,
            vertices,
            substeps,
            iterations,
            self_collision: false,
            legs: false,
            refine: 1,
        }
    }
    /// The same run shown refined, each triangle split in `k`².
    pub fn refined(mut self, k: u32) -> RunConfig {
        self.refine = k;
        self
    }
    pub fn with(mut self, self_collision: bool, legs: bool) -> RunConfig {
        self.self_collision = self_collision;
        self.legs = legs;
        self
    }
    pub fn peer(label: &str, vertices: usize, substeps: u32, iterations: u32) -> RunConfig {
        RunConfig {
            solver: Solver::RapierClothCore,
            ..RunConfig::ours(label, vertices, substeps, iterations)
        }
    }
}

/// The sweep.
#[derive(Clone, Debug)]
pub struct AccuracyPlan {
    pub frames: usize,
    /// Errors are taken every `sample_every` frames (and on the last).
    pub sample_every: usize,
    pub reference: RunConfig,
    pub runs: Vec<RunConfig>,
    /// Labels of the leave-out comparison: (minimal, with legs, with legs + self-collision).
    pub leave_out: [String; 3],
}

impl AccuracyPlan {
    /// Small enough for the test suite: ≤ 2K vertices, 20 frames.
    pub fn quick() -> AccuracyPlan {
        let o = RunConfig::ours;
        AccuracyPlan {
            frames: 20,
            sample_every: 5,
            reference: o("reference 2k s16 i8", 2000, 16, 8),
            runs: vec![
                o("500 s4 i2", 500, 4, 2),
                o("1k s4 i2", 1000, 4, 2),
                o("2k s4 i2", 2000, 4, 2),
                o("500 s8 i2", 500, 8, 2),
                o("500 s4 i4", 500, 4, 4),
                o("500 s4 i2 +legs", 500, 4, 2).with(false, true),
                o("500 s4 i2 +legs +self", 500, 4, 2).with(true, true),
                o("500 s4 i2 shown x4", 500, 4, 2).refined(2),
                RunConfig::peer("peer 500 s4 i8", 500, 4, 8),
            ],
            leave_out: [
                "500 s4 i2".into(),
                "500 s4 i2 +legs".into(),
                "500 s4 i2 +legs +self".into(),
            ],
        }
    }

    /// The sweep: 500..20K vertices, substeps 2..16, iterations 1..8.
    pub fn full() -> AccuracyPlan {
        let o = RunConfig::ours;
        let p = RunConfig::peer;
        AccuracyPlan {
            frames: 45,
            sample_every: 5,
            reference: o("reference 20k s16 i4", 20_000, 16, 4),
            runs: vec![
                o("500 s4 i2", 500, 4, 2),
                o("1k s4 i2", 1000, 4, 2),
                o("2k s4 i2", 2000, 4, 2),
                o("5k s4 i2", 5000, 4, 2),
                o("20k s4 i2", 20_000, 4, 2),
                o("2k s2 i2", 2000, 2, 2),
                o("2k s8 i2", 2000, 8, 2),
                o("2k s16 i2", 2000, 16, 2),
                o("2k s4 i1", 2000, 4, 1),
                o("2k s4 i4", 2000, 4, 4),
                o("2k s4 i8", 2000, 4, 8),
                o("2k s4 i2 +self", 2000, 4, 2).with(true, false),
                o("2k s4 i2 +legs", 2000, 4, 2).with(false, true),
                o("2k s4 i2 +legs +self", 2000, 4, 2).with(true, true),
                o("2k s16 i2 shown x9", 2000, 16, 2).refined(3),
                p("peer 500 s4 i8", 500, 4, 8),
                p("peer 2k s4 i8", 2000, 4, 8),
                p("peer 5k s4 i8", 5000, 4, 8),
            ],
            leave_out: [
                "2k s4 i2".into(),
                "2k s4 i2 +legs".into(),
                "2k s4 i2 +legs +self".into(),
            ],
        }
    }

    pub fn sample_frames(&self) -> Vec<usize> {
        let mut v: Vec<usize> = (1..=self.frames)
            .filter(|f| f % self.sample_every.max(1) == 0)
            .collect();
        if v.last() != Some(&self.frames) {
            v.push(self.frames);
        }
        v
    }
}

/// A finished simulation: what the error metrics need.
pub struct Sim {
    pub config: RunConfig,
    pub garment: Garment,
    /// Positions at the sample frames.
    pub samples: Vec<Vec<Vec3>>,
    pub frame_ms: Vec<f64>,
    pub strain_violation_fraction: f32,
    pub penetrating_vertices: usize,
    pub max_penetration_mm: f32,
    pub substeps_max: u32,
    pub stages: Value,
    pub error: Option<String>,
}

fn scene_for(c: &RunConfig, frames: usize) -> super::Result<Scene> {
    let mut s = Scene::builtin("tshirt-walk")?;
    s.frames = frames;
    s.garment.vertices = c.vertices;
    s.solver.substeps = c.substeps;
    s.solver.iterations = c.iterations;
    s.solver.self_collision = c.self_collision;
    s.features.self_collision = c.self_collision;
    s.body.legs = Some(c.legs);
    s.garment.refine = c.refine;
    Ok(s)
}

/// Penetrating vertices (deeper than 1 mm) and the deepest, mm: behind the tangent plane
/// of the nearest body-mesh vertex when the body has a mesh (the collider the solver uses
/// then), else inside a capsule.
fn penetration(x: &[Vec3], c: &Colliders) -> (usize, f32) {
    let depths = x.iter().map(|&p| c.depth_inside(p));
    let (n, deepest) = depths.fold((0, 0.0f32), |(n, d), e| {
        (n + (e > 0.001) as usize, d.max(e))
    });
    (n, deepest * 1e3)
}

/// Share of triangles outside the limits for positions `x` (measured with our F-SVD).
fn violation_fraction(meter: &mut Cloth, x: &[Vec3]) -> f32 {
    meter.x.copy_from_slice(x);
    meter.measure_strain();
    1.0 - super::stability::strain_ok_fraction(meter)
}

/// Runs one configuration.
pub fn simulate(c: &RunConfig, plan: &AccuracyPlan) -> super::Result<Sim> {
    let scene = scene_for(c, plan.frames)?;
    let samples_at = plan.sample_frames();
    let mut p = Prepared::new(&scene)?;
    let g = p.garment.clone();
    let mut meter = Cloth::new(&g, scene.fabric()?.density, p.cloth.settings);
    let mut viol = 0.0;
    let mut samples = Vec::new();
    match c.solver {
        Solver::Tryon => {
            let mut ms = Vec::with_capacity(plan.frames);
            let mut sub = 0;
            for f in 1..=plan.frames {
                let t = Instant::now();
                let r = p.step();
                ms.push(t.elapsed().as_secs_f64() * 1e3);
                sub = sub.max(r.substeps);
                if samples_at.contains(&f) {
                    samples.push(p.cloth.x.clone());
                    viol += violation_fraction(&mut meter, &p.cloth.x);
                }
            }
            let (pen, depth) = penetration(&p.cloth.x, &p.cur);
            Ok(Sim {
                config: c.clone(),
                garment: g,
                strain_violation_fraction: viol / samples.len().max(1) as f32,
                samples,
                frame_ms: ms,
                penetrating_vertices: pen,
                max_penetration_mm: depth,
                substeps_max: sub,
                stages: stage_report(&p.cloth, plan.frames),
                error: None,
            })
        }
        Solver::RapierClothCore => {
            let m = scene.measurements()?;
            let mut motion = WalkingCapsules::new(m, c.legs, true);
            let s = p.cloth.settings;
            let r = super::peer::run(
                &g,
                &mut motion,
                &s,
                scene.fabric()?.density,
                plan.frames,
                c.substeps,
                c.iterations as usize,
                &samples_at,
            )?;
            for x in &r.samples {
                viol += violation_fraction(&mut meter, x);
            }
            let last = r.samples.last().cloned().unwrap_or_default();
            let (pen, depth) = penetration(&last, &r.last_colliders);
            Ok(Sim {
                config: c.clone(),
                garment: g,
                strain_violation_fraction: viol / r.samples.len().max(1) as f32,
                samples: r.samples,
                frame_ms: r.frame_ms,
                penetrating_vertices: pen,
                max_penetration_mm: depth,
                substeps_max: c.substeps,
                stages: json!([{"stage": "peer step (rapier-cloth-core)", "share": 1.0}]),
                error: (r.failed_substeps > 0)
                    .then(|| format!("{} failed substeps", r.failed_substeps)),
            })
        }
    }
}

/// RMS and max distance (mm) of `run` from `reference` through the built-shape
/// correspondence, over all sampled frames.
pub fn errors(reference: &Sim, run: &Sim) -> (f64, f64) {
    let emb = Embedding::new(&reference.garment, &run.garment);
    let mut mapped = Vec::new();
    let (mut sum, mut n, mut max) = (0.0f64, 0usize, 0.0f64);
    for (rx, x) in reference.samples.iter().zip(&run.samples) {
        emb.apply(x, &run.garment.triangles, &mut mapped);
        for (a, b) in rx.iter().zip(&mapped) {
            let d = a.distance(*b) as f64;
            let d = if d.is_finite() { d } else { f64::INFINITY };
            sum += d * d;
            max = max.max(d);
            n += 1;
        }
    }
    (((sum / n.max(1) as f64).sqrt()) * 1e3, max * 1e3)
}

fn run_json(s: &Sim, rms: f64, max: f64) -> Value {
    json!({
        "label": s.config.label,
        "config": s.config,
        "vertices": s.garment.vertex_count(),
        "triangles": s.garment.triangles.len(),
        "ms_per_frame": median(&s.frame_ms),
        "rms_error_mm": rms,
        "max_error_mm": max,
        "strain_violation_fraction": s.strain_violation_fraction,
        "penetrating_vertices": s.penetrating_vertices,
        "max_penetration_mm": s.max_penetration_mm,
        "substeps_max": s.substeps_max,
        "stages": s.stages,
        "error": s.error,
    })
}

/// Runs the sweep (a progress bar on a terminal, one line per run on stderr) and returns
/// the report object.
pub fn run(plan: &AccuracyPlan) -> super::Result<Value> {
    let t0 = Instant::now();
    let progress = Progress::new(1 + plan.runs.len() as u64, "bench accuracy");
    progress.println(format!(
        "bench accuracy: reference `{}` ({} frames)",
        plan.reference.label, plan.frames
    ));
    progress.set_message(format!("reference {}", plan.reference.label));
    let reference = simulate(&plan.reference, plan)?;
    progress.inc();
    let (r0, m0) = errors(&reference, &reference);
    let mut runs = vec![run_json(&reference, r0, m0)];
    runs[0]["reference"] = json!(true);
    let mut sims: Vec<(String, Vec<Vec<Vec3>>)> = Vec::new();
    for c in &plan.runs {
        let t = Instant::now();
        progress.set_message(c.label.clone());
        match simulate(c, plan) {
            Ok(s) => {
                let (rms, max) = errors(&reference, &s);
                progress.println(format!(
                    "  {}: {:.2} ms/frame, rms {:.2} mm, max {:.1} mm ({:.1} s)",
                    c.label,
                    median(&s.frame_ms),
                    rms,
                    max,
                    t.elapsed().as_secs_f64()
                ));
                runs.push(run_json(&s, rms, max));
                sims.push((c.label.clone(), s.samples));
            }
            Err(e) => {
                progress.println(format!("  {}: failed: {e:#}", c.label));
                runs.push(json!({"label": c.label, "config": c, "error": format!("{e:#}")}));
            }
        }
        progress.inc();
    }
    progress.finish();
    mark_pareto(&mut runs);
    let leave_out = leave_out_report(plan, &runs, &sims);
    Ok(json!({
        "bench": "accuracy",
        "scene": "tshirt-walk",
        "frames": plan.frames,
        "sample_frames": plan.sample_frames(),
        "reference": plan.reference,
        "correspondence": "built placement (shared material-to-world map of the re-cut pattern); nearest triangle + barycentrics",
        "seconds": t0.elapsed().as_secs_f64(),
        "runs": runs,
        "leave_out": leave_out,
    }))
}

/// Flags the runs no other run beats on both time and RMS error.
pub fn mark_pareto(runs: &mut [Value]) {
    let pts: Vec<Option<(f64, f64)>> = runs
        .iter()
        .map(|r| Some((r["ms_per_frame"].as_f64()?, r["rms_error_mm"].as_f64()?)))
        .collect();
    for (i, r) in runs.iter_mut().enumerate() {
        let Some((t, e)) = pts[i] else { continue };
        let dominated = pts.iter().enumerate().any(|(j, q)| {
            j != i && q.is_some_and(|(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        });
        r["pareto"] = json!(!dominated);
    }
}

/// The leave-out comparison: a T-shirt without leg colliders and self-collision against
/// the same run with them, cost and result difference (same mesh, vertex by vertex).
fn leave_out_report(
    plan: &AccuracyPlan,
    runs: &[Value],
    sims: &[(String, Vec<Vec<Vec3>>)],
) -> Value {
    let find = |l: &str| runs.iter().find(|r| r["label"] == l);
    let samples = |l: &str| sims.iter().find(|s| s.0 == l).map(|s| &s.1);
    let [a, b, c] = &plan.leave_out;
    let (Some(ra), Some(sa)) = (find(a), samples(a)) else {
        return json!({"error": "minimal run missing"});
    };
    let ms_a = ra["ms_per_frame"].as_f64().unwrap_or(0.0);
    let mut cmp = Vec::new();
    for l in [b, c] {
        let (Some(r), Some(s)) = (find(l), samples(l)) else {
            continue;
        };
        let (mut sum, mut n, mut max) = (0.0f64, 0usize, 0.0f64);
        for (x, y) in sa.iter().zip(s) {
            for (p, q) in x.iter().zip(y) {
                let d = p.distance(*q) as f64;
                sum += d * d;
                max = max.max(d);
                n += 1;
            }
        }
        let ms = r["ms_per_frame"].as_f64().unwrap_or(0.0);
        // Per stage: this run's ms per frame minus the minimal run's (0 where it did not run).
        let stage_ms = |v: &Value, name: &str| {
            v["stages"]
                .as_array()
                .and_then(|a| a.iter().find(|s| s["stage"] == name))
                .and_then(|s| s["ms_per_frame"].as_f64())
                .unwrap_or(0.0)
        };
        let diff: serde_json::Map<String, Value> = crate::cloth::Stage::ALL
            .iter()
            .map(|s| {
                let n = s.name();
                (n.to_string(), json!(stage_ms(r, n) - stage_ms(ra, n)))
            })
            .collect();
        cmp.push(json!({
            "stage_ms_difference": diff,
            "with": l,
            "ms_per_frame": ms,
            "extra_cost_fraction": if ms_a > 0.0 { ms / ms_a - 1.0 } else { 0.0 },
            "rms_difference_mm": (sum / n.max(1) as f64).sqrt() * 1e3,
            "max_difference_mm": max * 1e3,
            "stages": r["stages"],
        }));
    }
    json!({
        "minimal": a,
        "minimal_ms_per_frame": ms_a,
        "minimal_stages": ra["stages"],
        "compared": cmp,
    })
}

/// The runs as CSV (one header line).
pub fn to_csv(report: &Value) -> String {
    let mut s = String::from("label,solver,vertices,substeps,iterations,self_collision,legs,ms_per_frame,rms_error_mm,max_error_mm,strain_violation_fraction,penetrating_vertices,max_penetration_mm,pareto\n");
    for r in report["runs"].as_array().into_iter().flatten() {
        let c = &r["config"];
        let f = |v: &Value| match v {
            Value::Null => String::new(),
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        s.push_str(&format!(
            "\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            f(&r["label"]),
            f(&c["solver"]),
            f(&r["vertices"]),
            f(&c["substeps"]),
            f(&c["iterations"]),
            f(&c["self_collision"]),
            f(&c["legs"]),
            f(&r["ms_per_frame"]),
            f(&r["rms_error_mm"]),
            f(&r["max_error_mm"]),
            f(&r["strain_violation_fraction"]),
            f(&r["penetrating_vertices"]),
            f(&r["max_penetration_mm"]),
            f(&r["pareto"]),
        ));
    }
    s
}
