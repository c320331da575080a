//! The constraint kernels: pure projections of one edge, hinge or triangle, and the
//! orderings that keep consecutive Gauss-Seidel projections independent.

use super::*;

/// The body a frame moves between: `prev` → `cur` where both are valid and alike; else
/// `cur` held still, or, when `cur` is bad too, the last body held (nothing to collide
/// against is worse than a frame of stale body). `true`: a bad frame, to be counted.
pub(super) fn usable_colliders<'a>(
    prev: &'a Colliders,
    cur: &'a Colliders,
) -> (&'a Colliders, &'a Colliders, bool) {
    if prev.is_valid() && cur.is_valid() && prev.capsules.len() == cur.capsules.len() {
        (prev, cur, false)
    } else if cur.is_valid() {
        (cur, cur, true)
    } else {
        (prev, prev, true)
    }
}

/// Reorders `order` (constraints between vertex pairs) so that no constraint shares a
/// vertex with the [`INTERLEAVE_GAP`] before it, taking each from the next
/// [`INTERLEAVE_WINDOW`] of the original order (which stays roughly as it was: top to
/// bottom). Consecutive Gauss-Seidel projections on a shared vertex wait for each other
/// (sqrt and divide latency); independent ones overlap.
pub(super) fn interleave(order: &[usize], pair: impl Fn(usize) -> [u32; 2]) -> Vec<usize> {
    let mut out = Vec::with_capacity(order.len());
    let mut pending: std::collections::VecDeque<usize> = std::collections::VecDeque::new();
    let mut next = 0;
    while out.len() < order.len() {
        while pending.len() < INTERLEAVE_WINDOW && next < order.len() {
            pending.push_back(order[next]);
            next += 1;
        }
        let recent = &out[out.len().saturating_sub(INTERLEAVE_GAP)..];
        let free = |k: usize| {
            let [a, b] = pair(k);
            recent.iter().all(|&r: &usize| {
                let [c, d] = pair(r);
                a != c && a != d && b != c && b != d
            })
        };
        let pick = pending.iter().position(|&k| free(k)).unwrap_or(0);
        if let Some(k) = pending.remove(pick) {
            out.push(k);
        }
    }
    out
}

pub(super) const INTERLEAVE_WINDOW: usize = 32;
pub(super) const INTERLEAVE_GAP: usize = 3;

/// A vertex without a body plane: its signed distance to it is NaN, which
/// [`Cloth::push_out_planes`] takes as no contact.
pub(super) const NO_PLANE: (Vec3, Vec3) = (Vec3::NAN, Vec3::ZERO);

/// Strain limiting of one triangle (the paper's Eq. 7 limit as a projection): with
/// F = U Σ Vᵀ the SVD of its deformation gradient (3×2), the singular values are clamped,
/// F' = U clamp(Σ, lo, hi) Vᵀ, and the corners rebuilt about the mass-weighted centroid c:
/// xᵢ' = c + F' (Xᵢ − X̄). Pinned corners (w = 0) do not move.
#[inline(always)]
pub(super) fn project_triangle(
    x: &mut [Vec3],
    w: &[f32],
    t: &[u32; 3],
    r: &TriRest,
    lo: f32,
    hi: f32,
) {
    let (i0, i1, i2) = (t[0] as usize, t[1] as usize, t[2] as usize);
    let (p0, p1, p2) = (x[i0], x[i1], x[i2]);
    let (f0, f1) = r.deformation(p1 - p0, p2 - p0);
    let (s1, s2, v1) = strain::svd32(f0, f1);
    let t1 = s1.clamp(lo, hi);
    let t2 = s2.clamp(lo, hi);
    if (t1 - s1).abs() < 1e-6 && (t2 - s2).abs() < 1e-6 {
        return;
    }
    if s1 < 1e-6 {
        return; // collapsed to a point: nothing to orient by
    }
    let v2 = v1.perp();
    // U columns: u1 = F v1 / σ1, u2 = F v2 / σ2 (or ⟂ u1 when σ2 vanishes).
    let fv1 = f0 * v1.x + f1 * v1.y;
    let fv2 = f0 * v2.x + f1 * v2.y;
    let u1 = fv1 / s1;
    let mut u2 = fv2 - u1 * u1.dot(fv2);
    let l2 = u2.length();
    u2 = if l2 > 1e-7 * s1 {
        u2 / l2
    } else {
        u1.any_orthonormal_vector()
    };
    // F' = t1 u1 v1ᵀ + t2 u2 v2ᵀ; goal_i = c + F' (X_i - X̄), mass-weighted.
    let a1 = u1 * t1;
    let a2 = u2 * t2;
    let fp = |m: Vec2| a1 * (v1.dot(m)) + a2 * (v2.dot(m));
    let (w0, w1, w2) = (w[i0], w[i1], w[i2]);
    let m0 = if w0 > 0.0 { 1.0 / w0 } else { 1e8 };
    let m1 = if w1 > 0.0 { 1.0 / w1 } else { 1e8 };
    let m2 = if w2 > 0.0 { 1.0 / w2 } else { 1e8 };
    let mt = 1.0 / (m0 + m1 + m2);
    let c = (p0 * m0 + p1 * m1 + p2 * m2) * mt;
    let xb = (r.x1 * m1 + r.x2 * m2) * mt;
    let (g0, g1, g2) = (c + fp(-xb), c + fp(r.x1 - xb), c + fp(r.x2 - xb));
    if w0 > 0.0 {
        x[i0] = g0;
    }
    if w1 > 0.0 {
        x[i1] = g1;
    }
    if w2 > 0.0 {
        x[i2] = g2;
    }
}

/// The flat rest distance between the vertices opposite edge (a, b) of triangles t1, t2:
/// t2's chart is laid next to t1's across the shared edge.
pub(super) fn flat_hinge(
    a: u32,
    b: u32,
    tris: &[[u32; 3]],
    uvs: &[[Vec2; 3]],
    t1: usize,
    t2: usize,
) -> Option<Hinge> {
    let find = |t: usize, v: u32| tris[t].iter().position(|&q| q == v);
    let other = |t: usize| tris[t].iter().copied().find(|&q| q != a && q != b);
    let (c, d) = (other(t1)?, other(t2)?);
    let (a1, b1, c1) = (
        uvs[t1][find(t1, a)?],
        uvs[t1][find(t1, b)?],
        uvs[t1][find(t1, c)?],
    );
    let (a2, b2, d2) = (
        uvs[t2][find(t2, a)?],
        uvs[t2][find(t2, b)?],
        uvs[t2][find(t2, d)?],
    );
    let e1 = b1 - a1;
    let e2 = b2 - a2;
    let (l1, l2) = (e1.length(), e2.length());
    if l1 < 1e-9 || l2 < 1e-9 {
        return None;
    }
    // d in t2's edge frame: along-edge and across-edge coordinates.
    let dir2 = e2 / l2;
    let rel = d2 - a2;
    let along = rel.dot(dir2) * (l1 / l2);
    let across = rel.perp_dot(dir2).abs();
    let dir1 = e1 / l1;
    let nrm = dir1.perp();
    // c is on one side of the edge in t1's chart: put d on the other.
    let side_c = (c1 - a1).dot(nrm);
    let dpos = a1 + dir1 * along - nrm * side_c.signum() * across;
    let rest = c1.distance(dpos);
    (rest.is_finite() && rest > 1e-9).then_some(Hinge { c, d, rest })
}
