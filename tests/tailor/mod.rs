//! A tailor's measurements of a standing body, found from its mesh alone, with none of the
//! builder's landmarks: an independent check of what the body builder claims.
//!
//! Horizontal sections every 5 mm. The torso's loop at a height is the section loop that
//! surrounds the body's vertical axis (the centroid of the largest loop at 55% of the
//! height). Going up from there, the armpit is the last height before the torso's loop
//! takes in the arms (its girth jumps by a tenth in one step); going down, the crotch is
//! the first height where no loop surrounds the axis (the gap between the legs).
//! - waist: the narrowest torso in the middle half between crotch and armpit;
//! - chest: the first fullest torso above the waist (fullest within 1 cm either way);
//! - hip: the fullest between the crotch and the waist;
//! - neck: the narrowest between the armpit and the head's widest (in the top eighth).
#![allow(dead_code)]

use glam::Vec2;
use tryon::avatar::measure::{contains, cross_section, perimeter};
use tryon::geometry::TriMesh;

#[derive(Debug)]
pub struct Tailored {
    pub height: f32,
    pub crotch_y: f32,
    pub armpit_y: f32,
    pub chest: f32,
    pub waist: f32,
    pub hip: f32,
    pub neck: f32,
}

pub fn tailor(mesh: &TriMesh) -> Tailored {
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    let height = hi - lo;
    let mid = lo + 0.55 * height;
    let axis = {
        let l = cross_section(mesh, mid);
        let t = l
            .iter()
            .max_by(|a, b| perimeter(a).total_cmp(&perimeter(b)))
            .expect("a section at mid height");
        t.iter().copied().sum::<Vec2>() / t.len() as f32
    };
    let step = 0.005;
    let ys: Vec<f32> = (1..(height / step) as usize)
        .map(|k| lo + k as f32 * step)
        .collect();
    let torso: Vec<Option<f32>> = ys
        .iter()
        .map(|&y| {
            cross_section(mesh, y)
                .iter()
                .find(|p| contains(p, axis))
                .map(|p| perimeter(p))
        })
        .collect();
    let girth = |k: usize| torso[k].unwrap_or(0.0);
    let k_mid = ys.iter().position(|&y| y >= mid).unwrap();
    let k_crotch = (0..k_mid)
        .rev()
        .find(|&k| torso[k].is_none())
        .expect("a gap between the legs")
        + 1;
    let k_arm = (k_mid..ys.len() - 1)
        .find(|&k| girth(k + 1) > 1.1 * girth(k))
        .expect("the arms join the torso");
    let span = k_arm - k_crotch;
    let k_waist = (k_crotch + span / 4..k_arm - span / 4)
        .min_by(|&a, &b| girth(a).total_cmp(&girth(b)))
        .unwrap();
    let fullest = |a: usize, b: usize| (a..b).map(girth).fold(0.0f32, f32::max);
    // The bust's fullest: the first height above the waist that is the fullest within a
    // centimetre either way (in a T pose the torso widens again into the armpit).
    let chest = (k_waist + 2..k_arm - 1)
        .find(|&k| (k - 2..=k + 2).all(|j| girth(j) <= girth(k)))
        .map_or_else(|| fullest(k_waist, k_arm + 1), girth);
    let k_head = (k_arm..ys.len())
        .filter(|&k| ys[k] > hi - height / 8.0)
        .max_by(|&a, &b| girth(a).total_cmp(&girth(b)))
        .unwrap();
    let neck = (k_arm + 1..k_head)
        .filter_map(|k| torso[k])
        .fold(f32::MAX, f32::min);
    Tailored {
        height,
        crotch_y: ys[k_crotch],
        armpit_y: ys[k_arm],
        chest,
        waist: girth(k_waist),
        hip: fullest(k_crotch, k_waist),
        neck,
    }
}
