//! `tryon avatar`: build a parametric body from measurements (or a preset) and write it;
//! `tryon bench avatar`: skinning and collision-body update speed.

use crate::avatar::body::build_parametric;
use crate::avatar::makehuman::MakeHumanRig;
use crate::avatar::measure::{closedness, measure};
use crate::measurements::{Measurements, Preset, RestPose};
use clap::Parser;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(
    about = "Build a parametric body from measurements (metres), write OBJ or GLB",
    allow_negative_numbers = true
)]
struct AvatarArgs {
    /// Start from this preset; explicit measurements override its fields.
    #[arg(long, value_enum, default_value = "standard")]
    preset: Preset,
    #[arg(long)]
    height: Option<f32>,
    #[arg(long)]
    chest: Option<f32>,
    #[arg(long)]
    waist: Option<f32>,
    #[arg(long)]
    hip: Option<f32>,
    #[arg(long)]
    shoulder: Option<f32>,
    #[arg(long)]
    arm: Option<f32>,
    #[arg(long)]
    leg: Option<f32>,
    #[arg(long)]
    neck: Option<f32>,
    /// Rest pose of the arms.
    #[arg(long, value_enum, default_value = "a")]
    pose: RestPose,
    /// Approximate vertex count (1000..60000).
    #[arg(long, default_value_t = crate::avatar::body::DEFAULT_VERTICES)]
    vertices: usize,
    /// Output file: .obj (mesh) or .glb (skinned mesh with rig).
    #[arg(long)]
    out: PathBuf,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Instead of the parametric body, convert the MakeHuman body with this MPFB2 rig.
    #[arg(long, value_enum)]
    makehuman: Option<MakeHumanRig>,
    /// Folder of the MakeHuman data (default: `bodies/makehuman` of the assets folder).
    #[arg(long)]
    makehuman_dir: Option<PathBuf>,
}

fn makehuman(a: &AvatarArgs, rig: MakeHumanRig) -> anyhow::Result<()> {
    let dir = match &a.makehuman_dir {
        Some(d) => d.clone(),
        None => crate::avatar::makehuman::default_dir()?,
    };
    let av = crate::avatar::makehuman::load(&dir, rig)?;
    crate::avatar::io::save(&av, &a.out)?;
    let c = closedness(&av.mesh);
    let (lo, hi) = crate::avatar::measure::bounds(&av.mesh.positions);
    if a.json {
        let j = serde_json::json!({
            "out": a.out.display().to_string(),
            "source": "makehuman",
            "rig": rig.file_stem(),
            "vertices": av.mesh.positions.len(),
            "triangles": av.mesh.triangles.len(),
            "bones": av.rig.bones.len(),
            "watertight": c.watertight,
            "measured": {"height": hi.y - lo.y},
        });
        println!("{j}");
    } else {
        println!(
            "wrote {}: MakeHuman body, {} vertices, {} triangles, {} bones ({}), height {:.3} m",
            a.out.display(),
            av.mesh.positions.len(),
            av.mesh.triangles.len(),
            av.rig.bones.len(),
            rig.file_stem(),
            hi.y - lo.y
        );
    }
    Ok(())
}

pub fn avatar(argv: Vec<String>) -> anyhow::Result<()> {
    let a: AvatarArgs = super::parse(argv)?;
    if let Some(rig) = a.makehuman {
        return makehuman(&a, rig);
    }
    let mut m = Measurements::preset(a.preset);
    if let Some(h) = a.height {
        m = m.with_height(h);
    }
    for (v, f) in [
        (a.chest, &mut m.chest),
        (a.waist, &mut m.waist),
        (a.hip, &mut m.hip),
        (a.shoulder, &mut m.shoulder),
        (a.arm, &mut m.arm),
        (a.leg, &mut m.leg),
        (a.neck, &mut m.neck),
    ] {
        if let Some(v) = v {
            *f = v;
        }
    }
    m.validate()?;
    let t0 = Instant::now();
    eprintln!(
        "building a parametric body ({} vertices asked)...",
        a.vertices
    );
    let av = build_parametric(&m, a.pose, a.vertices)?;
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    crate::avatar::io::save(&av, &a.out)?;
    let c = closedness(&av.mesh);
    let got = measure(&av.mesh, &m);
    if a.json {
        let j = serde_json::json!({
            "out": a.out.display().to_string(),
            "vertices": av.mesh.positions.len(),
            "triangles": av.mesh.triangles.len(),
            "bones": av.rig.bones.len(),
            "watertight": c.watertight,
            "volume_m3": c.volume,
            "asked": m,
            "measured": got,
            "pose": a.pose,
            "build_ms": build_ms,
        });
        println!("{j}");
    } else {
        println!(
            "wrote {}: {} vertices, {} triangles, watertight {}, measured height {:.3} chest {:.3} waist {:.3} hip {:.3} neck {:.3} m",
            a.out.display(),
            av.mesh.positions.len(),
            av.mesh.triangles.len(),
            c.watertight,
            got.height,
            got.chest,
            got.waist,
            got.hip,
            got.neck
        );
    }
    Ok(())
}

#[derive(Parser, Debug)]
#[command(about = "Speed of scaled LBS on a 10K-vertex body and of the collision-body update")]
struct BenchArgs {
    /// Vertices of the body to skin.
    #[arg(long, default_value_t = 10_000)]
    vertices: usize,
    /// Frames per run.
    #[arg(long, default_value_t = 500, value_parser = super::count::<usize, 1, 100000>)]
    frames: usize,
    /// Runs (the median is reported).
    #[arg(long, default_value_t = 5, value_parser = super::count::<usize, 1, 100>)]
    runs: usize,
    #[arg(long)]
    json: bool,
}

/// `tryon bench avatar`
pub fn bench_avatar(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchArgs = super::parse(argv)?;
    let r = crate::bench::avatar::run(&crate::bench::avatar::AvatarBenchOptions {
        vertices: a.vertices,
        frames: a.frames,
        runs: a.runs,
    })?;
    if a.json {
        println!("{r}");
    } else {
        println!(
            "skinning {} vertices: {:.4} ms/frame (target 0.3); collision body ({} vertices, {} capsules): {:.4} ms/frame (target 0.2), {:.4} ms/frame straight from the pose; medians of {} runs x {} frames",
            r["vertices"],
            r["skin_ms_per_frame"].as_f64().unwrap_or(f64::NAN),
            r["collision_vertices"],
            r["collision_capsules"],
            r["collision_ms_per_frame"].as_f64().unwrap_or(f64::NAN),
            r["collision_from_pose_ms_per_frame"].as_f64().unwrap_or(f64::NAN),
            a.runs,
            a.frames
        );
    }
    Ok(())
}
