//! A fine garment on a coarser simulation ([`Cloth::embedded`], a scene's
//! `garment.refine`): the solver simulates the garment as cut (say 2K vertices), the
//! garment shown is that one refined (each triangle split in 9: 18.6K vertices), and every
//! shown vertex follows the simulation at its barycentric point. A shown triangle lies
//! inside one simulated triangle, so it has that triangle's deformation gradient and the
//! simulation's strain limit carries over exactly; the shown mesh then gets its own body
//! contact (a flat simulated triangle cuts into a curved body between its corners) and
//! frame-end strain limit (for what the contact pushes did), so each frame ends outside
//! the body and within the limits at the shown resolution.
//!
//! What it leaves out: folds finer than the simulated mesh; the shown garment is as
//! smooth as the simulated one. (Phong tessellation on the simulated normals, tried,
//! left 2,100 of the 37K shown triangles outside the ±10% limit after it, against none
//! flat, and the frame-end limit then cost twice as much.)

use super::{Cloth, FrameReport, SolverSettings, Stage};
use crate::cloth::collision::{CapsuleQ, Colliders};
use crate::garment::{resample::Embedding, Garment};

/// The simulated level of an embedded garment.
pub struct Driver {
    /// The coarse garment's simulation.
    pub cloth: Cloth,
    emb: Embedding,
    /// Coarse triangles as the embedding indexes them (the coarse garment's order).
    tris: Vec<[u32; 3]>,
}

impl Driver {
    /// `coarse` simulated with `settings`; `emb` puts the shown garment's vertices on
    /// its triangles.
    pub fn new(coarse: Garment, emb: Embedding, density: f32, settings: SolverSettings) -> Driver {
        Driver {
            cloth: Cloth::new(&coarse, density, settings),
            emb,
            tris: coarse.triangles,
        }
    }

    /// Coarse vertices.
    pub fn vertices(&self) -> usize {
        self.cloth.x.len()
    }
}

impl Cloth {
    /// The simulated level of an embedded garment ([`Cloth::embedded`]).
    pub fn driver(&self) -> Option<&Driver> {
        self.driver.as_deref()
    }

    /// One frame of an embedded garment: the coarse level steps, the fine mesh follows
    /// it, then fine contact and the fine frame-end strain limit (stage `fine_level`).
    pub(super) fn step_embedded(
        &mut self,
        prev: &Colliders,
        cur: &Colliders,
        measure: bool,
    ) -> FrameReport {
        let Some(mut d) = self.driver.take() else {
            return FrameReport::default();
        };
        let r = d.cloth.step(prev, cur, false);
        // The coarse level's stage times are this garment's.
        let t = std::mem::take(&mut d.cloth.timers);
        self.timers.merge(&t);
        self.nan_rollbacks = d.cloth.nan_rollbacks;
        self.bad_collider_frames = d.cloth.bad_collider_frames;
        self.speed_clamps = d.cloth.speed_clamps;
        self.rigid_jumps = d.cloth.rigid_jumps;
        self.nsub = r.substeps;
        self.counts = r.collisions;
        // The body the simulated level moved between (it counted a bad frame).
        let (prev, cur, _) = super::usable_colliders(prev, cur);
        self.time(Stage::FineLevel, |c| {
            c.pre_final.copy_from_slice(&c.x);
            d.emb.apply(&d.cloth.x, &d.tris, &mut c.x);
            // Contact, then the strain limit (the frame ends on it, as the simulated level's).
            c.fine_contact(prev, cur);
            c.limit_left = c.limit_strain_final();
            let inv = 1.0 / c.settings.dt;
            for ((v, x), x0) in c.v.iter_mut().zip(&c.x).zip(&c.pre_final) {
                *v = (*x - *x0) * inv;
            }
        });
        self.driver = Some(d);
        let fit = if measure {
            self.time(Stage::MeasureStrain, |c| c.measure_strain())
        } else {
            Default::default()
        };
        FrameReport { fit, ..r }
    }

    /// Every fine vertex pushed out to the cloth thickness from the body at the frame's
    /// end, without friction (the coarse level had it): off the nearest body vertex's
    /// plane on a mesh body, else off the capsules within reach.
    fn fine_contact(&mut self, prev: &Colliders, cur: &Colliders) {
        let th = self.settings.thickness;
        let mut contacts = 0;
        if cur.mesh.is_some() {
            self.prepare_mesh(prev, cur);
            self.mesh_only = true;
            // A walk from last frame's nearest body triangle (a search where there is
            // none): the shown vertex moved with the simulation, a few cm at most.
            let pass = super::contact::MeshPass {
                body: &self.body,
                thickness: th,
                mu: 0.0,
                s0: 1.0,
                s1: 1.0,
                search: false,
                travel: 0.0,
            };
            let mut windings = 0;
            for i in 0..self.x.len() {
                if self.w[i] == 0.0 {
                    continue;
                }
                let x = self.x[i];
                if let Some((_, c)) = pass.nearest(&mut self.mesh_contact[i], x, &mut windings) {
                    let n = c.normal * self.mesh_contact[i].side;
                    let sd = (x - c.point).dot(n);
                    if sd < th {
                        self.x[i] = x + n * (th - sd);
                        contacts += 1;
                    }
                }
            }
        } else {
            self.mesh_only = false;
            let ncap = cur.capsules.len().min(32);
            self.broad_phase(cur, cur, ncap, self.settings.dt);
            self.caps0.clear();
            self.caps1.clear();
            for c in cur.capsules.iter().take(ncap) {
                self.caps1.push(CapsuleQ::new(c, th));
            }
            // No history across the frame: the fine mesh has none of its own.
            self.caps0.clone_from(&self.caps1);
            self.x0.clone_from(&self.x);
            self.collide_body(1.0, false);
            return;
        }
        self.counts.vertex_contacts += contacts;
    }
}
