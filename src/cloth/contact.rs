//! Body contact: the nearest body surface (mesh or capsules), untangling and preventing
//! penetrations, friction, and edges that pierce thin capsules.

use super::*;

impl Cloth {
    /// Stage 2: body collision (capsules + mesh) at substep fraction `s1`, with friction.
    pub fn collide_body(&mut self, s1: f32, friction: bool) {
        let th = self.settings.thickness;
        let mu = if friction {
            self.settings.friction
        } else {
            0.0
        };
        let mut contacts = 0u64;
        let mut saves = 0u64;
        // Only `substep_friction` reads the contacts' record.
        let record = self.settings.substep_friction;
        for i in 0..self.x.len() {
            let mut bits = self.near[i];
            if bits == 0 || self.w[i] == 0.0 {
                continue;
            }
            let mut x = self.x[i];
            let x0 = self.x0[i];
            let mut touched = false;
            while bits != 0 {
                let k = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if let Some((depth, n, disp)) = collision::push_out_capsule(
                    &mut x,
                    x0,
                    &self.caps1[k],
                    &self.caps0[k],
                    th,
                    &mut saves,
                ) {
                    contacts += 1;
                    touched = true;
                    if mu > 0.0 {
                        collision::apply_friction(&mut x, x0, n, disp, depth, mu);
                    }
                    if record {
                        let c = &mut self.contact[i];
                        *c = (c.0 + depth, n, disp);
                    }
                }
            }
            self.x[i] = x;
            if touched {
                self.w_solve[i] = self.w[i] * self.settings.contact_weight;
            }
        }
        // The nearest body vertex is searched once per substep (the first call, with
        // friction); the sweeps' passes reuse its plane.
        if !friction && !self.mesh_p1.is_empty() {
            contacts += self.push_out_planes();
        } else if !self.mesh_p1.is_empty() {
            for i in 0..self.x.len() {
                if self.w[i] == 0.0 {
                    continue;
                }
                let x = self.x[i];
                if let Some(j) = self.nearest_body_vertex(i, x) {
                    let j = j as usize;
                    let (p, n) = (self.mesh_p0[j].lerp(self.mesh_p1[j], s1), self.mesh_n[j]);
                    self.mesh_plane[i] = (p, n);
                    let sd = (x - p).dot(n);
                    if sd < th {
                        let depth = th - sd;
                        // Pre-stabilisation: the part of the push that was already
                        // penetration at the substep's start (by this surface) moves the
                        // start too, so it does not turn into velocity (a 4 cm untangling
                        // push in a 2 ms substep would fling the vertex at 20 m/s).
                        let s0 = s1 - 1.0 / self.nsub.max(1) as f32;
                        let p0 = self.mesh_p0[j].lerp(self.mesh_p1[j], s0);
                        let pre = (th - (self.x0[i] - p0).dot(n)).clamp(0.0, depth);
                        self.x0[i] += n * pre;
                        let mut nx = x + n * depth;
                        if mu > 0.0 || record {
                            let disp = self.mesh_p1[j] - self.mesh_p0[j];
                            let disp = disp / self.nsub.max(1) as f32;
                            if mu > 0.0 {
                                collision::apply_friction(&mut nx, self.x0[i], n, disp, depth, mu);
                            }
                            if record {
                                let c = &mut self.contact[i];
                                *c = (c.0 + depth, n, disp);
                            }
                        }
                        self.x[i] = nx;
                        self.w_solve[i] = self.w[i] * self.settings.contact_weight;
                        contacts += 1;
                    }
                }
            }
        }
        self.counts.vertex_contacts += contacts;
        self.counts.history_saves += saves;
    }

    /// The body-mesh vertex nearest cloth vertex `i` at `q`, for the substep's first
    /// contact pass: on the grid at a frame's first substep (or without a previous one),
    /// else by a walk from the previous one; within [`DEEP_REACH`]; the previous one kept
    /// where [`SolverSettings::keep_contact_side`] says so. Records it, and clears the
    /// vertex's plane when there is none.
    pub(super) fn nearest_body_vertex(&mut self, i: usize, q: Vec3) -> Option<u32> {
        let th = self.settings.thickness;
        let old = self.mesh_near[i];
        // The grid only looks one cell around: a vertex pushed deeper than that (by the
        // frame-end strain limit, or a fast body part) keeps the surface it had by walking
        // from it, instead of losing contact and falling through the body.
        let found = if self.grid_search || old == u32::MAX {
            self.grid.nearest(&self.mesh_p1, q)
        } else {
            None
        };
        // Within a frame (same body positions) a walk from `old` that won by a margin
        // returns `old` again while the query has moved less than half of it: skipped,
        // with the same result.
        let (from, margin) = (self.walk_from[i], self.walk_margin[i]);
        let mut walked = None;
        let j = match found {
            Some(j) => Some(j),
            None if old == u32::MAX => None,
            None if !self.grid_search
                && (q - from).length_squared() < (WALK_SKIP * margin).powi(2) =>
            {
                walked = Some((old, margin));
                Some(old)
            }
            None => {
                let (j, m) = collision::walk_nearest_margin(
                    &self.mesh_p1,
                    &self.mesh_adj_start,
                    &self.mesh_adj,
                    old,
                    q,
                );
                self.walk_from[i] = q;
                walked = Some((j, m));
                Some(j)
            }
        }
        .filter(|&j| self.mesh_p1[j as usize].distance_squared(q) < DEEP_REACH * DEEP_REACH);
        let j = match j {
            Some(jn) if self.settings.keep_contact_side && old != u32::MAX => {
                let (pn, nn) = (self.mesh_p1[jn as usize], self.mesh_n[jn as usize]);
                let turned = nn.dot(self.mesh_n[old as usize]) < 0.0;
                (turned && (q - pn).dot(nn) < th).then_some(old).or(j)
            }
            _ => j,
        };
        self.mesh_near[i] = j.unwrap_or(u32::MAX);
        self.walk_margin[i] = match walked {
            Some((w, m)) if j == Some(w) => m,
            _ => 0.0,
        };
        if j.is_none() {
            self.mesh_plane[i] = NO_PLANE;
        }
        j
    }

