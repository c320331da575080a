//! The paper's experiments (`tryon fit --case NAME`) run through the binary at their own
//! size (1,500-vertex garment, 4,000-vertex bodies: a few seconds each) with the default
//! restore schedule, each judged by the criteria written here, not by the fit's verdict:
//! no garment vertex inside the body, the material area (the grade) within 1%, at least
//! 99% of the triangles within the ±10% strain limits.
//!
//! At a third of that size the verdicts change (measured: `pose-standing` and
//! `pose-fight` end with 98.3% and 97.9% within the limits at 500 vertices; `child` comes
//! off and `loop` returns 5.5 mm at 1,000), which is why the cases run at their own.

mod gate;

use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// Runs `tryon fit --case case --out dir --json`: its exit success and its JSON.
fn run_case(case: &str, dir: &Path) -> (bool, Value) {
    let o = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(["fit", "--case", case, "--json", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!stderr.contains("panicked"), "{case}: {stderr}");
    let text = String::from_utf8_lossy(&o.stdout);
    let j: Value = serde_json::from_str(text.trim())
        .unwrap_or_else(|e| panic!("{case}: not one JSON object ({e}): {text}\n{stderr}"));
    (o.status.success(), j)
}

/// The paper's criteria for one fit report (a JSON object of `tryon fit`).
fn meets_the_criteria(case: &str, r: &Value) {
    let f = |k: &str| {
        r[k].as_f64()
            .unwrap_or_else(|| panic!("{case}: no number `{k}` in {r}"))
    };
    assert_eq!(f("penetrating_vertices"), 0.0, "{case}: {r}");
    assert!(f("area_change").abs() <= 0.01, "{case}: {r}");
    assert!(f("within_limits_fraction") >= 0.99, "{case}: {r}");
    assert!(f("nan_rollbacks") == 0.0, "{case}: {r}");
    // The restore ran the default schedule (15..120 steps, from the change), not a fixed one.
    assert!((15.0..=120.0).contains(&f("restore_steps")), "{case}: {r}");
}

/// Files `tryon fit` writes for one fit named `stem`.
fn wrote(dir: &Path, stem: &str) {
    for f in [
        format!("{stem}.obj"),
        format!("{stem}.json"),
        format!("{stem}-stress.png"),
    ] {
        let p = dir.join(&f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{f} missing"
        );
    }
    assert!(dir.join("case.json").is_file());
}

#[test]
fn the_body_cases_put_the_shirt_on_a_slim_a_standard_a_strong_and_a_child_body_within_the_criteria()
{
    for case in ["body-slim", "body-standard", "body-strong", "child"] {
        let dir = tempfile::tempdir().unwrap();
        let (ok, j) = run_case(case, dir.path());
        meets_the_criteria(case, &j);
        assert_eq!(j["off_body_vertices"], 0, "{case}: {j}");
        assert!(ok && j["fitted"] == true, "{case}: {j}");
        wrote(dir.path(), case);
        // The written garment reads back with the vertex count the report gives.
        let g = tryon::garment::obj::load_tryon(&dir.path().join(format!("{case}.obj"))).unwrap();
        assert_eq!(
            Some(g.vertex_count() as u64),
            j["garment_vertices"].as_u64()
        );
        assert!(g.positions.iter().all(|p| p.is_finite()));
    }
}

#[test]
fn the_grades_case_names_a_grade_larger_than_m_for_the_strong_body() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, j) = run_case("grades", dir.path());
    assert!(ok, "{j}");
    let fits = j["fits"].as_array().unwrap();
    let names: Vec<&str> = fits
        .iter()
        .map(|f| f["garment"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["tshirt-S", "tshirt-M", "tshirt-L", "tshirt-XL"]);
    // The strong body's chest (1.10 m) is larger than the standard one the grades are cut
    // for: a larger grade sits with less strain, so the mean strain falls from S to XL.
    let strain: Vec<f64> = fits
        .iter()
        .map(|f| f["mean_strain"].as_f64().unwrap())
        .collect();
    assert!(
        strain.windows(2).all(|w| w[0] >= w[1]),
        "mean strain by grade {strain:?}"
    );
    let best = j["best_grade"].as_str().unwrap();
    assert!(best == "L" || best == "XL", "{best}");
    let chosen = &fits[["S", "M", "L", "XL"]
        .iter()
        .position(|g| *g == best)
        .unwrap()];
    meets_the_criteria("grades", chosen);
    for g in ["S", "M", "L", "XL"] {
        wrote(dir.path(), g);
    }
}

