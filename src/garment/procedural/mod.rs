//! Procedural garments cut for a reference body ([`Measurements`] + `rest_joints(A)`).
//!
//! Every garment is a set of tubes (torso, sleeves, legs, skirt) whose rows are rings
//! placed slightly outside the body; each tube is unrolled into 2D panels: u = arc
//! length along the row measured from the panel's centre line, v = distance along the
//! columns. Front and back panels meet at side seams, sleeves meet the torso at the
//! armhole (the sleeve's first ring *is* the armhole loop, so the seam is welded), the
//! shoulder seam welds the front and back top rows. Each triangle's rest shape is its
//! panel shape; the placement is close to isometric, so the garment starts near rest.
//!
//! Grade: girths + 6 cm per step from M, lengths + 3% per step; ease per garment kind.

use super::{Garment, GarmentError, Grade, Result};
use crate::measurements::{Measurements, RestPose};
use crate::skeleton::Joint;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

mod builder;
use builder::{ellipse_a, ellipse_a_for_b, Builder};

/// What to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GarmentKind {
    Tshirt,
    LongSleeve,
    Pants,
    Skirt,
}

impl GarmentKind {
    pub fn parse(s: &str) -> Option<GarmentKind> {
        match s {
            "tshirt" | "t-shirt" => Some(GarmentKind::Tshirt),
            "long-sleeve" | "longsleeve" | "shirt" => Some(GarmentKind::LongSleeve),
            "pants" | "trousers" => Some(GarmentKind::Pants),
            "skirt" => Some(GarmentKind::Skirt),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            GarmentKind::Tshirt => "tshirt",
            GarmentKind::LongSleeve => "long-sleeve",
            GarmentKind::Pants => "pants",
            GarmentKind::Skirt => "skirt",
        }
    }
}

/// Builds `kind` at `grade` for `body`, aiming at about `target_vertices` (300..40,000).
pub fn build(
    kind: GarmentKind,
    grade: Grade,
    body: &Measurements,
    target_vertices: usize,
) -> Result<Garment> {
    let name = format!("{}-{:?}", kind.name(), grade);
    if !(100..=60_000).contains(&target_vertices) {
        return Err(GarmentError::Build {
            name,
            what: format!("target vertex count {target_vertices} is outside 100..60000"),
        });
    }
    body.validate().map_err(|e| GarmentError::Build {
        name: name.clone(),
        what: e.to_string(),
    })?;
    // Edge length from the expected area; one correction pass hits the target within ~10%.
    let mut h = (estimate_area(kind, body) / target_vertices as f32).sqrt();
    let mut g = build_at(kind, grade, body, h, &name)?;
    let ratio = g.vertex_count() as f32 / target_vertices as f32;
    if !(0.9..=1.1).contains(&ratio) {
        h *= ratio.sqrt();
        g = build_at(kind, grade, body, h, &name)?;
    }
    g.validate()?;
    Ok(g)
}

fn estimate_area(kind: GarmentKind, m: &Measurements) -> f32 {
    match kind {
        GarmentKind::Tshirt => (m.chest + 0.1) * 0.42 * m.height + 2.0 * 0.45 * 0.22,
        GarmentKind::LongSleeve => (m.chest + 0.1) * 0.42 * m.height + 2.0 * 0.42 * m.arm,
        GarmentKind::Pants => (m.hip + 0.1) * 0.2 + 2.0 * 0.6 * m.leg,
        GarmentKind::Skirt => (m.hip + 0.3) * 0.32 * m.height,
    }
}

const DEPTH_RATIO: f32 = 0.72;
const BODY_Z: f32 = -0.015;

fn build_at(
    kind: GarmentKind,
    grade: Grade,
    m: &Measurements,
    h: f32,
    name: &str,
) -> Result<Garment> {
    let mut b = Builder::default();
    b.g.name = name.to_string();
    let step = grade.step();
    let gs = 0.06 * step; // girth offset
    let ls = 1.0 + 0.03 * step; // length scale
    match kind {
        GarmentKind::Tshirt | GarmentKind::LongSleeve => shirt(&mut b, kind, m, h, gs, ls, name)?,
        GarmentKind::Pants => pants(&mut b, m, h, gs, ls),
        GarmentKind::Skirt => skirt(&mut b, m, h, gs, ls),
    }
    let mut g = b.g;
    g.drop_unused_vertices();
    Ok(g)
}

