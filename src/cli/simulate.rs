//! `tryon simulate` (a scene's garment on its moving body) and `tryon bench sim` (solver
//! speed on built-in scenes, side by side with the peer solver rapier-cloth-core).
//!
//! Output of `simulate --out DIR`:
//! - `garment.bin`: little-endian; header `b"TRYG"`, u32 version (1), u32 vertex count V,
//!   u32 triangle count T, T×3 u32 indices; then per frame: u32 frame number, V×3 f32
//!   positions (metres, Y up), T×2 f32 principal stretches (η1, η2).
//! - `first.obj`, `last.obj`: the garment at the start and after the last frame.
//! - `summary.json`: the run summary (also printed on stdout with `--json`).

use crate::scene::{Scene, BUILTIN};
use crate::simulate::{run_scene, Prepared};
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(about = "Simulate a scene's garment on its moving body")]
struct SimArgs {
    /// A built-in scene name or a scene TOML file.
    #[arg(long, default_value = "tshirt-walk")]
    scene: String,
    /// Frames to simulate (default: the scene's).
    #[arg(long, value_parser = super::count::<usize, 1, 100000>)]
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

pub fn simulate(argv: Vec<String>) -> anyhow::Result<()> {
    let a: SimArgs = super::parse(argv)?;
    crate::progress::set_quiet(a.json);
    if a.list_scenes {
        super::print_lines(BUILTIN);
        return Ok(());
    }
    let scene = Scene::resolve(&a.scene)?;
    let frames = a.frames.unwrap_or(scene.frames);
    anyhow::ensure!(
        (1..=100_000).contains(&frames),
        "--frames {frames} is outside 1..100000"
    );
    eprintln!("simulate: scene `{}`, {frames} frames", scene.name);
    let mut p = Prepared::new(&scene)?;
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
    #[arg(long, default_value_t = 90, value_parser = super::count::<usize, 1, 10000>)]
    frames: usize,
    /// Skip the peer solver.
    #[arg(long)]
    no_peer: bool,
    /// Also run the peer on the 20K case (slow).
    #[arg(long)]
    peer_20k: bool,
    /// Peer iterations per substep (its default is 8).
    #[arg(long, default_value_t = 8, value_parser = super::count::<usize, 1, 256>)]
    peer_iterations: usize,
}

pub fn bench_sim(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchArgs = super::parse(argv)?;
    crate::progress::set_quiet(a.json);
    let out = crate::bench::sim::run(&crate::bench::sim::SimBenchOptions {
        frames: a.frames,
        peer: !a.no_peer,
        peer_20k: a.peer_20k,
        peer_iterations: a.peer_iterations,
    })?;
    if a.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}
