//! `tryon simulate` (a scene's garment on its moving body) and `tryon bench sim` (solver
//! speed on built-in scenes, side by side with the peer solver rapier-cloth-core).
//!
//! Output of `simulate --out DIR`:
//! - `garment.bin`: little-endian; header `b"TRYG"`, u32 version (1), u32 vertex count V,
//!   u32 triangle count T, T×3 u32 indices; then per frame: u32 frame number, V×3 f32
//!   positions (metres, Y up), T×2 f32 principal stretches (η1, η2).
//! - `first.obj`, `last.obj`: the garment at the start and after the last frame.
//! - `summary.json`: the run summary (also printed on stdout with `--json`).

use crate::cloth::collision::Colliders;
use crate::cloth::{Cloth, STAGES};
use crate::scene::{Prepared, Scene, BUILTIN};
use anyhow::Context;
use clap::Parser;
use glam::Vec3;
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "Simulate a scene's garment on its moving body")]
struct SimArgs {
    /// A built-in scene name or a scene TOML file.
    #[arg(long, default_value = "tshirt-walk")]
    scene: String,
    /// Frames to simulate (default: the scene's).
    #[arg(long)]
    frames: Option<usize>,
    /// Output folder (garment.bin, first.obj, last.obj, summary.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the built-in scene names, one per line.
    #[arg(long)]
    list_scenes: bool,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// The `q` quantile (0..=1) of ascending `sorted`: the element at ⌊q·n⌋ (the last for
/// q = 1); 0 when empty.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let at = ((q * sorted.len() as f64) as usize).min(sorted.len().saturating_sub(1));
    sorted.get(at).copied().unwrap_or(0.0)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn write_obj(path: &Path, x: &[Vec3], tris: &[[u32; 3]]) -> anyhow::Result<()> {
    let mut s = String::with_capacity(x.len() * 40 + tris.len() * 24);
    for p in x {
        s.push_str(&format!("v {:.6} {:.6} {:.6}\n", p.x, p.y, p.z));
    }
    for t in tris {
        s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// Result of running a scene.
pub struct RunResult {
    pub summary: serde_json::Value,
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
) -> anyhow::Result<RunResult> {
    // Start as the real-time session does: settled on the rest body.
    p.settle(crate::drive::SETTLE_FRAMES);
    let mut bin = match out {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            write_obj(&dir.join("first.obj"), &p.cloth.x, &p.cloth.tris)?;
            let f = std::fs::File::create(dir.join("garment.bin"))?;
            let mut w = std::io::BufWriter::new(f);
            w.write_all(b"TRYG")?;
            for v in [1u32, p.cloth.x.len() as u32, p.cloth.tris.len() as u32] {
                w.write_all(&v.to_le_bytes())?;
            }
            for t in &p.cloth.tris {
                for i in t {
                    w.write_all(&i.to_le_bytes())?;
                }
            }
            Some(w)
        }
        None => None,
    };
    let mut frame_ms = Vec::with_capacity(frames);
    let mut per_frame = Vec::with_capacity(frames);
    let mut substeps = Vec::with_capacity(frames);
    let (mut max_s, mut min_s) = (f32::MIN, f32::MAX);
    let mut counts = crate::cloth::collision::CollisionCounts::default();
    let mut nan_detected = false;
    for f in 0..frames {
        let t = Instant::now();
        let r = p.step();
        let ms = t.elapsed().as_secs_f64() * 1e3;
        frame_ms.push(ms);
        substeps.push(r.substeps);
        nan_detected |= r.nan_rollbacks > 0 || p.cloth.has_nan();
        counts.vertex_contacts += r.collisions.vertex_contacts;
        counts.history_saves += r.collisions.history_saves;
        counts.pierced_edges += r.collisions.pierced_edges;
        counts.self_contacts += r.collisions.self_contacts;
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
            w.write_all(&((f + 1) as u32).to_le_bytes())?;
            for q in &p.cloth.x {
                for c in q.to_array() {
                    w.write_all(&c.to_le_bytes())?;
                }
            }
            for e in &p.cloth.eta {
                for c in e {
                    w.write_all(&c.to_le_bytes())?;
                }
            }
        }
        if frames >= 10 && (f + 1) % (frames / 10).max(1) == 0 {
            eprintln!("  frame {}/{frames}: {ms:.2} ms", f + 1);
        }
    }
    if !p.strain_map {
        // Strain not tracked per frame: measure the final state once (reported honestly).
        let fit = p.cloth.measure_strain();
        max_s = fit.max_stretch;
        min_s = fit.max_compression;
    }
    if let Some(mut w) = bin {
        w.flush()?;
    }
    if let Some(dir) = out {
        write_obj(&dir.join("last.obj"), &p.cloth.x, &p.cloth.tris)?;
    }
    let pen = p.cloth.penetrating_vertices(&p.cur, 0.001);
    let stage_ms: serde_json::Map<String, serde_json::Value> = STAGES
        .iter()
        .enumerate()
        .filter(|(i, _)| p.cloth.stages_ran[*i])
        .map(|(i, s)| {
            (
                s.to_string(),
                json!(p.cloth.timers.seconds[i] * 1e3 / frames.max(1) as f64),
            )
        })
        .collect();
    let mut sorted = frame_ms.clone();
    let summary = json!({
        "scene": scene.name,
        "garment": p.garment.name,
        "frames": frames,
        "settle_frames": crate::drive::SETTLE_FRAMES,
        "vertices": p.cloth.vertex_count(),
        "triangles": p.cloth.tris.len(),
        // Where the garment is shown refined on its simulation (`garment.refine`).
        "simulated_vertices": p.cloth.driver().map_or(p.cloth.vertex_count(), |d| d.vertices()),
        "median_ms_per_frame": median(&mut sorted),
        "mean_ms_per_frame": frame_ms.iter().sum::<f64>() / frames.max(1) as f64,
        // `sorted` was sorted by `median`: the frames a real-time loop must also fit in.
        "p95_ms_per_frame": quantile(&sorted, 0.95),
        "max_ms_per_frame": quantile(&sorted, 1.0),
        "max_strain": max_s,
        "min_strain": min_s,
        "strain_limit": p.cloth.settings.strain_limit,
        "penetrating_vertices_last_frame": pen,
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
    Ok(RunResult {
        summary,
        frame_ms,
        max_strain: max_s,
        min_strain: min_s,
        substeps,
    })
}

pub fn simulate(argv: Vec<String>) -> anyhow::Result<()> {
    let a: SimArgs = super::parse(argv)?;
    if a.list_scenes {
        for s in BUILTIN {
            println!("{s}");
        }
        return Ok(());
    }
    let scene = Scene::resolve(&a.scene)?;
    let frames = a.frames.unwrap_or(scene.frames);
    anyhow::ensure!(
        (1..=100_000).contains(&frames),
        "--frames {frames} is outside 1..100000"
    );
    eprintln!("simulate: scene `{}`, {frames} frames", scene.name);
    let mut p = scene.prepare()?;
    eprintln!(
        "  garment `{}`: {} vertices, {} triangles",
        p.garment.name,
        p.cloth.vertex_count(),
        p.cloth.tris.len()
    );
    let r = run_scene(&scene, &mut p, frames, a.out.as_deref())?;
    let text = serde_json::to_string_pretty(&r.summary)?;
    if let Some(dir) = &a.out {
        std::fs::write(dir.join("summary.json"), &text)?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&r.summary)?);
    } else {
        eprintln!(
            "  median {:.2} ms/frame, max strain {:.4}, min strain {:.4}, stages {:?}",
            r.summary["median_ms_per_frame"].as_f64().unwrap_or(0.0),
            r.max_strain,
            r.min_strain,
            r.summary["stages"]
        );
    }
    Ok(())
}

#[derive(Parser, Debug)]
#[command(about = "Cloth solver speed on built-in scenes, side by side with rapier-cloth-core")]
struct BenchArgs {
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Frames per case (the 20K case runs two thirds of it).
    #[arg(long, default_value_t = 90)]
    frames: usize,
    /// Skip the peer solver.
    #[arg(long)]
    no_peer: bool,
    /// Also run the peer on the 20K case (slow).
    #[arg(long)]
    peer_20k: bool,
    /// Peer iterations per substep (its default is 8).
    #[arg(long, default_value_t = 8)]
    peer_iterations: usize,
}

pub fn bench_sim(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchArgs = super::parse(argv)?;
    let mut cases = Vec::new();
    for (name, scene_name, frames, peer) in [
        ("tshirt-2k", "tshirt-walk", a.frames, !a.no_peer),
        ("tshirt-2k-self", "tshirt-walk-self", a.frames, false),
        (
            "tshirt-20k",
            "tshirt-20k-walk",
            (a.frames * 2 / 3).max(10),
            a.peer_20k && !a.no_peer,
        ),
        (
            "tshirt-20k-embedded",
            "tshirt-20k-embedded",
            (a.frames * 2 / 3).max(10),
            false,
        ),
    ] {
        let scene = Scene::builtin(scene_name)?;
        eprintln!("bench sim: {name} ({scene_name}), {frames} frames");
        let mut p = scene.prepare()?;
        let g = p.garment.clone();
        let r = run_scene(&scene, &mut p, frames, None)?;
        let s = &r.summary;
        let mut case = json!({
            "name": name,
            "scene": scene_name,
            "vertices": s["vertices"],
            "triangles": s["triangles"],
            "simulated_vertices": s["simulated_vertices"],
            "self_collision": s["self_collision"],
            "frames": frames,
            "median_ms_per_frame": s["median_ms_per_frame"],
            "p95_ms_per_frame": s["p95_ms_per_frame"],
            "max_ms_per_frame": s["max_ms_per_frame"],
            "settle_frames": s["settle_frames"],
            "max_strain": s["max_strain"],
            "min_strain": s["min_strain"],
            "penetrating_vertices_last_frame": s["penetrating_vertices_last_frame"],
            "nan_detected": s["nan_detected"],
            "substeps_min": s["substeps_min"],
            "substeps_max": s["substeps_max"],
            "iterations": s["iterations"],
            "stage_ms_per_frame": s["stage_ms_per_frame"],
            "threads": 1,
        });
        eprintln!(
            "  ours: {:.2} ms/frame (p95 {:.2}), max strain {:.4}",
            s["median_ms_per_frame"].as_f64().unwrap_or(0.0),
            s["p95_ms_per_frame"].as_f64().unwrap_or(0.0),
            r.max_strain
        );
        if peer {
            match peer::run(&scene, &g, &r.substeps, a.peer_iterations) {
                Ok(pr) => {
                    eprintln!(
                        "  peer: {:.2} ms/frame, max strain {:.4} ({} failed substeps)",
                        pr.median_ms, pr.max_strain, pr.failed_steps
                    );
                    case["peer"] = json!("rapier-cloth-core 0.3 (XPBD)");
                    case["peer_median_ms_per_frame"] = json!(pr.median_ms);
                    case["peer_max_strain"] = json!(pr.max_strain);
                    case["peer_min_strain"] = json!(pr.min_strain);
                    case["peer_iterations"] = json!(a.peer_iterations);
                    case["peer_failed_substeps"] = json!(pr.failed_steps);
                    case["peer_penetrating_vertices_last_frame"] = json!(pr.penetrating);
                    case["speedup"] =
                        json!(pr.median_ms / s["median_ms_per_frame"].as_f64().unwrap_or(f64::MAX));
                }
                Err(e) => {
                    eprintln!("  peer failed: {e:#}");
                    case["peer_error"] = json!(format!("{e:#}"));
                }
            }
        }
        cases.push(case);
    }
    let out = json!({ "bench": "sim", "threads": 1, "cases": cases });
    if a.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}

/// The peer solver on the same mesh, body, time step and substeps.
mod peer {
    use super::*;

