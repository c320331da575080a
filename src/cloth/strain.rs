//! Strain (paper §6, Eq. 7): the deformation gradient F (3×2) of each triangle maps its
//! material (pattern) shape onto its world shape; the singular values η1 ≥ η2 of F are the
//! principal stretches (1 = rest). Strain limiting keeps them inside
//! [1 + lo, 1 + hi] (default [-10%, +10%]) by projecting F onto the clamped singular
//! values, a per-triangle position projection (no global solve, no allocation).

use glam::{Vec2, Vec3};

/// The rest state of one triangle in material space.
#[derive(Clone, Copy, Debug)]
pub struct TriRest {
    /// Inverse of the material edge matrix Dm = [X1 - X0, X2 - X0], row-major [p, q, r, s].
    pub dm_inv: [f32; 4],
    /// Material corners relative to corner 0 (corner 0 is the origin).
    pub x1: Vec2,
    pub x2: Vec2,
    /// Material area, m².
    pub area: f32,
    /// Shape quality: 2·area / (longest edge)² (equilateral ≈ 0.87, sliver → 0).
    pub quality: f32,
}

impl TriRest {
    /// None for a degenerate rest triangle.
    pub fn new([a, b, c]: [Vec2; 3]) -> Option<TriRest> {
        let x1 = b - a;
        let x2 = c - a;
        let det = x1.x * x2.y - x2.x * x1.y;
        if !(det.is_finite() && det.abs() > 1e-14) {
            return None;
        }
        let inv = 1.0 / det;
        let lmax2 = x1
            .length_squared()
            .max(x2.length_squared())
            .max((x2 - x1).length_squared());
        Some(TriRest {
            quality: det.abs() / lmax2,
            dm_inv: [x2.y * inv, -x2.x * inv, -x1.y * inv, x1.x * inv],
            x1,
            x2,
            area: 0.5 * det.abs(),
        })
    }

    /// Columns of F = [e1 e2] · Dm⁻¹ for world edges e1 = x1 - x0, e2 = x2 - x0.
    #[inline(always)]
    pub fn deformation(&self, e1: Vec3, e2: Vec3) -> (Vec3, Vec3) {
        let [p, q, r, s] = self.dm_inv;
        (e1 * p + e2 * r, e1 * q + e2 * s)
    }
}

/// Singular values and right singular vectors of a 3×2 F given by its columns:
/// returns (η1, η2, v1) with η1 ≥ η2 ≥ 0 and v1 the unit right vector of η1
/// (v2 = perp(v1)). Closed form from the 2×2 eigenproblem of FᵀF.
#[inline(always)]
pub fn svd32(f0: Vec3, f1: Vec3) -> (f32, f32, Vec2) {
    let a = f0.dot(f0);
    let b = f0.dot(f1);
    let c = f1.dot(f1);
    let m = 0.5 * (a + c);
    let hd = 0.5 * (a - c);
    let d = (hd * hd + b * b).sqrt();
    let l1 = m + d;
    let l2 = (m - d).max(0.0);
    // Eigenvector of λ1: (b, λ1 - a) or (λ1 - c, b), whichever is better conditioned.
    let va = Vec2::new(b, l1 - a);
    let vb = Vec2::new(l1 - c, b);
    let v = if va.length_squared() > vb.length_squared() {
        va
    } else {
        vb
    };
    let len2 = v.length_squared();
    let v1 = if len2 > 1e-24 {
        v / len2.sqrt()
    } else if a >= c {
        Vec2::X
    } else {
        Vec2::Y
    };
    (l1.sqrt(), l2.sqrt(), v1)
}

/// Principal stretches (η1, η2) of a triangle.
#[inline]
pub fn principal_stretches(rest: &TriRest, x0: Vec3, x1: Vec3, x2: Vec3) -> (f32, f32) {
    let (f0, f1) = rest.deformation(x1 - x0, x2 - x0);
    let (s1, s2, _) = svd32(f0, f1);
    (s1, s2)
}

/// Fit statistics of one frame.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct FitStats {
    /// Largest η1 - 1 over the triangles (stretch; 0.1 = 10%).
    pub max_stretch: f32,
    /// Smallest η2 - 1 (compression, negative).
    pub max_compression: f32,
    /// Share of the material area whose strain is beyond the limits (0..1).
    pub area_over_limit: f32,
    /// Share of the material area stretched beyond the upper limit.
    pub area_over_stretch: f32,
    /// Share of the material area compressed beyond the lower limit.
    pub area_over_compression: f32,
    /// Area-weighted mean of the dominant |η - 1|.
    pub mean_strain: f32,
}

