//! The paper's experiments as named cases (`tryon fit --case NAME`).
//!
//! The reference is always the standard parametric body in its A rest pose wearing a
//! procedural garment cut for it (grade M unless the case varies it); the garment is
//! placed on R as built (close to its pattern shape).

use super::measure::rms_distance;
use super::sources::{BodySpec, PoseSpec};
use super::{fit, Body, FitError, FitOptions, FitOutcome, FitReport, Result};
use crate::garment::procedural::{build, GarmentKind};
use crate::garment::{Garment, Grade};
use crate::measurements::{Measurements, Preset};
use crate::progress::Progress;

/// (name, what it shows). The first is the quick one.
pub const CASES: &[(&str, &str)] = &[
    (
        "body-slim",
        "same pose, different body: standard → slim (T-shirt M)",
    ),
    (
        "body-standard",
        "same pose, same body: standard → standard (the identity transfer)",
    ),
    (
        "body-strong",
        "same pose, different body: standard → strong (T-shirt M, slenderized)",
    ),
    (
        "pose-standing",
        "same body, different pose: T-pose → MakeHuman standing01 (BVH)",
    ),
    (
        "pose-fight",
        "same body, different pose: T-pose → MakeHuman fight01 (BVH)",
    ),
    (
        "pose-gym",
        "same body, different pose: T-pose → MakeHuman gym01 (BVH)",
    ),
    (
        "grades",
        "grades S, M, L, XL on the strong body; the best fit named from the strain",
    ),
    (
        "loop",
        "loop transfer standard → slim → strong → standard: RMS back to the first state",
    ),
    (
        "child",
        "a child-sized body wearing the adult T-shirt M (the paper's Fig. 5)",
    ),
    (
        "table2",
        "the T-shirt M from the standard body onto the paper's ten bodies (Table 2, Fig. 8)",
    ),
    (
        "fig4-twist",
        "long sleeves from the standard body onto the strong one in a pronated arm swing, with and without twist in the alignment (Fig. 4)",
    ),
    (
        "fig12-retarget",
        "long sleeves onto the standard body posed from a pronating sensor stream retargeted with and without twist (Fig. 12)",
    ),
];

/// The paper's Table 2, millimetres: height, chest, hip, waist girth, shoulder width, arm
/// length, leg length, neck girth.
pub const TABLE2_MM: [[f32; 8]; 10] = [
    [1700.0, 857.0, 904.0, 795.0, 457.0, 446.0, 755.0, 370.0],
    [1658.0, 911.0, 878.0, 797.0, 451.0, 424.0, 727.0, 350.0],
    [1729.0, 1058.0, 1018.0, 953.0, 527.0, 460.0, 714.0, 508.0],
    [1638.0, 913.0, 924.0, 853.0, 456.0, 451.0, 728.0, 375.0],
    [1713.0, 1014.0, 1055.0, 938.0, 500.0, 455.0, 729.0, 424.0],
    [1685.0, 863.0, 868.0, 790.0, 435.0, 474.0, 790.0, 367.0],
    [1718.0, 1019.0, 987.0, 932.0, 489.0, 413.0, 700.0, 395.0],
    [1704.0, 1015.0, 1011.0, 940.0, 508.0, 453.0, 725.0, 476.0],
    [1690.0, 919.0, 937.0, 844.0, 413.0, 399.0, 721.0, 392.0],
    [1685.0, 866.0, 935.0, 812.0, 434.0, 451.0, 747.0, 403.0],
];

/// Body `i` (0-based) of Table 2 as [`Measurements`]. Height and the four girths are the
/// table's. Its shoulder width, arm and leg lengths are taken over the body's surface (457,
/// 446 and 755 mm for body 1, whose height and girths are the standard body's), where ours
/// are between joints: each is the standard body's, scaled by the table's ratio to body 1.
pub fn table2_body(i: usize) -> Measurements {
    let t = TABLE2_MM[i];
    let (one, std) = (TABLE2_MM[0], Measurements::preset(Preset::Standard));
    Measurements {
        height: t[0] / 1000.0,
        chest: t[1] / 1000.0,
        hip: t[2] / 1000.0,
        waist: t[3] / 1000.0,
        shoulder: std.shoulder * t[4] / one[4],
        arm: std.arm * t[5] / one[5],
        leg: std.leg * t[6] / one[6],
        neck: t[7] / 1000.0,
    }
}

