//! Global strain limiting: one Newton-type projection of every triangle whose principal
//! stretch is outside the limits back onto them, all at once (a "fast projection" in
//! the sense of Goldenthal et al. 2007, with the SVD stretches of Eq. 7 as constraints).
//!
//! Gauss-Seidel projections of one triangle at a time converge slowly where a whole
//! region carries load (a garment hanging from the shoulders: its weight stretches a band
//! of triangles; a local projection only moves the excess to the neighbours, measured at
//! thousands of rounds). Here the violated constraints C(x) = η − limit are linearised,
//! J W Jᵀ λ = C is solved by matrix-free conjugate gradients and x ← x − W Jᵀ λ; a few
//! such steps reach the limits, then local rounds clean up what the linearisation left.

use super::strain::{svd32, TriRest};
use glam::Vec3;

/// The strain limits as stretch ratios (e.g. 0.9, 1.1), the targets just inside them the
/// projection aims at, and the tolerance beyond which a stretch counts as a violation.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    pub lo: f32,
    pub hi: f32,
    pub lo_t: f32,
    pub hi_t: f32,
    pub tol: f32,
}

/// How much work one call may do.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    pub newton_steps: u32,
    pub cg_iterations: u32,
    /// Largest move of a vertex in one Newton step, metres.
    pub max_move: f32,
}

/// One violated principal stretch of one triangle, linearised.
#[derive(Clone, Copy, Debug)]
struct Row {
    tri: [u32; 3],
    /// True for a stretch row (needs λ ≥ 0), false for a compression row (λ ≤ 0).
    stretch: bool,
    /// Constraint value η − target (positive: too stretched; negative: too compressed).
    c: f32,
    /// ∂η/∂x per corner.
    g: [Vec3; 3],
}

/// Reusable buffers of the global projection (no allocation once warm).
#[derive(Clone, Debug, Default)]
pub struct GlobalLimit {
    rows: Vec<Row>,
    lambda: Vec<f32>,
    r: Vec<f32>,
    p: Vec<f32>,
    ap: Vec<f32>,
    z: Vec<Vec3>,
    /// Newton steps taken by the last call.
    pub steps: u32,
    violations: usize,
}

impl GlobalLimit {
    /// Projects `x` toward the strain limits of `b`. `w` = inverse masses (0 = pinned);
    /// `scan` = the triangles to consider (all when None). Returns the number of
    /// violations found by the last check.
    #[allow(clippy::too_many_arguments)]
    pub fn project(
        &mut self,
        x: &mut [Vec3],
        w: &[f32],
        tris: &[[u32; 3]],
        rest: &[TriRest],
        scan: Option<&[u32]>,
        b: Bounds,
        budget: Budget,
    ) -> usize {
        self.z.resize(x.len(), Vec3::ZERO);
        self.steps = 0;
        let mut found = 0;
        let (cg_iterations, max_move) = (budget.cg_iterations, budget.max_move);
        let band = 0.5 * (b.hi_t - b.lo_t).min(0.1) * 0.25;
        for _ in 0..budget.newton_steps {
            self.linearise(x, tris, rest, scan, b, band);
            found = self.violations;
            if found == 0 {
                break;
            }
            self.steps += 1;
            // Active set: rows whose multiplier has the wrong sign (a slack limit that
            // would be pulled onto its bound) leave, and the rest is solved again.
            for _ in 0..3 {
                self.solve(w, cg_iterations);
                let before = self.rows.len();
                let mut k = 0;
                let lambda = &self.lambda;
                self.rows.retain(|r| {
                    let keep = if r.stretch {
                        lambda[k] >= 0.0
                    } else {
                        lambda[k] <= 0.0
                    };
                    k += 1;
                    keep
                });
                if self.rows.len() == before {
                    break;
                }
                if self.rows.is_empty() {
                    self.lambda.clear();
                    break;
                }
            }
            if self.lambda.len() != self.rows.len() {
                self.solve(w, cg_iterations);
            }
            // Δx = −W Jᵀ λ, scaled down where a vertex would move more than `max_move`
            // (the linearisation of a sliver's stretch is only good very near it).
            for row in &self.rows {
                for &v in &row.tri {
                    self.z[v as usize] = Vec3::ZERO;
                }
            }
            for (row, &l) in self.rows.iter().zip(&self.lambda) {
                for k in 0..3 {
                    let v = row.tri[k] as usize;
                    self.z[v] -= row.g[k] * (l * w[v]);
                }
            }
            let mut big = 0.0f32;
            for row in &self.rows {
                for &v in &row.tri {
                    big = big.max(self.z[v as usize].length());
                }
            }
            let scale = if big > max_move { max_move / big } else { 1.0 };
            for row in &self.rows {
                for &v in &row.tri {
                    let v = v as usize;
                    x[v] += self.z[v] * scale;
                    self.z[v] = Vec3::ZERO;
                }
            }
        }
        found
    }

