//! The benchmark suite (issue 8): error against run time ([`accuracy`]), numerical
//! stability on stiff and extreme cases ([`stability`]), what a scene leaves out (every
//! report lists the stages that ran and their share of the time; the accuracy sweep
//! compares a T-shirt with and without leg colliders and self-collision), and one folder
//! with everything (`tryon bench all`, [`machine`] + `summary.md`).

pub mod accuracy;
pub mod all;
pub mod avatar;
pub mod body;
pub mod body_measure;
pub mod garments;
pub mod ipc;
pub mod latency;
#[cfg(feature = "foxglove-ws")]
pub mod live;
pub mod load;
pub mod peer;
pub mod plot;
pub mod pose;
pub mod render;
pub mod report;
pub mod sim;
pub mod stability;

use serde_json::{json, Value};
use std::path::PathBuf;

/// Why a benchmark could not run or write its results.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    Simulate(#[from] crate::simulate::SimulateError),
    #[error(transparent)]
    Garment(#[from] crate::garment::GarmentError),
    #[error(transparent)]
    Drive(#[from] crate::drive::DriveError),
    #[error(transparent)]
    Avatar(#[from] crate::avatar::AvatarError),
    #[error(transparent)]
    Process(#[from] crate::process::ProcessError),
    #[error(transparent)]
    Pipeline(#[from] crate::pipeline::PipelineError),
    #[error(transparent)]
    Transport(#[from] crate::transport::TransportError),
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    #[error("the peer solver: {0}")]
    Peer(String),
    #[error("{0}")]
    Invalid(String),
    #[error("{path}: cannot {op}")]
    Io {
        path: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{what}: {error}")]
    Json {
        what: String,
        error: serde_json::Error,
    },
}

pub type Result<T> = std::result::Result<T, BenchError>;

/// The accuracy sweep: `quick` or full, `frames` per run where given (1..=10000).
pub fn accuracy_plan(quick: bool, frames: Option<usize>) -> Result<accuracy::AccuracyPlan> {
    let mut plan = if quick {
        accuracy::AccuracyPlan::quick()
    } else {
        accuracy::AccuracyPlan::full()
    };
    if let Some(f) = frames {
        if !(1..=10_000).contains(&f) {
            return Err(BenchError::Invalid(format!(
                "--frames {f} is outside 1..10000"
            )));
        }
        plan.frames = f;
    }
    Ok(plan)
}

/// The machine a benchmark ran on: CPU model, cores, load (Linux `/proc`).
pub fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|v| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let load: Vec<f64> = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| {
            s.split_whitespace()
                .take(3)
                .filter_map(|v| v.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    json!({
        "cpu": cpu,
        "cores": cores,
        "load_1_5_15": load,
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
        "threads_used": 1,
    })
}

/// The Pareto plot of an accuracy report: RMS error against ms per frame.
pub fn pareto_plot(report: &Value) -> crate::render::Image {
    let mut pts = Vec::new();
    let mut zero = Vec::new();
    for r in report["runs"].as_array().into_iter().flatten() {
        let (Some(x), Some(y)) = (r["ms_per_frame"].as_f64(), r["rms_error_mm"].as_f64()) else {
            continue;
        };
        let series = if r["reference"] == true {
            2
        } else if r["config"]["solver"] == "rapier-cloth-core" {
            1
        } else {
            0
        };
        if y <= 0.0 {
            zero.push(r["label"].as_str().unwrap_or("?").to_string());
        }
        pts.push(plot::Point {
            x,
            y,
            label: r["label"].as_str().unwrap_or("?").to_string(),
            series,
            front: r["pareto"] == true,
        });
    }
    let note = if zero.is_empty() {
        "error against the reference through the built-shape correspondence".to_string()
    } else {
        format!("not drawn (zero error): {}", zero.join(", "))
    };
    plot::scatter_loglog(
        "error against run time (T-shirt, walking)",
        "ms per frame (one core)",
        "RMS error, mm",
        &pts,
        &["tryon", "rapier-cloth-core", "reference"],
        &note,
    )
}

/// Bar chart of the stage shares of every accuracy run of our solver.
pub fn stage_plot(report: &Value) -> crate::render::Image {
    let mut items = Vec::new();
    for r in report["runs"].as_array().into_iter().flatten() {
        if r["config"]["solver"] != "tryon" {
            continue;
        }
        for (k, s) in r["stages"].as_array().into_iter().flatten().enumerate() {
            let name = s["stage"].as_str().unwrap_or("?");
            items.push((
                format!("{} {name}", r["label"].as_str().unwrap_or("?")),
                s["ms_per_frame"].as_f64().unwrap_or(0.0),
                k % 2,
            ));
        }
    }
    plot::bars("stage time per frame (what ran)", "ms", &items)
}

/// The stability report as a bar chart: worst speed / bound and pass marks.
pub fn stability_plot(report: &Value) -> crate::render::Image {
    let items: Vec<(String, f64, usize)> = report["cases"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|c| {
            let passed = c["passed"] == true;
            (
                format!(
                    "{} {}",
                    if passed { "pass" } else { "FAIL" },
                    c["name"].as_str().unwrap_or("?")
                ),
                c["peak_ke_j"].as_f64().unwrap_or(0.0) * 1e3,
                if passed { 2 } else { 1 },
            )
        })
        .collect();
    plot::bars("stability cases: peak kinetic energy", "mJ", &items)
}
