//! One frame of the cloth: substeps of predict → collide_body → project_constraints →
//! collide_self → update_velocities, then the frame-end strain limit and measurement.

use super::*;

impl Cloth {
    /// `frames` quasi-static frames on a still `body`, velocities zeroed after each, so
    /// the pushes out of the body (a garment cut for the measurements, not for this exact
    /// mesh) are not kept as speed and do not fling the garment away.
    pub fn settle_on(&mut self, body: &Colliders, frames: usize) {
        for _ in 0..frames {
            self.step(body, body, false);
            self.v.fill(Vec3::ZERO);
            if let Some(d) = self.driver.as_mut() {
                d.cloth.v.fill(Vec3::ZERO);
            }
        }
    }

    /// Advances one frame while the body moves from `prev` to `cur`.
    /// `measure` = run the strain stage (a headless benchmark may skip it).
    pub fn step(&mut self, prev: &Colliders, cur: &Colliders, measure: bool) -> FrameReport {
        if self.driver.is_some() {
            return self.step_embedded(prev, cur, measure);
        }
        let s = self.settings;
        self.counts = CollisionCounts::default();
        let (prev, cur, bad) = usable_colliders(prev, cur);
        self.bad_collider_frames += bad as u64;
        // Tracking lost and regained, or a body teleported: the garment follows the body's
        // rigid motion at once; the substeps then only see what is left of the motion.
        let moved = self.follow_rigid_jump(prev, cur);
        let prev = moved.as_ref().unwrap_or(prev);
        let ncap = cur.capsules.len().min(32);
        self.prepare_mesh(prev, cur);
        self.mesh_only = cur.mesh.is_some();
        // Capsules that can touch the cloth this frame (all of them with a mesh, which they
        // stand in for in the substep count).
        let reach = if self.mesh_only {
            self.near.fill(0);
            u32::MAX
        } else {
            self.broad_phase(prev, cur, ncap, s.dt);
            self.near.iter().fold(0, |a, &b| a | b)
        };
        // Adaptive substeps: the body surface the cloth can touch moves < half its thinnest
        // radius per substep (a swinging leg that never reaches a shirt sets nothing).
        let mut max_move = 0.0f32;
        let mut min_r = f32::MAX;
        let pairs = prev.capsules.iter().zip(&cur.capsules).take(ncap);
        for (k, (p, c)) in pairs.enumerate() {
            if reach & (1 << k) == 0 {
                continue;
            }
            max_move = max_move.max(p.a.distance(c.a)).max(p.b.distance(c.b));
            min_r = min_r.min(c.ra.min(c.rb).max(0.01));
        }
        let need = if min_r < f32::MAX {
            (max_move / (0.5 * min_r)).ceil() as u32
        } else {
            0
        };
        let nsub = s.substeps.max(need).min(s.max_substeps.max(s.substeps));
        let h = s.dt / nsub as f32;
        self.nsub = nsub;
        let mut rollbacks = 0;
        for k in 0..nsub {
            let s0 = k as f32 / nsub as f32;
            let s1 = (k + 1) as f32 / nsub as f32;
            self.caps0.clear();
            self.caps1.clear();
            for (p, c) in prev.capsules.iter().zip(&cur.capsules).take(ncap) {
                self.caps0.push(CapsuleQ::new(
                    &collision::lerp_capsule(p, c, s0),
                    s.thickness,
                ));
                self.caps1.push(CapsuleQ::new(
                    &collision::lerp_capsule(p, c, s1),
                    s.thickness,
                ));
            }
            self.last_substep = k + 1 == nsub;
            self.grid_search = k == 0;
            self.time(0, |c| c.predict(h));
            self.time(1, |c| c.collide_body(s1, true));
            self.time(2, |c| c.project_constraints(s1));
            if self.self_col.is_some() {
                self.time(3, |c| c.collide_self());
            }
            if s.substep_friction && s.friction > 0.0 {
                self.time(1, |c| c.substep_friction());
            }
            if !self.time(4, |c| c.update_velocities(h)) {
                rollbacks += 1;
            }
        }
        // Edges piercing a thin capsule: pushed out after the frame-end limit when contact
        // has the last word, before it when strain has (their push moves whole edges and
        // after the limit undid it: capsule body, 2K shirt standing still, max stretch
        // 0.75 and 3% of the area over the limit every frame).
        if !self.mesh_only && s.last_word == LastWord::Strain {
            self.time(1, |c| c.collide_edges());
        }
        // The frame's last word. Its correction is not turned into velocity (a large one
        // would launch the cloth next frame), but the velocity it opposes is removed:
        // where the limit alone carries the cloth (few sweeps per frame), that velocity
        // would otherwise grow by g·dt every frame until the garment falls off the body.
        // Where contact has the last word, only a velocity along gravity (a fall) is
        // removed: a sheet lifted by a fast sphere lost its push and the sphere went
        // through. Where strain has (the avatar scenes), all of it: measured on the quick
        // stability cases, 9 of 13 pass so and 8 with falls only.
        self.pre_final.copy_from_slice(&self.x);
        self.limit_left = self.time(2, |c| c.limit_strain_final());
        let before = std::mem::take(&mut self.pre_final);
        let only_falls = s.last_word == LastWord::Contact;
        self.time(4, |c| c.filter_velocities(&before, only_falls));
        self.pre_final = before;
        if s.last_word == LastWord::Contact {
            self.time(1, |c| c.collide_body(1.0, false));
            if !self.mesh_only {
                self.time(1, |c| c.collide_edges());
            }
        }
        let fit = if measure {
            self.time(5, |c| c.measure_strain())
        } else {
            FitStats::default()
        };
        FrameReport {
            substeps: nsub,
            fit,
            collisions: self.counts,
            nan_rollbacks: rollbacks,
        }
    }