    /// Collects the stretches outside the limits or within `band` of the targets, with
    /// their gradients.
    fn linearise(
        &mut self,
        x: &[Vec3],
        tris: &[[u32; 3]],
        rest: &[TriRest],
        scan: Option<&[u32]>,
        b: Bounds,
        band: f32,
    ) {
        let Bounds {
            lo,
            hi,
            lo_t,
            hi_t,
            tol,
        } = b;
        self.rows.clear();
        self.violations = 0;
        let n = scan.map_or(tris.len(), |s| s.len());
        for i in 0..n {
            let k = scan.map_or(i, |s| s[i] as usize);
            let (t, r) = (&tris[k], &rest[k]);
            let (p0, p1, p2) = (x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
            let (f0, f1) = r.deformation(p1 - p0, p2 - p0);
            let (s1, s2, v1) = svd32(f0, f1);
            // Rows near the limits too (a band inside them): the neighbours of a violator
            // are pushed over by its projection unless they are in the same solve.
            let over = s1 > hi_t - band;
            let under = s2 < lo_t + band;
            if s1 > hi + tol || s2 < lo - tol {
                self.violations += 1;
            }
            if !(over || under) || s1 < 1e-6 {
                continue;
            }
            let [p, q, rr, s] = r.dm_inv;
            let u1 = (f0 * v1.x + f1 * v1.y) / s1;
            // dη = uᵀ dF v = a1 u·de1 + a2 u·de2 with a = Dm⁻¹ v.
            let grad = |u: Vec3, v: glam::Vec2| {
                let a1 = p * v.x + q * v.y;
                let a2 = rr * v.x + s * v.y;
                [-(u * (a1 + a2)), u * a1, u * a2]
            };
            if over {
                self.rows.push(Row {
                    tri: *t,
                    stretch: true,
                    c: s1 - hi_t,
                    g: grad(u1, v1),
                });
            }
            if under {
                let v2 = v1.perp();
                let fv2 = f0 * v2.x + f1 * v2.y;
                let u2 = fv2 - u1 * u1.dot(fv2);
                let l2 = u2.length();
                let u2 = if l2 > 1e-7 * s1 {
                    u2 / l2
                } else {
                    u1.any_orthonormal_vector()
                };
                self.rows.push(Row {
                    tri: *t,
                    stretch: false,
                    c: s2 - lo_t,
                    g: grad(u2, v2),
                });
            }
        }
    }

    /// y = J W Jᵀ p (plus a small diagonal for redundant rows).
    fn apply(&mut self, w: &[f32]) {
        let src = &self.p;
        for row in &self.rows {
            for &v in &row.tri {
                self.z[v as usize] = Vec3::ZERO;
            }
        }
        for (row, &pv) in self.rows.iter().zip(src) {
            for k in 0..3 {
                let v = row.tri[k] as usize;
                self.z[v] += row.g[k] * (pv * w[v]);
            }
        }
        self.ap.clear();
        for (row, &pv) in self.rows.iter().zip(src) {
            let mut y = 0.0;
            let mut diag = 0.0;
            for k in 0..3 {
                let v = row.tri[k] as usize;
                y += row.g[k].dot(self.z[v]);
                diag += row.g[k].length_squared() * w[v];
            }
            self.ap.push(y + 1e-4 * diag * pv);
        }
    }

    /// Conjugate gradients on J W Jᵀ λ = C, from λ = 0.
    fn solve(&mut self, w: &[f32], iterations: u32) {
        let m = self.rows.len();
        self.lambda.clear();
        self.lambda.resize(m, 0.0);
        self.r.clear();
        self.r.extend(self.rows.iter().map(|r| r.c));
        self.p.clone_from(&self.r);
        let mut rr: f64 = self.r.iter().map(|&v| (v as f64) * (v as f64)).sum();
        let stop = rr * 1e-8;
        for _ in 0..iterations {
            if rr <= stop || rr == 0.0 {
                break;
            }
            self.apply(w);
            let pap: f64 = self
                .p
                .iter()
                .zip(&self.ap)
                .map(|(&a, &b)| a as f64 * b as f64)
                .sum();
            if pap.is_nan() || pap <= 0.0 {
                break;
            }
            let alpha = (rr / pap) as f32;
            for i in 0..m {
                self.lambda[i] += alpha * self.p[i];
                self.r[i] -= alpha * self.ap[i];
            }
            let rr_new: f64 = self.r.iter().map(|&v| (v as f64) * (v as f64)).sum();
            let beta = (rr_new / rr) as f32;
            for i in 0..m {
                self.p[i] = self.r[i] + beta * self.p[i];
            }
            rr = rr_new;
        }
        if self.lambda.iter().any(|l| !l.is_finite()) {
            self.lambda.fill(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::strain::principal_stretches;
    use glam::Vec2;

    #[test]
    fn a_uniformly_stretched_strip_is_brought_within_the_limit_in_a_few_steps() {
        // A strip of 40 quads stretched 30% along its length: local projections need
        // hundreds of rounds to shed the excess; the global one a few Newton steps.
        let n = 40;
        let mut x = Vec::new();
        let mut tris = Vec::new();
        let mut rest = Vec::new();
        for i in 0..=n {
            x.push(Vec3::new(i as f32 * 0.013, 0.0, 0.0));
            x.push(Vec3::new(i as f32 * 0.013, 0.01, 0.0));
        }
        for i in 0..n as u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1);
            let uv = |k: u32| Vec2::new((k / 2) as f32 * 0.01, (k % 2) as f32 * 0.01);
            tris.push([a, b, c]);
            rest.push(TriRest::new([uv(a), uv(b), uv(c)]).unwrap());
            tris.push([a, c, d]);
            rest.push(TriRest::new([uv(a), uv(c), uv(d)]).unwrap());
        }
        let w = vec![1.0; x.len()];
        let mut g = GlobalLimit::default();
        let b = Bounds {
            lo: 0.9,
            hi: 1.1,
            lo_t: 0.902,
            hi_t: 1.098,
            tol: 1e-4,
        };
        let budget = Budget {
            newton_steps: 8,
            cg_iterations: 200,
            max_move: 0.01,
        };
        let left = g.project(&mut x, &w, &tris, &rest, None, b, budget);
        for (t, r) in tris.iter().zip(&rest) {
            let (s1, s2) =
                principal_stretches(r, x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
            assert!(
                s1 <= 1.101 && s2 >= 0.899,
                "{s1} {s2} after {} steps, {left} left",
                g.steps
            );
        }
        assert!(g.steps <= 6, "{} Newton steps", g.steps);
    }
}
