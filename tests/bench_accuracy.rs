//! The accuracy sweep's bookkeeping: the reference against itself, determinism, the
//! material-space correspondence across resolutions, and the report's fields.

use tryon::bench::accuracy::{self, AccuracyPlan, RunConfig};

fn plan(frames: usize, runs: Vec<RunConfig>) -> AccuracyPlan {
    AccuracyPlan {
        frames,
        sample_every: 1,
        reference: RunConfig::ours("ref 1k s8 i4", 1000, 8, 4),
        runs,
        leave_out: ["a".into(), "b".into(), "c".into()],
    }
}

#[test]
fn the_reference_compared_with_itself_and_with_a_rerun_has_zero_error() {
    let p = plan(2, vec![]);
    let r = accuracy::simulate(&p.reference, &p).unwrap();
    assert_eq!(accuracy::errors(&r, &r), (0.0, 0.0));
    let again = accuracy::simulate(&p.reference, &p).unwrap();
    let (rms, max) = accuracy::errors(&r, &again);
    assert!(
        rms < 1e-6 && max < 1e-6,
        "the solver is not deterministic: {rms} {max}"
    );
}

#[test]
fn error_decreases_toward_the_reference_resolution() {
    // Same settings as the reference, only the resolution differs: the built shapes
    // coincide up to discretisation, so the error must shrink as the mesh approaches it.
    let p = plan(
        2,
        vec![
            RunConfig::ours("300", 300, 8, 4),
            RunConfig::ours("600", 600, 8, 4),
        ],
    );
    let r = accuracy::simulate(&p.reference, &p).unwrap();
    let e: Vec<f64> = p
        .runs
        .iter()
        .map(|c| accuracy::errors(&r, &accuracy::simulate(c, &p).unwrap()).0)
        .collect();
    assert!(e[0] > e[1], "rms error 300 → 600 vertices: {e:?}");
    assert!(e[1] > 0.0 && e[0] < 100.0, "{e:?}");
}

#[test]
fn the_report_has_a_run_per_config_with_the_issues_fields_and_a_pareto_front() {
    let mut p = plan(
        2,
        vec![
            RunConfig::ours("a", 300, 4, 2),
            RunConfig::ours("b", 300, 4, 2).with(false, true),
            RunConfig::ours("c", 300, 4, 2).with(true, true),
            RunConfig::peer("peer", 300, 4, 4),
        ],
    );
    p.reference = RunConfig::ours("ref", 600, 8, 4);
    let r = accuracy::run(&p).unwrap();
    let runs = r["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 5);
    for x in runs {
        for f in [
            "config",
            "ms_per_frame",
            "rms_error_mm",
            "max_error_mm",
            "strain_violation_fraction",
            "penetrating_vertices",
            "stages",
        ] {
            assert!(!x[f].is_null(), "{} lacks {f}: {x}", x["label"]);
        }
    }
    assert_eq!(runs[0]["rms_error_mm"], 0.0);
    assert!(runs.iter().any(|x| x["pareto"] == true));
    // Stages that ran are listed with shares summing to one; self-collision only with it on.
    let stages = |i: usize| -> Vec<String> {
        runs[i]["stages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["stage"].as_str().unwrap().to_string())
            .collect()
    };
    assert!(!stages(1).contains(&"collide_self".to_string()));
    assert!(stages(3).contains(&"collide_self".to_string()));
    let share: f64 = runs[1]["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["share"].as_f64().unwrap())
        .sum();
    assert!((share - 1.0).abs() < 1e-6);
    let lo = &r["leave_out"]["compared"];
    assert_eq!(lo.as_array().unwrap().len(), 2, "{}", r["leave_out"]);
    let csv = accuracy::to_csv(&r);
    assert_eq!(csv.lines().count(), 6);
    let img = tryon::bench::pareto_plot(&r);
    assert!(
        img.rgba.chunks(4).any(|p| p[2] > 150 && p[0] < 80),
        "no blue point drawn"
    );
}

#[test]
fn a_run_shown_refined_has_about_the_error_of_the_run_it_shows() {
    // The refined mesh follows its simulation exactly but for its own contact and strain
    // limit, so against the reference it is about as far off as the simulation is.
    let p = plan(
        4,
        vec![
            RunConfig::ours("300", 300, 8, 2),
            RunConfig::ours("300 shown x9", 300, 8, 2).refined(3),
        ],
    );
    let r = accuracy::simulate(&p.reference, &p).unwrap();
    let sims: Vec<_> = p
        .runs
        .iter()
        .map(|c| accuracy::simulate(c, &p).unwrap())
        .collect();
    assert!(sims[1].garment.vertex_count() > 6 * sims[0].garment.vertex_count());
    let (e0, e1) = (
        accuracy::errors(&r, &sims[0]).0,
        accuracy::errors(&r, &sims[1]).0,
    );
    assert!(
        e0 > 0.0 && (e1 - e0).abs() < 0.2 * e0 + 1.0,
        "{e0} mm against {e1} mm"
    );
}
