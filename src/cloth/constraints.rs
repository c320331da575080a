//! The constraint sweeps (membrane, strain limiting, bending, contact in the sweeps) and
//! the frame-end strain limit's active-set rounds.

use super::*;

impl Cloth {
    /// Stage 3: Gauss-Seidel sweeps, four constraints at a time ([`distance`]): the
    /// edges toward their material rest lengths (membrane), the coarse level where there
    /// is one, the hinges (bending), then body contact; the last sweep first re-limits
    /// strain on the violating triangles and their neighbours.
    pub fn project_constraints(&mut self, s1: f32) {
        let k_bend = self.settings.bending;
        for it in 0..self.settings.iterations {
            // Contact changed w_solve since the last sweep: the contact weights travel
            // with the positions.
            self.padded.load_weighted(&self.x, &self.w_solve);
            distance::project_lane_weights(&mut self.padded, &self.edge_batches, 1.0);
            if let Some(c) = &mut self.coarse {
                self.padded.store(&mut self.x);
                // Its own stage, inside project_constraints' timer: taken off there so
                // that the shares add up.
                let t = Instant::now();
                c.correct(&mut self.x, &self.w);
                self.timers
                    .move_time(Stage::ProjectConstraints, Stage::CoarseLevel, t.elapsed());
                self.padded.load_weighted(&self.x, &self.w_solve);
            }
            if k_bend > 0.0 {
                distance::project_lane_weights(&mut self.padded, &self.hinge_batches, k_bend);
            }
            self.padded.store(&mut self.x);
            // Contact last in each sweep, so the sweep ends collision-free; the last
            // sweep first re-limits strain on the violating triangles and their
            // neighbours until none is left (bounded), so both hold at the end.
            if it + 1 == self.settings.iterations {
                self.limit_strain_active(LIMIT_ROUNDS);
            }
            self.collide_body(s1, false);
        }
    }

    /// The frame-end strain limit: global Newton projections of all violators at once
    /// ([`limit::GlobalLimit`]) alternated with local active-set rounds, until no
    /// triangle is outside the limits or [`FINAL_PASSES`] are spent. Returns those left.
    pub fn limit_strain_final(&mut self) -> usize {
        let lim = self.settings.strain_limit;
        let (lo, hi) = (1.0 + lim[0], 1.0 + lim[1]);
        // Aim 2% of the limit inside it: the local rounds then have room to settle.
        let bounds = limit::Bounds {
            lo,
            hi,
            lo_t: lo + 0.02 * lim[0].abs(),
            hi_t: hi - 0.02 * lim[1],
            tol: 1e-4,
        };
        let budget = limit::Budget {
            newton_steps: FINAL_NEWTON_STEPS,
            cg_iterations: FINAL_CG_ITERATIONS,
            max_move: 0.5 * self.mean_edge,
        };
        let mut left = 0;
        let width = lim[1].min(-lim[0]).clamp(1e-3, 0.1);
        let narrower = 0.1 / width; // exactly 1 at ±10% and wider
        let give_up_at = ((self.tris.len() / FINAL_GIVE_UP_SHARE) as f32 * narrower) as usize;
        // The first pass scans every triangle; later ones only the neighbourhood (two
        // rings) of what is left, which is usually a few dozen triangles.
        let mut cand: Vec<u32> = Vec::new();
        // The true masses here, not the contact-heavier ones of the substeps: with those the
        // projection stalls more often (2K shirt, 90 frames of walking: max stretch 0.16
        // with the contact weights, 0.105 with the masses; long sleeves 0.39 and 0.29).
        self.w_solve.copy_from_slice(&self.w);
        for pass in 0..FINAL_PASSES {
            let scan = (pass > 0).then_some(cand.as_slice());
            self.global.project(
                &mut self.x,
                &self.w,
                &self.tris,
                &self.rest,
                scan,
                bounds,
                budget,
            );
            left = match scan {
                None => self.limit_strain_active(FINAL_LIMIT_ROUNDS),
                Some(_) => self.limit_strain_seeded(&cand, FINAL_LIMIT_ROUNDS),
            };
            // The local scans may miss a triangle pushed over just outside them: converged
            // locally, check everything before stopping.
            if left == 0 && scan.is_some() {
                left = self.limit_strain_active(FINAL_LIMIT_ROUNDS);
            }
            // Done; or too far off to converge here (a blown-up frame: thousands of
            // violators), where more passes cost seconds and the next frame goes on anyway.
            if left == 0 || left > give_up_at {
                break;
            }
            let seed = std::mem::take(&mut self.active);
            cand = self.neighbourhood(&seed, 2);
            self.active = seed;
        }
        left
    }