fn shirt(
    b: &mut Builder,
    kind: GarmentKind,
    m: &Measurements,
    h: f32,
    gs: f32,
    ls: f32,
    name: &str,
) -> Result<()> {
    let j = m.rest_joints(RestPose::A);
    let l = m.landmarks();
    let sh_y = j[Joint::ShoulderLeft.index()].y;
    let ease = 0.12;
    let y_top = sh_y + 0.065;
    let y_hem = (l.hip_y - 0.06 * ls).max(l.crotch_y + 0.03);
    let y_round = sh_y - 0.06; // where the shoulder rounding starts
    let y_arm = sh_y - 0.13; // armpit: the armhole's bottom
    let rows = (((y_top - y_hem) / h).ceil() as usize).max(4);
    let mut n = (((m.chest + ease + gs) / h).round() as usize).max(16);
    n += (4 - n % 4) % 4;
    let theta = |k: usize| 2.0 * PI * k as f32 / n as f32;
    let mut rings = Vec::with_capacity(rows + 1);
    let mut ring_y = Vec::with_capacity(rows + 1);
    for r in 0..=rows {
        let y = y_hem + (y_top - y_hem) * r as f32 / rows as f32;
        // A straight (box) cut: one girth from hem to armpit, an elliptic cylinder, so
        // the front and back panels develop exactly onto the plane.
        let girth = m.chest.max(m.waist).max(m.hip) + ease + gs;
        let mut a = ellipse_a(girth, DEPTH_RATIO);
        let mut bz = DEPTH_RATIO * a;
        if y > y_round {
            // Over the shoulders the ring flattens to the shoulder seam while keeping its
            // perimeter, so the pattern stays (nearly) developable there.
            let t = ((y - y_round) / (y_top - y_round)).clamp(0.0, 1.0);
            bz *= (1.0 - t * t).max(0.0).sqrt();
            a = ellipse_a_for_b(girth, bz);
        }
        let pts: Vec<Vec3> = (0..n)
            .map(|k| {
                let th = theta(k);
                Vec3::new(a * th.cos(), y, BODY_Z + bz * th.sin())
            })
            .collect();
        rings.push(b.ring(&pts));
        ring_y.push(y);
    }
    let front = b.panel("front");
    let back = b.panel("back");
    // Armhole: quads near the sides (θ ≈ 0, π) above the armpit; neckline: front scoop.
    let hole = 0.16 * n as f32; // columns per armhole (about 58° of the ring)
    let neck_w = m.neck / (2.0 * PI) * 1.25 + 0.015;
    let pos = b.g.positions.clone();
    let keep = |r: usize, k: usize| -> bool {
        let yc = 0.5 * (ring_y[r] + ring_y[r + 1]);
        let kc = k as f32 + 0.5;
        let side_dist = [0.0, n as f32 * 0.5, n as f32]
            .iter()
            .map(|s| (kc - s).abs())
            .fold(f32::MAX, f32::min);
        if yc > y_arm && side_dist < hole * 0.5 {
            return false;
        }
        let p = pos[rings[r][k] as usize];
        let x = p.x;
        let front_side = k < n / 2;
        let depth = if front_side { 0.085 } else { 0.025 };
        let e = (x / neck_w).powi(2) + ((y_top - yc) / depth).powi(2);
        e >= 1.0
    };
    let range = b.tube(&rings, &[(0, front), (n / 2, back)], &keep, false);
    // The shoulder yoke (doubly curved where the ring flattens into the seam) takes its
    // placed shape as rest, like an eased/pressed yoke; below it the panels are exact.
    for t in range.clone() {
        let p = b.g.triangles[t].map(|i| b.g.positions[i as usize]);
        if (p[0].y + p[1].y + p[2].y) / 3.0 > y_round {
            b.g.tri_uv[t] = super::flatten_triangle(p);
        }
    }
    b.orient_outward(
        range,
        (Vec3::new(0.0, y_hem, BODY_Z), Vec3::new(0.0, y_top, BODY_Z)),
    );
    // Shoulder seam: front column k meets back column n-k on the collapsed top ring.
    let top = &rings[rows];
    let mut used = vec![false; b.g.positions.len()];
    for t in &b.g.triangles {
        for &i in t {
            used[i as usize] = true;
        }
    }
    let pairs: Vec<(u32, u32)> = (1..n / 2)
        .filter(|&k| used[top[k] as usize] && used[top[n - k] as usize])
        .map(|k| (top[n - k], top[k]))
        .collect();
    b.weld(&pairs);
    // Sleeves start on the armhole loops.
    let loops = b.boundary_loops();
    let sleeve_len = match kind {
        GarmentKind::Tshirt => 0.36 * m.arm * ls,
        _ => 0.97 * m.arm * ls,
    };
    for (side, shj, elj, pname) in [
        (1.0f32, Joint::ShoulderLeft, Joint::ElbowLeft, "sleeve-left"),
        (
            -1.0,
            Joint::ShoulderRight,
            Joint::ElbowRight,
            "sleeve-right",
        ),
    ] {
        let hole = loops
            .iter()
            .filter(|lp| {
                let c = loop_centroid(&b.g.positions, lp);
                c.x * side > 0.08 && c.y > y_arm - 0.02
            })
            .max_by_key(|lp| lp.len())
            .cloned()
            .ok_or_else(|| GarmentError::Build {
                name: name.to_string(),
                what: format!("no armhole found for {pname} (resolution too coarse?)"),
            })?;
        let s = j[shj.index()];
        let dir = (j[elj.index()] - s).normalize();
        sleeve(b, &hole, s, dir, sleeve_len, h, pname);
    }
    Ok(())
}

