//! The cloth solver: position-based dynamics with small substeps (XPBD-style, stiff
//! constraints as direct projections), on one core, flat `Vec`s, no allocation per step.
//!
//! Per frame: the body moves from the previous frame's [`Colliders`] to the current ones;
//! the frame is split into substeps (more when the body moves fast) and each substep runs
//! the stages, each a function with its own timer:
//!
//! 1. [`Cloth::predict`]: gravity, damping, explicit position prediction;
//! 2. [`Cloth::collide_body`]: untangle / prevent body penetrations, friction;
//! 3. [`Cloth::project_constraints`]: Gauss-Seidel sweeps of membrane + strain limiting
//!    (one per-triangle projection from the SVD of F), bending, body contact;
//! 4. [`Cloth::collide_self`] (only when enabled): proximity on a spatial hash;
//! 5. [`Cloth::update_velocities`]: v = Δx / h, with a NaN guard that restores the last
//!    good state and counts it;
//!
//! and once per frame, after the substeps, [`Cloth::limit_strain_final`] (global Newton
//! projections of all violating triangles plus local rounds: the frame ends inside the
//! strain limits where it converges; see [`limit`]) and [`Cloth::measure_strain`] (η1, η2
//! per triangle, fit statistics).
//!
//! A garment shown refined on its simulation ([`Cloth::embedded`]) runs the stages on the
//! simulated garment and then one more, `fine_level`, on the shown one ([`embedded`]).
//!
//! Body collision uses the body mesh where the colliders have one (nearest body vertex
//! on a grid once per frame, then a greedy walk per substep); the capsules then only set
//! the adaptive substep count. Without a mesh the capsules are the body.
//!
//! Membrane ([`Membrane`]): each triangle's world shape pulled toward its material rest
//! shape (F toward the closest rotation, by `membrane_stiffness` per sweep) with its
//! singular values clamped to the strain limits, or distance constraints on every edge
//! toward its material rest length. Either way, per substep, the triangles still outside
//! the strain limits get F' = U clamp(Σ) Vᵀ, positions rebuilt about the mass-weighted
//! centroid (an active set: violators and their neighbours). Bending: distance constraints across each interior
//! edge toward the flat (material) opposite-vertex distance.

pub mod body;
pub(crate) mod build;
pub mod coarse;
pub mod collision;
mod constraints;
mod contact;
pub mod distance;
pub mod embedded;
mod kernels;
pub mod limit;
pub mod self_collision;
mod settings;
pub mod stage;
mod step;
pub mod strain;

use kernels::*;
pub use settings::{SolverPreset, SolverSettings};
pub use stage::{Stage, StageTimers};

use crate::garment::Garment;
use collision::{CapsuleQ, Colliders, CollisionCounts};
use glam::{Vec2, Vec3};
use std::time::Instant;
use strain::{violates, FitStats, TriRest};

/// The frame-end strain limit ([`Cloth::limit_strain_final`]): passes of Newton steps
/// (each a conjugate-gradient solve) and local active-set rounds. Chosen on the 2K
/// T-shirt on the walking avatar: max stretch over 90 frames 0.13 at about 8 ms/frame,
/// against 0.40 with 200 local rounds alone; passes after the first scan only the
/// neighbourhood of what is left, so the later ones cost little. 60 passes: with 30 the
/// limit ran out on one frame in 300 of walking (max stretch 0.104) once the sweeps were
/// interleaved; the extra passes cost only on such frames.
const FINAL_PASSES: u32 = 60;
const FINAL_NEWTON_STEPS: u32 = 2;
const FINAL_CG_ITERATIONS: u32 = 25;
const FINAL_LIMIT_ROUNDS: u32 = 10;
/// The frame-end limit stops after its first pass when more than 1/this of the triangles
/// are still outside (a blown-up frame, where more passes cost seconds), for a ±10%
/// limit; the share grows as the limit narrows (2/5 at ±5%, never at ±1%), since a
/// narrower limit leaves more triangles a little outside after the sweeps. A deep squat
/// legitimately leaves 6% outside on the 2K shirt: with 1/20 the limit gave up there every
/// frame and 94% stayed within; with 1/5 it converges. A ±1% limit leaves over 40% of
/// the 2K shirt outside after the first pass on every frame, none far: with 1/5 the limit
/// gave up on all of them and 27% stayed outside (max stretch 8.5%); with all passes
/// 0.1% (1.1%), at 360 against 28 ms/frame.
const FINAL_GIVE_UP_SHARE: usize = 5;

