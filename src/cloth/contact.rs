//! Body contact: the nearest body surface (mesh or capsules), untangling and preventing
//! penetrations, friction, and edges that pierce thin capsules.

use super::*;
use body::{BodySurface, Closest};

/// A vertex farther than the cloth thickness plus this from the body surface, by a
/// bound on how far both moved since it was measured, is not searched for its nearest
/// triangle (m): the sweeps of one substep move a vertex less than this.
const CLEAR_MARGIN: f32 = 0.002;

/// One cloth vertex's contact with the body mesh, kept across substeps.
#[derive(Clone, Copy, Debug)]
pub(super) struct MeshContact {
    /// Its nearest body triangle ([`body::NONE`]: none), found at a frame's first
    /// substep and followed by walking across edges after that.
    pub tri: u32,
    /// +1 where it belongs on the outside of its triangle (the normal's side), −1 where
    /// it is outside the body behind a triangle that faces away (a crease between body
    /// parts), as the winding number said when the contact began.
    pub side: f32,
    /// Its distance from the surface when last searched (0: in contact or unknown),
    /// where it was then and how far the body had travelled then: while it has moved
    /// less than `clear` minus the thickness since, relative to the surface, it cannot
    /// have reached the surface, and the search is skipped.
    clear: f32,
    at: Vec3,
    travel: f64,
}

impl MeshContact {
    pub const NEW: MeshContact = MeshContact {
        tri: body::NONE,
        side: 1.0,
        clear: 0.0,
        at: Vec3::ZERO,
        travel: 0.0,
    };
}

/// One vertex's state that a mesh contact pass changes.
struct VertexState<'a> {
    x: &'a mut Vec3,
    x0: &'a mut Vec3,
    mesh: &'a mut MeshContact,
    plane: &'a mut (Vec3, Vec3),
    disp: &'a mut Vec3,
    contact: &'a mut (f32, Vec3, Vec3),
    w_solve: &'a mut f32,
}

/// What a substep's first contact pass against the body mesh reads, the same for
/// every vertex.
pub(super) struct MeshPass<'a> {
    pub body: &'a BodySurface,
    pub thickness: f32,
    pub mu: f32,
    /// The substep's start and end as fractions of the body's path.
    pub s0: f32,
    pub s1: f32,
    /// Search every vertex's nearest triangle afresh (a frame's first substep).
    pub search: bool,
    /// The body's travel so far ([`BodySurface::travel`]).
    pub travel: f64,
}

impl MeshPass<'_> {
    /// One vertex: its nearest triangle (unless it is clear of the body), the plane
    /// there for the sweeps, and a push out to the thickness with pre-stabilisation and
    /// friction where it is nearer. Returns (pushed, skipped as clear).
    fn vertex(&self, v: VertexState, w: f32, windings: &mut u32) -> (bool, bool) {
        let th = self.thickness;
        let x = *v.x;
        let mc = *v.mesh;
        let moved = x.distance(mc.at) + (self.travel - mc.travel) as f32;
        if !self.search && mc.clear - moved > th + CLEAR_MARGIN {
            *v.plane = NO_PLANE;
            return (false, true);
        }
        let Some((t, c)) = self.nearest(v.mesh, x, windings) else {
            *v.plane = NO_PLANE;
            v.mesh.clear = 0.0;
            return (false, false);
        };
        let n = c.normal * v.mesh.side;
        let p0 = self.body.point(t, c.bary, self.s0);
        let disp = c.point - p0;
        *v.plane = (c.point, n);
        *v.disp = disp;
        let sd = (x - c.point).dot(n);
        // Clear of the body (on its side, beyond the thickness): by how much, off the
        // plane the contact uses (nearer than the closest point where the smooth normal
        // leans off the offset).
        v.mesh.clear = if sd > th { sd } else { 0.0 };
        v.mesh.at = x;
        v.mesh.travel = self.travel;
        if sd >= th {
            return (false, false);
        }
        let depth = th - sd;
        // Pre-stabilisation: the part of the push that was already penetration at the
        // substep's start (by this surface) moves the start too, so it does not turn into
        // velocity (a 4 cm untangling push in a 2 ms substep would fling the vertex at
        // 20 m/s).
        let pre = (th - (*v.x0 - p0).dot(n)).clamp(0.0, depth);
        *v.x0 += n * pre;
        let mut nx = x + n * depth;
        if self.mu > 0.0 {
            collision::apply_friction(&mut nx, *v.x0, n, disp, depth, self.mu);
        }
        let ct = &mut *v.contact;
        *ct = (ct.0 + depth, n, disp);
        *v.x = nx;
        *v.w_solve = w * CONTACT_WEIGHT;
        (true, false)
    }

    /// The body triangle nearest a cloth vertex at `q`, with its closest point:
    /// searched afresh at a frame's first substep (or where it had none), walked to from
    /// the last one after that; `None` farther than [`DEEP_REACH`].
    ///
    /// Which side of it the vertex belongs on is decided when the search finds it: the
    /// outside of the triangle, unless the vertex is behind the triangle by more than the
    /// cloth's thickness. Then the body's winding number decides (orientation-based
    /// untangling, paper §5): inside the body, it is pushed out through that triangle;
    /// outside (a crease where the nearest surface faces away), it is kept on the side it
    /// is on. A vertex that stays near the triangle it had keeps its side without asking.
    pub(super) fn nearest(
        &self,
        mc: &mut MeshContact,
        q: Vec3,
        windings: &mut u32,
    ) -> Option<(u32, Closest)> {
        let (body, s) = (self.body, self.s1);
        let old = mc.tri;
        let found = if self.search || old == body::NONE {
            let t = body.nearest(q);
            (t != body::NONE).then(|| body.walk(t, q, s))
        } else {
            Some(body.walk(old, q, s))
        };
        let found = found.filter(|(_, c)| c.d2 < DEEP_REACH * DEEP_REACH);
        let Some((t, c)) = found else {
            mc.tri = body::NONE;
            return None;
        };
        if t != old && !body.are_neighbours(t, old) {
            // A new contact (or a jump to another part of the body): which side?
            let behind = (q - c.point).dot(c.normal) < -self.thickness;
            mc.side = if !behind {
                1.0
            } else if *windings < WINDING_BUDGET {
                *windings += 1;
                if body.winding_number(q, s) > 0.5 {
                    1.0
                } else {
                    -1.0
                }
            } else {
                1.0
            };
        }
        mc.tri = t;
        Some((t, c))
    }
}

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
            let pass = MeshPass {
                body: &self.body,
                thickness: th,
                mu,
                s0: s1 - 1.0 / self.nsub.max(1) as f32,
                s1,
                search: self.grid_search,
                travel: self.body.travel(),
            };
            let mut windings = 0u32;
            let mut skipped = 0u64;
            for i in 0..self.x.len() {
                if self.w[i] == 0.0 {
                    continue;
                }
                let (c, sk) = pass.vertex(
                    VertexState {
                        x: &mut self.x[i],
                        x0: &mut self.x0[i],
                        mesh: &mut self.mesh_contact[i],
                        plane: &mut self.mesh_plane[i],
                        disp: &mut self.plane_disp[i],
                        contact: &mut self.contact[i],
                        w_solve: &mut self.w_solve[i],
                    },
                    self.w[i],
                    &mut windings,
                );
                contacts += c as u64;
                skipped += sk as u64;
            }
            self.counts.winding_queries += windings as u64;
            self.counts.clear_skips += skipped;
        }
        self.counts.vertex_contacts += contacts;
        self.counts.history_saves += saves;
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