fn loop_centroid(p: &[Vec3], lp: &[u32]) -> Vec3 {
    lp.iter().map(|&i| p[i as usize]).sum::<Vec3>() / lp.len() as f32
}

/// A sleeve (or leg) tube whose first ring is the existing loop `hole`, continuing along
/// `dir` from `origin` to `length`; rings are circles spaced about `h`.
fn sleeve(
    b: &mut Builder,
    hole: &[u32],
    origin: Vec3,
    dir: Vec3,
    length: f32,
    h: f32,
    pname: &str,
) {
    sleeve_tapered(b, hole, origin, dir, length, h, pname, 1.0);
}

#[allow(clippy::too_many_arguments)]
fn sleeve_tapered(
    b: &mut Builder,
    hole: &[u32],
    origin: Vec3,
    dir: Vec3,
    length: f32,
    h: f32,
    pname: &str,
    end_scale: f32,
) {
    let p = |i: u32| b.g.positions[i as usize];
    let n = hole.len();
    let e1 = dir.any_orthonormal_vector();
    let e2 = dir.cross(e1);
    let mut arc = vec![0.0f32; n + 1];
    for k in 0..n {
        arc[k + 1] = arc[k] + p(hole[k]).distance(p(hole[(k + 1) % n]));
    }
    let circ = arc[n];
    let ctr = loop_centroid(&b.g.positions, hole);
    // Start at the loop's distance along the axis; wind in the loop's own sense.
    let s0 = (ctr - origin).dot(dir).max(0.0);
    let ang = |q: Vec3| {
        let d = q - origin;
        d.dot(e2).atan2(d.dot(e1))
    };
    let mut turn = 0.0;
    for k in 0..n {
        let mut d = ang(p(hole[(k + 1) % n])) - ang(p(hole[k]));
        if d > PI {
            d -= 2.0 * PI;
        }
        if d < -PI {
            d += 2.0 * PI;
        }
        turn += d;
    }
    let sense = if turn >= 0.0 { 1.0 } else { -1.0 };
    let phi0 = ang(p(hole[0]));
    let r0 = circ / (2.0 * PI);
    // Start the tube just past the opening's farthest point along the axis.
    let s_far = hole
        .iter()
        .map(|&i| (p(i) - origin).dot(dir))
        .fold(s0, f32::max);
    // The opening is slanted against the axis (its vertices span `ext` along it). The cap
    // band walks every opening vertex to the first full ring in `nb` even steps of its
    // own (at most about 2h), so no row is much taller than wide: starting all vertices'
    // first row at one axial position made slivers (quality 0.02 at 20K vertices).
    let s_min = hole
        .iter()
        .map(|&i| (p(i) - origin).dot(dir))
        .fold(f32::MAX, f32::min);
    let ext = (s_far - s_min).max(0.0);
    // Rows spaced about h at the opening's farthest vertex; the first `nb` of them (the
    // cap band) also take up the opening's slant.
    let rows = (((length - s_far) / h).ceil() as usize).max(3);
    let nb = ((ext / h).ceil() as usize + 3).min(rows);
    let s_nb = s_far + (length - s_far).max(h) * nb as f32 / rows as f32;
    let tail = rows - nb;
    let s1 = s_far;
    // Unwrapped angle of each opening vertex around the axis (continuous, in `sense`).
    let mut phi_open = vec![phi0; n];
    for k in 1..n {
        let mut d = ang(p(hole[k])) - ang(p(hole[k - 1]));
        if d > PI {
            d -= 2.0 * PI;
        }
        if d < -PI {
            d += 2.0 * PI;
        }
        phi_open[k] = phi_open[k - 1] + d;
    }
    let mut rings = vec![hole.to_vec()];
    let loop_pts: Vec<Vec3> = hole.iter().map(|&i| p(i)).collect();
    let span = (length - s1).max(h);
    for r in 1..=rows {
        let pts: Vec<Vec3> = (0..n)
            .map(|k| {
                let even = phi0 + sense * 2.0 * PI * arc[k] / circ;
                let ak = (loop_pts[k] - origin).dot(dir);
                let (axial, blend) = if r <= nb {
                    let step = (s_nb - ak) / nb as f32;
                    // The shape turns round within three rows (the opening's own shape
                    // runs inside the arm where it is kept longer).
                    (ak + step * r as f32, (r as f32 / 3.0).min(1.0))
                } else {
                    let end = s_far + (length - s_far).max(h);
                    (
                        s_nb + (end - s_nb) * (r - nb) as f32 / tail.max(1) as f32,
                        1.0,
                    )
                };
                let t = ((axial - s1) / span).clamp(0.0, 1.0);
                let rad = r0 * (1.0 + (end_scale - 1.0) * t);
                let phi = phi_open[k] + (even - phi_open[k]) * blend;
                let circle = (e1 * phi.cos() + e2 * phi.sin()) * rad;
                let off = loop_pts[k] - origin;
                let own = off - dir * off.dot(dir);
                origin + dir * axial + own.lerp(circle, blend)
            })
            .collect();
        rings.push(b.ring(&pts));
    }
    let pid = b.panel(pname);
    let range = b.tube(&rings, &[(0, pid)], &|_, _| true, true);
    // The cap band joining the (non-planar) opening to the tube (its `nb` rows) takes its
    // placed shape as rest (an eased seam band); the rest is its straight pattern.
    for t in range.start..(range.start + 2 * nb * n).min(range.end) {
        let p = b.g.triangles[t].map(|i| b.g.positions[i as usize]);
        b.g.tri_uv[t] = super::flatten_triangle(p);
    }
    b.orient_outward(range, (origin, origin + dir * length));
}