    /// When the body's rigid motion over one frame exceeds [`RIGID_JUMP`] (no body moves
    /// that fast: the tracker lost and found it, or it teleported), moves the cloth by the
    /// same rigid motion (positions, start positions, velocities rotated) and returns the
    /// previous body moved with it. Counted in `rigid_jumps`.
    pub(super) fn follow_rigid_jump(
        &mut self,
        prev: &Colliders,
        cur: &Colliders,
    ) -> Option<Colliders> {
        let pts = |c: &Colliders| -> Vec<Vec3> {
            match &c.mesh {
                Some((m, _)) => m.positions.clone(),
                None => c.capsules.iter().flat_map(|k| [k.a, k.b]).collect(),
            }
        };
        // Cheap test first, without copying (it runs every frame): nothing moved far,
        // nothing to do.
        let far = |a: &Vec3, b: &Vec3| a.distance_squared(*b) > RIGID_JUMP * RIGID_JUMP;
        let any_far = match (&prev.mesh, &cur.mesh) {
            (Some((a, _)), Some((b, _))) => {
                a.positions.iter().zip(&b.positions).any(|(p, q)| far(p, q))
            }
            (None, None) => prev
                .capsules
                .iter()
                .zip(&cur.capsules)
                .any(|(p, q)| far(&p.a, &q.a) || far(&p.b, &q.b)),
            _ => false,
        };
        if !any_far {
            return None;
        }
        let (p, q) = (pts(prev), pts(cur));
        if p.len() != q.len() || p.is_empty() {
            return None;
        }
        let (r, cp, cq) = collision::rigid_fit(&p, &q)?;
        let rigid_move = p
            .iter()
            .map(|&x| (r * (x - cp) + cq).distance(x))
            .fold(0.0f32, f32::max);
        if rigid_move <= RIGID_JUMP {
            return None;
        }
        let tf = |x: Vec3| r * (x - cp) + cq;
        // Only a motion the rigid fit explains (mean residual under 5 cm): a body that
        // changed shape (arms snapping to a new pose) is left to the substeps.
        let resid = p
            .iter()
            .zip(&q)
            .map(|(a, b)| tf(*a).distance(*b))
            .sum::<f32>()
            / p.len() as f32;
        if resid > 0.05 {
            return None;
        }
        for i in 0..self.x.len() {
            self.x[i] = tf(self.x[i]);
            self.x0[i] = tf(self.x0[i]);
            self.last_good_x[i] = tf(self.last_good_x[i]);
            self.v[i] = r * self.v[i];
        }
        self.rigid_jumps += 1;
        let mut out = prev.clone();
        for c in &mut out.capsules {
            c.a = tf(c.a);
            c.b = tf(c.b);
        }
        if let Some((m, n)) = &mut out.mesh {
            m.positions.iter_mut().for_each(|x| *x = tf(*x));
            n.iter_mut().for_each(|x| *x = r * *x);
        }
        Some(out)
    }

