//! Every command no other test runs, through the binary as a user runs it, on tiny inputs:
//! its exit status, its output files and the keys of its JSON.

mod bvh_text;
mod gate;

use std::path::Path;
use std::process::Command;

/// Runs `tryon ARGS` in `dir`; returns its stdout's JSON object (the last line that is one).
fn tryon_json(dir: &Path, args: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(args)
        .current_dir(dir)
        .env_remove("TRYON_ASSETS")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "tryon {}: {stderr}", args.join(" "));
    assert!(!stderr.contains("panicked"), "{stderr}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .unwrap_or_else(|| panic!("tryon {}: no JSON on stdout: {stdout}", args.join(" ")));
    serde_json::from_str(line).unwrap()
}

fn has(j: &serde_json::Value, keys: &[&str]) {
    for k in keys {
        assert!(!j[k].is_null(), "no `{k}` in {j}");
    }
}

#[test]
fn simulate_writes_its_garment_frames_and_a_summary_with_the_run_fields() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("walk");
    let j = tryon_json(
        d.path(),
        &[
            "simulate",
            "--frames",
            "3",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ],
    );
    has(
        &j,
        &[
            "median_ms_per_frame",
            "max_strain",
            "stayed_on",
            "within_limits_fraction",
            "penetrating_vertices_last",
            "pinched_vertices_last",
            "simulated_vertices",
            "stages",
        ],
    );
    assert_eq!(j["frames"], 3);
    for f in ["garment.bin", "first.obj", "last.obj", "summary.json"] {
        assert!(out.join(f).is_file(), "no {f}");
    }
    // garment.bin: header, then 3 frames of positions and strains (format in garments.md).
    let bin = std::fs::read(out.join("garment.bin")).unwrap();
    let u32_at = |i: usize| u32::from_le_bytes(bin[i..i + 4].try_into().unwrap()) as usize;
    assert_eq!(&bin[..4], b"TRYG");
    let (v, t) = (u32_at(8), u32_at(12));
    assert_eq!(v, j["vertices"].as_u64().unwrap() as usize);
    assert_eq!(bin.len(), 16 + 12 * t + 3 * (4 + 12 * v + 8 * t));
}

/// The test BVH (`tests/bvh_text`: Mixamo-style names, about 160 units, centimetres), 4
/// frames at 25 Hz, the root walking 1 cm a frame.
fn mixamo_like_bvh() -> String {
    bvh_text::text("0.04", &bvh_text::walking(4))
}

#[test]
fn import_turns_a_bvh_capture_into_a_recording_that_inspect_reads_back() {
    let d = tempfile::tempdir().unwrap();
    let bvh = d.path().join("walk.bvh");
    std::fs::write(&bvh, mixamo_like_bvh()).unwrap();
    let mcap = d.path().join("walk.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args([
            "import",
            "bvh",
            bvh.to_str().unwrap(),
            "--out",
            mcap.to_str().unwrap(),
            "--placement",
            "first-frame",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("BVH joint naming: Mixamo"), "{stderr}");
    let j = tryon_json(d.path(), &["inspect", mcap.to_str().unwrap(), "--json"]);
    // Four frames at 25 Hz (0.12 s), resampled at 30 Hz: 0, 1/30, 2/30 and 3/30 s.
    assert_eq!(j["frames"], 4, "{j}");
    assert!(j["min_z"].as_f64().unwrap() > 2.0, "{j}");
    assert!(j["source"].as_str().unwrap().contains("Mixamo"), "{j}");
    let (frames, _) = tryon::recording::read_recording(&mcap).unwrap();
    use tryon::skeleton::Joint;
    let at = |f: usize, j: Joint| frames[f].joints[j.index()].position;
    // Person-sized in metres (the file is in centimetres, found from the skeleton's size),
    // feet on the floor 1 m below the camera, the first frame 2.5 m in front of it.
    let h = at(0, Joint::Head).y - at(0, Joint::FootLeft).y;
    assert!((1.5..1.65).contains(&h), "head above toe {h} m");
    assert!(
        (at(0, Joint::FootLeft).y + 1.0).abs() < 0.05,
        "{}",
        at(0, Joint::FootLeft)
    );
    assert!((at(0, Joint::SpineBase).z - 2.5).abs() < 1e-3);
    // The root walked 1 cm per 1/25 s: 2.5 cm by 0.1 s.
    let walked = at(3, Joint::SpineBase).distance(at(0, Joint::SpineBase));
    assert!((walked - 0.025).abs() < 0.002, "walked {walked} m");
}

