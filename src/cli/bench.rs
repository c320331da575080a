//! `tryon bench accuracy | stability | all` (issue 8; the work is in `crate::bench`).

use crate::bench::report::{accuracy_table, stability_table, write_accuracy, write_stability};
use crate::bench::{self, accuracy_plan, stability};
use clap::Parser;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    about = "Error against run time: resolution, substeps, iterations, self-collision, legs; ours and the peer"
)]
struct AccuracyArgs {
    /// A small sweep (≤ 2K vertices, 20 frames), fit for the test suite.
    #[arg(long)]
    quick: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write accuracy.json, accuracy.csv, pareto.png and stages.png here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Frames per run (default: 20 quick, 45 full).
    #[arg(long, value_parser = super::count::<usize, 1, 10000>)]
    frames: Option<usize>,
}

#[derive(Parser, Debug)]
#[command(about = "Stiff and extreme cases judged by NaN, speed, energy, penetration and strain")]
struct StabilityArgs {
    /// 500-vertex garment and short timelines, fit for the test suite.
    #[arg(long)]
    quick: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write stability.json and stability.png here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Garment vertices (default: 500 quick, 2000 full).
    #[arg(long, value_parser = super::count::<usize, 300, 40000>)]
    vertices: Option<usize>,
    /// The capsule stand-in body instead of the skinned avatar (the same solver settings).
    #[arg(long)]
    capsules: bool,
    /// Run only the cases whose name contains this (repeatable); `--list` prints names.
    #[arg(long = "case")]
    cases: Vec<String>,
    /// Print the case names, one per line, and exit.
    #[arg(long)]
    list: bool,
}

#[derive(Parser, Debug)]
#[command(
    about = "Every garment the project can load, on synthetic and real motion, on the parametric and MakeHuman bodies: stays on, strain, penetration, speed"
)]
struct GarmentsArgs {
    /// A subset (every garment and every motion source once; under 3 minutes here).
    #[arg(long)]
    quick: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write garments.json and the contact sheets (contact-sheet-NN.png) here.
    #[arg(long, default_value = "bench-out/garments")]
    out: PathBuf,
    /// Motion frames per run (default: 45 quick, 90 full; the frame-rate runs use the
    /// next multiple of 12).
    #[arg(long, value_parser = super::count::<usize, 1, 10000>)]
    frames: Option<usize>,
    /// Run only the runs whose label (`garment@vertices / motion / body`) contains this
    /// (repeatable); `--list` prints the labels.
    #[arg(long = "only")]
    only: Vec<String>,
    /// Print the run labels of the plan, one per line, and exit.
    #[arg(long)]
    list: bool,
    /// No contact sheets.
    #[arg(long)]
    no_pictures: bool,
    /// Skip the peer solver (rapier-cloth-core) on the default scene.
    #[arg(long)]
    no_peer: bool,
}

/// `tryon bench garments`
pub fn garments(argv: Vec<String>) -> anyhow::Result<()> {
    let a: GarmentsArgs = super::parse(argv)?;
    crate::progress::set_quiet(a.json);
    if let Some(f) = a.frames {
        anyhow::ensure!(
            (1..=10_000).contains(&f),
            "--frames {f} is outside 1..10000"
        );
    }
    let mut plan = crate::bench::garments::GarmentsPlan::new(a.quick, a.frames);
    if !a.only.is_empty() {
        plan.runs
            .retain(|r| a.only.iter().any(|o| r.label().contains(o.as_str())));
        anyhow::ensure!(
            !plan.runs.is_empty(),
            "--only {:?} matches no run (see --list)",
            a.only
        );
    }
    if a.list {
        super::print_lines(plan.runs.iter().map(|r| r.label()));
        return Ok(());
    }
    plan.pictures = (!a.no_pictures).then(|| a.out.clone());
    plan.peer = !a.no_peer;
    crate::progress::log(format!(
        "bench garments: {} runs{}",
        plan.runs.len(),
        if a.quick { " (quick)" } else { "" }
    ));
    let mut r = crate::bench::garments::run(&plan)?;
    r["machine"] = bench::machine();
    crate::bench::report::write(&a.out, "garments.json", &serde_json::to_string_pretty(&r)?)?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        print!("{}", crate::bench::garments::table(&r));
    }
    Ok(())
}

