//! The peer solver (rapier-cloth-core, XPBD) on one of our scenes: same garment mesh,
//! same capsule body at every substep, same time step, substeps, damping and friction.
//! Its rest shape is the garment's built shape (the crate takes no material charts).
//! Mirrors what `tryon bench sim` does, but keeps the sampled positions for the accuracy
//! comparison.

use crate::cloth::collision::{lerp_capsule, CapsuleQ, Colliders};
use crate::garment::Garment;
use crate::motion::BodyMotion;
use glam::Vec3;
use rapier_cloth_core as rc;
use std::time::Instant;

pub(crate) fn v(p: Vec3) -> rc::Vec3 {
    rc::Vec3::new(p.x, p.y, p.z)
}
pub(crate) fn u(p: rc::Vec3) -> Vec3 {
    Vec3::new(p.x, p.y, p.z)
}

/// Capsule contacts for the peer: the capsules our solver sees at the same substep
/// (shared with `tryon bench sim`).
pub(crate) struct Capsules {
    pub(crate) now: Vec<CapsuleQ>,
    pub(crate) before: Vec<CapsuleQ>,
    pub(crate) h: f32,
    pub(crate) friction: f32,
}

impl rc::ContactSource for Capsules {
    fn contacts(
        &mut self,
        _previous: &[rc::Vec3],
        positions: &[rc::Vec3],
        radius: rc::Real,
        _stage: rc::ContactStage,
        out: &mut Vec<rc::Contact>,
    ) -> Result<(), rc::ClothError> {
        let margin = radius * 1.5;
        for (i, p) in positions.iter().enumerate() {
            let x = u(*p);
            for (k, (c, c0)) in self.now.iter().zip(&self.before).enumerate() {
                if (x - c.centre).length_squared() > c.bound2 + margin {
                    continue;
                }
                let (t, q, r) = c.closest(x);
                let off = x - q;
                let d = off.length();
                if d >= r + radius + margin || d < 1e-9 {
                    continue;
                }
                let n = off / d;
                let (q0, _) = c0.at(t);
                out.push(rc::Contact {
                    key: rc::ContactKey {
                        particle: i as u32,
                        external: k as u64,
                        feature: 0,
                    },
                    normal: v(n),
                    point: v(q + n * r),
                    surface_velocity: v((q - q0) / self.h),
                    friction: self.friction,
                });
            }
        }
        Ok(())
    }
}

/// What a peer run produced.
pub struct PeerRun {
    pub frame_ms: Vec<f64>,
    /// Positions after each frame in `sample_frames` (1-based frame numbers).
    pub samples: Vec<Vec<Vec3>>,
    pub failed_substeps: u32,
    pub last_colliders: Colliders,
}

/// The peer cloth, its solver and its contact source: built once, stepped frame by frame.
pub(crate) struct PeerSim {
    cloth: rc::Cloth,
    solver: rc::Solver,
    settings: rc::SolverSettings,
    src: Capsules,
    gravity: rc::Vec3,
    dt: f32,
    thickness: f32,
}

impl PeerSim {
    /// The peer on garment `g` (rest = its built shape) with our settings `s`.
    pub(crate) fn new(
        g: &Garment,
        s: &crate::cloth::SolverSettings,
        density: f32,
        iterations: usize,
    ) -> super::Result<PeerSim> {
        let mesh = rc::ClothMesh::new(
            g.positions.iter().map(|&q| v(q)).collect(),
            g.triangles.clone(),
        )
        .map_err(|e| super::BenchError::Peer(format!("mesh: {e:?}")))?;
        let material = rc::ClothMaterial {
            surface_density: density,
            stretch_compliance: 0.0,
            bend_compliance: 1.0e-4,
            damping: s.damping,
            friction: s.friction,
            contact_radius: s.thickness,
            stitch_compliance: 0.0,
        };
        let cloth = rc::Cloth::new(mesh, material)
            .map_err(|e| super::BenchError::Peer(format!("cloth: {e:?}")))?;
        Ok(PeerSim {
            cloth,
            solver: rc::Solver::new(),
            settings: rc::SolverSettings {
                iterations,
                max_substep: s.dt,
                max_contacts: 1 << 20,
            },
            src: Capsules {
                now: Vec::new(),
                before: Vec::new(),
                h: s.dt,
                friction: s.friction,
            },
            gravity: rc::Vec3::from_array(s.gravity),
            dt: s.dt,
            thickness: s.thickness,
        })
    }

    /// One frame of `nsub` substeps while the capsules move from `prev` to `cur`.
    /// Returns the substeps the peer reported as failed.
    pub(crate) fn step(&mut self, prev: &Colliders, cur: &Colliders, nsub: u32) -> u32 {
        let nsub = nsub.max(1);
        let h = self.dt / nsub as f32;
        self.src.h = h;
        let mut failed = 0;
        for k in 0..nsub {
            let (s0, s1) = (k as f32 / nsub as f32, (k + 1) as f32 / nsub as f32);
            self.src.now.clear();
            self.src.before.clear();
            for (a, b) in prev.capsules.iter().zip(&cur.capsules) {
                let th = self.thickness;
                self.src
                    .now
                    .push(CapsuleQ::new(&lerp_capsule(a, b, s1), th));
                self.src
                    .before
                    .push(CapsuleQ::new(&lerp_capsule(a, b, s0), th));
            }
            let r = self.solver.step_with_contacts(
                &mut self.cloth,
                h,
                self.gravity,
                &self.settings,
                &[],
                &mut self.src,
            );
            failed += r.is_err() as u32;
        }
        failed
    }

    /// The peer's positions as ours.
    pub(crate) fn positions(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.cloth.positions().iter().map(|&q| u(q))
    }
}

/// Runs `frames` frames of the peer with `substeps` substeps and `iterations` sweeps.
#[allow(clippy::too_many_arguments)]
pub fn run(
    g: &Garment,
    motion: &mut dyn BodyMotion,
    s: &crate::cloth::SolverSettings,
    density: f32,
    frames: usize,
    substeps: u32,
    iterations: usize,
    sample_frames: &[usize],
) -> super::Result<PeerRun> {
    let mut peer = PeerSim::new(g, s, density, iterations)?;
    let mut prev = Colliders::default();
    let mut cur = Colliders::default();
    motion.colliders_at(0.0, &mut cur);
    let mut out = PeerRun {
        frame_ms: Vec::with_capacity(frames),
        samples: Vec::new(),
        failed_substeps: 0,
        last_colliders: Colliders::default(),
    };
    for f in 0..frames {
        std::mem::swap(&mut prev, &mut cur);
        motion.colliders_at((f + 1) as f32 * s.dt, &mut cur);
        let t = Instant::now();
        out.failed_substeps += peer.step(&prev, &cur, substeps);
        out.frame_ms.push(t.elapsed().as_secs_f64() * 1e3);
        if sample_frames.contains(&(f + 1)) {
            out.samples.push(peer.positions().collect());
        }
    }
    out.last_colliders = cur;
    Ok(out)
}
