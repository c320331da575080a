//! The three real processes (capture, sim, render) on the checked-in walk: frames flow end
//! to end, a killed sim is restarted, both modes agree, two sessions do not mix.
//! Small frames (160x120, no PNG per frame) and few poses keep them fast.

mod gate;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use tryon::recording::sim_output::read_steps;

/// The pipelines share two cores: one test at a time.
static SERIAL: Mutex<()> = Mutex::new(());

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_tryon")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn demo(args: &[&str], out: &Path) -> serde_json::Value {
    let mut a = vec![
        "demo",
        "--headless",
        "--width",
        "160",
        "--height",
        "120",
        "--png-every",
        "0",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend_from_slice(args);
    let o = Command::new(bin())
        .args(&a)
        .current_dir(root())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "tryon {}: {stderr}", a.join(" "));
    assert!(!stderr.contains("panicked"), "{stderr}");
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

fn renderer_present() -> bool {
    gate::adapter()
}

#[test]
fn the_three_processes_move_frames_end_to_end_and_all_exit_cleanly() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    if !renderer_present() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let e2e = format!("t-e2e-{}", std::process::id());
    let rec = dir.path().join("e2e.mcap");
    let r = demo(
        &[
            "--session",
            &e2e,
            "--frames",
            "12",
            "--every-pose",
            "--record-out",
            rec.to_str().unwrap(),
        ],
        dir.path(),
    );
    let s = &r["stages"];
    assert_eq!(s["capture"]["frames_published"], 12, "{s}");
    assert_eq!(s["sim"]["frames_published"], 12, "{s}");
    // The renderer shows what reached it in order, none skipped or repeated (the demo
    // may end before the last frame arrives: shown, not all).
    let shown = &s["render"]["render"];
    assert!(shown["frames_shown"].as_u64().unwrap() >= 1, "{s}");
    assert_eq!(shown["gaps"]["skipped"], 0, "{s}");
    assert_eq!(shown["gaps"]["repeats"], 0, "{s}");
    assert_eq!(shown["rejected"]["count"], 0, "{s}");
    assert!(
        s["render"]["draw"]["frames_drawn"].as_u64().unwrap() >= 1,
        "{s}"
    );
    assert_eq!(s["sim"]["rejected"]["count"], 0);
    assert!(dir.path().join("frames/contact_sheet.png").is_file());
    let e2e = &s["render"]["latency"]["end_to_end"];
    assert!(
        e2e["count"].as_u64().unwrap() >= 1 && e2e["p50_us"].as_f64().unwrap() > 0.0,
        "{e2e}"
    );
    // What the sim sent, as recorded: every frame in order, the whole garment, finite, and
    // on the body (its centroid stays within 10 cm of where it sat relative to SpineMid).
    let steps = read_steps(&rec).unwrap();
    assert_eq!(steps.len(), 12);
    assert!(steps.windows(2).all(|w| w[0].time_ns < w[1].time_ns));
    let n = steps[0].positions.len();
    assert!(n > 1000, "{n} garment vertices");
    let spine = tryon::skeleton::Joint::SpineMid.index();
    let offset = |st: &tryon::recording::sim_output::RecordedStep| {
        let c = st.positions.iter().copied().sum::<glam::Vec3>() / st.positions.len() as f32;
        c - st.joints.expect("the avatar's joints with every step").0[spine]
    };
    let first = offset(&steps[0]);
    for (i, st) in steps.iter().enumerate() {
        assert_eq!(st.positions.len(), n, "step {i}");
        assert!(st.positions.iter().all(|p| p.is_finite()), "step {i}");
        let drift = offset(st).distance(first);
        assert!(
            drift < 0.10,
            "step {i}: the garment moved {drift} m off its place"
        );
    }
}