#[derive(Parser, Debug)]
#[command(about = "Every benchmark (sim, latency, accuracy, stability) into one folder")]
struct AllArgs {
    #[arg(long)]
    out: PathBuf,
    /// Quick variants of every benchmark.
    #[arg(long)]
    quick: bool,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

pub fn accuracy(argv: Vec<String>) -> anyhow::Result<()> {
    let a: AccuracyArgs = super::parse(argv)?;
    crate::progress::set_quiet(a.json);
    let plan = accuracy_plan(a.quick, a.frames)?;
    let mut r = crate::bench::accuracy::run(&plan)?;
    r["machine"] = bench::machine();
    if let Some(dir) = &a.out {
        write_accuracy(dir, &r)?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        print!("{}", accuracy_table(&r));
    }
    Ok(())
}

pub fn stability(argv: Vec<String>) -> anyhow::Result<()> {
    let a: StabilityArgs = super::parse(argv)?;
    crate::progress::set_quiet(a.json);
    if a.list {
        super::print_lines(stability::CASES);
        return Ok(());
    }
    for c in &a.cases {
        anyhow::ensure!(
            stability::CASES.iter().any(|n| n.contains(c.as_str())),
            "--case `{c}` matches no stability case (see --list)"
        );
    }
    let mut plan = if a.quick {
        stability::StabilityPlan::quick()
    } else {
        stability::StabilityPlan::full()
    };
    if let Some(v) = a.vertices {
        anyhow::ensure!(
            (300..=40_000).contains(&v),
            "--vertices {v} is outside 300..40000"
        );
        plan.vertices = v;
    }
    if a.capsules {
        plan.avatar = false;
    }
    eprintln!(
        "bench stability: {} cases, {} vertices",
        stability::CASES.len(),
        plan.vertices
    );
    plan.only = a.cases.clone();
    plan.pictures = a.out.as_ref().map(|d| d.join("stability-cases"));
    let mut r = stability::run(&plan)?;
    r["machine"] = bench::machine();
    if let Some(dir) = &a.out {
        write_stability(dir, &r)?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        print!("{}", stability_table(&r));
    }
    Ok(())
}

/// `tryon bench all`
pub fn all(argv: Vec<String>) -> anyhow::Result<()> {
    let a: AllArgs = super::parse(argv)?;
    crate::progress::set_quiet(a.json);
    let (summary, md) = crate::bench::all::run(&a.out, a.quick)?;
    if a.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print!("{md}");
    }
    Ok(())
}

#[derive(Parser, Debug)]
#[command(
    about = "The pipeline in one process with the recording looped at 10x its pace into a sim that cannot keep up: RSS over time, latency, the garment's drift"
)]
struct LoadArgs {
    /// Replay speed, times the recorded pace (load: 10, soak: 1).
    #[arg(long)]
    speed: Option<f64>,
    /// Length of the run, s (load: 60, soak: 600).
    #[arg(long)]
    seconds: Option<f64>,
    /// Scene: a built-in name or a TOML file.
    #[arg(long, default_value = "tshirt")]
    scene: String,
    /// Output folder for load.json or soak.json and the renderer's contact sheet
    /// (default: bench-out/load or bench-out/soak).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

fn load_or_soak(name: &'static str, a: LoadArgs) -> anyhow::Result<()> {
    let (speed, seconds) = if name == "soak" {
        (1.0, 600.0)
    } else {
        (10.0, 60.0)
    };
    let out = crate::bench::load::run(&crate::bench::load::LoadOptions {
        name,
        speed: a.speed.unwrap_or(speed),
        seconds: a.seconds.unwrap_or(seconds),
        scene: a.scene,
        out: a.out.unwrap_or_else(|| format!("bench-out/{name}").into()),
    })?;
    if a.json {
        println!("{out}");
    } else {
        println!(
            "bench {name}: RSS {:.1} MB max, grew {:.2} MB after start-up; end to end p50 {:.1} ms, p99 {:.1} ms; drift {:.3} m; {} NaN rollbacks; {}",
            out["rss_max_mb"].as_f64().unwrap_or(0.0),
            out["rss_growth_mb"].as_f64().unwrap_or(0.0),
            out["end_to_end"]["p50_us"].as_f64().unwrap_or(0.0) / 1e3,
            out["end_to_end"]["p99_us"].as_f64().unwrap_or(0.0) / 1e3,
            out["garment_drift_max_m"].as_f64().unwrap_or(0.0),
            out["nan_rollbacks"],
            if out["passed"] == true { "passed".to_string() } else { format!("missed: {}", out["misses"]) }
        );
    }
    Ok(())
}

/// `tryon bench load`
pub fn load(argv: Vec<String>) -> anyhow::Result<()> {
    load_or_soak("load", super::parse(argv)?)
}

/// `tryon bench soak`: the same at the recorded pace, ten minutes by default.
pub fn soak(argv: Vec<String>) -> anyhow::Result<()> {
    load_or_soak("soak", super::parse(argv)?)
}

#[cfg(feature = "foxglove-ws")]
#[derive(Parser, Debug)]
#[command(
    about = "What the live Foxglove view (--foxglove-ws) costs the sim per step with no client connected"
)]
struct LiveArgs {
    /// Garment vertices of the stand-in stages.
    #[arg(long, default_value_t = 2000, value_parser = super::count::<usize, 3, 100000>)]
    vertices: usize,
    /// Steps per round (seven rounds; the median round is reported).
    #[arg(long, default_value_t = 20000, value_parser = super::count::<usize, 1, 10000000>)]
    steps: usize,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// `tryon bench live`
#[cfg(feature = "foxglove-ws")]
pub fn live(argv: Vec<String>) -> anyhow::Result<()> {
    let a: LiveArgs = super::parse(argv)?;
    let out = crate::bench::live::run(a.vertices, a.steps)?;
    if a.json {
        println!("{out}");
    } else {
        println!(
            "bench live: {:.2} us per step served with no client, {:.2} us bare: {:.4} ms per step (target 0.2 ms): {}",
            out["live_no_client_us_per_step"].as_f64().unwrap_or(0.0),
            out["bare_us_per_step"].as_f64().unwrap_or(0.0),
            out["no_client_overhead_ms_per_step"].as_f64().unwrap_or(0.0),
            if out["passed"] == true { "passed" } else { "missed" }
        );
    }
    Ok(())
}
