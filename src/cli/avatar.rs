//! `tryon avatar`: build a parametric body from measurements (or a preset) and write it;
//! `tryon bench avatar`: skinning and collision-body update speed.

use crate::avatar::body::build_parametric;
use crate::avatar::collision::{parts_for_upper_body, CollisionBody};
use crate::avatar::lbs::{JointPose, Skinner};
use crate::avatar::makehuman::MakeHumanRig;
use crate::avatar::measure::{closedness, measure};
use crate::measurements::{Measurements, Preset, RestPose};
use crate::skeleton::{Joint, JOINT_COUNT};
use clap::Parser;
use glam::{Quat, Vec3};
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
    #[arg(long, default_value_t = 6000)]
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
    // Height alone scales the preset's lengths so the body stays proportioned.
    if let Some(h) = a.height {
        let k = h / m.height;
        if k.is_finite() && k > 0.0 {
            m.shoulder *= k;
            m.arm *= k;
            m.leg *= k;
        }
        m.height = h;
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
    #[arg(long, default_value_t = 500)]
    frames: usize,
    /// Runs (the median is reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    #[arg(long)]
    json: bool,
}

/// A moving pose for benchmarks: arms and legs swinging (rotation about X / Z per frame).
pub fn swing_pose(rest: &[Vec3; JOINT_COUNT], frame: usize) -> JointPose {
    let mut p = JointPose::rest(rest);
    let t = frame as f32 * 0.05;
    for (j, axis, amp) in [
        (Joint::ShoulderLeft, Vec3::Z, 0.6),
        (Joint::ShoulderRight, Vec3::Z, -0.6),
        (Joint::HipLeft, Vec3::X, 0.4),
        (Joint::HipRight, Vec3::X, -0.4),
        (Joint::SpineMid, Vec3::Y, 0.2),
    ] {
        p.world_rotations[j.index()] = Quat::from_axis_angle(axis, amp * t.sin());
    }
    // World rotations: children of a rotated joint carry its rotation.
    for j in crate::skeleton::joints::topological_order() {
        if let Some(par) = j.parent() {
            if p.world_rotations[j.index()] == Quat::IDENTITY {
                p.world_rotations[j.index()] = p.world_rotations[par.index()];
            } else {
                p.world_rotations[j.index()] =
                    p.world_rotations[par.index()] * p.world_rotations[j.index()];
            }
        }
    }
    p
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

pub fn bench_avatar(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchArgs = super::parse(argv)?;
    anyhow::ensure!(
        a.frames > 0 && a.runs > 0,
        "--frames and --runs must be positive"
    );
    let m = Measurements::preset(Preset::Standard);
    eprintln!("building a {}-vertex body...", a.vertices);
    let av = build_parametric(&m, RestPose::A, a.vertices)?;
    let rest = m.rest_joints(RestPose::A);
    let mut sk = Skinner::new(&av)?;
    let mut col = CollisionBody::build(&av, &parts_for_upper_body(), 1500)?;
    let poses: Vec<JointPose> = (0..64).map(|f| swing_pose(&rest, f)).collect();
    let (mut skin_ms, mut col_ms, mut lean_ms) = (Vec::new(), Vec::new(), Vec::new());
    for run in 0..a.runs {
        let t = Instant::now();
        for f in 0..a.frames {
            sk.skin_kinect(&poses[f % poses.len()]);
        }
        skin_ms.push(t.elapsed().as_secs_f64() * 1e3 / a.frames as f64);
        let t = Instant::now();
        for _ in 0..a.frames {
            col.update(&sk);
        }
        col_ms.push(t.elapsed().as_secs_f64() * 1e3 / a.frames as f64);
        // Collision body straight from the pose (only its own vertices skinned).
        let t = Instant::now();
        for f in 0..a.frames {
            sk.pose_kinect(&poses[f % poses.len()]);
            col.update_from_pose(&sk);
        }
        lean_ms.push(t.elapsed().as_secs_f64() * 1e3 / a.frames as f64);
        eprintln!(
            "run {}: skin {:.4} ms/frame, collision {:.4} ms/frame",
            run + 1,
            skin_ms[run],
            col_ms[run]
        );
    }
    anyhow::ensure!(
        sk.positions.iter().all(|p| p.is_finite()),
        "skinning produced a non-finite vertex"
    );
    let (s, c, l) = (
        median(skin_ms.clone()),
        median(col_ms.clone()),
        median(lean_ms.clone()),
    );
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "vertices": av.mesh.positions.len(),
                "triangles": av.mesh.triangles.len(),
                "frames": a.frames,
                "runs": a.runs,
                "skin_ms_per_frame": s,
                "skin_ms_runs": skin_ms,
                "skin_target_ms": 0.3,
                "collision_ms_per_frame": c,
                "collision_ms_runs": col_ms,
                "collision_from_pose_ms_per_frame": l,
                "collision_target_ms": 0.2,
                "collision_vertices": col.mesh.positions.len(),
                "collision_capsules": col.capsules.len(),
            })
        );
    } else {
        println!(
            "skinning {} vertices: {:.4} ms/frame (target 0.3); collision body ({} vertices, {} capsules): {:.4} ms/frame (target 0.2), {:.4} ms/frame straight from the pose; medians of {} runs x {} frames",
            av.mesh.positions.len(),
            s,
            col.mesh.positions.len(),
            col.capsules.len(),
            c,
            l,
            a.runs,
            a.frames
        );
    }
    Ok(())
}
