//! The stability cases: each one's garment, settings and body timeline (joint paths
//! through the cleaner and the retargeter).

use super::*;

/// Sweeps of the one-substep case: 64 per 1,000 garment vertices, at least 64. A hanging
/// garment is carried by its sweeps (each passes the weight about one ring of triangles
/// on) before the frame-end limit: with the scenes' 2 per substep alone the shirt slid off
/// the body from the first frame. Measured (walking, quick timeline): 545 vertices slid
/// off with 32 sweeps (the scenes' 16 × 2 per frame) and held with 64 and 96; 2,114 slid
/// off with 32, kept 1-2% inside with 64, held with 128.
pub(super) fn one_substep_sweeps(vertices: usize) -> u32 {
    (64 * vertices as u32 / 1000).max(64)
}

pub(super) fn smooth(s: f32) -> f32 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

pub(super) fn lerp_dir(a: Vec3, b: Vec3, s: f32) -> Vec3 {
    a.normalize().lerp(b.normalize(), s).normalize_or_zero()
}

pub(super) fn limb_dirs(r: &Joints, left: bool) -> (Vec3, Vec3) {
    let (s, e, w) = if left {
        (Joint::ShoulderLeft, Joint::ElbowLeft, Joint::WristLeft)
    } else {
        (Joint::ShoulderRight, Joint::ElbowRight, Joint::WristRight)
    };
    (r[e.index()] - r[s.index()], r[w.index()] - r[e.index()])
}

/// Aims both arms toward mirrored targets (given for the left arm) by `s` of the way.
pub(super) fn arms_toward(
    j: &mut Joints,
    r: &Joints,
    up_l: Vec3,
    fore_l: Vec3,
    right_lift: f32,
    s: f32,
) {
    arms_along(j, r, &[(up_l, fore_l)], right_lift, s);
}

/// Aims both arms `s` of the way along a path of mirrored (upper arm, forearm) directions
/// given for the left arm, from the rest pose through each waypoint in turn (each leg an
/// equal share of `s`): a path keeps the hands off a line through the body.
pub(super) fn arms_along(
    j: &mut Joints,
    r: &Joints,
    path: &[(Vec3, Vec3)],
    right_lift: f32,
    s: f32,
) {
    let legs = path.len().max(1) as f32;
    let k = ((s * legs).floor() as usize).min(path.len().saturating_sub(1));
    let t = (s * legs - k as f32).clamp(0.0, 1.0);
    for left in [true, false] {
        let mir = |v: Vec3| {
            if left {
                v
            } else {
                Vec3::new(-v.x, v.y + right_lift, v.z)
            }
        };
        let (u0, f0) = match k {
            0 => limb_dirs(r, left),
            _ => (mir(path[k - 1].0), mir(path[k - 1].1)),
        };
        let (u1, f1) = path.get(k).map_or((u0, f0), |&(u, f)| (mir(u), mir(f)));
        aim_arm(j, r, left, lerp_dir(u0, u1, t), lerp_dir(f0, f1, t));
    }
}

/// Bends a leg: thigh and shin toward the given directions.
pub(super) fn aim_leg(j: &mut Joints, left: bool, thigh: Vec3, shin: Vec3) {
    let (h, k, a) = if left {
        (Joint::HipLeft, Joint::KneeLeft, Joint::AnkleLeft)
    } else {
        (Joint::HipRight, Joint::KneeRight, Joint::AnkleRight)
    };
    let cur = j[k.index()] - j[h.index()];
    rotate_subtree(
        j,
        h,
        Quat::from_rotation_arc(cur.normalize(), thigh.normalize()),
    );
    let cur = j[a.index()] - j[k.index()];
    rotate_subtree(
        j,
        k,
        Quat::from_rotation_arc(cur.normalize(), shin.normalize()),
    );
}