#[test]
fn bench_sim_reports_every_case_with_its_time_and_strain() {
    let d = tempfile::tempdir().unwrap();
    let j = tryon_json(
        d.path(),
        &["bench", "sim", "--frames", "3", "--no-peer", "--json"],
    );
    let cases = j["cases"].as_array().unwrap();
    let names: Vec<&str> = cases.iter().map(|c| c["name"].as_str().unwrap()).collect();
    for n in [
        "tshirt-2k",
        "tshirt-2k-self",
        "tshirt-20k",
        "tshirt-20k-embedded",
    ] {
        assert!(names.contains(&n), "{names:?}");
    }
    for c in cases {
        has(
            c,
            &[
                "simulated_vertices",
                "threads",
                "self_collision",
                "median_ms_per_frame",
                "max_strain",
            ],
        );
        assert!(c["max_strain"].as_f64().unwrap().is_finite(), "{c}");
    }
}

#[test]
fn bench_pose_and_bench_avatar_print_their_speeds() {
    let d = tempfile::tempdir().unwrap();
    let j = tryon_json(
        d.path(),
        &["bench", "pose", "--runs", "1", "--seconds", "2", "--json"],
    );
    has(
        &j,
        &["mcap_read_frames_per_s", "clean_retarget_us_per_frame"],
    );
    assert!(j["mcap_read_frames_per_s"].as_f64().unwrap() > 0.0, "{j}");
    let j = tryon_json(
        d.path(),
        &[
            "bench",
            "avatar",
            "--vertices",
            "2000",
            "--frames",
            "5",
            "--runs",
            "1",
            "--json",
        ],
    );
    has(
        &j,
        &[
            "skin_ms_per_frame",
            "collision_ms_per_frame",
            "collision_vertices",
        ],
    );
}

#[test]
fn bench_latency_measures_every_hop_of_the_three_processes() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("latency");
    let j = tryon_json(
        d.path(),
        &[
            "bench",
            "latency",
            "--frames",
            "20",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ],
    );
    has(&j, &["end_to_end", "hops"]);
    assert!(j["end_to_end"]["count"].as_u64().unwrap() > 0, "{j}");
    for h in ["capture->sim", "sim->render"] {
        assert!(j["hops"][h]["p99_us"].as_f64().unwrap() > 0.0, "{h}: {j}");
    }
}

#[test]
fn snapshot_and_bench_render_draw_on_the_adapter_here() {
    if !gate::adapter() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let png = d.path().join("s.png");
    let j = tryon_json(
        d.path(),
        &[
            "snapshot",
            "--width",
            "160",
            "--height",
            "120",
            "--out",
            png.to_str().unwrap(),
            "--json",
        ],
    );
    assert!(png.is_file(), "{j}");
    let img = tryon::render::read_png(&png).unwrap();
    assert_eq!((img.width, img.height), (160, 120));
    let j = tryon_json(
        d.path(),
        &[
            "bench", "render", "--width", "160", "--height", "120", "--frames", "2", "--json",
        ],
    );
    has(&j, &["adapter", "median_frame_ms", "triangles"]);
}

/// One second of the synthetic walk at 30 Hz, in Kinect camera space: what a sensor sees.
fn walk_frames() -> Vec<tryon::pose::PoseFrame> {
    let clean = tryon::synth::SynthOptions {
        noise: 0.0,
        dropouts: 0.0,
        seed: 1,
    };
    tryon::synth::synthesize(tryon::synth::Motion::Walk, 1.0, 30.0, &clean)
}

