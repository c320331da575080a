//! `tryon bench accuracy | stability | all` (issue 8; the work is in `crate::bench`).

use crate::bench::{self, accuracy, stability};
use anyhow::Context;
use clap::Parser;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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
    #[arg(long)]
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
    #[arg(long)]
    vertices: Option<usize>,
    /// Membrane model for every case: triangles | edges (default: the avatar's, edges).
    #[arg(long)]
    membrane: Option<String>,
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

fn write(dir: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let p = dir.join(name);
    std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
}

fn accuracy_plan(quick: bool, frames: Option<usize>) -> anyhow::Result<accuracy::AccuracyPlan> {
    let mut plan = if quick {
        accuracy::AccuracyPlan::quick()
    } else {
        accuracy::AccuracyPlan::full()
    };
    if let Some(f) = frames {
        anyhow::ensure!(
            (1..=10_000).contains(&f),
            "--frames {f} is outside 1..10000"
        );
        plan.frames = f;
    }
    Ok(plan)
}

fn write_accuracy(dir: &Path, r: &Value) -> anyhow::Result<()> {
    write(dir, "accuracy.json", &serde_json::to_string_pretty(r)?)?;
    write(dir, "accuracy.csv", &accuracy::to_csv(r))?;
    crate::render::write_png(&dir.join("pareto.png"), &bench::pareto_plot(r))?;
    crate::render::write_png(&dir.join("stages.png"), &bench::stage_plot(r))?;
    Ok(())
}

fn write_stability(dir: &Path, r: &Value) -> anyhow::Result<()> {
    write(dir, "stability.json", &serde_json::to_string_pretty(r)?)?;
    crate::render::write_png(&dir.join("stability.png"), &bench::stability_plot(r))?;
    Ok(())
}

fn accuracy_table(r: &Value) -> String {
    let mut s = String::from(
        "| run | vertices | ms/frame | RMS error mm | max error mm | strain violations | penetrating | Pareto |\n|---|---|---|---|---|---|---|---|\n",
    );
    for x in r["runs"].as_array().into_iter().flatten() {
        if let Some(e) = x["error"].as_str().filter(|_| x["ms_per_frame"].is_null()) {
            s.push_str(&format!(
                "| {} | failed: {e} |||||||\n",
                x["label"].as_str().unwrap_or("?")
            ));
            continue;
        }
        s.push_str(&format!(
            "| {} | {} | {:.2} | {:.2} | {:.1} | {:.2}% | {} | {} |\n",
            x["label"].as_str().unwrap_or("?"),
            x["vertices"],
            x["ms_per_frame"].as_f64().unwrap_or(f64::NAN),
            x["rms_error_mm"].as_f64().unwrap_or(f64::NAN),
            x["max_error_mm"].as_f64().unwrap_or(f64::NAN),
            100.0 * x["strain_violation_fraction"].as_f64().unwrap_or(f64::NAN),
            x["penetrating_vertices"],
            if x["pareto"] == true { "yes" } else { "" },
        ));
    }
    s
}

fn stability_table(r: &Value) -> String {
    let mut s = String::from(
        "| case | passed | worst speed / its bound m/s | KE back after frames | penetration <1% after frames | inside last frame (pinched) | strain ok last frame | why not |\n|---|---|---|---|---|---|---|---|\n",
    );
    let opt = |v: &Value| v.as_u64().map_or("never".to_string(), |n| n.to_string());
    for c in r["cases"].as_array().into_iter().flatten() {
        s.push_str(&format!(
            "| {} | {} | {:.1} / {:.1} | {} | {} | {} ({}) | {:.1}% | {} |\n",
            match (c["name"].as_str(), c["picture"].as_str()) {
                (Some(n), Some(f)) => format!("[{n}](stability-cases/{f})"),
                (n, _) => n.unwrap_or("?").to_string(),
            },
            if c["passed"] == true { "yes" } else { "**no**" },
            c["speed_at_worst_frame_m_s"].as_f64().unwrap_or(f64::NAN),
            c["speed_bound_m_s"].as_f64().unwrap_or(f64::NAN),
            opt(&c["ke_recovered_after_frames"]),
            opt(&c["penetration_below_1pct_after_frames"]),
            c["penetrating_vertices_last"],
            c["pinched_vertices_last"],
            100.0 * c["strain_ok_fraction_last"].as_f64().unwrap_or(f64::NAN),
            c["failures"]
                .as_array()
                .map(|f| f
                    .iter()
                    .filter_map(|x| x.as_str())
                    .collect::<Vec<_>>()
                    .join("; "))
                .unwrap_or_default(),
        ));
    }
    s
}

