//! `tryon avatar`: one JSON object, measured back on the written mesh, clear errors.

mod tailor;

use std::process::Command;

fn tryon(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn tryon_avatar_json_reports_a_watertight_body_measured_within_two_percent() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b.obj");
    let o = tryon(&[
        "avatar",
        "--height",
        "1.70",
        "--chest",
        "0.857",
        "--waist",
        "0.795",
        "--hip",
        "0.904",
        "--vertices",
        "2500",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert_eq!(
        stdout.trim().lines().count(),
        1,
        "one JSON object: {stdout}"
    );
    let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(j["watertight"], true);
    for (k, want) in [
        ("height", 1.70),
        ("chest", 0.857),
        ("waist", 0.795),
        ("hip", 0.904),
    ] {
        let got = j["measured"][k].as_f64().unwrap();
        assert!(((got - want) / want).abs() < 0.02, "{k}: {got}");
    }
    // ... and so does a tailor's measure of the written OBJ (heights found on the mesh).
    let t = tailor::tailor(&tryon::garment::obj::read_body_mesh(&out).unwrap());
    for (k, got, want) in [
        ("height", t.height, 1.70),
        ("chest", t.chest, 0.857),
        ("waist", t.waist, 0.795),
        ("hip", t.hip, 0.904),
    ] {
        assert!(((got - want) / want).abs() < 0.02, "tailored {k}: {got}");
    }
    // The OBJ has the reported counts.
    let text = std::fs::read_to_string(&out).unwrap();
    let v = text.lines().filter(|l| l.starts_with("v ")).count();
    let f = text.lines().filter(|l| l.starts_with("f ")).count();
    assert_eq!(v as u64, j["vertices"].as_u64().unwrap());
    assert_eq!(f as u64, j["triangles"].as_u64().unwrap());
}

#[test]
fn a_negative_height_or_a_waist_larger_than_the_height_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.glb");
    for (flag, value, field) in [("--height", "-1", "height"), ("--waist", "1.9", "waist")] {
        let o = tryon(&["avatar", flag, value, "--out", out.to_str().unwrap()]);
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(field) && !e.contains("panicked"), "{e}");
    }
    assert!(!out.exists());
}

#[test]
fn a_glb_written_by_the_cli_loads_as_a_skinned_avatar() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b.glb");
    let o = tryon(&[
        "avatar",
        "--preset",
        "child",
        "--vertices",
        "2000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = tryon::avatar::io::load(&out).unwrap();
    assert_eq!(a.rig.bones.len(), 25);
}