#[allow(clippy::too_many_arguments)]
fn waist_tube(
    b: &mut Builder,
    m: &Measurements,
    h: f32,
    y_top: f32,
    y_bot: f32,
    girth_top: f32,
    girth_bot: f32,
    n: usize,
) -> Vec<Vec<u32>> {
    let rows = (((y_top - y_bot) / h).ceil() as usize).max(2);
    let _ = m;
    let mut rings = Vec::new();
    for r in 0..=rows {
        let t = r as f32 / rows as f32;
        let y = y_top + (y_bot - y_top) * t;
        let girth = girth_top + (girth_bot - girth_top) * t;
        let a = ellipse_a(girth, DEPTH_RATIO);
        let pts: Vec<Vec3> = (0..n)
            .map(|k| {
                let th = 2.0 * PI * k as f32 / n as f32;
                Vec3::new(a * th.cos(), y, BODY_Z + DEPTH_RATIO * a * th.sin())
            })
            .collect();
        rings.push(b.ring(&pts));
    }
    rings
}

fn pants(b: &mut Builder, m: &Measurements, h: f32, gs: f32, ls: f32) {
    let l = m.landmarks();
    let j = m.rest_joints(RestPose::A);
    let ease = 0.06;
    let top_g = m.waist + 0.03 + gs;
    let hip_g = m.hip + ease + gs;
    let mut n = ((hip_g / h).round() as usize).max(16);
    n += (4 - n % 4) % 4;
    let y_crotch = l.crotch_y - 0.01;
    let y_hip = l.hip_y;
    // Waist → hip (widening) → crotch (straight).
    let upper = waist_tube(b, m, h, l.waist_y, y_hip, top_g, hip_g, n);
    let mut lower = waist_tube(b, m, h, y_hip, y_crotch, hip_g, hip_g, n);
    // Reuse the hip ring so the two parts are one mesh.
    lower[0] = upper.last().unwrap().clone();
    let mut rings = upper;
    rings.extend(lower.into_iter().skip(1));
    let front = b.panel("front");
    let back = b.panel("back");
    let range = b.tube(&rings, &[(0, front), (n / 2, back)], &|_, _| true, false);
    let y0 = l.waist_y;
    b.orient_outward(
        range,
        (Vec3::new(0.0, y0, BODY_Z), Vec3::new(0.0, y_crotch, BODY_Z)),
    );
    // Crotch: the last ring splits into two legs sharing a front-to-back chord at x = 0.
    let last = rings.last().unwrap().clone();
    let fc = last[n / 4];
    let bc = last[3 * n / 4];
    let pf = b.g.positions[fc as usize];
    let pb = b.g.positions[bc as usize];
    let m_chord = ((pf.distance(pb) / h).round() as usize).max(2);
    let chord: Vec<u32> = (1..m_chord)
        .map(|i| {
            let t = i as f32 / m_chord as f32;
            let q = pb + (pf - pb) * t;
            b.vertex(q)
        })
        .collect();
    // Left ring: front centre → left side (θ decreasing to 0 and on to 3π/2) → back centre → chord.
    let mut left = Vec::new();
    let mut k = n / 4;
    loop {
        left.push(last[k]);
        if k == 3 * n / 4 {
            break;
        }
        k = (k + n - 1) % n;
    }
    left.extend(chord.iter());
    let mut right: Vec<u32> = last[n / 4..=3 * n / 4].to_vec();
    right.extend(chord.iter());
    let leg_len = (y_crotch - j[Joint::AnkleLeft.index()].y - 0.02) * ls;
    for (ring, hip, knee, pname) in [
        (left, Joint::HipLeft, Joint::KneeLeft, "leg-left"),
        (right, Joint::HipRight, Joint::KneeRight, "leg-right"),
    ] {
        let hp = j[hip.index()];
        let kn = j[knee.index()];
        let origin = Vec3::new(hp.x, y_crotch + 0.0, hp.z);
        let dir = (kn - hp).normalize();
        sleeve_tapered(b, &ring, origin, dir, leg_len, h, pname, 0.85);
    }
}

