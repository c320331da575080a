//! How the collision body moves over time: a [`BodyMotion`] fills the [`Colliders`] of
//! each instant. Built in: [`WalkingCapsules`] (a capsule body from [`Measurements`] whose
//! joints follow an analytic 1 Hz walk from the A rest pose), [`StaticMesh`] (a body mesh
//! held still) and [`MovingCapsule`] (drape and tunnelling tests). The skinned avatar
//! moved by a recording plugs in through the same trait ([`crate::drive::AvatarMotion`]).
//! A scene names its motion in [`source`]: a built-in name or a recording file.

pub mod source;

use crate::avatar::lbs::JointPose;
use crate::cloth::collision::Colliders;
use crate::geometry::{Capsule, TriMesh};
use crate::measurements::{Measurements, RestPose};
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::{Quat, Vec3};

/// A per-frame source of the collision body.
pub trait BodyMotion {
    /// Fills `out` with the collision body at time `t` (seconds).
    fn colliders_at(&mut self, t: f32, out: &mut Colliders);

    /// The joints of the body at the last `colliders_at` (world positions, and rotations
    /// rest → posed), where the motion has a skeleton: what a garment's anchor joint
    /// frame is read from ([`crate::bench::body_measure`]). `None`: no skeleton (a static
    /// mesh), measured in the world frame.
    fn joint_pose(&self) -> Option<JointPose> {
        None
    }
}

/// A capsule body from measurements following an analytic walk (or standing still).
pub struct WalkingCapsules {
    pub m: Measurements,
    rest: [Vec3; JOINT_COUNT],
    pub legs: bool,
    pub walk: bool,
    /// Steps per second (one leg cycle per second by default).
    pub frequency: f32,
    /// The joints of the last `colliders_at`.
    last: [Vec3; JOINT_COUNT],
}

impl WalkingCapsules {
    pub fn new(m: Measurements, legs: bool, walk: bool) -> WalkingCapsules {
        let rest = m.rest_joints(RestPose::A);
        WalkingCapsules {
            m,
            rest,
            last: rest,
            legs,
            walk,
            frequency: 1.0,
        }
    }

    /// The joints at time t: arms and legs swing about the X axis (sagittal plane).
    pub fn joints_at(&self, t: f32) -> [Vec3; JOINT_COUNT] {
        let mut j = self.rest;
        if !self.walk {
            return j;
        }
        let ph = 2.0 * std::f32::consts::PI * self.frequency * t;
        let ramp = (t / 0.5).clamp(0.0, 1.0); // start from the rest pose
        let sw = ramp * ph.sin();
        let rot = |q: Quat, root: Vec3, p: Vec3| root + q * (p - root);
        for (side, sh, el, wr, hip, kn, an) in [
            (
                1.0f32,
                Joint::ShoulderLeft,
                Joint::ElbowLeft,
                Joint::WristLeft,
                Joint::HipLeft,
                Joint::KneeLeft,
                Joint::AnkleLeft,
            ),
            (
                -1.0,
                Joint::ShoulderRight,
                Joint::ElbowRight,
                Joint::WristRight,
                Joint::HipRight,
                Joint::KneeRight,
                Joint::AnkleRight,
            ),
        ] {
            let arm = Quat::from_rotation_x(0.45 * side * sw);
            let s = j[sh.index()];
            let e = rot(arm, s, j[el.index()]);
            let w = rot(arm, s, j[wr.index()]);
            let fore = Quat::from_rotation_x(-ramp * (0.25 + 0.2 * (side * sw).max(0.0)));
            let w = rot(fore, e, w);
            j[el.index()] = e;
            j[wr.index()] = w;
            let leg = Quat::from_rotation_x(-0.4 * side * sw);
            let hp = j[hip.index()];
            let k = rot(leg, hp, j[kn.index()]);
            let a = rot(leg, hp, j[an.index()]);
            let flex = ramp * 0.5 * (ph + side * 1.2).sin().max(0.0);
            let a = rot(Quat::from_rotation_x(flex), k, a);
            j[kn.index()] = k;
            j[an.index()] = a;
        }
        let bob = ramp * 0.01 * (2.0 * ph).cos();
        for p in &mut j {
            p.y += bob;
        }
        j
    }
}