/// Imports `file` as `format` into `out` and reads it back: the frames as recorded.
fn import_and_read(
    d: &Path,
    format: &str,
    file: &Path,
) -> (serde_json::Value, Vec<tryon::pose::PoseFrame>) {
    let mcap = d.join(format!("{format}.mcap"));
    let o = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(["import", format])
        .arg(file)
        .arg("--out")
        .arg(&mcap)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = tryon_json(d, &["inspect", mcap.to_str().unwrap(), "--json"]);
    (j, tryon::recording::read_recording(&mcap).unwrap().0)
}

#[test]
fn import_turns_a_kinect_csv_and_a_keraal_file_into_recordings_that_hold_their_positions() {
    let d = tempfile::tempdir().unwrap();
    let frames = walk_frames();
    // Kinect CSV: ticks of 100 ns, then x, y, z, state (2: tracked) per joint.
    let csv: String = frames
        .iter()
        .map(|f| {
            let mut l = format!("{},", f.timestamp_ns / 100);
            for j in &f.joints {
                l += &format!("{},{},{},2,", j.position.x, j.position.y, j.position.z);
            }
            l + "\n"
        })
        .collect();
    // KERAAL: x y z and a quaternion x y z w per joint, no timestamps (30 Hz).
    let keraal: String = frames
        .iter()
        .map(|f| {
            let v: Vec<String> = f
                .joints
                .iter()
                .map(|j| format!("{} {} {} 0 0 0 1", j.position.x, j.position.y, j.position.z))
                .collect();
            v.join(" ") + "\n"
        })
        .collect();
    for (format, text) in [("kinect-csv", csv), ("keraal", keraal)] {
        let file = d.path().join(format!("walk.{format}"));
        std::fs::write(&file, text).unwrap();
        let (j, back) = import_and_read(d.path(), format, &file);
        assert_eq!(j["frames"], 30, "{format}: {j}");
        assert!(
            (j["rate_hz"].as_f64().unwrap() - 30.0).abs() < 0.1,
            "{format}: {j}"
        );
        assert_eq!(back.len(), frames.len());
        // The positions come back as written (the importers do not move a capture that
        // already stands before the camera), to the text's precision.
        for (a, b) in frames.iter().zip(&back) {
            for (p, q) in a.joints.iter().zip(&b.joints) {
                assert!(p.position.distance(q.position) < 1e-5, "{format}");
            }
        }
    }
}

