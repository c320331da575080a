//! Distance constraints four at a time: the edge membrane and the bending hinges of the
//! avatar scenes, the bulk of a substep's sweeps.
//!
//! One at a time, a Gauss-Seidel sweep runs at about 20 cycles per constraint: each
//! projection (a chain of some 25 dependent floating-point operations through a square
//! root and a divide) waits for the stores of one a few places before it that shares a
//! vertex. Here the constraints are grouped, at build time, into batches of four that
//! share no vertex with each other nor with the batch before, and a batch is projected
//! with one SSE instruction per operation. Within a batch the order does not matter, so
//! a sweep is still Gauss-Seidel, in batch order (about the order given: top to bottom).

use glam::Vec3;
use std::collections::VecDeque;

/// Lanes per batch.
const LANES: usize = 4;
/// How far past the oldest unbatched constraint a batch may reach for one.
const WINDOW: usize = 16;
/// A batch shares no vertex with this many batches before it: its loads need not wait
/// for their stores.
const GAP: usize = 1;

/// Constraints (a, b, rest length) in batches of four vertex-disjoint ones. Empty lanes
/// point both ends at the padding vertex (index n, weight 0), which they leave unchanged.
#[derive(Clone, Debug, Default)]
pub struct Batches {
    a: Vec<[u32; LANES]>,
    b: Vec<[u32; LANES]>,
    rest: Vec<[f32; LANES]>,
    /// The largest vertex index in any lane (the padding vertex's where lanes are empty):
    /// positions and weights longer than it need no check per batch.
    max_index: u32,
}

impl Batches {
    /// Batches `pairs` (with their rest lengths) over `n` vertices, keeping their order
    /// as far as the disjointness rules allow.
    pub fn new(pairs: &[[u32; 2]], rest: &[f32], n: usize) -> Batches {
        let pad = n as u32;
        let mut out = Batches::default();
        let mut pending: VecDeque<usize> = VecDeque::new();
        let mut next = 0;
        while next < pairs.len() || !pending.is_empty() {
            while pending.len() < WINDOW && next < pairs.len() {
                if pairs[next][0] != pairs[next][1] {
                    pending.push_back(next); // a pair on one vertex does nothing
                }
                next += 1;
            }
            if pending.is_empty() {
                continue;
            }
            let recent = out.a.len().saturating_sub(GAP)..out.a.len();
            let (ra, rb) = (&out.a[recent.clone()], &out.b[recent]);
            let in_recent = |v: u32| ra.iter().chain(rb).any(|q| q.contains(&v));
            let (mut a, mut b, mut r) = ([pad; LANES], [pad; LANES], [0.0; LANES]);
            let mut lane = 0;
            // First only pairs free of the recent batches; where none is left in the
            // window, any pair free of this batch.
            for strict in [true, false] {
                let mut k = 0;
                while k < pending.len() && lane < LANES {
                    let [i, j] = pairs[pending[k]];
                    let used = |v: u32| {
                        a[..lane].contains(&v) || b[..lane].contains(&v) || (strict && in_recent(v))
                    };
                    if used(i) || used(j) {
                        k += 1;
                        continue;
                    }
                    let c = pending.remove(k).expect("k < len");
                    (a[lane], b[lane], r[lane]) = (i, j, rest[c]);
                    lane += 1;
                }
                if lane > 0 {
                    break;
                }
            }
            out.max_index = a.iter().chain(&b).fold(out.max_index, |m, &v| m.max(v));
            out.a.push(a);
            out.b.push(b);
            out.rest.push(r);
        }
        out
    }

    /// The pairs, in sweep order (empty lanes left out).
    pub fn pairs(&self) -> impl Iterator<Item = [u32; 2]> + '_ {
        self.a
            .iter()
            .zip(&self.b)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(&i, &j)| [i, j]))
            .filter(|[i, j]| i != j)
    }

    /// Number of batches.
    /// Every constraint with its rest length, in batch order.
    pub fn pairs_rest(&self) -> impl Iterator<Item = ([u32; 2], f32)> + '_ {
        self.a
            .iter()
            .zip(&self.b)
            .zip(&self.rest)
            .flat_map(|((a, b), r)| (0..LANES).map(move |k| ([a[k], b[k]], r[k])))
            .filter(|([i, j], _)| i != j)
    }

    pub fn len(&self) -> usize {
        self.a.len()
    }

    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }
}

