//! `tryon demo`, `tryon sim`, `tryon bench latency`, `tryon bench ipc`: flags in, the
//! pipeline's library functions ([`crate::pipeline`], [`crate::bench`]) called, results
//! printed.

use std::path::PathBuf;

use clap::Parser;

use crate::process::latency::LatencyReport;
use crate::process::spec::{PipelineSpec, SimSpec};

#[derive(Parser, Debug)]
#[command(about = "retarget, skin, step the cloth, publish body and garment frames")]
struct SimArgs {
    #[command(flatten)]
    spec: SimSpec,
}

/// `tryon sim`
pub fn sim(argv: Vec<String>) -> anyhow::Result<()> {
    let a: SimArgs = crate::cli::parse(argv)?;
    crate::pipeline::sim_process(&a.spec)?;
    Ok(())
}

/// Inputs of one pipeline run.
#[derive(clap::Args, Debug, Clone)]
struct Inputs {
    /// Pose recording to replay (default: the synthetic walk in recordings/; for
    /// `bench latency` its 10 s version, which loops without a seam).
    #[arg(long)]
    recording: Option<PathBuf>,
    /// Scene: a built-in name or a TOML file.
    #[arg(long, default_value = "tshirt")]
    scene: String,
    /// Body measurements (a preset name or key=value list).
    #[arg(long)]
    measurements: Option<String>,
}

#[derive(Parser, Debug)]
#[command(about = "capture + sim + render on built-in defaults, writes frames and report.json")]
struct DemoArgs {
    #[command(flatten)]
    inputs: Inputs,
    /// A garment file instead of the scene's garment: Berkeley OBJ (combined or `-m.obj`),
    /// MakeHuman `.mhclo`, any OBJ (its unit detected); see docs/garments.md.
    #[arg(long)]
    garment: Option<PathBuf>,
    /// Output folder (frames/, report.json).
    #[arg(long, default_value = "demo-out")]
    out: PathBuf,
    /// Render in a window (default when a display is present).
    #[arg(long, conflicts_with = "headless")]
    window: bool,
    /// Render off-screen to PNG frames (default without a display).
    #[arg(long)]
    headless: bool,
    /// Run the three stages on threads of this process instead of three processes.
    #[arg(long)]
    in_process: bool,
    /// Session name (default: demo-<pid>, so two demos never mix).
    #[arg(long)]
    session: Option<String>,
    /// Stop after this many frames.
    #[arg(long, value_parser = crate::cli::count::<u64, 1, 1000000>)]
    frames: Option<u64>,
    /// Write what the sim produced to this MCAP file.
    #[arg(long)]
    record_out: Option<PathBuf>,
    /// Serve what the sim produces live to the Foxglove app (Foxglove WebSocket protocol)
    /// on ADDR:PORT, or on loopback given only PORT.
    #[arg(long, value_name = "ADDR:PORT")]
    foxglove_ws: Option<String>,
    /// The sim steps every pose in order (deterministic: same garment in both modes).
    #[arg(long)]
    every_pose: bool,
    /// Retarget by swing alone, ignoring the sensor's joint orientations (see `tryon sim`).
    #[arg(long)]
    no_twist: bool,
    /// Real-time scheduling for the sim process (see `tryon sim --realtime`).
    #[arg(long)]
    realtime: bool,
    /// Size of the rendered frames.
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Write every n-th drawn frame as PNG (0 = only the contact sheet).
    #[arg(long, default_value_t = 1, value_parser = crate::cli::count::<u64, 0, 1000000>)]
    png_every: u64,
}

/// `tryon demo`
pub fn demo(argv: Vec<String>) -> anyhow::Result<()> {
    let a: DemoArgs = crate::cli::parse(argv)?;
    let session = a
        .session
        .clone()
        .unwrap_or_else(|| format!("demo-{}", std::process::id()));
    let mut spec = PipelineSpec::new(&session, &a.out);
    spec.recording = a.inputs.recording;
    spec.scene = a.inputs.scene;
    spec.measurements = a.inputs.measurements;
    spec.garment = a.garment;
    spec.frames = a.frames;
    spec.every_pose = a.every_pose;
    spec.no_twist = a.no_twist;
    spec.realtime = a.realtime;
    spec.record_out = a.record_out;
    spec.foxglove_ws = a.foxglove_ws;
    spec.render.headless = a.headless;
    spec.render.window = a.window;
    spec.render.width = a.width;
    spec.render.height = a.height;
    spec.render.png_every = a.png_every;
    crate::pipeline::run_demo(&spec, a.in_process)?;
    Ok(())
}