/// What twist compensation changed in a `fig4-twist` or `fig12-retarget` run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TwistReport {
    /// The frame of the synthetic arm swing used (30 Hz), the one whose forearms turn the
    /// most about themselves.
    pub stream_frame: usize,
    /// Twist of each forearm about its bone (left, right) that is lost without twist
    /// compensation: in the stream's retargeting (`fig12-retarget`) or in the alignment of
    /// the tr-skel with R (`fig4-twist`), degrees.
    pub forearm_twist_lost_deg: [f32; 2],
    /// The same with twist compensation on (0 where it recovers all of it).
    pub forearm_twist_error_deg: [f32; 2],
}

/// One body of the `table2` case.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BodyRow {
    /// `table2-01` .. `table2-10`.
    pub body: String,
    pub fitted: bool,
    pub within_limits_fraction: f32,
    pub area_change: f32,
    pub penetrating_vertices: usize,
    /// Wall time of the fit (s).
    pub seconds: f64,
    pub failure: Option<String>,
}

/// Resolution of the case runs (kept small: a case runs in seconds to a minute).
#[derive(Clone, Copy, Debug)]
pub struct CaseSize {
    pub garment_vertices: usize,
    pub body_vertices: usize,
}

impl Default for CaseSize {
    fn default() -> Self {
        CaseSize {
            garment_vertices: 1500,
            body_vertices: 4000,
        }
    }
}

/// The outcome of a case: its main fit (the one the case is about) and every fit it ran.
#[derive(serde::Serialize)]
pub struct CaseReport {
    pub case: String,
    pub description: String,
    /// Set when the case could not run here (e.g. no assets folder).
    pub skipped: Option<String>,
    #[serde(flatten)]
    pub main: FitReport,
    pub fits: Vec<FitReport>,
    /// `grades`: the grade with the least mean strain among those that fit.
    pub best_grade: Option<String>,
    /// `loop`: RMS distance of the garment back on the first body to its first state (m).
    pub loop_rms_m: Option<f32>,
    pub loop_within_5mm: Option<bool>,
    /// `table2`: one row per body.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bodies: Option<Vec<BodyRow>>,
    /// `fig4-twist`, `fig12-retarget`: what twist compensation changed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub twist: Option<TwistReport>,
    #[serde(skip)]
    pub outcomes: Vec<(String, FitOutcome)>,
}

fn body(p: Preset, size: CaseSize) -> Result<Body> {
    let spec = BodySpec::Parametric(Measurements::preset(p));
    Ok(Body::at_rest(&spec.name(), spec.build(size.body_vertices)?))
}

fn tshirt(grade: Grade, size: CaseSize) -> Result<Garment> {
    Ok(build(
        GarmentKind::Tshirt,
        grade,
        &Measurements::preset(Preset::Standard),
        size.garment_vertices,
    )?)
}

fn opts(progress: bool) -> FitOptions {
    FitOptions {
        progress,
        ..FitOptions::default()
    }
}

fn single(name: &str, desc: &str, outcome: FitOutcome) -> CaseReport {
    CaseReport {
        case: name.into(),
        description: desc.into(),
        skipped: None,
        main: outcome.report.clone(),
        fits: vec![outcome.report.clone()],
        best_grade: None,
        loop_rms_m: None,
        loop_within_5mm: None,
        bodies: None,
        twist: None,
        outcomes: vec![(name.into(), outcome)],
    }
}

/// How many fits case `name` runs (the steps of its progress bar).
fn fit_count(name: &str) -> u64 {
    match name {
        "grades" | "loop" => 4,
        "table2" => TABLE2_MM.len() as u64,
        "fig12-retarget" => 2,
        "fig4-twist" => 3,
        "pose-standing" | "pose-fight" | "pose-gym" => 2,
        _ => 1,
    }
}

/// Runs case `name`; with `progress`, a bar over its fits on a terminal and the fit's
/// stage lines on stderr.
pub fn run(name: &str, size: CaseSize, progress: bool) -> Result<CaseReport> {
    let desc = CASES
        .iter()
        .find(|c| c.0 == name)
        .ok_or_else(|| FitError::UnknownCase(name.into()))?
        .1;
    let o = opts(progress);
    let bar = if progress {
        Progress::new(fit_count(name), &format!("fit {name}"))
    } else {
        Progress::hidden()
    };
    let fit = |g: &Garment, r: &Body, t: &Body, o: &FitOptions| {
        bar.set_message(format!("{} onto {}", g.name, t.name));
        let out = fit(g, r, t, o);
        bar.inc();
        out
    };
    let report = run_case(name, desc, size, progress, &o, &fit);
    bar.finish();
    report
}

