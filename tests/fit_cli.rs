//! `tryon fit` on the command line: case names, bad input.

use std::process::Command;

fn tryon(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn list_cases_prints_the_case_names_one_per_line() {
    let o = tryon(&["fit", "--list-cases"]);
    assert!(o.status.success());
    let s = String::from_utf8(o.stdout).unwrap();
    let names: Vec<&str> = s.lines().collect();
    let want: Vec<&str> = tryon::fit::cases::CASES.iter().map(|c| c.0).collect();
    assert_eq!(names, want);
    for n in ["body-slim", "grades", "loop", "child", "pose-fight"] {
        assert!(names.contains(&n), "{n}");
    }
}

#[test]
fn an_unknown_case_and_a_bad_body_are_refused_by_name() {
    let o = tryon(&["fit", "--case", "nope", "--out", "/tmp/x"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown fit case `nope`"));
    let o = tryon(&[
        "fit",
        "--garment",
        "tshirt",
        "--target-body",
        "giant",
        "--out",
        "/tmp/x",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("`giant`"));
    let o = tryon(&[
        "fit",
        "--garment",
        "tshirt",
        "--target-body",
        "slim",
        "--target-pose",
        "missing.bvh@2",
        "--out",
        "/tmp/x",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.bvh"));
}

#[test]
fn a_pose_case_is_skipped_with_a_message_when_the_data_is_absent() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/mocap/bvh/makehuman_poses/fight01.bvh");
    if data.is_file() {
        eprintln!(
            "skip: {} is present (the case runs instead)",
            data.display()
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let o = tryon(&[
        "fit",
        "--case",
        "pose-fight",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("skipped"));
}
