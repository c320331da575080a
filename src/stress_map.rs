//! The stress-map colours (paper §6): one colour per triangle from its principal stretches.
//!
//! η1 ≥ η2 are the singular values of the triangle's deformation gradient (1 = rest).
//! The larger deviation from 1 decides the kind: stretch (η1 − 1 ≥ 1 − η2) or compression.
//! Its size relative to the strain limit picks the shade:
//! - |dev| = 0: neutral light grey `NEUTRAL`;
//! - stretch within the limit: grey → yellow → red at the limit; beyond it `OVER_STRETCH`;
//! - compression within the limit: grey → cyan → blue at the limit; beyond it `OVER_COMPRESSION`.

/// Colour of an unstrained triangle (linear RGB, 0..1).
pub const NEUTRAL: [f32; 3] = [0.82, 0.82, 0.80];
/// Stretch at half the limit.
pub const HALF_STRETCH: [f32; 3] = [0.98, 0.85, 0.20];
/// Stretch at the limit.
pub const FULL_STRETCH: [f32; 3] = [0.90, 0.10, 0.08];
/// Stretch beyond the limit.
pub const OVER_STRETCH: [f32; 3] = [0.55, 0.00, 0.35];
/// Compression at half the limit.
pub const HALF_COMPRESSION: [f32; 3] = [0.25, 0.85, 0.90];
/// Compression at the limit.
pub const FULL_COMPRESSION: [f32; 3] = [0.10, 0.20, 0.90];
/// Compression beyond the limit.
pub const OVER_COMPRESSION: [f32; 3] = [0.15, 0.00, 0.45];

/// What a triangle's strain is, by the larger deviation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrainKind {
    Stretch,
    Compression,
}

/// Kind and signed deviation (η − 1) that decides a triangle's colour.
pub fn dominant_strain(eta1: f32, eta2: f32) -> (StrainKind, f32) {
    let s = eta1 - 1.0;
    let c = 1.0 - eta2;
    if s >= c {
        (StrainKind::Stretch, s)
    } else {
        (StrainKind::Compression, -c)
    }
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Colour of a triangle with principal stretches η1, η2 under a strain limit (e.g. 0.10).
/// Non-finite input gives the over-stretch colour, so bad values are visible, not hidden.
pub fn stress_color(eta1: f32, eta2: f32, limit: f32) -> [f32; 3] {
    if !(eta1.is_finite() && eta2.is_finite()) {
        return OVER_STRETCH;
    }
    let limit = if limit > 0.0 { limit } else { 0.1 };
    let (kind, dev) = dominant_strain(eta1, eta2);
    let t = dev.abs() / limit;
    let (half, full, over) = match kind {
        StrainKind::Stretch => (HALF_STRETCH, FULL_STRETCH, OVER_STRETCH),
        StrainKind::Compression => (HALF_COMPRESSION, FULL_COMPRESSION, OVER_COMPRESSION),
    };
    if t <= 0.5 {
        lerp3(NEUTRAL, half, t / 0.5)
    } else if t <= 1.0 {
        lerp3(half, full, (t - 0.5) / 0.5)
    } else {
        // Beyond the limit: a distinct, darker shade reached at 1.5× the limit.
        lerp3(full, over, ((t - 1.0) / 0.5).min(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unstrained_triangle_is_neutral() {
        assert_eq!(stress_color(1.0, 1.0, 0.1), NEUTRAL);
    }

    #[test]
    fn the_larger_deviation_decides_stretch_or_compression() {
        assert_eq!(dominant_strain(1.05, 0.97).0, StrainKind::Stretch);
        assert_eq!(dominant_strain(1.02, 0.93).0, StrainKind::Compression);
        let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3);
        assert!(close(stress_color(1.10, 1.0, 0.1), FULL_STRETCH));
        assert!(close(stress_color(1.0, 0.90, 0.1), FULL_COMPRESSION));
        assert!(close(stress_color(1.05, 1.0, 0.1), HALF_STRETCH));
        assert!(close(stress_color(1.3, 1.0, 0.1), OVER_STRETCH));
        assert!(close(stress_color(1.0, 0.95, 0.1), HALF_COMPRESSION));
    }

    #[test]
    fn nan_strain_is_shown_not_hidden() {
        assert_eq!(stress_color(f32::NAN, 1.0, 0.1), OVER_STRETCH);
    }
}
