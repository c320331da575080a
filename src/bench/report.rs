//! What the benchmarks write: JSON, CSV and plots into a folder, and the Markdown tables
//! of `tryon bench all`'s `summary.md`.

use super::{accuracy, BenchError, Result};
use serde_json::Value;
use std::path::Path;

/// Writes `text` to `dir/name` (the folder made first).
pub fn write(dir: &Path, name: &str, text: &str) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| BenchError::Io {
        path: dir.to_path_buf(),
        op: "create",
        source,
    })?;
    let p = dir.join(name);
    std::fs::write(&p, text).map_err(|source| BenchError::Io {
        path: p.clone(),
        op: "write",
        source,
    })
}

fn pretty(v: &Value) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|error| BenchError::Json {
        what: "a report".into(),
        error,
    })
}

/// `accuracy.json`, `accuracy.csv`, `pareto.png` and `stages.png` into `dir`.
pub fn write_accuracy(dir: &Path, r: &Value) -> Result<()> {
    write(dir, "accuracy.json", &pretty(r)?)?;
    write(dir, "accuracy.csv", &accuracy::to_csv(r))?;
    crate::render::write_png(&dir.join("pareto.png"), &super::pareto_plot(r))?;
    crate::render::write_png(&dir.join("stages.png"), &super::stage_plot(r))?;
    Ok(())
}

/// `stability.json` and `stability.png` into `dir`.
pub fn write_stability(dir: &Path, r: &Value) -> Result<()> {
    write(dir, "stability.json", &pretty(r)?)?;
    crate::render::write_png(&dir.join("stability.png"), &super::stability_plot(r))?;
    Ok(())
}

/// The accuracy runs as a Markdown table.
pub fn accuracy_table(r: &Value) -> String {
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

/// The stability cases as a Markdown table.
pub fn stability_table(r: &Value) -> String {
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

/// The latency report as a table: one row per hop and end to end, p50/p95/p99/max in ms,
/// for each run (recorded pace, as fast as possible); the full JSON is `latency.json`.
pub fn latency_table(v: &Value) -> String {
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

/// `summary.md` of `tryon bench all`.
pub fn summary_md(s: &Value, acc: &str, st: &str) -> String {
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