fn skirt(b: &mut Builder, m: &Measurements, h: f32, gs: f32, ls: f32) {
    let l = m.landmarks();
    let j = m.rest_joints(RestPose::A);
    let knee_y = j[Joint::KneeLeft.index()].y;
    let y_hem = knee_y + 0.10 - (ls - 1.0) * (l.waist_y - knee_y);
    let top_g = m.waist + 0.03 + gs;
    let hip_g = m.hip + 0.08 + gs;
    let hem_g = hip_g * 1.35;
    let mut n = ((hem_g / h).round() as usize).max(16);
    n += (4 - n % 4) % 4;
    let mut rings = waist_tube(b, m, h, l.waist_y, l.hip_y, top_g, hip_g, n);
    let lower = waist_tube(b, m, h, l.hip_y, y_hem, hip_g, hem_g, n);
    rings.pop();
    let hip_ring = lower[0].clone();
    rings.push(hip_ring);
    rings.extend(lower.into_iter().skip(1));
    let front = b.panel("front");
    let back = b.panel("back");
    let range = b.tube(&rings, &[(0, front), (n / 2, back)], &|_, _| true, false);
    b.orient_outward(
        range,
        (
            Vec3::new(0.0, l.waist_y, BODY_Z),
            Vec3::new(0.0, y_hem, BODY_Z),
        ),
    );
}