/// Rigid body motion per frame (metres, any point) beyond which the garment is carried
/// along rigidly: 0.25 m per 1/30 s frame is 7.5 m/s of the whole body.
pub const RIGID_JUMP: f32 = 0.25;

/// Inverse-mass factor of a vertex in body contact during the constraint sweeps (the
/// default of [`SolverSettings::contact_weight`]).
pub const CONTACT_WEIGHT: f32 = 0.1;
/// Active-set strain-limit rounds per substep (twice that in a frame's last substep).
const LIMIT_ROUNDS: u32 = 4;
/// Speed cap (m/s): a safety net against blow-ups; clamped vertices are counted.
const MAX_SPEED: f32 = 50.0;
/// Self-collision proximity radius as a share of the mean rest edge length.
const SELF_RADIUS: f32 = 0.5;
/// Adaptive substeps go up to this many times the settings' substeps.
const MAX_SUBSTEP_FACTOR: u32 = 4;
/// A garment over this many vertices gets a coarse level of [`COARSE_VERTICES`]
/// ([`coarse::CoarseLevel`]): its sweeps alone let it sag (20K shirt: 40% of the area
/// over the limit without one).
const COARSE_ABOVE: usize = 6000;
const COARSE_VERTICES: usize = 2000;
/// The coarse level's stretch cap as a share of the upper strain limit. Walking 20K
/// shirt, 24 frames: at 1 (+10%) a third of the area ended over the limit, at 0.5 up to
/// 10% on some frames; at 0.25 and 0.1 most frames ended within it, a few at 0.1-0.6%.
const COARSE_STRETCH: f32 = 0.25;
/// Rest triangles with 2·area / (longest edge)² below this are slivers, left out of the
/// solver (an equilateral triangle is 0.87; the procedural garments' worst is 0.05).
pub const MIN_QUALITY: f32 = 1e-3;
/// Farthest a garment vertex may be from its nearest body triangle and still be tested
/// against it (m): deep enough for any penetration a frame can make, near enough that a
/// vertex hanging free is not tested against a far surface's tangent plane.
const DEEP_REACH: f32 = 0.1;
/// Winding-number queries allowed per frame (each sums over every body triangle); a
/// vertex past the budget is taken to be inside, as almost all of them are.
const WINDING_BUDGET: u32 = 64;

/// A bending constraint between the two vertices opposite an interior edge.
#[derive(Clone, Copy, Debug)]
struct Hinge {
    c: u32,
    d: u32,
    rest: f32,
}

/// What one frame did.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameReport {
    pub substeps: u32,
    pub fit: FitStats,
    pub collisions: CollisionCounts,
    /// Substeps whose result had a non-finite value and were rolled back.
    pub nan_rollbacks: u32,
}

