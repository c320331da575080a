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

    /// Advances one frame (`settings.dt`) while the body moves from `prev` to `cur`.
    /// `measure` = run the strain stage (a headless benchmark may skip it).
    pub fn step(&mut self, prev: &Colliders, cur: &Colliders, measure: bool) -> FrameReport {
        self.advance(&[prev, cur], self.settings.dt, measure)
    }

    /// Advances `dt` seconds while the body moves along `path`: its poses at equal
    /// intervals over the step (`path[0]` where it was, the last where it is now; a sim
    /// that skipped poses passes the skipped ones between). The substeps keep their
    /// length (`settings.dt / settings.substeps`), so a longer step takes more of them,
    /// and each sees the body where it was at that instant: the result does not depend on
    /// how many poses one step covers.
    pub fn advance(&mut self, path: &[&Colliders], dt: f32, measure: bool) -> FrameReport {
        let (Some(&first), Some(&last)) = (path.first(), path.last()) else {
            return FrameReport::default();
        };
        if self.driver.is_some() {
            return self.step_embedded(first, last, measure);
        }
        let s = self.settings;
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { s.dt };
        self.counts = CollisionCounts::default();
        // A pose of the path that is not usable (non-finite, another capsule count) is
        // replaced by the last good one before it.
        let mut good: Vec<&Colliders> = Vec::with_capacity(path.len());
        let mut bad = false;
        for (k, &c) in path.iter().enumerate() {
            let ok = c.is_valid()
                && good
                    .last()
                    .is_none_or(|p: &&Colliders| p.capsules.len() == c.capsules.len());
            match (ok, good.last().copied()) {
                (true, _) => good.push(c),
                (false, Some(p)) => {
                    good.push(p);
                    bad = true;
                }
                (false, None) => {
                    // The first pose is bad: start from the first good one after it.
                    let next = path[k..].iter().copied().find(|c| c.is_valid());
                    good.push(next.unwrap_or(c));
                    bad = true;
                }
            }
        }
        self.bad_collider_frames += bad as u64;
        // Tracking lost and regained, or a body teleported: the garment follows the body's
        // rigid motion at once; the substeps then only see what is left of the motion.
        let moved = self.follow_rigid_jump(good[0], good[good.len() - 1]);
        if let Some(m) = &moved {
            good[0] = m;
        }
        let (prev, cur) = (good[0], good[good.len() - 1]);
        let ncap = cur.capsules.len().min(32);
        let frames = ((dt / s.dt).round() as u32).max(1);
        // With a pose for every frame, each frame moves the body over its own leg of the
        // path, found from its own surface: exactly a step per pose. Without (fewer poses
        // than frames), the frames share the whole path.
        let aligned = frames > 1 && good.len() == frames as usize + 1;
        if !aligned {
            self.prepare_path(&good);
        }
        self.mesh_only = cur.mesh.is_some();
        // Capsules that can touch the cloth this frame (all of them with a mesh, which they
        // stand in for in the substep count).
        let reach = if self.mesh_only {
            self.near.fill(0);
            u32::MAX
        } else {
            self.broad_phase(prev, cur, ncap, dt);
            self.near.iter().fold(0, |a, &b| a | b)
        };
        // A step of several frames' time runs as that many frames, each ending on the strain
        // limit, with its own substeps: the settings' count, more where the body surface the
        // cloth can touch moves more than half its thinnest radius per substep (a swinging
        // leg that never reaches a shirt sets nothing). With the poses in between on the
        // path, that is stepping pose by pose. (A step a rounding error longer than a frame
        // takes no extra substep.)
        let frame_dt = dt / frames as f32;
        let base = ((s.substeps as f32 * frame_dt / s.dt - 1e-3).ceil() as u32).max(1);
        let mut min_r = f32::MAX;
        for k in 0..ncap {
            if reach & (1 << k) != 0 {
                let c = &cur.capsules[k];
                min_r = min_r.min(c.ra.min(c.rb).max(0.01));
            }
        }
        let per_frame: Vec<u32> = (0..frames)
            .map(|j| {
                let (s0, s1) = (j as f32 / frames as f32, (j + 1) as f32 / frames as f32);
                let mut max_move = 0.0f32;
                for k in 0..ncap {
                    if reach & (1 << k) != 0 {
                        max_move = max_move.max(move_on_path(&good, k, s0, s1));
                    }
                }
                let need = if min_r < f32::MAX {
                    (max_move / (0.5 * min_r)).ceil() as u32
                } else {
                    0
                };
                base.max(need).min(MAX_SUBSTEP_FACTOR * base)
            })
            .collect();
        let nsub: u32 = per_frame.iter().sum();
        self.nsub = nsub;
        let mut rollbacks = 0;
        for (j, &per) in per_frame.iter().enumerate() {
            let h = frame_dt / per as f32;
            let (seg, sa, sb) = if aligned {
                self.prepare_path(&good[j..j + 2]);
                if !self.mesh_only {
                    self.broad_phase(good[j], good[j + 1], ncap, frame_dt);
                }
                // The substep length in path parameter, for the contact's continuous test.
                self.nsub = per;
                (&good[j..j + 2], 0.0, 1.0)
            } else {
                let f = frames as f32;
                (&good[..], j as f32 / f, (j + 1) as f32 / f)
            };
            for k in 0..per {
                let s0 = sa + (sb - sa) * (k as f32 / per as f32);
                let s1 = sa + (sb - sa) * ((k + 1) as f32 / per as f32);
                self.caps0.clear();
                self.caps1.clear();
                for c in 0..ncap {
                    self.caps0
                        .push(CapsuleQ::new(&capsule_on_path(seg, c, s0), s.thickness));
                    self.caps1
                        .push(CapsuleQ::new(&capsule_on_path(seg, c, s1), s.thickness));
                }
                let frame_end = k + 1 == per;
                self.last_substep = frame_end;
                self.grid_search = k == 0;
                self.body.set_substep(s0, s1);
                self.time(Stage::Predict, |c| c.predict(h));
                self.time(Stage::CollideBody, |c| c.collide_body(s1, true));
                self.time(Stage::ProjectConstraints, |c| c.project_constraints(s1));
                if self.self_col.is_some() {
                    self.time(Stage::CollideSelf, |c| c.collide_self());
                }
                if s.friction > 0.0 {
                    self.time(Stage::CollideBody, |c| c.substep_friction());
                }
                if !self.time(Stage::UpdateVelocities, |c| c.update_velocities(h)) {
                    rollbacks += 1;
                }
                if frame_end {
                    self.end_frame();
                }
            }
        }
        let fit = if measure {
            self.time(Stage::MeasureStrain, |c| c.measure_strain())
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

    /// A frame's end: edges over thin capsules, then the strain limit.
    fn end_frame(&mut self) {
        // Edges piercing a thin capsule: pushed out before the frame-end limit (their
        // push moves whole edges and after the limit undid it: capsule body, 2K shirt
        // standing still, max stretch 0.75 and 3% of the area over the limit every frame).
        if !self.mesh_only {
            self.time(Stage::CollideBody, |c| c.collide_edges());
        }
        // The frame ends on the strain limit (a contact pass after it, on the walking
        // avatar: max stretch 0.98 against 0.1001 over 90 frames of the 2K shirt; strain
        // limiting with the contacts in the same solve: 1.36, and the skirt slower by
        // 10×). Its correction is not turned into velocity (a large one would launch the
        // cloth next frame), but the velocity it opposes is removed: where the limit
        // alone carries the cloth (few sweeps per frame), that velocity would otherwise
        // grow by g·dt every frame until the garment falls off the body.
        self.pre_final.copy_from_slice(&self.x);
        self.limit_left = self.time(Stage::LimitStrain, |c| c.limit_strain_final());
        let before = std::mem::take(&mut self.pre_final);
        self.time(Stage::UpdateVelocities, |c| {
            c.filter_velocities(&before, false)
        });
        self.pre_final = before;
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

    /// The body surface of this frame: the mesh from `prev` to `cur` (held still where
    /// `prev` has no mesh of the same size).
    pub(super) fn prepare_mesh(&mut self, prev: &Colliders, cur: &Colliders) {
        self.prepare_path(&[prev, cur]);
    }

    /// The body surface along `path` (poses whose mesh is missing or of another size are
    /// left out; none with a mesh: no surface).
    pub(super) fn prepare_path(&mut self, path: &[&Colliders]) {
        let Some((m, _)) = path.last().and_then(|c| c.mesh.as_ref()) else {
            self.body.set_path(&[]);
            return;
        };
        let poses: Vec<(&crate::geometry::TriMesh, &[Vec3])> = path
            .iter()
            .filter_map(|c| c.mesh.as_ref())
            .filter(|(pm, _)| pm.positions.len() == m.positions.len())
            .map(|(pm, pn)| (pm, pn.as_slice()))
            .collect();
        self.body.set_path(&poses);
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
        self.contact.fill((0.0, Vec3::ZERO, Vec3::ZERO));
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
        let vmax = MAX_SPEED;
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

/// Capsule `k` at fraction `s` of a step along `path` (piecewise linear between poses).
/// How far capsule `k`'s end points travel along the path between parameters `s0` and
/// `s1` (the larger of the two ends' distances, through the poses in between).
fn move_on_path(path: &[&Colliders], k: usize, s0: f32, s1: f32) -> f32 {
    let last = path.len().saturating_sub(1).max(1) as f32;
    let inner = (1..path.len().saturating_sub(1))
        .map(|i| i as f32 / last)
        .filter(|&s| s > s0 && s < s1);
    let (mut ma, mut mb) = (0.0f32, 0.0f32);
    let mut p = capsule_on_path(path, k, s0);
    for s in inner.chain(std::iter::once(s1)) {
        let q = capsule_on_path(path, k, s);
        ma += p.a.distance(q.a);
        mb += p.b.distance(q.b);
        p = q;
    }
    ma.max(mb)
}

fn capsule_on_path(path: &[&Colliders], k: usize, s: f32) -> crate::geometry::Capsule {
    let n = path.len();
    if n == 1 {
        return path[0].capsules[k];
    }
    let f = s.clamp(0.0, 1.0) * (n - 1) as f32;
    let i = (f as usize).min(n - 2);
    collision::lerp_capsule(&path[i].capsules[k], &path[i + 1].capsules[k], f - i as f32)
}
