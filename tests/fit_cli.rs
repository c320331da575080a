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
    let dir = tempfile::tempdir().unwrap();
    let x = dir.path().join("x");
    let x = x.to_str().unwrap();
    let o = tryon(&["fit", "--case", "nope", "--out", x]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown fit case `nope`"));
    let o = tryon(&[
        "fit",
        "--garment",
        "tshirt",
        "--target-body",
        "giant",
        "--out",
        x,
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
        x,
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.bvh"));
}

#[test]
fn a_pose_case_is_skipped_with_a_message_when_the_data_is_absent() {
    let dir = tempfile::tempdir().unwrap();
    // No assets folder, whatever this machine has.
    let o = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(["fit", "--case", "pose-fight", "--out"])
        .arg(dir.path())
        .env_remove("TRYON_ASSETS")
        .output()
        .unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("skipped"), "{err}");
    assert!(err.contains("TRYON_ASSETS"), "{err}");
}

#[test]
fn a_fitted_garment_written_by_fit_loads_back_on_its_body_with_its_material_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let (first, second) = (dir.path().join("first"), dir.path().join("second"));
    let o = tryon(&[
        "fit",
        "--garment",
        "tshirt",
        "--target-body",
        "slim",
        "--garment-vertices",
        "400",
        "--body-vertices",
        "2000",
        "--restore-steps",
        "15",
        "--out",
        first.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let obj = first.join("fitted.obj");
    let fitted = tryon::garment::load(&obj, None).unwrap();
    // Positions as written, the pattern (not the draped shape) as the rest state.
    let m = tryon::measurements::Measurements::preset(tryon::measurements::Preset::Standard);
    let cut = tryon::garment::procedural::build(
        tryon::garment::procedural::GarmentKind::Tshirt,
        tryon::garment::Grade::M,
        &m,
        400,
    )
    .unwrap();
    assert_eq!(fitted.triangles, cut.triangles);
    let area = |g: &tryon::garment::Garment| g.material_area() as f64;
    assert!((area(&fitted) / area(&cut) - 1.0).abs() < 1e-4);
    assert!(fitted.panels.len() > 1, "panels {:?}", fitted.panels);
    // Fitting it again on the same body starts where it is: nothing inside the body.
    let o = tryon(&[
        "fit",
        "--garment",
        obj.to_str().unwrap(),
        "--reference-body",
        "slim",
        "--target-body",
        "slim",
        "--body-vertices",
        "2000",
        "--restore-steps",
        "15",
        "--json",
        "--out",
        second.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rep["penetrating_before_untangle"], 0, "{rep}");
    assert!(rep["area_change"].as_f64().unwrap().abs() < 1e-3, "{rep}");
}
