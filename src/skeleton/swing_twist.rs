//! Swing-twist decomposition (paper §4.3): `q = swing · twist`, where `twist` is a rotation
//! about `axis` and `swing` a rotation about an axis perpendicular to it.
//!
//! Robust where the naive formula is not:
//! - canonical sign: `q` and `-q` give the same result (both parts have `w >= 0`);
//! - near a 180° swing the twist projection vanishes; the twist is then identity (any
//!   twist is as good, and identity keeps the swing equal to `q`);
//! - a zero-length (or non-finite) axis gives `(q, identity)`;
//! - angles come from `atan2`, never `acos` (no loss of precision near 0 and π).

use glam::{Quat, Vec3};

/// Below this norm the twist projection is treated as undefined (180° swing).
const DEGENERATE: f32 = 1e-6;

/// Splits `q` into `(swing, twist)` about `axis` (need not be unit) with `q = swing * twist`.
pub fn swing_twist(q: Quat, axis: Vec3) -> (Quat, Quat) {
    let q = if q.w < 0.0 { -q } else { q };
    let len = axis.length();
    if !(len.is_finite() && len > 1e-12) {
        return (q, Quat::IDENTITY);
    }
    let a = axis / len;
    let v = Vec3::new(q.x, q.y, q.z);
    let p = a * v.dot(a);
    let t = Quat::from_xyzw(p.x, p.y, p.z, q.w);
    let n = t.length();
    if n < DEGENERATE {
        return (q, Quat::IDENTITY);
    }
    let mut twist = t / n;
    if twist.w < 0.0 {
        twist = -twist;
    }
    let mut swing = (q * twist.conjugate()).normalize();
    if swing.w < 0.0 {
        swing = -swing;
    }
    (swing, twist)
}

/// Signed angle (radians, in (-π, π]) of a rotation about `axis` (the twist part of `q`).
pub fn twist_angle(q: Quat, axis: Vec3) -> f32 {
    let (_, t) = swing_twist(q, axis);
    let a = axis.normalize_or_zero();
    let s = Vec3::new(t.x, t.y, t.z).dot(a);
    let ang = 2.0 * s.atan2(t.w);
    if ang > std::f32::consts::PI {
        ang - std::f32::consts::TAU
    } else {
        ang
    }
}

/// Angle of a rotation (radians, [0, π]) by atan2.
pub fn rotation_angle(q: Quat) -> f32 {
    let q = if q.w < 0.0 { -q } else { q };
    2.0 * Vec3::new(q.x, q.y, q.z).length().atan2(q.w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Rng;
    use std::f32::consts::PI;

    fn close(a: Quat, b: Quat, eps: f32) -> bool {
        a.dot(b).abs() > 1.0 - eps
    }

    #[test]
    fn identity_splits_into_two_identities() {
        let (s, t) = swing_twist(Quat::IDENTITY, Vec3::X);
        assert!(close(s, Quat::IDENTITY, 1e-7) && close(t, Quat::IDENTITY, 1e-7));
    }

    #[test]
    fn a_180_degree_swing_has_no_twist_and_is_all_swing() {
        let q = Quat::from_axis_angle(Vec3::Z, PI);
        let (s, t) = swing_twist(q, Vec3::Y);
        assert!(close(t, Quat::IDENTITY, 1e-6));
        assert!(close(s, q, 1e-6));
        assert!(s.is_finite() && t.is_finite());
    }

    #[test]
    fn twist_axis_parallel_to_the_rotation_axis_is_all_twist() {
        let q = Quat::from_axis_angle(Vec3::Y, 1.2);
        let (s, t) = swing_twist(q, Vec3::Y * 3.0);
        assert!(close(s, Quat::IDENTITY, 1e-6));
        assert!(close(t, q, 1e-6));
        assert!((twist_angle(q, Vec3::Y) - 1.2).abs() < 1e-5);
    }

    #[test]
    fn twist_axis_antiparallel_gives_the_same_parts_and_a_negated_angle() {
        let q = Quat::from_axis_angle(Vec3::Y, 1.2);
        let (s, t) = swing_twist(q, -Vec3::Y);
        assert!(close(s, Quat::IDENTITY, 1e-6));
        assert!(close(t, q, 1e-6));
        assert!((twist_angle(q, -Vec3::Y) + 1.2).abs() < 1e-5);
    }

    #[test]
    fn a_zero_length_axis_leaves_everything_in_the_swing() {
        let q = Quat::from_axis_angle(Vec3::X, 0.7);
        let (s, t) = swing_twist(q, Vec3::ZERO);
        assert!(close(s, q, 1e-7) && t == Quat::IDENTITY);
        let (s, t) = swing_twist(q, Vec3::splat(f32::NAN));
        assert!(close(s, q, 1e-7) && t == Quat::IDENTITY);
    }

    #[test]
    fn q_and_minus_q_give_the_same_canonical_parts() {
        let q = Quat::from_euler(glam::EulerRot::XYZ, 0.3, -2.0, 1.1);
        let a = swing_twist(q, Vec3::new(1.0, 2.0, 0.5));
        let b = swing_twist(-q, Vec3::new(1.0, 2.0, 0.5));
        assert_eq!(a, b);
        assert!(a.0.w >= 0.0 && a.1.w >= 0.0);
    }

    #[test]
    fn random_rotations_recompose_to_within_1e_5_and_the_swing_is_perpendicular() {
        let mut rng = Rng::new(42);
        for _ in 0..2000 {
            let q =
                Quat::from_xyzw(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalize();
            let axis = rng.normal3();
            let (s, t) = swing_twist(q, axis);
            let back = s * t;
            assert!(close(back, q, 1e-5), "{q:?} -> {back:?}");
            // The swing's axis is perpendicular to the twist axis.
            let sv = Vec3::new(s.x, s.y, s.z);
            assert!(sv.dot(axis.normalize()).abs() < 1e-4);
            // The twist's axis is the twist axis.
            let tv = Vec3::new(t.x, t.y, t.z);
            assert!(tv.cross(axis.normalize()).length() < 1e-4);
        }
    }

    #[test]
    fn angles_near_pi_come_out_exact() {
        let q = Quat::from_axis_angle(Vec3::X, PI - 1e-4);
        assert!((rotation_angle(q) - (PI - 1e-4)).abs() < 1e-5);
        assert!((twist_angle(q, Vec3::X) - (PI - 1e-4)).abs() < 1e-4);
    }
}