    pub struct PeerResult {
        pub median_ms: f64,
        pub max_strain: f32,
        pub min_strain: f32,
        pub failed_steps: u32,
        pub penetrating: usize,
    }

    use crate::bench::peer::PeerSim;

    pub fn run(
        scene: &Scene,
        g: &crate::garment::Garment,
        substeps: &[u32],
        iterations: usize,
    ) -> anyhow::Result<PeerResult> {
        let p = scene.prepare()?; // same motion, same settings
        let s = p.cloth.settings;
        let mut motion = p.motion;
        let fabric = scene.fabric()?;
        let mut peer = PeerSim::new(g, &s, fabric.density, iterations)?;
        let mut prev = Colliders::default();
        let mut cur = Colliders::default();
        motion.colliders_at(0.0, &mut cur);
        let mut ms = Vec::with_capacity(substeps.len());
        let mut failed = 0;
        let (mut max_s, mut min_s) = (f32::MIN, f32::MAX);
        let mut ours = Cloth::new(g, fabric.density, s); // rest state for measuring
        for (f, &nsub) in substeps.iter().enumerate() {
            std::mem::swap(&mut prev, &mut cur);
            motion.colliders_at((f + 1) as f32 * s.dt, &mut cur);
            let t = Instant::now();
            failed += peer.step(&prev, &cur, nsub);
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            for (d, q) in ours.x.iter_mut().zip(peer.positions()) {
                *d = q;
            }
            let fit = ours.measure_strain();
            max_s = max_s.max(fit.max_stretch);
            min_s = min_s.min(fit.max_compression);
        }
        let penetrating = ours.penetrating_vertices(&cur, 0.001);
        Ok(PeerResult {
            median_ms: median(&mut ms),
            max_strain: max_s,
            min_strain: min_s,
            failed_steps: failed,
            penetrating,
        })
    }
}