/// A position padded to four floats (one aligned SSE load).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(16))]
pub struct P4(pub [f32; 4]);

/// Positions in the batched layout, plus the padding vertex; filled before and emptied
/// after each run of batched sweeps.
#[derive(Clone, Debug, Default)]
pub struct Padded {
    pub x: Vec<P4>,
}

impl Padded {
    pub fn load(&mut self, x: &[Vec3]) {
        self.x.clear();
        self.x.extend(x.iter().map(|p| P4([p.x, p.y, p.z, 0.0])));
        self.x.push(P4::default());
    }

    /// As [`Padded::load`], with each vertex's inverse mass in its fourth lane, where
    /// [`project_lane_weights`] reads it (one aligned load brings position and weight).
    pub fn load_weighted(&mut self, x: &[Vec3], w: &[f32]) {
        self.x.clear();
        self.x
            .extend(x.iter().zip(w).map(|(p, &w)| P4([p.x, p.y, p.z, w])));
        self.x.push(P4::default());
    }

    pub fn store(&self, x: &mut [Vec3]) {
        for (p, q) in x.iter_mut().zip(&self.x) {
            *p = Vec3::new(q.0[0], q.0[1], q.0[2]);
        }
    }
}

/// Inverse masses plus the padding vertex's 0.
pub fn padded_weights(w: &[f32], out: &mut Vec<f32>) {
    out.clear();
    out.extend_from_slice(w);
    out.push(0.0);
}

/// One Gauss-Seidel sweep over `c`: each pair moved toward its rest length by the share
/// `k`, in proportion to its inverse masses `w` (padded; pinned ends, w = 0, stay).
pub fn project(p: &mut Padded, w: &[f32], c: &Batches, k: f32) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE and SSE2 are part of the x86_64 baseline; batches with an index past
    // the padded arrays go to the scalar code instead.
    if (c.max_index as usize) < p.x.len().min(w.len()) {
        unsafe { sse::project::<false>(p, w, c, k) }
    } else {
        project_scalar(p, w, c, k)
    }
    #[cfg(not(target_arch = "x86_64"))]
    project_scalar(p, w, c, k)
}

/// [`project`] with the inverse masses in the positions' fourth lane
/// ([`Padded::load_weighted`]): the same arithmetic on the same values.
pub fn project_lane_weights(p: &mut Padded, c: &Batches, k: f32) {
    #[cfg(target_arch = "x86_64")]
    if (c.max_index as usize) < p.x.len() {
        // SAFETY: as in `project`; the weights are read from the checked positions.
        unsafe { sse::project::<true>(p, &[], c, k) };
        return;
    }
    let w: Vec<f32> = p.x.iter().map(|q| q.0[3]).collect();
    project_scalar(p, &w, c, k)
}

/// The same sweep one constraint at a time (other targets, and the reference).
pub fn project_scalar(p: &mut Padded, w: &[f32], c: &Batches, k: f32) {
    for ((a, b), r) in c.a.iter().zip(&c.b).zip(&c.rest) {
        project_batch_scalar(p, w, a, b, r, k);
    }
}