pub fn accuracy(argv: Vec<String>) -> anyhow::Result<()> {
    let a: AccuracyArgs = super::parse(argv)?;
    let plan = accuracy_plan(a.quick, a.frames)?;
    let mut r = accuracy::run(&plan)?;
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
        plan.membrane = Default::default();
    }
    if let Some(m) = &a.membrane {
        plan.membrane = serde_json::from_value(json!(m))
            .map_err(|_| anyhow::anyhow!("--membrane `{m}` is not one of triangles, edges"))?;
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

/// Runs `tryon <args>` as a child (its own process, so a failing benchmark cannot take
/// this one down) and returns the last JSON object it printed, or why there is none.
fn child_json(args: &[&str], limit: Duration) -> Result<Value, String> {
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

/// The latency report as a table: one row per hop and end to end, p50/p95/p99/max in ms,
/// for each run (recorded pace, as fast as possible); the full JSON is `latency.json`.
fn latency_table(v: &Value) -> String {
    let ms = |x: &Value, k: &str| {
        x[k].as_f64()
            .map(|u| format!("{:.2}", u / 1e3))
            .unwrap_or_else(|| "-".into())
    };
    let mut md = String::from("![latency](latency/recorded_pace/render.png)\n");
    for run in ["recorded_pace", "as_fast_as_possible"] {
        let l = &v["runs"][run]["latency"];
        let Some(hops) = l["hops"].as_object() else {
            continue;
        };
        md.push_str(&format!(
            "\n{run} ({} frames), ms:\n\n| hop | p50 | p95 | p99 | max |\n|---|---|---|---|---|\n",
            l["frames"]
        ));
        let rows = hops
            .iter()
            .map(|(k, x)| (k.as_str(), x))
            .chain([("end to end", &l["end_to_end"])]);
        for (k, x) in rows {
            md.push_str(&format!(
                "| {k} | {} | {} | {} | {} |\n",
                ms(x, "p50_us"),
                ms(x, "p95_us"),
                ms(x, "p99_us"),
                ms(x, "max_us")
            ));
        }
    }
    if let Some(n) = v["note"].as_str() {
        md.push_str(&format!("\n{n}. Full figures: `latency.json`.\n"));
    }
    md
}

pub fn all(argv: Vec<String>) -> anyhow::Result<()> {
    let a: AllArgs = super::parse(argv)?;
    let dir = &a.out;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let t0 = Instant::now();
    let machine = bench::machine();
    let mut summary = json!({"bench": "all", "quick": a.quick, "machine": machine});
    // sim: the cloth's own benchmark.
    let sim_frames = if a.quick { "20" } else { "90" };
    match child_json(
        &["bench", "sim", "--json", "--frames", sim_frames],
        Duration::from_secs(900),
    ) {
        Ok(v) => {
            write(dir, "sim.json", &serde_json::to_string_pretty(&v)?)?;
            summary["sim"] = v;
        }
        Err(e) => summary["sim"] = json!({"error": e}),
    }
    // latency: the three processes (may not be available in this build).
    let lat_dir = dir.join("latency");
    let lat_dir_s = lat_dir.to_string_lossy().to_string();
    let lat_frames = if a.quick { "60" } else { "300" };
    match child_json(
        &[
            "bench", "latency", "--json", "--frames", lat_frames, "--out", &lat_dir_s,
        ],
        Duration::from_secs(600),
    ) {
        Ok(v) => {
            write(dir, "latency.json", &serde_json::to_string_pretty(&v)?)?;
            summary["latency"] = v;
        }
        Err(e) => summary["latency"] = json!({"error": e}),
    }
    // accuracy and stability in this process.
    let acc = accuracy::run(&accuracy_plan(a.quick, None)?);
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
            summary["accuracy"] = json!({"error": format!("{e:#}")});
            format!("failed: {e:#}\n")
        }
    };
    let mut plan = if a.quick {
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
            summary["stability"] = json!({"error": format!("{e:#}")});
            format!("failed: {e:#}\n")
        }
    };
    summary["seconds"] = json!(t0.elapsed().as_secs_f64());
    let md = summary_md(&summary, &acc_md, &st_md);
    write(dir, "summary.md", &md)?;
    write(
        dir,
        "summary.json",
        &serde_json::to_string_pretty(&summary)?,
    )?;
    if a.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print!("{md}");
    }
    Ok(())
}