/// A garment being simulated.
pub struct Cloth {
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
    /// Inverse masses; 0 = pinned.
    pub w: Vec<f32>,
    /// Triangles in solver (top-to-bottom) order; `tri_source[k]` is the garment's index.
    pub tris: Vec<[u32; 3]>,
    pub tri_source: Vec<u32>,
    pub rest: Vec<TriRest>,
    /// Every mesh edge toward its material rest length (the stretch/shear distance
    /// constraints) and the hinges (bending, as pairs d, c), top-down, in batches of
    /// four ([`distance`]).
    edge_batches: distance::Batches,
    hinge_batches: distance::Batches,
    /// Positions, with the contact weights (w_solve) in the fourth lane, in the batched
    /// layout during the sweeps.
    padded: distance::Padded,
    /// Edges whose length can let a thin capsule pass between their ends.
    long_edges: Vec<[u32; 2]>,
    /// (η1, η2) per triangle from the last `measure_strain`.
    pub eta: Vec<[f32; 2]>,
    pub settings: SolverSettings,
    pub timers: StageTimers,
    /// Total counts since the start.
    pub nan_rollbacks: u64,
    pub clamped_settings: Vec<&'static str>,
    pub bad_collider_frames: u64,
    /// Vertex velocities capped at `max_speed` since the start.
    pub speed_clamps: u64,
    /// Garment triangles left out of the solver as degenerate (see [`MIN_QUALITY`]).
    pub degenerate_triangles: usize,
    x0: Vec<Vec3>,
    /// Per vertex, this substep: total normal push of the body contacts (m), the last
    /// contact normal and the body surface's motion there (for `substep_friction`).
    contact: Vec<(f32, Vec3, Vec3)>,
    last_good_x: Vec<Vec3>,
    last_good_v: Vec<Vec3>,
    /// Positions before the frame-end strain limit (its velocity filter).
    pre_final: Vec<Vec3>,
    self_col: Option<self_collision::SelfCollision>,
    /// The coarse level ([`SolverSettings::coarse_vertices`]).
    coarse: Option<coarse::CoarseLevel>,
    /// The simulated level of an embedded garment ([`Cloth::embedded`]).
    driver: Option<Box<embedded::Driver>>,
    caps0: Vec<CapsuleQ>,
    caps1: Vec<CapsuleQ>,
    /// Per vertex: bit k set when capsule k is near this frame (broad phase).
    near: Vec<u32>,
    /// The body mesh along its path over the frame ([`body::BodySurface`]).
    body: body::BodySurface,
    /// Per cloth vertex: its contact with the body mesh ([`contact::MeshContact`]).
    mesh_contact: Vec<contact::MeshContact>,
    /// Per vertex: the body point and normal its substep's first contact pass used
    /// ([`NO_PLANE`]: none), and the body's motion there over the substep; the sweeps'
    /// passes (same body, same substep fraction) read them here, in vertex order and
    /// without branches ([`Cloth::push_out_planes`]).
    mesh_plane: Vec<(Vec3, Vec3)>,
    plane_disp: Vec<Vec3>,
    /// True in a frame's first substep: the nearest body triangle is searched afresh.
    grid_search: bool,
    /// True when the body has a mesh: the mesh is the collider and the capsules only set
    /// the substeps (capsules fitted to the bones poke out of the real surface at the
    /// shoulders and push the cloth against the mesh's contact: measured max stretch 5.5
    /// with both, 0.4 with the mesh alone, on the walking avatar).
    mesh_only: bool,
    /// Substeps of the current frame.
    nsub: u32,
    global: limit::GlobalLimit,
    /// Frames where the body jumped rigidly and the cloth followed (see `RIGID_JUMP`).
    pub rigid_jumps: u64,
    /// Strain-limit violators left at the end of the last frame (0 = limits hold).
    pub limit_left: usize,
    counts: CollisionCounts,
    mean_edge: f32,
    /// Inverse masses used by the constraint sweeps: a vertex touching the body counts
    /// as heavier there, so the cloth gives way around a contact instead of pulling the
    /// contact back into the body (fewer contact/strain fights).
    w_solve: Vec<f32>,
    /// Vertex → triangles (CSR), for the active-set strain limiting.
    vert_tri_start: Vec<u32>,
    vert_tris: Vec<u32>,
    stamp: Vec<u32>,
    stamp_gen: u32,
    active: Vec<u32>,
    next_active: Vec<u32>,
    last_substep: bool,
}

impl Cloth {
    pub fn vertex_count(&self) -> usize {
        self.x.len()
    }

    pub fn mean_edge(&self) -> f32 {
        self.mean_edge
    }