    pub(super) fn prepare_mesh(&mut self, prev: &Colliders, cur: &Colliders) {
        self.mesh_p0.clear();
        self.mesh_p1.clear();
        self.mesh_n.clear();
        if let Some((m, n)) = &cur.mesh {
            self.mesh_p1.extend_from_slice(&m.positions);
            self.mesh_n.extend_from_slice(n);
            match &prev.mesh {
                Some((pm, _)) if pm.positions.len() == m.positions.len() => {
                    self.mesh_p0.extend_from_slice(&pm.positions)
                }
                _ => self.mesh_p0.extend_from_slice(&m.positions),
            }
            // Search radius: a few body edges, plus the cloth edge, plus the thickness.
            let mut e = 0.0;
            let mut cnt = 0;
            for t in m.triangles.iter().take(2000) {
                e += m.positions[t[0] as usize].distance(m.positions[t[1] as usize]);
                cnt += 1;
            }
            let body_edge = if cnt > 0 { e / cnt as f32 } else { 0.02 };
            self.mesh_cell = (2.0 * body_edge)
                .max(self.settings.thickness * 4.0)
                .max(0.01);
            self.grid.rebuild(&self.mesh_p1, self.mesh_cell);
            if self.mesh_tri_count != m.triangles.len() {
                self.mesh_tri_count = m.triangles.len();
                collision::vertex_adjacency(
                    m.positions.len(),
                    &m.triangles,
                    &mut self.mesh_adj_start,
                    &mut self.mesh_adj,
                );
                self.mesh_near.fill(u32::MAX);
            }
        }
    }

    /// Marks, per vertex, the capsules within reach this frame (bitmask).
    pub(super) fn broad_phase(&mut self, prev: &Colliders, cur: &Colliders, ncap: usize, dt: f32) {
        let margin = 0.03 + self.settings.thickness;
        let qs: Vec<(CapsuleQ, CapsuleQ)> = prev
            .capsules
            .iter()
            .zip(&cur.capsules)
            .take(ncap)
            .map(|(p, c)| (CapsuleQ::new(p, margin), CapsuleQ::new(c, margin)))
            .collect();
        for i in 0..self.x.len() {
            let x = self.x[i];
            let reach = margin + self.v[i].length() * dt * 1.5;
            let mut bits = 0u32;
            for (k, (p, c)) in qs.iter().enumerate() {
                for q in [p, c] {
                    let (_, pt, r) = q.closest(x);
                    let rr = r + reach;
                    if (x - pt).length_squared() < rr * rr {
                        bits |= 1 << k;
                    }
                }
            }
            self.near[i] = bits;
        }
    }

    /// Stage 1: gravity, damping, prediction.
    pub fn predict(&mut self, h: f32) {
        self.w_solve.copy_from_slice(&self.w);

        let g = Vec3::from(self.settings.gravity) * h;
        let damp = (-self.settings.damping * h).exp();
        self.x0.copy_from_slice(&self.x);
        if self.settings.substep_friction {
            self.contact.fill((0.0, Vec3::ZERO, Vec3::ZERO));
        }
        for i in 0..self.x.len() {
            if self.w[i] == 0.0 {
                continue;
            }
            let v = (self.v[i] + g) * damp;
            self.v[i] = v;
            self.x[i] += v * h;
        }
    }

    /// Stage 5: velocities from positions; rolls back a non-finite substep.
    pub fn update_velocities(&mut self, h: f32) -> bool {
        let inv = 1.0 / h;
        let vmax = self.settings.max_speed;
        let mut ok = true;
        let mut clamped = 0u64;
        for i in 0..self.x.len() {
            let mut v = (self.x[i] - self.x0[i]) * inv;
            if !v.is_finite() {
                ok = false;
                break;
            }

            let s2 = v.length_squared();
            if s2 > vmax * vmax {
                v *= vmax / s2.sqrt();
                self.x[i] = self.x0[i] + v * h;
                clamped += 1;
            }
            self.v[i] = v;
        }
        self.speed_clamps += clamped;
        if ok {
            self.last_good_x.copy_from_slice(&self.x);
            self.last_good_v.copy_from_slice(&self.v);
        } else {
            self.x.copy_from_slice(&self.last_good_x);
            self.v.fill(Vec3::ZERO);
            self.nan_rollbacks += 1;
        }
        ok
    }

    /// Removes from each velocity the component against the position correction made
    /// since `before` (inelastic: the correction adds no velocity of its own); with
    /// `only_falls`, only where the vertex moves along gravity.
    pub fn filter_velocities(&mut self, before: &[Vec3], only_falls: bool) {
        let g = Vec3::from(self.settings.gravity);
        for ((v, x), b) in self.v.iter_mut().zip(&self.x).zip(before) {
            if only_falls && v.dot(g) <= 0.0 {
                continue;
            }
            let d = *x - *b;
            let l2 = d.length_squared();
            if l2 > 1e-16 {
                let vn = v.dot(d);
                if vn < 0.0 {
                    *v -= d * (vn / l2);
                }
            }
        }
    }
}