fn summary_md(s: &Value, acc: &str, st: &str) -> String {
    let m = &s["machine"];
    let mut md = format!(
        "# tryon benchmarks\n\nMachine: {} ({} cores visible, load {} at the start), {} {}, one solver thread. Total {:.0} s{}.\n\n",
        m["cpu"].as_str().unwrap_or("?"),
        m["cores"],
        m["load_1_5_15"],
        m["os"].as_str().unwrap_or("?"),
        m["arch"].as_str().unwrap_or("?"),
        s["seconds"].as_f64().unwrap_or(0.0),
        if s["quick"] == true { " (quick variants)" } else { "" },
    );
    md.push_str("## Cloth solver (`bench sim`)\n\n");
    match s["sim"]["cases"].as_array() {
        Some(cases) => {
            md.push_str("| case | vertices (simulated) | ms/frame | max strain | peer ms/frame |\n|---|---|---|---|---|\n");
            for c in cases {
                md.push_str(&format!(
                    "| {} | {} ({}) | {:.2} | {:.3} | {} |\n",
                    c["name"].as_str().unwrap_or("?"),
                    c["vertices"],
                    c["simulated_vertices"],
                    c["median_ms_per_frame"].as_f64().unwrap_or(f64::NAN),
                    c["max_strain"].as_f64().unwrap_or(f64::NAN),
                    c["peer_median_ms_per_frame"]
                        .as_f64()
                        .map_or("-".into(), |v| format!("{v:.2}")),
                ));
            }
        }
        None => md.push_str(&format!("not run: {}\n", s["sim"]["error"])),
    }
    md.push_str("\n## Latency (`bench latency`)\n\n");
    match &s["latency"] {
        v if v.get("error").is_some() => md.push_str(&format!("not available: {}\n", v["error"])),
        v => md.push_str(&latency_table(v)),
    }
    md.push_str("\n## Error against run time (`bench accuracy`)\n\n![pareto](pareto.png)\n\n");
    md.push_str(acc);
    let lo = &s["accuracy"]["leave_out"];
    if let Some(c) = lo["compared"].as_array() {
        md.push_str(&format!(
            "\nLeft out: `{}` takes {:.2} ms/frame.\n",
            lo["minimal"].as_str().unwrap_or("?"),
            lo["minimal_ms_per_frame"].as_f64().unwrap_or(f64::NAN)
        ));
        for x in c {
            md.push_str(&format!(
                "- with `{}`: {:.2} ms/frame ({:+.0}%; {}), result differs by {:.2} mm RMS ({:.1} mm max)\n",
                x["with"].as_str().unwrap_or("?"),
                x["ms_per_frame"].as_f64().unwrap_or(f64::NAN),
                100.0 * x["extra_cost_fraction"].as_f64().unwrap_or(f64::NAN),
                x["stage_ms_difference"]
                    .as_object()
                    .map(|m| m
                        .iter()
                        .filter(|(_, v)| v.as_f64().is_some_and(|d| d.abs() >= 0.005))
                        .map(|(k, v)| format!("{k} {:+.2} ms", v.as_f64().unwrap_or(0.0)))
                        .collect::<Vec<_>>()
                        .join(", "))
                    .unwrap_or_default(),
                x["rms_difference_mm"].as_f64().unwrap_or(f64::NAN),
                x["max_difference_mm"].as_f64().unwrap_or(f64::NAN),
            ));
        }
    }
    md.push_str("\n## Stability (`bench stability`)\n\n![stability](stability.png)\n\n");
    md.push_str(st);
    md
}