    /// Triangles within `rings` vertex rings of `seed` (sorted, unique).
    pub(super) fn neighbourhood(&mut self, seed: &[u32], rings: u32) -> Vec<u32> {
        self.stamp_gen = self.stamp_gen.wrapping_add(1);
        let mut out: Vec<u32> = Vec::with_capacity(seed.len() * 16);
        for &t in seed {
            if self.stamp[t as usize] != self.stamp_gen {
                self.stamp[t as usize] = self.stamp_gen;
                out.push(t);
            }
        }
        let mut start = 0;
        for _ in 0..rings {
            let end = out.len();
            for k in start..end {
                let t = out[k] as usize;
                for &v in &self.tris[t] {
                    let v = v as usize;
                    for &u in &self.vert_tris
                        [self.vert_tri_start[v] as usize..self.vert_tri_start[v + 1] as usize]
                    {
                        if self.stamp[u as usize] != self.stamp_gen {
                            self.stamp[u as usize] = self.stamp_gen;
                            out.push(u);
                        }
                    }
                }
            }
            start = end;
        }
        out.sort_unstable();
        out
    }

    /// [`Cloth::limit_strain_active`] checking only the triangles of `seed` at the start.
    pub fn limit_strain_seeded(&mut self, seed: &[u32], rounds: u32) -> usize {
        let lim = self.settings.strain_limit;
        let (lo, hi) = (1.0 + lim[0], 1.0 + lim[1]);
        self.active.clear();
        for &k in seed {
            let k = k as usize;
            if violates(&self.x, &self.tris[k], &self.rest[k], lo, hi, 1e-4) {
                self.active.push(k as u32);
            }
        }
        self.limit_rounds_from_active(rounds)
    }

    /// Strain limiting on the violating triangles only: a check pass over all triangles,
    /// then up to `rounds` Gauss-Seidel rounds over the violators, each round adding the
    /// neighbours that its projections pushed over the limits. Returns those left.
    pub fn limit_strain_active(&mut self, rounds: u32) -> usize {
        let lim = self.settings.strain_limit;
        let (lo, hi) = (1.0 + lim[0], 1.0 + lim[1]);
        self.active.clear();
        strain::scan_violators(
            &self.x,
            &self.tris,
            &self.rest,
            (lo, hi, 1e-4),
            &mut self.active,
        );
        self.limit_rounds_from_active(rounds)
    }

    /// Up to `rounds` Gauss-Seidel rounds over `self.active` (the violators found), each
    /// round adding the neighbours its projections pushed over. Returns those left.
    pub(super) fn limit_rounds_from_active(&mut self, rounds: u32) -> usize {
        let lim = self.settings.strain_limit;
        let (lo, hi) = (1.0 + lim[0], 1.0 + lim[1]);
        let (lo_t, hi_t) = (
            lo + 0.002 * lim[0].abs().min(0.5),
            hi - 0.002 * lim[1].min(0.5),
        );
        let tol = 1e-4;
        for _ in 0..rounds {
            if self.active.is_empty() {
                break;
            }
            self.active.sort_unstable(); // solver order: top to bottom
            for &k in &self.active {
                let k = k as usize;
                project_triangle(
                    &mut self.x,
                    &self.w_solve,
                    &self.tris[k],
                    &self.rest[k],
                    lo_t,
                    hi_t,
                );
            }
            self.stamp_gen = self.stamp_gen.wrapping_add(1);
            self.next_active.clear();
            for &k in &self.active {
                for &v in &self.tris[k as usize] {
                    let v = v as usize;
                    for &u in &self.vert_tris
                        [self.vert_tri_start[v] as usize..self.vert_tri_start[v + 1] as usize]
                    {
                        let uu = u as usize;
                        if self.stamp[uu] == self.stamp_gen {
                            continue;
                        }
                        self.stamp[uu] = self.stamp_gen;
                        if violates(&self.x, &self.tris[uu], &self.rest[uu], lo, hi, tol) {
                            self.next_active.push(u);
                        }
                    }
                }
            }
            std::mem::swap(&mut self.active, &mut self.next_active);
        }
        self.active.len()
    }
}