fn run_case(
    name: &str,
    desc: &str,
    size: CaseSize,
    progress: bool,
    o: &FitOptions,
    fit: &dyn Fn(&Garment, &Body, &Body, &FitOptions) -> Result<FitOutcome>,
) -> Result<CaseReport> {
    match name {
        "body-slim" | "body-standard" | "body-strong" | "child" => {
            let p = match name {
                "body-slim" => Preset::Slim,
                "body-standard" => Preset::Standard,
                "body-strong" => Preset::Strong,
                _ => Preset::Child,
            };
            let r = body(Preset::Standard, size)?;
            let t = body(p, size)?;
            let g = tshirt(Grade::M, size)?;
            Ok(single(name, desc, fit(&g, &r, &t, o)?))
        }
        "pose-standing" | "pose-fight" | "pose-gym" => {
            let file = format!("{}01.bvh", name.trim_start_matches("pose-"));
            let rel = format!("mocap/bvh/makehuman_poses/{file}");
            let path = match crate::assets::require(&rel) {
                Ok(p) => p,
                Err(e) => {
                    let why = e.to_string();
                    return Ok(CaseReport {
                        case: name.into(),
                        description: desc.into(),
                        skipped: Some(why),
                        main: FitReport::default(),
                        fits: vec![],
                        best_grade: None,
                        loop_rms_m: None,
                        loop_within_5mm: None,
                        bodies: None,
                        twist: None,
                        outcomes: vec![],
                    });
                }
            };
            let r = body(Preset::Standard, size)?;
            let g = tshirt(Grade::M, size)?;
            // First onto the T-pose (the paper's source pose), then onto the BVH pose.
            let tp = r.clone().posed(PoseSpec::TPose.resolve(&r.rest)?);
            let first = fit(&g, &r, &tp, o)?;
            let pose = PoseSpec::Bvh { path, frame: 0 }.resolve(&r.rest)?;
            let t = r.clone().posed(pose);
            let second = fit(&first.garment, &tp, &t, o)?;
            Ok(CaseReport {
                case: name.into(),
                description: desc.into(),
                skipped: None,
                main: second.report.clone(),
                fits: vec![first.report.clone(), second.report.clone()],
                best_grade: None,
                loop_rms_m: None,
                loop_within_5mm: None,
                bodies: None,
                twist: None,
                outcomes: vec![("tpose".into(), first), (name.into(), second)],
            })
        }
        "grades" => {
            let r = body(Preset::Standard, size)?;
            let t = body(Preset::Strong, size)?;
            let mut outcomes = Vec::new();
            for grade in [Grade::S, Grade::M, Grade::L, Grade::XL] {
                let g = tshirt(grade, size)?;
                let out = fit(&g, &r, &t, o)?;
                outcomes.push((format!("{grade:?}"), out));
            }
            let best = outcomes
                .iter()
                .filter(|(_, o)| o.report.fitted)
                .min_by(|a, b| a.1.report.mean_strain.total_cmp(&b.1.report.mean_strain))
                .or_else(|| {
                    outcomes.iter().min_by(|a, b| {
                        (1.0 - a.1.report.within_limits_fraction)
                            .total_cmp(&(1.0 - b.1.report.within_limits_fraction))
                    })
                });
            let (best_name, main) = best
                .map(|(n, o)| (n.clone(), o.report.clone()))
                .expect("four grades ran");
            if progress {
                crate::progress::log(format!(
                    "fit: best fit on the strong body: grade {best_name}"
                ));
            }
            Ok(CaseReport {
                case: name.into(),
                description: desc.into(),
                skipped: None,
                main,
                fits: outcomes.iter().map(|(_, o)| o.report.clone()).collect(),
                best_grade: Some(best_name),
                loop_rms_m: None,
                loop_within_5mm: None,
                bodies: None,
                twist: None,
                outcomes,
            })
        }
        "loop" => {
            let a = body(Preset::Standard, size)?;
            let b = body(Preset::Slim, size)?;
            let c = body(Preset::Strong, size)?;
            let g = tshirt(Grade::M, size)?;
            let first = fit(&g, &a, &a, o)?;
            let on_b = fit(&first.garment, &a, &b, o)?;
            let on_c = fit(&on_b.garment, &b, &c, o)?;
            let back = fit(&on_c.garment, &c, &a, o)?;
            let rms = rms_distance(&first.garment.positions, &back.garment.positions);
            if progress {
                crate::progress::log(format!(
                    "fit: loop back on the standard body: RMS {:.2} mm",
                    rms * 1e3
                ));
            }
            let mut main = back.report.clone();
            if rms > 0.005 {
                main.fitted = false;
                let why = format!(
                    "the loop returned {:.1} mm RMS from the first state",
                    rms * 1e3
                );
                main.failure = Some(match main.failure {
                    Some(f) => format!("{f}; {why}"),
                    None => why,
                });
            }
            Ok(CaseReport {
                case: name.into(),
                description: desc.into(),
                skipped: None,
                main,
                fits: [&first, &on_b, &on_c, &back]
                    .iter()
                    .map(|o| o.report.clone())
                    .collect(),
                best_grade: None,
                loop_rms_m: Some(rms),
                loop_within_5mm: Some(rms <= 0.005),
                bodies: None,
                twist: None,
                outcomes: vec![
                    ("A".into(), first),
                    ("B".into(), on_b),
                    ("C".into(), on_c),
                    ("A-again".into(), back),
                ],
            })
        }
        "table2" => {
            let r = body(Preset::Standard, size)?;
            let g = tshirt(Grade::M, size)?;
            let mut rows = Vec::new();
            let mut outcomes = Vec::new();
            for i in 0..TABLE2_MM.len() {
                let name = format!("table2-{:02}", i + 1);
                let spec = BodySpec::Parametric(table2_body(i));
                let t = Body::at_rest(&name, spec.build(size.body_vertices)?);
                let t0 = std::time::Instant::now();
                let out = fit(&g, &r, &t, o)?;
                let rep = &out.report;
                rows.push(BodyRow {
                    body: name.clone(),
                    fitted: rep.fitted,
                    within_limits_fraction: rep.within_limits_fraction,
                    area_change: rep.area_change,
                    penetrating_vertices: rep.penetrating_vertices,
                    seconds: t0.elapsed().as_secs_f64(),
                    failure: rep.failure.clone(),
                });
                outcomes.push((name, out));
            }
            // The case's verdict is the worst body's: the first that did not fit, or the
            // one with the least of its triangles within the limits.
            let worst = outcomes
                .iter()
                .find(|(_, o)| !o.report.fitted)
                .or_else(|| {
                    outcomes.iter().min_by(|a, b| {
                        a.1.report
                            .within_limits_fraction
                            .total_cmp(&b.1.report.within_limits_fraction)
                    })
                })
                .map(|(_, o)| o.report.clone())
                .expect("ten bodies ran");
            let fitted = rows.iter().filter(|r| r.fitted).count();
            if progress {
                crate::progress::log(format!(
                    "fit: table2: {fitted} of {} bodies fitted",
                    rows.len()
                ));
            }
            Ok(CaseReport {
                case: name.into(),
                description: desc.into(),
                skipped: None,
                main: worst,
                fits: outcomes.iter().map(|(_, o)| o.report.clone()).collect(),
                best_grade: None,
                loop_rms_m: None,
                loop_within_5mm: None,
                bodies: Some(rows),
                twist: None,
                outcomes,
            })
        }
        "fig4-twist" | "fig12-retarget" => {
            let g = build(
                GarmentKind::LongSleeve,
                Grade::M,
                &Measurements::preset(Preset::Standard),
                size.garment_vertices,
            )?;
            let r = body(Preset::Standard, size)?;
            let (k, frames) = pronated_swing();
            let on_r = swing_pose(&r.rest, &frames[..=k], true);
            let mut outcomes = Vec::new();
            let twist = if name == "fig12-retarget" {
                // The stream's pose with and without twist, each fitted from rest.
                let off_r = swing_pose(&r.rest, &frames[..=k], false);
                for (stem, p) in [("twist", &on_r), ("no-twist", &off_r)] {
                    let t = r.clone().posed(*p);
                    outcomes.push((stem.to_string(), fit(&g, &r, &t, o)?));
                }
                TwistReport {
                    stream_frame: k,
                    forearm_twist_lost_deg: forearm_twist_deg(&r.rest, &on_r, &off_r),
                    forearm_twist_error_deg: [0.0; 2],
                }
            } else {
                // First onto R in the pose, then onto the strong body in the same pose,
                // aligned with and without twist.
                let rp = r.clone().posed(on_r);
                let first = fit(&g, &r, &rp, o)?;
                let t = body(Preset::Strong, size)?;
                let on_t = swing_pose(&t.rest, &frames[..=k], true);
                let tp = t.clone().posed(on_t);
                let aligned = |tw: bool| super::align::align_with(&t.rest, &r.rest, &rp.pose, tw);
                let (with, without) = (aligned(true), aligned(false));
                let mut second = Vec::new();
                for (stem, tw) in [("twist", true), ("no-twist", false)] {
                    let opts = FitOptions {
                        twist: tw,
                        ..o.clone()
                    };
                    second.push((stem.to_string(), fit(&first.garment, &rp, &tp, &opts)?));
                }
                outcomes.push(("on-standard".into(), first));
                outcomes.extend(second);
                TwistReport {
                    stream_frame: k,
                    forearm_twist_lost_deg: forearm_twist_deg(&t.rest, &with.pose, &without.pose),
                    forearm_twist_error_deg: forearm_twist_deg(&t.rest, &with.pose, &rp.pose),
                }
            };
            if progress {
                crate::progress::log(format!(
                    "fit: {name}: forearm twist lost without compensation {:.1}° / {:.1}° (frame {k})",
                    twist.forearm_twist_lost_deg[0], twist.forearm_twist_lost_deg[1]
                ));
            }
            let with = outcomes
                .iter()
                .find(|(s, _)| s == "twist")
                .map(|(_, o)| o.report.clone())
                .expect("the twist run ran");
            Ok(CaseReport {
                case: name.into(),
                description: desc.into(),
                skipped: None,
                main: with,
                fits: outcomes.iter().map(|(_, o)| o.report.clone()).collect(),
                best_grade: None,
                loop_rms_m: None,
                loop_within_5mm: None,
                bodies: None,
                twist: Some(twist),
                outcomes,
            })
        }
        _ => Err(FitError::UnknownCase(name.into())),
    }
}