    /// The sweeps' contact pass against the mesh body: every vertex pushed out to the
    /// cloth thickness off the plane its substep's first pass found, without friction.
    /// Branch-free (most vertices are off the body, and which ones is unpredictable).
    /// Returns the contacts.
    pub(super) fn push_out_planes(&mut self) -> u64 {
        let th = self.settings.thickness;
        // `substep_friction` reads every push of the substep, these included.
        let record = self.settings.substep_friction;
        let nsub = self.nsub.max(1) as f32;
        let mut contacts = 0u64;
        for i in 0..self.x.len() {
            let (p, n) = self.mesh_plane[i];
            // NaN off a NO_PLANE, and f32::max drops a NaN: no push.
            let depth = (th - (self.x[i] - p).dot(n)).max(0.0);
            self.x[i] += n * depth;
            let touched = depth > 0.0;
            contacts += touched as u64;
            if touched {
                self.w_solve[i] = self.w[i] * self.settings.contact_weight;
                if record {
                    // A plane was set from this nearest vertex in the substep's first pass.
                    let j = self.mesh_near[i] as usize;
                    let disp = (self.mesh_p1[j] - self.mesh_p0[j]) / nsub;
                    let c = &mut self.contact[i];
                    *c = (c.0 + depth, n, disp);
                }
            }
        }
        contacts
    }

    /// Friction against the substep's whole contact push (see
    /// [`SolverSettings::substep_friction`]), on resting contacts only: a vertex pushed
    /// a cloth thickness or more in one substep is being untangled or pinched, and held
    /// there it was dragged along by the pinching limb (MakeHuman gym pose: max stretch
    /// 2.0 so, 0.16 without those vertices).
    pub(super) fn substep_friction(&mut self) {
        let mu = self.settings.friction;
        let resting = self.settings.thickness;
        for ((x, x0), &(depth, n, disp)) in self.x.iter_mut().zip(&self.x0).zip(&self.contact) {
            if depth > 0.0 && depth < resting {
                collision::apply_friction(x, *x0, n, disp, depth, mu);
            }
        }
    }

    /// Long edges over thin capsules: push both ends out where the edge's midsection pierces.
    pub(super) fn collide_edges(&mut self) {
        let th = self.settings.thickness;
        let _ = th;
        let mut pierced = 0;
        for e in &self.long_edges {
            let (i, j) = (e[0] as usize, e[1] as usize);
            let bits = self.near[i] | self.near[j];
            if bits == 0 {
                continue;
            }
            let mut b = bits;
            while b != 0 {
                let k = b.trailing_zeros() as usize;
                b &= b - 1;
                let c = &self.caps1[k];
                let (s, t) = collision::segment_segment(self.x[i], self.x[j], c.a, c.a + c.ab);
                let q = self.x[i].lerp(self.x[j], s);
                let (p, r) = c.at(t);
                let off = q - p;
                let d = off.length();
                // Pierced means the edge's inside passes through the capsule itself (not
                // only its thickness shell), which vertex tests cannot see.
                if d < r && d > 1e-7 && s > 0.0 && s < 1.0 {
                    let push = off / d * (r + 0.5 * th - d);
                    if self.w[i] > 0.0 {
                        self.x[i] += push;
                    }
                    if self.w[j] > 0.0 {
                        self.x[j] += push;
                    }
                    pierced += 1;
                }
            }
        }
        self.counts.pierced_edges += pierced;
    }

    /// Stage 4: self-collision.
    pub fn collide_self(&mut self) {
        if let Some(sc) = &mut self.self_col {
            self.counts.self_contacts += sc.solve(&mut self.x, &self.x0, &self.w);
        }
    }

    /// Vertices deeper than `tol` inside the body ([`Colliders::depth_inside`]).
    pub fn penetrating_vertices(&self, c: &Colliders, tol: f32) -> usize {
        self.x.iter().filter(|&&x| c.depth_inside(x) > tol).count()
    }
}
