//! `tryon bench stability --quick` in the test suite: every named case runs and is judged.

use tryon::bench::stability::{self, StabilityPlan, CASES};

/// Runs the plan and asserts that every case but the `known_failures` passes.
fn assert_pass_but(plan: &StabilityPlan, known_failures: &[&str]) {
    let r = stability::run(plan).unwrap();
    let cases = r["cases"].as_array().unwrap();
    assert_eq!(cases.len(), CASES.len());
    for name in CASES.iter().filter(|n| !known_failures.contains(n)) {
        let c = cases.iter().find(|c| c["name"] == *name).unwrap();
        assert_eq!(c["passed"], true, "{name}: {}", c["failures"]);
    }
}

/// The issue's criteria, judged here from a case's figures (not from its `passed`):
/// what each case misses.
fn misses(c: &serde_json::Value) -> Vec<String> {
    let f = |k: &str| {
        c[k].as_f64()
            .unwrap_or_else(|| panic!("{} lacks {k}", c["name"]))
    };
    let mut out = Vec::new();
    // 1. Nothing non-finite, nothing rolled back.
    if c["nan_or_inf"] != false || f("nan_rollbacks") != 0.0 {
        out.push("non-finite values".to_string());
    }
    // 2. No vertex faster than twice the body's fastest point plus 5 m/s.
    if f("worst_speed_to_bound") > 1.0 {
        out.push(format!("speed {:.1}× its bound", f("worst_speed_to_bound")));
    }
    // 3. Within 30 frames of the event's end, kinetic energy back under twice its
    //    baseline plus the whole garment moving at 0.1 m/s.
    let ke: Vec<f64> = serde_json::from_value(c["ke_per_frame_j"].clone()).unwrap();
    let end = c["event_frames"][1].as_u64().unwrap() as usize;
    let limit = 2.0 * f("baseline_ke_j") + 0.5 * f("garment_mass_kg") * 0.1 * 0.1;
    let window = &ke[end.min(ke.len())..(end + 30).min(ke.len())];
    if !window.iter().any(|&e| e <= limit * (1.0 + 1e-9)) {
        out.push(format!("kinetic energy not back under {limit:.2e} J"));
    }
    // 4. Under 1% of the vertices inside the body where it does not pinch them, on the
    //    last frame (and on some frame of the recovery window).
    let n = f("vertices");
    let free = (f("penetrating_vertices_last") - f("pinched_vertices_last")) / n;
    if free >= 0.01 || c["penetration_below_1pct_after_frames"].is_null() {
        out.push(format!("{:.1}% penetrating, not pinched", 100.0 * free));
    }
    // 5. At least 99% of the triangles within the strain limits on the last frame.
    if f("strain_ok_fraction_last") < 0.99 {
        out.push(format!(
            "{:.1}% within the limits",
            100.0 * f("strain_ok_fraction_last")
        ));
    }
    // 6. At most 2% of the vertices end more than 15 cm from the body.
    if f("off_body_vertices_last") * 50.0 > n {
        out.push("came off the body".to_string());
    }
    out
}

#[test]
fn every_quick_stability_case_meets_the_issues_criteria() {
    let r = stability::run(&StabilityPlan::quick()).unwrap();
    let cases = r["cases"].as_array().unwrap();
    assert_eq!(cases.len(), CASES.len());
    let mut failed = Vec::new();
    for c in cases {
        let m = misses(c);
        // The bench's own verdict says the same (its judge and this one agree).
        assert_eq!(
            c["passed"] == true,
            m.is_empty(),
            "{}: {m:?} / {}",
            c["name"],
            c["failures"]
        );
        if !m.is_empty() {
            failed.push(format!("{}: {}", c["name"], m.join("; ")));
        }
    }
    assert!(failed.is_empty(), "failed cases:\n{}", failed.join("\n"));
}

#[test]
fn every_full_stability_case_passes_on_the_2k_shirt() {
    // The default `tryon bench stability` (2K shirt, 1 s transitions). Crossed arms failed
    // once: the forearms swung through the belly into the shirt, and the
    // cloth the body pinches counted as penetrating.
    assert_pass_but(&StabilityPlan::full(), &[]);
}

#[test]
fn crossed_arms_pinch_the_shirt_and_the_vertices_not_pinched_stay_outside() {
    // The case keeps its point: the body does pinch cloth (the criterion sets those
    // vertices apart), and of the rest under 1% end inside.
    let plan = StabilityPlan {
        only: vec!["crossed-arms".into()],
        ..StabilityPlan::quick()
    };
    let r = stability::run(&plan).unwrap();
    let c = &r["cases"][0];
    assert_eq!(c["name"], "crossed-arms-pinch");
    let pinched = c["pinched_vertices_last"].as_u64().unwrap();
    let inside = c["penetrating_vertices_last"].as_u64().unwrap();
    assert!(pinched > 0 && pinched <= inside, "{pinched} of {inside}");
    let free = c["unpinched_penetrating_fraction_last"].as_f64().unwrap();
    assert!(free < 0.01, "{free}");
}

#[test]
fn the_capsule_stand_in_keeps_the_standing_shirt_on_the_body() {
    // With the bare solver defaults the shirt slid off the standing capsule body.
    let plan = StabilityPlan {
        only: vec!["control".into()],
        avatar: false,
        ..StabilityPlan::quick()
    };
    let r = stability::run(&plan).unwrap();
    let c = &r["cases"][0];
    assert_eq!(c["off_body_vertices_last"], 0, "{}", c["failures"]);
    assert_eq!(c["passed"], true, "{}", c["failures"]);
}

#[test]
fn the_bad_stream_goes_through_the_cleaner_which_counts_what_it_fixed() {
    let plan = StabilityPlan::quick();
    let cases = stability::cases(&plan).unwrap();
    let c = cases.iter().find(|c| c.name == CASES[12]).unwrap();
    assert!(c.stream.clean.non_finite_joints >= 30, "{:?}", c.stream);
    assert!(c.stream.clean.bad_quaternions > 0, "{:?}", c.stream);
    assert!(
        c.stream.clean.dropped_too_few_joints >= 30,
        "{:?}",
        c.stream
    );
    assert!(c
        .poses
        .iter()
        .all(|p| p.world_positions.iter().all(|q| q.is_finite())
            && p.world_rotations.iter().all(|q| q.is_finite())));
}

#[test]
fn sliver_triangles_are_near_zero_area_and_consistent_with_the_rest_shape() {
    use tryon::garment::procedural::{build, GarmentKind};
    let m = tryon::measurements::Measurements::preset(tryon::measurements::Preset::Standard);
    let g = build(GarmentKind::Tshirt, tryon::garment::Grade::M, &m, 500).unwrap();
    let s = stability::with_slivers(&g, 40, 1e-4);
    assert!(s.triangles.len() > g.triangles.len());
    s.validate().unwrap();
    let mean = g.material_area() / g.triangles.len() as f32;
    let tiny = (0..s.triangles.len())
        .filter(|&t| s.material_area_of(t).abs() < 1e-3 * mean)
        .count();
    assert!(tiny >= g.triangles.len() / 40, "{tiny}");
    assert!((s.material_area() - g.material_area()).abs() < 1e-4 * g.material_area());
}
