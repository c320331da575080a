//! `tryon bench all`: every benchmark into one folder, with `summary.md`.

use super::report::{
    accuracy_table, stability_table, summary_md, write, write_accuracy, write_stability,
};
use super::{accuracy, stability, BenchError, Result};
use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn pretty(v: &Value) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|error| BenchError::Json {
        what: "a report".into(),
        error,
    })
}

/// Runs `tryon <args>` as a child (its own process, so a failing benchmark cannot take
/// this one down) and returns the last JSON object it printed, or why there is none.
fn child_json(args: &[&str], limit: Duration) -> std::result::Result<Value, String> {
    let exe = std::env::current_exe().map_err(|e| format!("own executable: {e}"))?;
    eprintln!("bench all: tryon {}", args.join(" "));
    let mut child = Command::new(exe)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("start: {e}"))?;
    // Both pipes are drained while it runs: a child that writes more than a pipe holds
    // (64 KiB; `bench latency`'s three processes log every frame) would block in write
    // and never exit.
    let drain = |r: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            buf
        })
    };
    let out_t = drain(child.stdout.take().map(|r| Box::new(r) as _));
    let err_t = drain(child.stderr.take().map(|r| Box::new(r) as _));
    let t = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(st)) => break st,
            Ok(None) if t.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("timed out after {} s", limit.as_secs()));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(100)),
            Err(e) => return Err(e.to_string()),
        }
    };
    let stdout = out_t.join().unwrap_or_default();
    let stderr = err_t.join().unwrap_or_default();
    let stdout = String::from_utf8_lossy(&stdout);
    let stderr = String::from_utf8_lossy(&stderr);
    if !status.success() {
        let last = stderr
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("");
        return Err(format!("{status}: {last}"));
    }
    stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str::<Value>(l.trim()).ok())
        .ok_or_else(|| "printed no JSON object".to_string())
}

/// Every benchmark into `dir` (quick variants when `quick`): sim and latency as child
/// processes (a failing one cannot take this one down), accuracy and stability here;
/// writes `summary.md` and `summary.json` and returns the summary and the Markdown.
pub fn run(dir: &Path, quick: bool) -> Result<(Value, String)> {
    std::fs::create_dir_all(dir).map_err(|source| BenchError::Io {
        path: dir.to_path_buf(),
        op: "create",
        source,
    })?;
    let t0 = Instant::now();
    let machine = super::machine();
    let mut summary = json!({"bench": "all", "quick": quick, "machine": machine});
    // sim: the cloth's own benchmark.
    let sim_frames = if quick { "20" } else { "90" };
    match child_json(
        &["bench", "sim", "--json", "--frames", sim_frames],
        Duration::from_secs(900),
    ) {
        Ok(v) => {
            write(dir, "sim.json", &pretty(&v)?)?;
            summary["sim"] = v;
        }
        Err(e) => summary["sim"] = json!({"error": e}),
    }
    // latency: the three processes (may not be available in this build).
    let lat_dir = dir.join("latency");
    let lat_dir_s = lat_dir.to_string_lossy().to_string();
    let lat_frames = if quick { "60" } else { "300" };
    match child_json(
        &[
            "bench", "latency", "--json", "--frames", lat_frames, "--out", &lat_dir_s,
        ],
        Duration::from_secs(600),
    ) {
        Ok(v) => {
            write(dir, "latency.json", &pretty(&v)?)?;
            summary["latency"] = v;
        }
        Err(e) => summary["latency"] = json!({"error": e}),
    }
    // accuracy and stability in this process.
    let acc = accuracy::run(&super::accuracy_plan(quick, None)?);
    let acc_md = match acc {
        Ok(mut r) => {
            r["machine"] = machine.clone();
            write_accuracy(dir, &r)?;
            let md = accuracy_table(&r);
            summary["accuracy"] = json!({
                "runs": r["runs"].as_array().map_or(0, |v| v.len()),
                "leave_out": r["leave_out"],
            });
            md
        }
        Err(e) => {
            summary["accuracy"] = json!({"error": format!("{e}")});
            format!("failed: {e}\n")
        }
    };
    let mut plan = if quick {
        stability::StabilityPlan::quick()
    } else {
        stability::StabilityPlan::full()
    };
    plan.pictures = Some(dir.join("stability-cases"));
    let st = stability::run(&plan);
    let st_md = match st {
        Ok(mut r) => {
            r["machine"] = machine.clone();
            write_stability(dir, &r)?;
            summary["stability"] = json!({
                "cases_passed": r["cases_passed"],
                "cases_total": r["cases_total"],
                "failed": r["cases"].as_array().map(|c| c.iter()
                    .filter(|x| x["passed"] != true).map(|x| x["name"].clone()).collect::<Vec<_>>()),
            });
            stability_table(&r)
        }
        Err(e) => {
            summary["stability"] = json!({"error": format!("{e}")});
            format!("failed: {e}\n")
        }
    };
    summary["seconds"] = json!(t0.elapsed().as_secs_f64());
    let md = summary_md(&summary, &acc_md, &st_md);
    write(dir, "summary.md", &md)?;
    write(dir, "summary.json", &pretty(&summary)?)?;
    Ok((summary, md))
}
