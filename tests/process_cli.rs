//! The `tryon` commands of the process layer, run as the user runs them.

use std::process::Command;

fn tryon(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(args)
        .current_dir(std::env::temp_dir())
        .output()
        .unwrap()
}

#[test]
fn bench_ipc_moves_garment_frames_between_two_processes_and_prints_one_json_object() {
    let out = tryon(&[
        "bench", "ipc", "--frames", "200", "--rate", "1000", "--json",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let stdout = String::from_utf8(out.stdout).unwrap();
    let j: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let hop = &j["hops"]["sim->render"];
    let (p50, p99) = (
        hop["p50_us"].as_f64().unwrap(),
        hop["p99_us"].as_f64().unwrap(),
    );
    assert!(p50 > 0.0 && p99 >= p50, "{j}");
    // Latest wins, so a frame may be skipped (how many depends on the machine's load), but
    // none arrives twice or out of order, or torn or altered, and none that was not sent.
    let (received, drained) = (
        j["received"].as_u64().unwrap(),
        j["drained"].as_u64().unwrap(),
    );
    assert!(received > 0 && received + drained <= 200, "{j}");
    assert_eq!(j["in_order"], true, "{j}");
    assert_eq!(j["corrupt_frames"], 0, "{j}");
    assert!(j["last_sequence"].as_u64().unwrap() < 200, "{j}");
    assert_eq!(j["bytes"], (3 * 2000 + 2 * 3800) * 4);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_bad_session_name_is_refused_with_the_rule() {
    let out = tryon(&["sim", "--session", "../x"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("session name"), "{stderr}");
}
