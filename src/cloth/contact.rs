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
        let record = true;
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
                self.w_solve[i] = self.w[i] * CONTACT_WEIGHT;
            }
        }
        // The nearest body triangle is found once per substep (the first call, with
        // friction); the sweeps' passes reuse its plane.
        if !friction && !self.body.is_empty() {
            contacts += self.push_out_planes();
        } else if !self.body.is_empty() {
            let s0 = s1 - 1.0 / self.nsub.max(1) as f32;
            let mut windings = 0u32;
            for i in 0..self.x.len() {
                if self.w[i] == 0.0 {
                    continue;
                }
                let x = self.x[i];
                let Some((t, c)) = self.nearest_body_triangle(i, x, s1, &mut windings) else {
                    continue;
                };
                let n = c.normal * self.contact_side[i];
                let p0 = self.body.point(t, c.bary, s0);
                let disp = c.point - p0;
                self.mesh_plane[i] = (c.point, n);
                self.plane_disp[i] = disp;
                let sd = (x - c.point).dot(n);
                if sd < th {
                    let depth = th - sd;
                    // Pre-stabilisation: the part of the push that was already
                    // penetration at the substep's start (by this surface) moves the
                    // start too, so it does not turn into velocity (a 4 cm untangling
                    // push in a 2 ms substep would fling the vertex at 20 m/s).
                    let pre = (th - (self.x0[i] - p0).dot(n)).clamp(0.0, depth);
                    self.x0[i] += n * pre;
                    let mut nx = x + n * depth;
                    if mu > 0.0 {
                        collision::apply_friction(&mut nx, self.x0[i], n, disp, depth, mu);
                    }
                    if record {
                        let c = &mut self.contact[i];
                        *c = (c.0 + depth, n, disp);
                    }
                    self.x[i] = nx;
                    self.w_solve[i] = self.w[i] * CONTACT_WEIGHT;
                    contacts += 1;
                }
            }
            self.counts.winding_queries += windings as u64;
        }
        self.counts.vertex_contacts += contacts;
        self.counts.history_saves += saves;
    }

    /// The body triangle nearest cloth vertex `i` at `q` and substep fraction `s`, with
    /// its closest point: searched afresh at a frame's first substep, walked to from the
    /// last one after that; `None` (and no plane) farther than [`DEEP_REACH`].
    ///
    /// Which side of it the vertex belongs on is decided when the search finds it: the
    /// outside of the triangle, unless the vertex is behind the triangle by more than the
    /// cloth's thickness. Then the body's winding number decides (orientation-based
    /// untangling, paper §5): inside the body, it is pushed out through that triangle;
    /// outside (a crease where the nearest surface faces away), it is kept on the side it
    /// is on. A vertex that stays near the triangle it had keeps its side without asking.
    pub(super) fn nearest_body_triangle(
        &mut self,
        i: usize,
        q: Vec3,
        s: f32,
        windings: &mut u32,
    ) -> Option<(u32, body::Closest)> {
        let old = self.contact_tri[i];
        let found = if self.grid_search || old == body::NONE {
            let t = self.body.nearest(q);
            (t != body::NONE).then(|| self.body.walk(t, q, s))
        } else {
            Some(self.body.walk(old, q, s))
        };
        let found = found.filter(|(_, c)| c.d2 < DEEP_REACH * DEEP_REACH);
        let Some((t, c)) = found else {
            self.contact_tri[i] = body::NONE;
            self.mesh_plane[i] = NO_PLANE;
            return None;
        };
        if t != old && !self.body.are_neighbours(t, old) {
            // A new contact (or a jump to another part of the body): which side?
            let behind = (q - c.point).dot(c.normal) < -self.settings.thickness;
            self.contact_side[i] = if !behind {
                1.0
            } else if *windings < WINDING_BUDGET {
                *windings += 1;
                if self.body.winding_number(q, s) > 0.5 {
                    1.0
                } else {
                    -1.0
                }
            } else {
                1.0
            };
        }
        self.contact_tri[i] = t;
        Some((t, c))
    }

    /// The sweeps' contact pass against the mesh body: every vertex pushed out to the
    /// cloth thickness off the plane its substep's first pass found, without friction.
    /// Branch-free (most vertices are off the body, and which ones is unpredictable).
    /// Returns the contacts.
    pub(super) fn push_out_planes(&mut self) -> u64 {
        let th = self.settings.thickness;
        let mut contacts = 0u64;
        for i in 0..self.x.len() {
            let (p, n) = self.mesh_plane[i];
            // NaN off a NO_PLANE, and f32::max drops a NaN: no push.
            let depth = (th - (self.x[i] - p).dot(n)).max(0.0);
            self.x[i] += n * depth;
            let touched = depth > 0.0;
            contacts += touched as u64;
            if touched {
                self.w_solve[i] = self.w[i] * CONTACT_WEIGHT;
                let c = &mut self.contact[i];
                *c = (c.0 + depth, n, self.plane_disp[i]);
            }
        }
        contacts
    }

    /// Friction against the substep's whole contact push (all sweeps), on resting
    /// contacts only. Without it, the sweeps' contact passes (no friction of their own)
    /// undo what the membrane pulls a stretched band into the body, and the band creeps
    /// along the skin: pants and skirts slid off the walking avatar (60 frames: waist
    /// from 1.03 m to 0.6 m), and held with it (1.02 to 1.03). On resting contacts only: a vertex pushed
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