/// Measures every triangle: writes (η1, η2) into `eta` and returns the frame statistics.
/// `limits` = (lo, hi), e.g. (-0.1, 0.1); a tolerance of 1e-3 decides "beyond".
pub fn measure(
    x: &[Vec3],
    tris: &[[u32; 3]],
    rest: &[TriRest],
    limits: (f32, f32),
    eta: &mut [[f32; 2]],
) -> FitStats {
    let mut st = FitStats {
        max_stretch: f32::MIN,
        max_compression: f32::MAX,
        ..Default::default()
    };
    let (mut total, mut over_s, mut over_c, mut mean) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for ((t, r), e) in tris.iter().zip(rest).zip(eta.iter_mut()) {
        let (s1, s2) = principal_stretches(r, x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
        *e = [s1, s2];
        st.max_stretch = st.max_stretch.max(s1 - 1.0);
        st.max_compression = st.max_compression.min(s2 - 1.0);
        total += r.area;
        if s1 - 1.0 > limits.1 + 1e-3 {
            over_s += r.area;
        } else if s2 - 1.0 < limits.0 - 1e-3 {
            over_c += r.area;
        }
        mean += r.area * (s1 - 1.0).max(1.0 - s2);
    }
    if total > 0.0 {
        st.area_over_stretch = over_s / total;
        st.area_over_compression = over_c / total;
        st.area_over_limit = (over_s + over_c) / total;
        st.mean_strain = mean / total;
    }
    if tris.is_empty() {
        st.max_stretch = 0.0;
        st.max_compression = 0.0;
    }
    st
}

/// Stress-map colour per triangle (paper §6) from measured (η1, η2).
pub fn colors(eta: &[[f32; 2]], limit: f32, out: &mut Vec<[f32; 3]>) {
    out.clear();
    out.extend(
        eta.iter()
            .map(|e| crate::stress_map::stress_color(e[0], e[1], limit)),
    );
}

/// True when a triangle's principal stretches are outside [lo, hi] by more than `tol`:
/// the eigenvalues of FᵀF against the squared limits, without the singular vectors.
#[inline(always)]
pub fn violates(x: &[Vec3], t: &[u32; 3], r: &TriRest, lo: f32, hi: f32, tol: f32) -> bool {
    let p0 = x[t[0] as usize];
    let (f0, f1) = r.deformation(x[t[1] as usize] - p0, x[t[2] as usize] - p0);
    let (a, b, c) = (f0.dot(f0), f0.dot(f1), f1.dot(f1));
    let m = 0.5 * (a + c);
    let hd = 0.5 * (a - c);
    let d = (hd * hd + b * b).sqrt();
    let (h, l) = (hi + tol, (lo - tol).max(0.0));
    m + d > h * h || m - d < l * l
}

/// Appends to `out` the index of every triangle that [`violates`] the limits: the check
/// every substep makes of the whole garment. Four triangles at a time on x86_64 (SSE,
/// the same arithmetic, so the same answer), one at a time elsewhere.
pub fn scan_violators(
    x: &[Vec3],
    tris: &[[u32; 3]],
    rest: &[TriRest],
    (lo, hi, tol): (f32, f32, f32),
    out: &mut Vec<u32>,
) {
    let n = tris.len().min(rest.len());
    let mut k = 0;
    #[cfg(target_arch = "x86_64")]
    if tris[..n].iter().flatten().all(|&v| (v as usize) < x.len()) {
        // SAFETY: SSE is part of the x86_64 baseline; every index was checked above.
        unsafe { sse::scan(x, &tris[..n], &rest[..n], (lo, hi, tol), out) };
        k = n - n % 4;
    }
    for i in k..n {
        if violates(x, &tris[i], &rest[i], lo, hi, tol) {
            out.push(i as u32);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod sse {
    use super::TriRest;
    use glam::Vec3;
    use std::arch::x86_64::*;

    /// The whole groups of four; the caller does the rest.
    pub unsafe fn scan(
        x: &[Vec3],
        tris: &[[u32; 3]],
        rest: &[TriRest],
        (lo, hi, tol): (f32, f32, f32),
        out: &mut Vec<u32>,
    ) {
        let (h, l) = (hi + tol, (lo - tol).max(0.0));
        let (h2, l2) = (_mm_set1_ps(h * h), _mm_set1_ps(l * l));
        let half = _mm_set1_ps(0.5);
        let xp = x.as_ptr() as *const f32;
        for (g, (t, r)) in tris.chunks_exact(4).zip(rest.chunks_exact(4)).enumerate() {
            let at = |corner: usize, comp: usize| {
                let v = |l: usize| *xp.add(3 * t[l][corner] as usize + comp);
                _mm_set_ps(v(3), v(2), v(1), v(0))
            };
            let p0 = [at(0, 0), at(0, 1), at(0, 2)];
            let e1 = [0, 1, 2].map(|c| _mm_sub_ps(at(1, c), p0[c]));
            let e2 = [0, 1, 2].map(|c| _mm_sub_ps(at(2, c), p0[c]));
            // dm_inv rows of the four triangles, transposed: P, Q, R, S across lanes.
            let d = [0, 1, 2, 3].map(|l| _mm_loadu_ps(r[l].dm_inv.as_ptr()));
            let (t0, t1) = (_mm_unpacklo_ps(d[0], d[1]), _mm_unpacklo_ps(d[2], d[3]));
            let (t2, t3) = (_mm_unpackhi_ps(d[0], d[1]), _mm_unpackhi_ps(d[2], d[3]));
            let (pp, qq) = (_mm_movelh_ps(t0, t1), _mm_movehl_ps(t1, t0));
            let (rr, ss) = (_mm_movelh_ps(t2, t3), _mm_movehl_ps(t3, t2));
            let f0 = [0, 1, 2].map(|c| _mm_add_ps(_mm_mul_ps(e1[c], pp), _mm_mul_ps(e2[c], rr)));
            let f1 = [0, 1, 2].map(|c| _mm_add_ps(_mm_mul_ps(e1[c], qq), _mm_mul_ps(e2[c], ss)));
            let dot = |u: &[__m128; 3], v: &[__m128; 3]| {
                _mm_add_ps(
                    _mm_add_ps(_mm_mul_ps(u[0], v[0]), _mm_mul_ps(u[1], v[1])),
                    _mm_mul_ps(u[2], v[2]),
                )
            };
            let (a, b, c) = (dot(&f0, &f0), dot(&f0, &f1), dot(&f1, &f1));
            let m = _mm_mul_ps(half, _mm_add_ps(a, c));
            let hd = _mm_mul_ps(half, _mm_sub_ps(a, c));
            let dd = _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(hd, hd), _mm_mul_ps(b, b)));
            let over = _mm_or_ps(
                _mm_cmpgt_ps(_mm_add_ps(m, dd), h2),
                _mm_cmplt_ps(_mm_sub_ps(m, dd), l2),
            );
            let mut bits = _mm_movemask_ps(over);
            while bits != 0 {
                let l = bits.trailing_zeros();
                bits &= bits - 1;
                out.push((4 * g) as u32 + l);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_four_at_a_time_scan_finds_exactly_the_violators_the_one_at_a_time_check_does() {
        let mut x = Vec::new();
        let mut tris = Vec::new();
        let mut rest = Vec::new();
        let r = TriRest::new([Vec2::ZERO, Vec2::X * 0.02, Vec2::Y * 0.02]).unwrap();
        for k in 0..203u32 {
            let s = k as f32;
            let (a, b) = (1.0 + 0.15 * (s * 0.7).sin(), 1.0 + 0.15 * (s * 1.3).cos());
            let o = Vec3::new(s, 0.0, 0.0);
            x.extend([
                o,
                o + Vec3::X * 0.02 * a,
                o + Vec3::new(0.0, 0.02 * b, 0.003 * s.sin()),
            ]);
            tris.push([3 * k, 3 * k + 1, 3 * k + 2]);
            rest.push(r);
        }
        x[40] = Vec3::NAN; // a NaN corner violates nothing, in both
        x[61] = x[60]; // a collapsed edge
        let mut fast = Vec::new();
        scan_violators(&x, &tris, &rest, (0.9, 1.1, 1e-4), &mut fast);
        let slow: Vec<u32> = (0..tris.len() as u32)
            .filter(|&k| violates(&x, &tris[k as usize], &rest[k as usize], 0.9, 1.1, 1e-4))
            .collect();
        assert_eq!(fast, slow);
        assert!(slow.len() > 20 && slow.len() < 180, "{} of 203", slow.len());
    }

    use super::*;

    #[test]
    fn a_stretched_triangle_has_the_stretch_as_its_first_singular_value() {
        let r = TriRest::new([Vec2::ZERO, Vec2::X, Vec2::Y]).unwrap();
        let (s1, s2) = principal_stretches(&r, Vec3::ZERO, Vec3::X * 1.2, Vec3::Z * 0.9);
        assert!(
            (s1 - 1.2).abs() < 1e-5 && (s2 - 0.9).abs() < 1e-5,
            "{s1} {s2}"
        );
    }

    #[test]
    fn a_sheared_triangle_has_the_analytic_singular_values() {
        let r = TriRest::new([Vec2::ZERO, Vec2::X, Vec2::Y]).unwrap();
        // F = [[1, k], [0, 1]] (shear): σ = sqrt((2 + k² ± k sqrt(k² + 4)) / 2).
        let k = 0.3f32;
        let (s1, s2) = principal_stretches(&r, Vec3::ZERO, Vec3::X, Vec3::new(k, 1.0, 0.0));
        let e1 = ((2.0 + k * k + k * (k * k + 4.0).sqrt()) / 2.0).sqrt();
        let e2 = ((2.0 + k * k - k * (k * k + 4.0).sqrt()) / 2.0).sqrt();
        assert!((s1 - e1).abs() < 1e-5 && (s2 - e2).abs() < 1e-5);
    }

    #[test]
    fn a_degenerate_rest_triangle_is_refused() {
        assert!(TriRest::new([Vec2::ZERO, Vec2::X, Vec2::X * 2.0]).is_none());
    }
}