#[test]
fn bench_accuracy_writes_its_table_and_plots_and_reports_every_run() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("acc");
    let j = tryon_json(
        d.path(),
        &[
            "bench",
            "accuracy",
            "--quick",
            "--frames",
            "4",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    for f in ["accuracy.json", "accuracy.csv", "pareto.png", "stages.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let runs = j["runs"]
        .as_array()
        .unwrap_or_else(|| panic!("no runs in {j}"));
    assert!(runs.len() >= 2, "{j}");
    for r in runs {
        has(
            r,
            &["label", "config", "ms_per_frame", "rms_error_mm", "pareto"],
        );
        assert!(r["rms_error_mm"].as_f64().unwrap().is_finite(), "{r}");
    }
}

#[test]
fn bench_stability_runs_a_named_case_and_writes_its_report_and_plot() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("stab");
    let j = tryon_json(
        d.path(),
        &[
            "bench",
            "stability",
            "--quick",
            "--case",
            "control-standing-still",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(out.join("stability.json").is_file() && out.join("stability.png").is_file());
    let cases = j["cases"]
        .as_array()
        .unwrap_or_else(|| panic!("no cases in {j}"));
    assert_eq!(cases.len(), 1, "{j}");
    has(
        &cases[0],
        &[
            "name",
            "passed",
            "nan_or_inf",
            "max_stretch_last",
            "peak_ke_j",
            "penetrating_vertices_last",
        ],
    );
}

#[test]
fn bench_garments_runs_one_labelled_run_and_reports_the_issues_fields() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("g");
    let j = tryon_json(
        d.path(),
        &[
            "bench",
            "garments",
            "--quick",
            "--only",
            "pants@2000 / turn",
            "--frames",
            "6",
            "--no-pictures",
            "--no-peer",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(out.join("garments.json").is_file());
    let runs = j["runs"]
        .as_array()
        .unwrap_or_else(|| panic!("no runs in {j}"));
    assert_eq!(runs.len(), 1, "{j}");
    has(
        &runs[0],
        &[
            "garment",
            "motion",
            "body",
            "stayed_on",
            "within_limits_fraction",
            "max_strain",
            "median_ms_per_frame",
        ],
    );
    let r = &runs[0];
    assert_eq!(
        (r["garment"].as_str(), r["motion"].as_str()),
        (Some("pants"), Some("turn"))
    );
    assert_eq!(r["steps"], 6, "{r}");
}

#[test]
fn bench_all_quick_fills_one_folder_with_every_benchmark_and_a_summary() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("all");
    let j = tryon_json(
        d.path(),
        &[
            "bench",
            "all",
            "--quick",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    has(
        &j,
        &[
            "sim",
            "latency",
            "accuracy",
            "stability",
            "machine",
            "seconds",
        ],
    );
    for f in [
        "summary.json",
        "summary.md",
        "sim.json",
        "latency.json",
        "accuracy.json",
        "stability.json",
        "pareto.png",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
}

#[test]
fn demo_no_twist_retargets_the_stream_by_swing_alone() {
    // Every pose stepped: without it a loaded machine's sim may take the last poses in one
    // step and end before the renderer draws (the demo then fails, rightly, having drawn
    // nothing).
    let d = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args([
            "demo",
            "--in-process",
            "--headless",
            "--frames",
            "6",
            "--every-pose",
            "--width",
            "64",
            "--height",
            "36",
            "--png-every",
            "0",
            "--no-twist",
            "--out",
        ])
        .arg(d.path().join("demo"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("retargeting by swing alone"), "{stderr}");
}

#[test]
fn bench_load_and_bench_soak_report_memory_latency_and_drift_over_the_run() {
    for (name, speed) in [("load", 10.0), ("soak", 1.0)] {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join(name);
        let j = tryon_json(
            d.path(),
            &[
                "bench",
                name,
                "--seconds",
                "3",
                "--json",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert!(out.join(format!("{name}.json")).is_file());
        has(
            &j,
            &[
                "rss_mb",
                "rss_growth_mb",
                "end_to_end",
                "end_to_end_window_p50_us",
                "garment_drift_max_m",
                "nan_rollbacks",
                "poses_drained_unread",
                "passed",
                "misses",
            ],
        );
        assert_eq!(j["run"], name);
        assert_eq!(j["speed"].as_f64(), Some(speed), "{j}");
        // A sample a second, of this process's resident memory.
        let rss = j["rss_mb"].as_array().unwrap();
        assert!(rss.len() >= 3, "{j}");
        assert!(rss.iter().all(|s| s[1].as_f64().unwrap() > 1.0), "{j}");
        assert!(j["garment_drift_max_m"].as_f64().unwrap().is_finite());
    }
}

#[test]
fn a_list_read_by_a_reader_that_stops_at_once_ends_quietly_not_in_a_panic() {
    use std::process::Stdio;
    for args in [
        &["bench", "garments", "--list"][..],
        &["simulate", "--list-scenes"],
        &["fit", "--list-cases"],
        &["bench", "stability", "--list"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_tryon"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The reader goes away before the first line (as `| head -0` would).
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(o.status.success(), "{args:?}: {}", o.status);
    }
}

#[test]
fn bench_live_times_the_live_view_with_no_client_against_the_same_stages_unwrapped() {
    let d = tempfile::tempdir().unwrap();
    let j = tryon_json(
        d.path(),
        &[
            "bench",
            "live",
            "--steps",
            "2000",
            "--vertices",
            "500",
            "--json",
        ],
    );
    has(
        &j,
        &[
            "bare_us_per_step",
            "live_no_client_us_per_step",
            "no_client_overhead_ms_per_step",
            "passed",
        ],
    );
    // Both were timed (what the wrapper adds is 0.1 µs here, below the timer noise of a
    // short run, so the two are not ordered here).
    let (bare, live) = (
        j["bare_us_per_step"].as_f64().unwrap(),
        j["live_no_client_us_per_step"].as_f64().unwrap(),
    );
    assert!(bare > 0.0 && live > 0.0, "{j}");
    assert!(j["garment_vertices"].as_u64().unwrap() >= 500, "{j}");
}