#[test]
fn in_process_and_three_processes_give_the_same_garment_and_two_sessions_do_not_mix() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    if !renderer_present() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = |name: &str| d.join(format!("{name}.mcap"));
    let walk = root().join("recordings/walk.mcap");
    let swing = root().join("recordings/arm-swing.mcap");
    let common = ["--every-pose", "--frames", "8"];
    // Two sessions side by side, with different recordings.
    let run = |session: &str, recording: &Path, out: PathBuf, mcap: PathBuf| {
        let mut a: Vec<String> = common.iter().map(|s| s.to_string()).collect();
        a.extend(["--session".into(), session.into(), "--recording".into()]);
        a.push(recording.display().to_string());
        a.extend(["--record-out".into(), mcap.display().to_string()]);
        std::thread::spawn(move || {
            let refs: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
            demo(&refs, Path::new(&out))
        })
    };
    let pid = std::process::id();
    let a = run(&format!("t-walk-{pid}"), &walk, d.join("a"), rec("walk"));
    let b = run(&format!("t-swing-{pid}"), &swing, d.join("b"), rec("swing"));
    a.join().unwrap();
    b.join().unwrap();
    let mut args: Vec<String> = common.iter().map(|s| s.to_string()).collect();
    args.extend([
        "--in-process".into(),
        "--session".into(),
        format!("t-inproc-{pid}"),
    ]);
    args.extend(["--record-out".into(), rec("inproc").display().to_string()]);
    let refs: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    demo(&refs, &d.join("c"));

    let procs = read_steps(&rec("walk")).unwrap();
    let inproc = read_steps(&rec("inproc")).unwrap();
    let swing = read_steps(&rec("swing")).unwrap();
    assert_eq!(procs.len(), 8);
    assert_eq!(inproc.len(), 8);
    for (p, q) in procs.iter().zip(&inproc) {
        let d = p
            .positions
            .iter()
            .zip(&q.positions)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max);
        assert!(
            d <= 1e-6,
            "step at {} ns: garments differ by {d} m",
            p.time_ns
        );
    }
    // The arm-swing session simulated its own poses.
    let last =
        |s: &[tryon::recording::sim_output::RecordedStep]| s.last().unwrap().joints.unwrap().0;
    let (w, s) = (last(&procs), last(&swing));
    let moved = w
        .iter()
        .zip(&s)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0f32, f32::max);
    assert!(
        moved > 0.01,
        "the two sessions produced the same avatar: mixed?"
    );
}

fn spawn(args: &[&str], log: &Path) -> Child {
    Command::new(bin())
        .args(args)
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).unwrap())
        .spawn()
        .unwrap()
}

fn wait(c: &mut Child, secs: u64) -> std::process::ExitStatus {
    let t = Instant::now();
    loop {
        if let Some(s) = c.try_wait().unwrap() {
            return s;
        }
        if t.elapsed() > Duration::from_secs(secs) {
            let _ = c.kill();
            panic!("a stage did not exit within {secs} s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_killed_sim_is_restarted_and_the_stream_resumes() {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    if !renderer_present() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |n: &str| d.join(n).display().to_string();
    let session = format!("t-restart-{}", std::process::id());
    let session = session.as_str();
    let (render_json, sim2_json) = (p("render.json"), p("sim2.json"));
    let frames = d.join("frames");
    let mut render = spawn(
        &[
            "render",
            "--session",
            session,
            "--headless",
            "--width",
            "160",
            "--height",
            "120",
            "--png-every",
            "10",
            "--out",
            &p("frames"),
            "--report-out",
            &render_json,
        ],
        &d.join("render.log"),
    );
    let mut capture = spawn(
        &["capture", "--session", session, "--loop", "--seconds", "14"],
        &d.join("capture.log"),
    );
    let mut sim = spawn(&["sim", "--session", session], &d.join("sim1.log"));
    // Mid-stream: once the first sim's garment frames are being drawn (a PNG written).
    let t = Instant::now();
    let drawn = || {
        std::fs::read_dir(&frames)
            .map(|r| {
                r.flatten()
                    .any(|e| e.path().extension().is_some_and(|x| x == "png"))
            })
            .unwrap_or(false)
    };
    while !drawn() {
        if t.elapsed() > Duration::from_secs(60) {
            panic!("hung: no frame drawn in 60 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    sim.kill().unwrap(); // SIGKILL: no cleanup, stale shared memory left behind
    sim.wait().unwrap();
    let mut sim2 = spawn(
        &["sim", "--session", session, "--report-out", &sim2_json],
        &d.join("sim2.log"),
    );
    for c in [&mut capture, &mut sim2, &mut render] {
        let st = wait(c, 60);
        assert!(
            st.success(),
            "{st}: {}",
            std::fs::read_to_string(d.join("sim2.log")).unwrap()
        );
    }
    let s2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&sim2_json).unwrap()).unwrap();
    assert!(s2["frames_published"].as_u64().unwrap() >= 3, "{s2}");
    assert!(s2["end_of_stream"].as_bool().unwrap(), "{s2}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&render_json).unwrap()).unwrap();
    let shown = r["render"]["frames_shown"].as_u64().unwrap();
    assert!(
        shown > s2["frames_published"].as_u64().unwrap(),
        "render saw only the second sim: {r}"
    );
    assert!(r["render"]["end_of_stream"].as_bool().unwrap(), "{r}");
}