/// Builds every case of the plan (garment, settings, body).
pub fn cases(plan: &StabilityPlan) -> crate::bench::Result<Vec<Case>> {
    let m = Measurements::preset(Preset::Standard);
    let rest = m.rest_joints(RestPose::A);
    let g0 = build(GarmentKind::Tshirt, Grade::M, &m, plan.vertices)?;
    // The scenes' settings on either body: with the bare defaults (4 substeps, contact
    // last) the T-shirt slid off the standing capsule body (544 of 544 vertices).
    let s0 = SolverSettings {
        ..SolverSettings::on_avatar()
    };
    let dt = 1.0 / RATE_HZ;
    let st = plan.settle;
    let walker = WalkingCapsules::new(m, false, true);
    let walk_at = |f: usize, end: usize| -> Joints {
        if f < st {
            rest
        } else {
            walker.joints_at((f.min(end) - st) as f32 * dt)
        }
    };
    let rec = RECOVERY_FRAMES + 5;
    let mut out = Vec::new();
    let mut push = |name: &'static str,
                    what: &'static str,
                    settings: SolverSettings,
                    garment: Garment,
                    event: (usize, usize),
                    traj: &dyn Fn(usize) -> Joints,
                    corrupt: &dyn Fn(usize, &mut crate::pose::PoseFrame)| {
        let frames = event.1 + rec;
        let stream: Vec<_> = (0..=frames)
            .map(|f| {
                let mut p = body::to_stream_frame(f as u64, RATE_HZ, &traj(f));
                corrupt(f, &mut p);
                p
            })
            .collect();
        let (poses, stream) = body::clean_and_retarget(&m, &stream);
        out.push(Case {
            name,
            what,
            settings,
            start_inside: if name == CASES[10] && plan.avatar {
                0.03
            } else {
                0.0
            },
            garment,
            avatar: plan.avatar,
            poses,
            stream,
            event,
            frames,
        });
    };
    let none = |_: usize, _: &mut crate::pose::PoseFrame| {};
    let we = st + plan.walk;
    let walk_traj = |f: usize| walk_at(f, we);
    push(
        CASES[0],
        "control: the default T-shirt on the body standing still (baseline for the rest)",
        s0,
        g0.clone(),
        (st, st + 1),
        &|_| rest,
        &none,
    );
    push(
        CASES[1],
        "near-inextensible fabric: strain limit ±1%, walking",
        SolverSettings {
            strain_limit: [-0.01, 0.01],
            ..s0
        },
        g0.clone(),
        (st, we),
        &walk_traj,
        &none,
    );
    push(
        CASES[2],
        "very stiff bending (bending stiffness 1.0 per sweep), walking",
        SolverSettings { bending: 1.0, ..s0 },
        g0.clone(),
        (st, we),
        &walk_traj,
        &none,
    );
    push(
        CASES[3],
        "one substep per 1/30 s frame (adaptive substeps off), the frame's sweeps in it, walking",
        SolverSettings {
            substeps: 1,
            iterations: one_substep_sweeps(g0.vertex_count()),
            ..s0
        },
        g0.clone(),
        (st, we),
        &walk_traj,
        &none,
    );
    // Arm swing at 4x speed: 2 Hz, ±0.9 rad, whole periods so it ends at rest.
    let swing_end = st + plan.walk.div_ceil(15) * 15;
    push(
        CASES[4],
        "arms swinging forward and back at 4x speed (2 Hz, ±0.9 rad)",
        s0,
        g0.clone(),
        (st, swing_end),
        &|f| {
            let mut j = rest;
            if f >= st && f < swing_end {
                let t = (f - st) as f32 * dt;
                let a = 0.9 * (2.0 * std::f32::consts::TAU * t).sin() * (t / 0.1).min(1.0);
                rotate_subtree(&mut j, Joint::ShoulderLeft, Quat::from_rotation_x(a));
                rotate_subtree(&mut j, Joint::ShoulderRight, Quat::from_rotation_x(-a));
            }
            j
        },
        &none,
    );
    push(
        CASES[5],
        "tracking lost and regained: the whole body 1 m to the side in one frame",
        s0,
        g0.clone(),
        (st, st + 1),
        &|f| {
            let mut j = rest;
            if f >= st {
                j.iter_mut().for_each(|p| *p += Vec3::new(1.0, 0.0, 0.0));
            }
            j
        },
        &none,
    );
    push(
        CASES[6],
        "the body turns 180° about the vertical in one frame",
        s0,
        g0.clone(),
        (st, st + 1),
        &|f| {
            let mut j = rest;
            if f >= st {
                let o = j[Joint::SpineBase.index()];
                let q = Quat::from_rotation_y(std::f32::consts::PI);
                j.iter_mut().for_each(|p| *p = o + q * (*p - o));
            }
            j
        },
        &none,
    );
    let te = st + plan.transition;
    let ramp = move |f: usize| smooth((f as f32 - st as f32) / plan.transition as f32);
    push(
        CASES[7],
        "arms crossed over the chest (hands forward, then across): forearms press into the torso and each other",
        s0,
        g0.clone(),
        (st, te),
        &|f| {
            let mut j = rest;
            // Hands forward first, then across: a straight blend of the directions
            // would swing the forearms through the belly and up inside the shirt.
            arms_along(
                &mut j,
                &rest,
                &[
                    (Vec3::new(0.1, -0.85, 0.45), Vec3::new(-0.15, 0.1, 1.0)),
                    (Vec3::new(-0.15, -0.85, 0.5), Vec3::new(-1.0, 0.2, -0.1)),
                ],
                0.06,
                ramp(f),
            );
            j
        },
        &none,
    );
    push(
        CASES[8],
        "deep squat (pelvis ~35 cm down), torso tilted forward, arms forward",
        s0,
        g0.clone(),
        (st, te),
        &|f| {
            let s = ramp(f);
            let mut j = rest;
            for left in [true, false] {
                let (h, k, a) = if left {
                    (Joint::HipLeft, Joint::KneeLeft, Joint::AnkleLeft)
                } else {
                    (Joint::HipRight, Joint::KneeRight, Joint::AnkleRight)
                };
                let t0 = rest[k.index()] - rest[h.index()];
                let s0 = rest[a.index()] - rest[k.index()];
                aim_leg(
                    &mut j,
                    left,
                    lerp_dir(t0, Vec3::new(0.0, -0.25, 1.0), s),
                    lerp_dir(s0, Vec3::new(0.0, -1.0, -0.25), s),
                );
            }
            rotate_subtree(&mut j, Joint::SpineMid, Quat::from_rotation_x(0.5 * s));
            let r = j;
            arms_toward(
                &mut j,
                &r,
                Vec3::new(0.1, -0.1, 1.0),
                Vec3::new(0.1, -0.1, 1.0),
                0.0,
                s,
            );
            let dy = rest[Joint::AnkleLeft.index()].y - j[Joint::AnkleLeft.index()].y;
            j.iter_mut().for_each(|p| p.y += dy);
            j
        },
        &none,
    );
    push(
        CASES[9],
        "both arms raised overhead",
        s0,
        g0.clone(),
        (st, te),
        &|f| {
            let mut j = rest;
            arms_toward(
                &mut j,
                &rest,
                Vec3::new(0.2, 1.0, 0.05),
                Vec3::new(0.1, 1.0, 0.05),
                0.0,
                ramp(f),
            );
            j
        },
        &none,
    );
    push(
        CASES[10],
        "garment started 3 cm inside the body (standing)",
        s0,
        if plan.avatar {
            g0.clone()
        } else {
            inside_body(&g0, &m, &rest, 0.03)
        },
        (0, 1),
        &|_| rest,
        &none,
    );
    push(
        CASES[11],
        "every 40th triangle split off a near-zero-area sliver (area ratio 1e-4), walking",
        s0,
        with_slivers(&g0, 40, 1e-4),
        (st, we),
        &walk_traj,
        &none,
    );
    let lost = (st + 20, st + 20 + RATE_HZ as usize);
    push(
        CASES[12],
        "stream: 3 NaN joints for 10 frames, zero quaternions for 10, then 1 s untracked",
        s0,
        g0.clone(),
        (st, lost.1),
        &|f| walk_at(f, lost.1),
        &|f, p| {
            if (st..st + 10).contains(&f) {
                for j in [Joint::ElbowLeft, Joint::WristRight, Joint::Head] {
                    p.joints[j.index()].position = Vec3::NAN;
                }
            } else if (st + 10..st + 20).contains(&f) {
                for (k, s) in p.joints.iter_mut().enumerate() {
                    if !Joint::from_index(k).is_some_and(|j| j.is_leaf()) {
                        s.orientation = Some(Quat::from_xyzw(0.0, 0.0, 0.0, 0.0));
                    }
                }
            } else if (lost.0..lost.1).contains(&f) {
                body::drop_tracking(p);
            }
        },
    );
    Ok(out)
}
