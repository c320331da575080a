//! The pose commands as a user runs them.

use std::process::Command;

fn tryon(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(args)
        .output()
        .expect("run tryon")
}

#[test]
fn record_then_inspect_json_prints_exactly_one_object_with_the_promised_keys() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("squat.mcap");
    let o = out.to_str().unwrap();
    let r = tryon(&[
        "record",
        "synth",
        "--motion",
        "squat",
        "--seconds",
        "2",
        "--out",
        o,
        "--noise",
        "0.01",
        "--dropouts",
        "0.05",
        "--seed",
        "4",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let r = tryon(&["inspect", o, "--json"]);
    assert!(r.status.success());
    let stdout = String::from_utf8(r.stdout).unwrap();
    assert_eq!(stdout.trim().lines().count(), 1);
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(j["frames"], 60);
    assert_eq!(j["joints"], 25);
    assert_eq!(j["has_orientations"], true);
    assert!((j["rate_hz"].as_f64().unwrap() - 30.0).abs() < 0.01);
    assert!((j["duration_s"].as_f64().unwrap() - 59.0 / 30.0).abs() < 1e-3);
    assert!(j["not_tracked"].as_u64().unwrap() > 0 && j["inferred"].as_u64().unwrap() > 0);
}

#[test]
fn inspecting_a_truncated_file_fails_with_a_message_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("walk.mcap");
    let o = out.to_str().unwrap();
    assert!(tryon(&[
        "record",
        "synth",
        "--motion",
        "walk",
        "--seconds",
        "1",
        "--out",
        o
    ])
    .status
    .success());
    let bytes = std::fs::read(&out).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let r = tryon(&["inspect", cut.to_str().unwrap()]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("cut.mcap") && err.contains("truncated"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
}

#[test]
fn absurd_parameters_are_refused_with_the_flag_named() {
    let dir = tempfile::tempdir().unwrap();
    let never = dir.path().join("never.mcap");
    let r = tryon(&[
        "record",
        "synth",
        "--motion",
        "walk",
        "--seconds",
        "1",
        "--rate",
        "1e9",
        "--out",
        never.to_str().unwrap(),
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--rate"));
    let r = tryon(&["capture", "--replay", "recordings/walk.mcap", "--speed=-2"]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("speed"));
}

#[test]
fn the_checked_in_recordings_open_and_replay_as_fast_as_possible() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings");
    for name in [
        "walk",
        "arm-swing",
        "turn",
        "cross-arms",
        "squat",
        "t-pose",
        "walk-noisy",
    ] {
        let p = dir.join(format!("{name}.mcap"));
        let r = tryon(&[
            "capture",
            "--replay",
            p.to_str().unwrap(),
            "--as-fast-as-possible",
            "--no-wait-for-sim",
            "--session",
            &format!("pose-cli-{name}-{}", std::process::id()),
            "--json",
        ]);
        assert!(
            r.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        assert!(
            j["summary"]["frames_published"].as_u64().unwrap() >= 60,
            "{name}"
        );
    }
}