    /// Names of the stages that ran at least once.
    /// The names of the stages that ran, in pipeline order.
    pub fn stage_names(&self) -> Vec<&'static str> {
        self.timers.ran().map(|(s, _)| s.name()).collect()
    }

    fn time<R>(&mut self, stage: Stage, f: impl FnOnce(&mut Self) -> R) -> R {
        let t = Instant::now();
        let r = f(self);
        self.timers.add(stage, t.elapsed());
        r
    }

    /// Stage 6: η1, η2 per triangle and the frame's fit statistics.
    pub fn measure_strain(&mut self) -> FitStats {
        let lim = self.settings.strain_limit;
        strain::measure(
            &self.x,
            &self.tris,
            &self.rest,
            (lim[0], lim[1]),
            &mut self.eta,
        )
    }

    /// True when any position or velocity is non-finite.
    pub fn has_nan(&self) -> bool {
        self.x.iter().chain(&self.v).any(|p| !p.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hinge_of_a_flat_square_has_the_diagonal_as_rest_length() {
        let g = crate::garment::procedural::sheet(2, 1.0, Vec3::ZERO);
        let c = Cloth::new(&g, 0.2, SolverSettings::default());
        let hinges: Vec<_> = c.hinge_batches.pairs_rest().collect();
        assert_eq!(hinges.len(), 1);
        assert!((hinges[0].1 - 2f32.sqrt()).abs() < 1e-5);
    }

    #[test]
    fn a_garment_moved_into_folds_keeps_the_bending_rest_and_order_of_its_built_shape() {
        use crate::garment::procedural::{build, GarmentKind};
        use crate::garment::Grade;
        use crate::measurements::{Measurements, Preset};
        let g = build(
            GarmentKind::Tshirt,
            Grade::M,
            &Measurements::preset(Preset::Standard),
            400,
        )
        .unwrap();
        // Crumpled: every vertex pulled towards the centre line by its height.
        let folded: Vec<Vec3> = g
            .positions
            .iter()
            .map(|p| Vec3::new(p.x * (0.6 + 0.3 * p.y.sin()), p.y, p.z * 0.5))
            .collect();
        let s = SolverSettings::default();
        let made = Cloth::new(&g, 0.15, s);
        let moved = Cloth::new(&g.moved_to(folded.clone()), 0.15, s);
        let rests = |c: &Cloth| c.hinge_batches.pairs_rest().collect::<Vec<_>>();
        assert_eq!(rests(&moved), rests(&made));
        assert_eq!(moved.tri_source, made.tri_source);
        assert_eq!(moved.x, folded);
        // A garment re-made at the folded positions would take the folds as its rest.
        let mut remade = g.clone();
        remade.positions = folded;
        assert_ne!(rests(&Cloth::new(&remade, 0.15, s)), rests(&made));
    }

    #[test]
    fn sliver_triangles_are_left_out_of_the_solver_and_their_edges_kept() {
        let g = crate::garment::procedural::sheet(6, 1.0, Vec3::ZERO);
        let s = crate::bench::stability::with_slivers(&g, 4, 1e-4);
        let plain = Cloth::new(&s, 0.2, SolverSettings::default());
        let slivers = s.triangles.len() - g.triangles.len();
        assert!(slivers > 0);
        // Each split makes one sliver and two ordinary triangles.
        assert_eq!(plain.degenerate_triangles, slivers / 2);
        assert_eq!(plain.tris.len(), s.triangles.len() - slivers / 2);
        assert!(plain.rest.iter().all(|r| r.quality >= MIN_QUALITY));
        // Every edge of every triangle, slivers' included, is still an edge constraint.
        for t in &s.triangles {
            for k in 0..3 {
                let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
                assert!(plain
                    .edge_batches
                    .pairs()
                    .any(|e| e[0].min(e[1]) == a && e[0].max(e[1]) == b));
            }
        }
        assert!(plain.w.iter().all(|w| w.is_finite() && *w > 0.0));
    }

    #[test]
    fn a_shirts_edges_and_hinges_go_into_nearly_full_batches_of_four() {
        use crate::garment::procedural::{build, GarmentKind};
        use crate::garment::Grade;
        use crate::measurements::{Measurements, Preset};
        let m = Measurements::preset(Preset::Standard);
        let g = build(GarmentKind::Tshirt, Grade::M, &m, 2000).unwrap();
        let c = Cloth::new(&g, 0.15, SolverSettings::on_avatar());
        let edges = c.edge_batches.pairs().count();
        let hinges = c.hinge_batches.pairs().count();
        // Every interior edge has a hinge: about as many hinges as edges, fewer by the
        // border's edges.
        assert!(
            edges > 3 * g.positions.len() - 200 && hinges < edges,
            "{edges} {hinges}"
        );
        let full = |b: usize, n: usize| b * 4 < n * 102 / 100;
        assert!(
            full(c.edge_batches.len(), edges),
            "{} for {edges}",
            c.edge_batches.len()
        );
        assert!(
            full(c.hinge_batches.len(), hinges),
            "{} for {hinges}",
            c.hinge_batches.len()
        );
    }

    #[test]
    fn absurd_settings_are_clamped_and_named() {
        let s = SolverSettings {
            dt: f32::NAN,
            iterations: 0,
            bending: 7.0,
            ..Default::default()
        };
        let (s, c) = s.sanitized();
        assert_eq!(s.dt, 1.0 / 30.0);
        assert_eq!(s.bending, SolverSettings::default().bending);
        assert!(c.contains(&"dt") && c.contains(&"iterations") && c.contains(&"bending"));
    }

    #[test]
    fn the_sweeps_branch_free_contact_pass_pushes_weights_and_records_as_a_plain_one_would() {
        // A UV sphere of radius 0.2 and a sheet laid 1 cm into its top.
        let (nu, nv, r) = (32u32, 16u32, 0.2f32);
        let mut mesh = crate::geometry::TriMesh {
            positions: Vec::new(),
            triangles: Vec::new(),
        };
        for j in 0..=nv {
            let t = std::f32::consts::PI * j as f32 / nv as f32;
            for i in 0..nu {
                let a = std::f32::consts::TAU * i as f32 / nu as f32;
                mesh.positions
                    .push(Vec3::new(t.sin() * a.cos(), t.cos(), t.sin() * a.sin()) * r);
            }
        }
        for j in 0..nv {
            for i in 0..nu {
                let (a, b) = (j * nu + i, j * nu + (i + 1) % nu);
                mesh.triangles.push([a, b, a + nu]);
                mesh.triangles.push([b, b + nu, a + nu]);
            }
        }
        let normals = mesh.vertex_normals();
        assert!(normals[nu as usize].y > 0.5, "outward normals");
        let body = Colliders {
            capsules: vec![],
            mesh: Some((mesh, normals)),
        };
        let g = crate::garment::procedural::sheet(20, 0.3, Vec3::Y * (r - 0.01));
        let cloth = || {
            let mut c = Cloth::new(&g, 0.2, SolverSettings::on_avatar());
            c.step(&body, &body, false);
            // Into the body again, and an empty record: what the sweeps' pass meets.
            for (k, x) in c.x.iter_mut().enumerate() {
                x.y -= 0.003 * (k % 3) as f32;
            }
            c.contact
                .iter_mut()
                .for_each(|c| *c = (0.0, Vec3::ZERO, Vec3::ZERO));
            c
        };
        let (mut fast, mut plain) = (cloth(), cloth());
        let contacts = fast.push_out_planes();
        let th = plain.settings.thickness;
        let mut expected = 0;
        for i in 0..plain.x.len() {
            if plain.mesh_contact[i].tri == body::NONE || plain.w[i] == 0.0 {
                continue;
            }
            let (p, n) = plain.mesh_plane[i];
            let sd = (plain.x[i] - p).dot(n);
            if sd < th {
                let depth = th - sd;
                plain.x[i] += n * depth;
                plain.w_solve[i] = plain.w[i] * CONTACT_WEIGHT;
                plain.contact[i] = (depth, n, plain.plane_disp[i]);
                expected += 1;
            }
        }
        assert!(
            expected > 50,
            "only {expected} contacts: the test is not testing"
        );
        assert_eq!(contacts, expected);
        assert_eq!(fast.x, plain.x);
        assert_eq!(fast.w_solve, plain.w_solve);
        assert_eq!(fast.contact, plain.contact);
    }

    #[test]
    fn a_coarse_level_is_built_only_for_a_garment_well_over_its_size() {
        let small = crate::garment::procedural::sheet(30, 1.0, Vec3::ZERO);
        let big = crate::garment::procedural::sheet(90, 1.0, Vec3::ZERO);
        assert!(Cloth::new(&small, 0.2, SolverSettings::default())
            .coarse
            .is_none());
        let c = Cloth::new(&big, 0.2, SolverSettings::default());
        assert!(c
            .coarse
            .as_ref()
            .is_some_and(|c| c.vertices <= COARSE_VERTICES));
    }
}

#[cfg(test)]
mod kernel_tests {
    use super::*;

    #[test]
    fn one_projection_brings_any_deformed_triangle_inside_the_limits() {
        let r = TriRest::new([Vec2::ZERO, Vec2::new(0.02, 0.0), Vec2::new(0.007, 0.018)]).unwrap();
        let mut seed = 12345u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        for _ in 0..2000 {
            let mut x = vec![
                Vec3::new(rnd(), rnd(), rnd()) * 0.05,
                Vec3::new(rnd(), rnd(), rnd()) * 0.05,
                Vec3::new(rnd(), rnd(), rnd()) * 0.05,
            ];
            let w = [1.0, 2.0, 0.5];
            project_triangle(&mut x, &w, &[0, 1, 2], &r, 0.9, 1.1);
            let (s1, s2) = strain::principal_stretches(&r, x[0], x[1], x[2]);
            assert!(s1 <= 1.1 + 1e-3 && s2 >= 0.9 - 1e-3, "{s1} {s2}");
        }
    }
}