#[derive(Parser, Debug)]
#[command(about = "per-hop latency of the three processes")]
struct BenchLatencyArgs {
    #[command(flatten)]
    inputs: Inputs,
    /// Frames per run.
    #[arg(long, default_value_t = 300, value_parser = crate::cli::count::<u64, 1, 1000000>)]
    frames: u64,
    /// Output folder for the JSON and histograms.
    #[arg(long, default_value = "bench-out/latency")]
    out: PathBuf,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Run the sim at normal priority instead of `--realtime` (SCHED_FIFO on its own
    /// core, where permitted), to see what real-time scheduling buys.
    #[arg(long)]
    no_realtime: bool,
}

/// `tryon bench latency`
pub fn bench_latency(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchLatencyArgs = crate::cli::parse(argv)?;
    let (out, lat) = crate::bench::latency::run(&crate::bench::latency::LatencyBenchOptions {
        recording: a.inputs.recording,
        scene: a.inputs.scene,
        measurements: a.inputs.measurements,
        frames: a.frames,
        out: a.out,
        realtime: !a.no_realtime,
    })?;
    if a.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        print_hops(&lat);
    }
    Ok(())
}

fn print_hops(r: &LatencyReport) {
    println!(
        "{:<16} {:>10} {:>10} {:>10} {:>10}",
        "hop", "p50 us", "p95 us", "p99 us", "max us"
    );
    let rows = r.hops.iter().map(|(k, v)| (k.as_str(), v));
    for (k, v) in rows.chain(std::iter::once(("end to end", &r.end_to_end))) {
        println!(
            "{k:<16} {:>10.1} {:>10.1} {:>10.1} {:>10.1}",
            v.p50_us, v.p95_us, v.p99_us, v.max_us
        );
    }
}

#[derive(Parser, Debug)]
#[command(about = "IPC hop of a garment frame between two processes (iceoryx2)")]
struct BenchIpcArgs {
    /// Garment vertices per frame.
    #[arg(long, default_value_t = 2000, value_parser = crate::cli::count::<usize, 3, 200_000>)]
    vertices: usize,
    /// Triangles per frame (strain values); default ≈ 1.9 × vertices, as a grid has.
    #[arg(long, value_parser = crate::cli::count::<usize, 1, 1000000>)]
    triangles: Option<usize>,
    /// Frames to send.
    #[arg(long, default_value_t = 2000, value_parser = crate::cli::count::<u64, 1, 1000000>)]
    frames: u64,
    /// Send rate (frames per second).
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Subscriber busy-polls instead of the sim's adaptive wait.
    #[arg(long)]
    spin: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    #[arg(long, hide = true)]
    role: Option<String>,
    #[arg(long, hide = true)]
    session: Option<String>,
}

/// `tryon bench ipc`
pub fn bench_ipc(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchIpcArgs = crate::cli::parse(argv)?;
    anyhow::ensure!(
        a.rate.is_finite() && (1.0..=100_000.0).contains(&a.rate),
        "--rate {} is outside 1..=100000 frames per second",
        a.rate
    );
    let triangles = a.triangles.unwrap_or(a.vertices * 19 / 10);
    if a.role.as_deref() == Some("subscriber") {
        let session = a
            .session
            .ok_or_else(|| anyhow::anyhow!("--session is required"))?;
        let len = crate::payload::garment_slice_len(a.vertices, triangles);
        crate::bench::ipc::subscriber(&session, len, a.spin)?;
        return Ok(());
    }
    let out = crate::bench::ipc::run(&crate::bench::ipc::IpcBenchOptions {
        vertices: a.vertices,
        triangles,
        frames: a.frames,
        rate: a.rate,
        spin: a.spin,
    })?;
    if a.json {
        println!("{out}");
    } else {
        let p = &out["hops"]["sim->render"];
        println!(
            "ipc hop, {} KB garment frame: p50 {} us, p95 {} us, p99 {} us, max {} us ({} of {} received)",
            out["bytes"].as_u64().unwrap_or(0) / 1024,
            p["p50_us"], p["p95_us"], p["p99_us"], p["max_us"], out["received"], a.frames
        );
    }
    Ok(())
}
