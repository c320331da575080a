//! Putting a loaded garment on a body it was not made on: which files are legwear, where
//! a garment hangs on a rest skeleton, and where the waist is.

use super::Garment;
use crate::skeleton::{Joint, JOINT_COUNT};
use glam::Vec3;
use std::path::Path;

/// Whether a garment file's name says it is worn on the legs: pants, shorts, skirts,
/// trousers, jeans, leggings.
pub fn legwear_by_name(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    ["pant", "short", "skirt", "trouser", "jean", "legging"]
        .iter()
        .any(|k| name.contains(k))
}

/// Hangs a loaded garment (made on a body we do not have) on a body of rest skeleton
/// `rest` (and rest mesh `mesh`, where there is one), rigidly: a translation (the file's
/// frame was turned into tryon's on load).
/// - Vertically: its top 4 cm above the shoulder joints (a top or a dress) or 2 cm above
///   the waist ([`waist_height`], `legwear`).
/// - Across and in depth: the middle of its bounds around the chest (15-30 cm below its
///   top) or the hips (its top 20 cm) onto the torso's there. The torso's middle is the
///   body mesh's (its vertices within 12 cm of the spine, so not the arms) or, without a
///   mesh, the spine's x and 2 cm in front of it (the parametric body's torso is centred
///   2 cm in front of its spine joints, at every preset). The bounds of that band only: a
///   flared hem or a long skirt does not pull the garment off the body.
pub fn place_on_body(
    g: &mut Garment,
    rest: &[Vec3; JOINT_COUNT],
    mesh: Option<&crate::geometry::TriMesh>,
    legwear: bool,
) {
    let top = g.positions.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    if !top.is_finite() {
        return;
    }
    let j = |k: Joint| rest[k.index()];
    let (target_top, band, spine) = if legwear {
        (waist_height(rest) + 0.02, (0.0, 0.20), j(Joint::SpineBase))
    } else {
        let shoulders = j(Joint::ShoulderLeft).y.max(j(Joint::ShoulderRight).y);
        (shoulders + 0.04, (0.15, 0.30), j(Joint::SpineMid))
    };
    let bounds = |pts: &mut dyn Iterator<Item = Vec3>| {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for p in pts {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        (lo.x <= hi.x).then(|| 0.5 * (lo + hi))
    };
    let in_band = |y: f32, top: f32| (band.0..=band.1).contains(&(top - y));
    let Some(mid) = bounds(&mut g.positions.iter().copied().filter(|p| in_band(p.y, top)))
        .or_else(|| bounds(&mut g.positions.iter().copied()))
    else {
        return;
    };
    let centre = mesh
        .and_then(|m| {
            bounds(
                &mut m
                    .positions
                    .iter()
                    .copied()
                    .filter(|p| in_band(p.y, target_top) && (p.x - spine.x).abs() < 0.12),
            )
        })
        .unwrap_or(Vec3::new(spine.x, 0.0, spine.z + 0.02));
    let shift = Vec3::new(centre.x - mid.x, target_top - top, centre.z - mid.z);
    for p in g.positions.iter_mut().chain(g.built.iter_mut()) {
        *p += shift;
    }
}

/// The waist's height on a rest skeleton: between the pelvis (SpineBase) and SpineMid.
pub fn waist_height(rest: &[Vec3; JOINT_COUNT]) -> f32 {
    let (b, m) = (
        rest[Joint::SpineBase.index()].y,
        rest[Joint::SpineMid.index()].y,
    );
    b + WAIST_ABOVE_PELVIS * (m - b)
}

/// Where the waist sits between SpineBase (0) and SpineMid (1): 0.69 on the parametric
/// bodies (standard, strong and slim alike).
pub const WAIST_ABOVE_PELVIS: f32 = 0.69;
