//! `tryon bench sim`: the cloth solver's speed and strain on the built-in scenes, side by
//! side with the peer solver rapier-cloth-core on the same mesh, body, time step and
//! substeps.

use super::Result;
use crate::scene::Scene;
use crate::simulate::{run_scene, Prepared};
use serde_json::{json, Value};

/// What `tryon bench sim` runs.
#[derive(Debug, Clone)]
pub struct SimBenchOptions {
    /// Frames per case (the 20K cases run two thirds of it).
    pub frames: usize,
    /// Run the peer solver beside the 2K case.
    pub peer: bool,
    /// Also run the peer on the 20K case (slow).
    pub peer_20k: bool,
    /// Peer iterations per substep (its default is 8).
    pub peer_iterations: usize,
}

impl Default for SimBenchOptions {
    fn default() -> Self {
        SimBenchOptions {
            frames: 90,
            peer: true,
            peer_20k: false,
            peer_iterations: 8,
        }
    }
}

/// `tryon bench sim`: the built-in cases (2K, 2K with self-collision, 20K simulated and
/// 20K shown on the 2K), each with the peer where asked; one JSON object with `cases`.
pub fn run(a: &SimBenchOptions) -> Result<Value> {
    let mut cases = Vec::new();
    for (name, scene_name, frames, peer) in [
        ("tshirt-2k", "tshirt-walk", a.frames, a.peer),
        ("tshirt-2k-self", "tshirt-walk-self", a.frames, false),
        (
            "tshirt-20k",
            "tshirt-20k-walk",
            (a.frames * 2 / 3).max(10),
            a.peer_20k && a.peer,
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
        let mut p = Prepared::new(&scene)?;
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
                    eprintln!("  peer failed: {e}");
                    case["peer_error"] = json!(e.to_string());
                }
            }
        }
        cases.push(case);
    }
    Ok(json!({ "bench": "sim", "threads": 1, "cases": cases }))
}

/// The peer solver on the same mesh, body, time step and substeps.
mod peer {
    use super::*;
    use crate::cloth::collision::Colliders;
    use crate::cloth::Cloth;
    use crate::scene::Scene;
    use std::time::Instant;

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
    ) -> Result<PeerResult> {
        let p = Prepared::new(scene)?; // same motion, same settings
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
            median_ms: crate::stats::midpoint_median(&mut ms),
            max_strain: max_s,
            min_strain: min_s,
            failed_steps: failed,
            penetrating,
        })
    }
}