/// A flat square sheet of `n × n` vertices and side `size`, centred at `centre`, in the
/// XZ plane (for tests and the drape scene). Material coordinates = the sheet itself.
pub fn sheet(n: usize, size: f32, centre: Vec3) -> Garment {
    let mut b = Builder::default();
    b.g.name = format!("sheet-{n}");
    let pid = b.panel("sheet");
    let n = n.max(2);
    let d = size / (n - 1) as f32;
    for r in 0..n {
        for c in 0..n {
            let x = -0.5 * size + c as f32 * d;
            let z = -0.5 * size + r as f32 * d;
            b.vertex(centre + Vec3::new(x, 0.0, z));
        }
    }
    for r in 0..n - 1 {
        for c in 0..n - 1 {
            let i = |r: usize, c: usize| (r * n + c) as u32;
            let uv = |r: usize, c: usize| Vec2::new(c as f32 * d, r as f32 * d);
            let (a, bb, cc, dd) = (i(r, c), i(r, c + 1), i(r + 1, c + 1), i(r + 1, c));
            let (ua, ub, uc, ud) = (uv(r, c), uv(r, c + 1), uv(r + 1, c + 1), uv(r + 1, c));
            // Winding with +Y normals: (a, d, c) in XZ with z down the rows.
            if (r + c) % 2 == 0 {
                b.tri([a, dd, cc], [ua, ud, uc], pid);
                b.tri([a, cc, bb], [ua, uc, ub], pid);
            } else {
                b.tri([a, dd, bb], [ua, ud, ub], pid);
                b.tri([bb, dd, cc], [ub, ud, uc], pid);
            }
        }
    }
    let mut g = b.g;
    for t in 0..g.triangles.len() {
        let [a, bb, c] = g.tri_uv[t];
        if (bb - a).perp_dot(c - a) < 0.0 {
            g.tri_uv[t] = [a, bb, c].map(|p| Vec2::new(-p.x, p.y));
        }
    }
    g.texture_uv.clone_from(&g.tri_uv);
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measurements::Preset;

    fn max_initial_strain(g: &Garment) -> f32 {
        let mut worst = 0.0f32;
        for (t, tri) in g.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| g.positions[i as usize]);
            let [ua, ub, uc] = g.tri_uv[t];
            for (p, q, u, v) in [(a, b, ua, ub), (b, c, ub, uc), (a, c, ua, uc)] {
                let s = p.distance(q) / u.distance(v) - 1.0;
                worst = worst.max(s.abs());
            }
        }
        worst
    }

    #[test]
    fn every_kind_and_grade_builds_a_valid_garment_near_the_asked_resolution() {
        let m = Measurements::preset(Preset::Standard);
        for kind in [
            GarmentKind::Tshirt,
            GarmentKind::LongSleeve,
            GarmentKind::Pants,
            GarmentKind::Skirt,
        ] {
            for grade in [Grade::S, Grade::XL] {
                let g = build(kind, grade, &m, 1500).unwrap();
                g.validate().unwrap();
                let r = g.vertex_count() as f32 / 1500.0;
                assert!(
                    (0.6..1.5).contains(&r),
                    "{kind:?} {grade:?}: {}",
                    g.vertex_count()
                );
            }
        }
    }

    #[test]
    fn the_shirts_have_no_sliver_triangles_worse_than_a_quality_of_0_08() {
        let m = Measurements::preset(Preset::Standard);
        for kind in [GarmentKind::Tshirt, GarmentKind::LongSleeve] {
            let g = build(kind, Grade::M, &m, 2000).unwrap();
            let worst = (0..g.triangles.len())
                .map(|t| {
                    let [a, b, c] = g.tri_uv[t];
                    let l2 = (b - a)
                        .length_squared()
                        .max((c - b).length_squared())
                        .max((a - c).length_squared());
                    (2.0 * g.material_area_of(t).abs() / l2, t)
                })
                .fold((f32::MAX, 0), |a, b| if b.0 < a.0 { b } else { a });
            let p = g.triangles[worst.1].map(|i| g.positions[i as usize]);
            assert!(
                worst.0 > 0.08,
                "{kind:?}: quality {} in {} at {}",
                worst.0,
                g.panels[g.tri_panel[worst.1] as usize],
                (p[0] + p[1] + p[2]) / 3.0
            );
        }
    }

    #[test]
    fn a_larger_grade_has_more_material_area() {
        let m = Measurements::preset(Preset::Standard);
        let s = build(GarmentKind::Tshirt, Grade::S, &m, 1200).unwrap();
        let xl = build(GarmentKind::Tshirt, Grade::XL, &m, 1200).unwrap();
        assert!(xl.material_area() > s.material_area() * 1.1);
    }

    #[test]
    fn the_skirt_starts_close_to_its_rest_shape() {
        let m = Measurements::preset(Preset::Standard);
        let g = build(GarmentKind::Skirt, Grade::M, &m, 1000).unwrap();
        assert!(max_initial_strain(&g) < 0.15, "{}", max_initial_strain(&g));
    }
}