fn project_batch_scalar(
    p: &mut Padded,
    w: &[f32],
    a: &[u32; LANES],
    b: &[u32; LANES],
    r: &[f32; LANES],
    k: f32,
) {
    let n = p.x.len().min(w.len());
    for l in 0..LANES {
        let (i, j) = (a[l] as usize, b[l] as usize);
        if i >= n || j >= n {
            continue;
        }
        let ws = w[i] + w[j];
        if ws <= 0.0 {
            continue;
        }
        let (xi, xj) = (p.x[i].0, p.x[j].0);
        let d = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
        let l2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if l2 < 1e-18 {
            continue;
        }
        let len = l2.sqrt();
        let f = k * (len - r[l]) / (len * ws);
        for (e, &de) in d.iter().enumerate() {
            let corr = de * f;
            p.x[i].0[e] += corr * w[i];
            p.x[j].0[e] -= corr * w[j];
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod sse {
    use super::{Batches, Padded, LANES};
    use std::arch::x86_64::*;

    #[inline(always)]
    unsafe fn transpose(r: [__m128; 4]) -> [__m128; 4] {
        let t0 = _mm_unpacklo_ps(r[0], r[1]);
        let t1 = _mm_unpacklo_ps(r[2], r[3]);
        let t2 = _mm_unpackhi_ps(r[0], r[1]);
        let t3 = _mm_unpackhi_ps(r[2], r[3]);
        [
            _mm_movelh_ps(t0, t1),
            _mm_movehl_ps(t1, t0),
            _mm_movelh_ps(t2, t3),
            _mm_movehl_ps(t3, t2),
        ]
    }

    /// Safety: every index in `c` is below `p.x.len()` and, unless `LANE_W` (weights in
    /// the positions' fourth lane), `wv.len()`.
    pub unsafe fn project<const LANE_W: bool>(p: &mut Padded, wv: &[f32], c: &Batches, k: f32) {
        let w = wv.as_ptr();
        let kk = _mm_set1_ps(k);
        let zero = _mm_setzero_ps();
        let eps = _mm_set1_ps(1e-18);
        for ((a, b), r) in c.a.iter().zip(&c.b).zip(&c.rest) {
            let x = p.x.as_mut_ptr() as *mut f32;
            let ld = |i: u32| _mm_load_ps(x.add(4 * i as usize));
            let pa = transpose([ld(a[0]), ld(a[1]), ld(a[2]), ld(a[3])]);
            let pb = transpose([ld(b[0]), ld(b[1]), ld(b[2]), ld(b[3])]);
            let wl = |v: &[u32; LANES]| {
                _mm_set_ps(
                    *w.add(v[3] as usize),
                    *w.add(v[2] as usize),
                    *w.add(v[1] as usize),
                    *w.add(v[0] as usize),
                )
            };
            let (wa, wb) = if LANE_W {
                (pa[3], pb[3])
            } else {
                (wl(a), wl(b))
            };
            let ws = _mm_add_ps(wa, wb);
            let dx = _mm_sub_ps(pb[0], pa[0]);
            let dy = _mm_sub_ps(pb[1], pa[1]);
            let dz = _mm_sub_ps(pb[2], pa[2]);
            let l2 = _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                _mm_mul_ps(dz, dz),
            );
            let len = _mm_sqrt_ps(l2);
            let f = _mm_div_ps(
                _mm_mul_ps(kk, _mm_sub_ps(len, _mm_loadu_ps(r.as_ptr()))),
                _mm_mul_ps(len, ws),
            );
            // Pinned pairs and empty lanes (ws = 0), coincident ends: no move.
            let ok = _mm_and_ps(_mm_cmpgt_ps(ws, zero), _mm_cmpge_ps(l2, eps));
            let f = _mm_and_ps(ok, f);
            // (d f) w, as the scalar code rounds.
            let (cx, cy, cz) = (_mm_mul_ps(dx, f), _mm_mul_ps(dy, f), _mm_mul_ps(dz, f));
            let na = transpose([
                _mm_add_ps(pa[0], _mm_mul_ps(cx, wa)),
                _mm_add_ps(pa[1], _mm_mul_ps(cy, wa)),
                _mm_add_ps(pa[2], _mm_mul_ps(cz, wa)),
                pa[3],
            ]);
            let nb = transpose([
                _mm_sub_ps(pb[0], _mm_mul_ps(cx, wb)),
                _mm_sub_ps(pb[1], _mm_mul_ps(cy, wb)),
                _mm_sub_ps(pb[2], _mm_mul_ps(cz, wb)),
                pb[3],
            ]);
            for l in 0..LANES {
                _mm_store_ps(x.add(4 * a[l] as usize), na[l]);
            }
            for l in 0..LANES {
                _mm_store_ps(x.add(4 * b[l] as usize), nb[l]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> (Vec<Vec3>, Vec<[u32; 2]>, Vec<f32>) {
        let mut x = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let s = (i * 7 + j * 13) as f32;
                x.push(Vec3::new(
                    i as f32 * 0.1 + 0.01 * s.sin(),
                    0.02 * s.cos(),
                    j as f32 * 0.1,
                ));
            }
        }
        let mut e = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let v = (j * n + i) as u32;
                if i + 1 < n {
                    e.push([v, v + 1]);
                }
                if j + 1 < n {
                    e.push([v, v + n as u32]);
                }
                if i + 1 < n && j + 1 < n {
                    e.push([v, v + n as u32 + 1]);
                }
            }
        }
        let rest = vec![0.1; e.len()];
        (x, e, rest)
    }

    #[test]
    fn batches_hold_every_constraint_once_and_share_no_vertex_with_their_neighbours() {
        let (x, e, rest) = grid(12);
        let c = Batches::new(&e, &rest, x.len());
        let real = |k: usize| -> Vec<u32> {
            c.a[k]
                .iter()
                .chain(&c.b[k])
                .copied()
                .filter(|&v| v < x.len() as u32)
                .collect()
        };
        let mut strict = 0;
        for k in 0..c.len() {
            let mut u = real(k);
            let m = u.len();
            u.sort_unstable();
            u.dedup();
            assert_eq!(u.len(), m, "batch {k} shares a vertex within itself");
            if k > 0 && real(k - 1).iter().all(|v| !u.contains(v)) {
                strict += 1;
            }
        }
        assert!(
            strict * 10 >= c.len() * 9,
            "{strict} of {} apart from the one before",
            c.len()
        );
        let mut seen: Vec<[u32; 2]> = c.pairs().collect();
        seen.sort_unstable();
        let mut want = e.clone();
        want.sort_unstable();
        assert_eq!(seen, want);
        // A grid in row order, not interleaved as the solver's are: at most a quarter of
        // the lanes stay empty (the shirt's are nearly full: a test in `cloth`).
        let lanes = c.len() * LANES;
        assert!(
            lanes < e.len() * 4 / 3,
            "{} batches for {}",
            c.len(),
            e.len()
        );
    }

    #[test]
    fn the_batched_sweep_moves_every_vertex_as_the_one_at_a_time_sweep_does() {
        let (x, e, rest) = grid(12);
        let mut w = vec![1.0; x.len()];
        w[0] = 0.0; // pinned
        w[5] = 0.3;
        let c = Batches::new(&e, &rest, x.len());
        let (mut p, mut q, mut r) = (Padded::default(), Padded::default(), Padded::default());
        p.load(&x);
        q.load(&x);
        r.load_weighted(&x, &w);
        let mut wp = Vec::new();
        padded_weights(&w, &mut wp);
        for _ in 0..5 {
            project(&mut p, &wp, &c, 0.7);
            project_scalar(&mut q, &wp, &c, 0.7);
            project_lane_weights(&mut r, &c, 0.7);
        }
        assert_eq!(p.x, q.x, "batched and one-at-a-time sweeps differ");
        let positions = |p: &Padded| {
            p.x.iter()
                .map(|q| [q.0[0], q.0[1], q.0[2]])
                .collect::<Vec<_>>()
        };
        assert_eq!(
            positions(&r),
            positions(&p),
            "weights in the fourth lane differ"
        );
        assert!(
            r.x.iter().zip(&wp).all(|(q, &w)| q.0[3] == w),
            "the weights changed"
        );
        let mut xp = x.clone();
        p.store(&mut xp);
        assert_eq!(xp[0], x[0], "a pinned vertex moved");
        let moved = xp
            .iter()
            .zip(&x)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f32::max);
        assert!(moved > 1e-3, "the sweeps did nothing");
        assert_eq!(p.x.last(), Some(&P4::default()), "the padding vertex moved");
    }
}