/// The capsules of a body from its joints (indices are stable for a given `legs`).
pub fn capsules_from_joints(
    m: &Measurements,
    j: &[Vec3; JOINT_COUNT],
    legs: bool,
    out: &mut Vec<Capsule>,
) {
    out.clear();
    let l = m.landmarks();
    let lift =
        j[Joint::SpineBase.index()].y - m.rest_joints(RestPose::A)[Joint::SpineBase.index()].y;
    let z = -0.015;
    let torso = |y: f32, girth: f32| {
        let r = girth * 0.13;
        let half = ((girth - 2.0 * std::f32::consts::PI * r) * 0.25).max(0.0);
        Capsule {
            a: Vec3::new(-half, y + lift, z),
            b: Vec3::new(half, y + lift, z),
            ra: r,
            rb: r,
        }
    };
    out.push(torso(l.hip_y, m.hip));
    out.push(torso(0.5 * (l.hip_y + l.waist_y), 0.5 * (m.hip + m.waist)));
    out.push(torso(l.waist_y, m.waist));
    out.push(torso(
        0.5 * (l.waist_y + l.chest_y),
        0.5 * (m.waist + m.chest),
    ));
    out.push(torso(l.chest_y, m.chest));
    let sl = j[Joint::ShoulderLeft.index()];
    let sr = j[Joint::ShoulderRight.index()];
    let k = m.chest / 0.92;
    let r_sh = 0.055 * k;
    out.push(Capsule {
        a: Vec3::new(sr.x + 0.03, sr.y - 0.02, sr.z),
        b: Vec3::new(sl.x - 0.03, sl.y - 0.02, sl.z),
        ra: r_sh,
        rb: r_sh,
    });
    let r_neck = m.neck / (2.0 * std::f32::consts::PI);
    out.push(Capsule {
        a: j[Joint::SpineShoulder.index()],
        b: j[Joint::Neck.index()] + Vec3::Y * 0.03,
        ra: r_neck,
        rb: r_neck,
    });
    let hd = j[Joint::Head.index()];
    out.push(Capsule {
        a: hd,
        b: hd + Vec3::Y * 0.03,
        ra: 0.1 * m.height / 1.7,
        rb: 0.09 * m.height / 1.7,
    });
    for (s, e, w) in [
        (Joint::ShoulderLeft, Joint::ElbowLeft, Joint::WristLeft),
        (Joint::ShoulderRight, Joint::ElbowRight, Joint::WristRight),
    ] {
        out.push(Capsule {
            a: j[s.index()],
            b: j[e.index()],
            ra: 0.048 * k,
            rb: 0.040 * k,
        });
        out.push(Capsule {
            a: j[e.index()],
            b: j[w.index()],
            ra: 0.038 * k,
            rb: 0.028 * k,
        });
    }
    if legs {
        let rt = m.hip / (2.0 * std::f32::consts::PI) * 0.55;
        for (h, kn, a) in [
            (Joint::HipLeft, Joint::KneeLeft, Joint::AnkleLeft),
            (Joint::HipRight, Joint::KneeRight, Joint::AnkleRight),
        ] {
            out.push(Capsule {
                a: j[h.index()],
                b: j[kn.index()],
                ra: rt,
                rb: rt * 0.65,
            });
            out.push(Capsule {
                a: j[kn.index()],
                b: j[a.index()],
                ra: rt * 0.6,
                rb: rt * 0.45,
            });
        }
    }
}

impl BodyMotion for WalkingCapsules {
    fn colliders_at(&mut self, t: f32, out: &mut Colliders) {
        let j = self.joints_at(t);
        capsules_from_joints(&self.m, &j, self.legs, &mut out.capsules);
        out.mesh = None;
        self.last = j;
    }

    /// The joints as they moved; the torso does not turn in this walk, so every rotation
    /// is the identity.
    fn joint_pose(&self) -> Option<JointPose> {
        Some(JointPose {
            world_positions: self.last,
            world_rotations: [Quat::IDENTITY; JOINT_COUNT],
        })
    }
}

/// A static body mesh (e.g. the MakeHuman body) plus optional capsules.
pub struct StaticMesh {
    pub mesh: TriMesh,
    pub normals: Vec<Vec3>,
}

impl BodyMotion for StaticMesh {
    fn colliders_at(&mut self, _t: f32, out: &mut Colliders) {
        out.capsules.clear();
        if out.mesh.is_none() {
            out.mesh = Some((self.mesh.clone(), self.normals.clone()));
        }
    }
}

/// A single capsule (a sphere when a = b) moving linearly from `from` to `to` over
/// `duration` seconds: for drape and tunnelling tests.
pub struct MovingCapsule {
    pub capsule: Capsule,
    pub velocity: Vec3,
}

impl BodyMotion for MovingCapsule {
    fn colliders_at(&mut self, t: f32, out: &mut Colliders) {
        out.capsules.clear();
        out.capsules.push(Capsule {
            a: self.capsule.a + self.velocity * t,
            b: self.capsule.b + self.velocity * t,
            ..self.capsule
        });
        out.mesh = None;
    }
}