/// Two seconds of the synthetic arm swing (forearms pronating) at 30 Hz, clean, and the
/// frame whose forearms are turned the most about themselves.
fn pronated_swing() -> (usize, Vec<crate::pose::PoseFrame>) {
    use crate::synth::{pose_avatar, rest_skeleton, synthesize, Motion, SynthOptions};
    let clean = SynthOptions {
        noise: 0.0,
        dropouts: 0.0,
        seed: 1,
    };
    let frames = synthesize(Motion::ArmSwing, 2.0, 30.0, &clean);
    let rest = rest_skeleton();
    let rest_pose = [glam::Quat::IDENTITY; crate::skeleton::JOINT_COUNT];
    let k = (0..frames.len())
        .max_by(|&a, &b| {
            let turn = |i: usize| {
                let (w, _) = pose_avatar(Motion::ArmSwing, i as f32 / 30.0);
                let [l, r] = twist_of(&rest, &w, &rest_pose);
                l.abs() + r.abs()
            };
            turn(a).total_cmp(&turn(b))
        })
        .unwrap_or(0);
    (k, frames)
}

/// The pose of the last of `frames` retargeted onto `rest` as a stream is (twist
/// calibrated on the first frame), with or without twist compensation.
fn swing_pose(
    rest: &[glam::Vec3; crate::skeleton::JOINT_COUNT],
    frames: &[crate::pose::PoseFrame],
    twist: bool,
) -> super::align::KinectPose {
    use crate::skeleton::retarget::{RestSkeleton, RetargetOptions, Retargeter};
    let mut rt = Retargeter::new(
        RestSkeleton::new(*rest),
        RetargetOptions {
            twist,
            translate_root: false,
            ..RetargetOptions::default()
        },
    );
    let mut last = None;
    for f in frames {
        last = Some(rt.retarget(f));
    }
    let out = last.expect("at least one frame");
    super::align::KinectPose::from_world(
        &out.world_rotations,
        rest[crate::skeleton::Joint::SpineBase.index()],
    )
}

/// The twist about each forearm (left, right) of `b` relative to `a` (world rotations),
/// radians.
fn twist_of(
    rest: &[glam::Vec3; crate::skeleton::JOINT_COUNT],
    a: &[glam::Quat; crate::skeleton::JOINT_COUNT],
    b: &[glam::Quat; crate::skeleton::JOINT_COUNT],
) -> [f32; 2] {
    use crate::skeleton::Joint::*;
    [(ElbowLeft, WristLeft), (ElbowRight, WristRight)].map(|(e, w)| {
        let axis = rest[w.index()] - rest[e.index()];
        let d = b[e.index()] * a[e.index()].conjugate();
        crate::skeleton::swing_twist::twist_angle(d, a[e.index()] * axis)
    })
}

/// [`twist_of`] between two poses on `rest`, degrees, as magnitudes.
fn forearm_twist_deg(
    rest: &[glam::Vec3; crate::skeleton::JOINT_COUNT],
    a: &super::align::KinectPose,
    b: &super::align::KinectPose,
) -> [f32; 2] {
    twist_of(rest, &a.world_rotations(), &b.world_rotations()).map(|t| t.to_degrees().abs())
}
