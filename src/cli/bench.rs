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
        plan.runs.iter().for_each(|r| println!("{}", r.label()));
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
        stability::CASES.iter().for_each(|c| println!("{c}"));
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