#[test]
fn the_loop_case_comes_back_to_its_first_state_within_5_mm_measured_on_the_written_objs() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, j) = run_case("loop", dir.path());
    assert!(ok, "{j}");
    for f in j["fits"].as_array().unwrap() {
        meets_the_criteria("loop", f);
    }
    // The RMS measured here from the files, not taken from the report.
    let load = |s: &str| {
        tryon::garment::obj::load_tryon(&dir.path().join(format!("{s}.obj")))
            .unwrap()
            .positions
    };
    let (first, back) = (load("A"), load("A-again"));
    assert_eq!(first.len(), back.len());
    let rms = (first
        .iter()
        .zip(&back)
        .map(|(a, b)| a.distance_squared(*b) as f64)
        .sum::<f64>()
        / first.len() as f64)
        .sqrt();
    assert!(rms <= 0.005, "loop RMS {:.2} mm", rms * 1e3);
    let reported = j["loop_rms_m"].as_f64().unwrap();
    assert!((rms - reported).abs() < 1e-4, "{rms} vs {reported}");
}

#[test]
fn the_pose_cases_move_the_shirt_from_the_t_pose_into_three_makehuman_poses_within_the_criteria() {
    for case in ["pose-standing", "pose-fight", "pose-gym"] {
        let bvh = format!("mocap/bvh/makehuman_poses/{}01.bvh", &case[5..]);
        if gate::asset(&bvh).is_none() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let (ok, j) = run_case(case, dir.path());
        assert!(j["skipped"].is_null(), "{case}: {j}");
        for f in j["fits"].as_array().unwrap() {
            meets_the_criteria(case, f);
        }
        // The second fit's restore is longer than the first's: it turns the arms down from
        // the T-pose (the schedule follows the largest joint rotation).
        let steps: Vec<u64> = j["fits"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["restore_steps"].as_u64().unwrap())
            .collect();
        assert!(steps[1] > steps[0], "{case}: restore steps {steps:?}");
        assert!(ok, "{case}: {j}");
        wrote(dir.path(), "tpose");
        wrote(dir.path(), case);
    }
}

#[test]
fn the_table2_case_fits_the_shirt_on_each_of_the_papers_ten_bodies_and_writes_a_contact_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, j) = run_case("table2", dir.path());
    let rows = j["bodies"]
        .as_array()
        .unwrap_or_else(|| panic!("no bodies in {j}"));
    assert_eq!(rows.len(), 10, "{j}");
    let fits = j["fits"].as_array().unwrap();
    for (k, (row, fit)) in rows.iter().zip(fits).enumerate() {
        let name = format!("table2-{:02}", k + 1);
        assert_eq!(row["body"], name.as_str());
        meets_the_criteria(&name, fit);
        assert_eq!(row["fitted"], true, "{row}");
        assert!(row["seconds"].as_f64().unwrap() > 0.0);
        wrote(dir.path(), &name);
    }
    // The bodies are the paper's (its Table 2, typed here: height and chest girth, mm).
    let paper = [
        (1700, 857),
        (1658, 911),
        (1729, 1058),
        (1638, 913),
        (1713, 1014),
        (1685, 863),
        (1718, 1019),
        (1704, 1015),
        (1690, 919),
        (1685, 866),
    ];
    for (k, (h, c)) in paper.iter().enumerate() {
        let m = tryon::fit::cases::table2_body(k);
        let mm = |v: f32| (v * 1000.0).round() as i32;
        assert_eq!((mm(m.height), mm(m.chest)), (*h, *c), "body {}", k + 1);
    }
    assert!(ok, "{j}");
    assert!(dir.path().join("contact-sheet.png").is_file());
}

#[test]
fn the_twist_cases_show_what_twist_compensation_keeps_side_by_side() {
    for (case, stems) in [
        ("fig12-retarget", &["twist", "no-twist"][..]),
        ("fig4-twist", &["on-standard", "twist", "no-twist"][..]),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let (ok, j) = run_case(case, dir.path());
        let t = &j["twist"];
        let deg = |k: &str, i: usize| t[k][i].as_f64().unwrap();
        // The arm swing pronates the forearms: without compensation a forearm loses at
        // least 30° of its turn about itself; with it, none (the alignment) or none that
        // the retargeting misses.
        assert!(
            deg("forearm_twist_lost_deg", 0).max(deg("forearm_twist_lost_deg", 1)) > 30.0,
            "{case}: {t}"
        );
        assert!(
            deg("forearm_twist_error_deg", 0).max(deg("forearm_twist_error_deg", 1)) < 0.5,
            "{case}: {t}"
        );
        let fits = j["fits"].as_array().unwrap();
        assert_eq!(fits.len(), stems.len(), "{case}");
        for f in fits {
            meets_the_criteria(case, f);
        }
        for s in stems {
            wrote(dir.path(), s);
        }
        assert!(dir.path().join("contact-sheet.png").is_file());
        assert!(ok, "{case}: {j}");
    }
}
