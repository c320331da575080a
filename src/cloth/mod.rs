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

pub mod coarse;
pub mod collision;
pub mod distance;
pub mod embedded;
pub mod limit;
pub mod self_collision;
pub mod strain;

use crate::garment::Garment;
use collision::{CapsuleQ, Colliders, CollisionCounts, MeshGrid};
use glam::{Vec2, Vec3};
use std::time::Instant;
use strain::{violates, FitStats, TriRest};

/// How the membrane (stretch/shear) is projected in each sweep.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Membrane {
    /// Per triangle: F pulled toward its closest rotation and clamped to the strain limits
    /// every sweep (fast convergence on free cloth).
    #[default]
    Triangles,
    /// Distance constraints on every edge, strain limits per substep on the violators:
    /// robust where the cloth is pressed between body parts (a crushed triangle's rotation
    /// fit can fling its corners; an edge cannot). Used on the skinned-avatar body.
    Edges,
}

/// Which constraint a frame ends on where the strain limits and the body disagree (cloth
/// pinched between body parts, a garment too small for the body).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LastWord {
    /// A contact pass after the frame-end strain limit: no vertex left inside the body.
    #[default]
    Contact,
    /// The strain limit last: measured on the walking avatar's mesh, ending on contact
    /// raised max stretch from 0.11 to 0.57 with no fewer penetrating vertices (0).
    Strain,
}

/// Solver settings (a scene's `[solver]` table).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// Frame time step, seconds.
    pub dt: f32,
    /// Substeps per frame (at least; more when the body moves fast).
    pub substeps: u32,
    /// Upper bound of adaptive substeps.
    pub max_substeps: u32,
    /// Gauss-Seidel sweeps per substep.
    pub iterations: u32,
    pub gravity: [f32; 3],
    /// Strain limits (lo, hi) on η - 1, e.g. [-0.1, 0.1].
    pub strain_limit: [f32; 2],
    /// Fraction (0..1) of the way to the rest shape per sweep (membrane stiffness).
    pub membrane_stiffness: f32,
    /// Membrane model (see [`Membrane`]).
    pub membrane: Membrane,
    /// Fraction (0..1) per sweep of the flat-distance bending correction.
    pub bending_stiffness: f32,
    /// Velocity damping, 1/s.
    pub damping: f32,
    /// Coulomb friction against the body.
    pub friction: f32,
    /// Cloth thickness (offset from the body surface), metres.
    pub thickness: f32,
    /// Self-collision on/off.
    pub self_collision: bool,
    /// Self-collision proximity radius as a fraction of the mean rest edge length.
    pub self_radius: f32,
    /// Shock propagation in the strain-limit rounds, 0..1: the share of a correction
    /// shifted so that a triangle's highest corner stays put (support reaches the hem in
    /// one top-down sweep). 0 = plain mass-weighted projection.
    pub shock: f32,
    /// Active-set strain-limit rounds per substep (twice that in a frame's last substep).
    pub limit_rounds: u32,
    /// Speed cap (m/s): a safety net against blow-ups; clamped vertices are counted.
    pub max_speed: f32,
    /// What a frame ends on (see [`LastWord`]).
    pub last_word: LastWord,
    /// Coulomb friction once more at the end of each substep, against the whole
    /// normal push the contact made in it (all sweeps): the sweeps' own tangential moves
    /// are then held too, so a garment at rest on a body stays put instead of creeping.
    /// On in the fit; off in the built-in scenes (on the walking avatar it held the shirt
    /// against the skin's stretch and the 2K walk cost 6 to 10 ms/frame against 4.8).
    pub substep_friction: bool,
    /// A coarse level of about this many vertices for a finer garment (0: none; built for
    /// a garment over 1.5 × this): every sweep caps the coarse edges' stretch at a quarter
    /// of the upper strain limit and carries that correction to the fine vertices
    /// ([`coarse::CoarseLevel`]). For garments far over 2K vertices, whose sweeps alone
    /// let them sag.
    pub coarse_vertices: u32,
    /// The edge membrane's and the hinges' sweeps four constraints at a time
    /// ([`distance`]): 1.5-2× faster per sweep, in a slightly different order (so other
    /// trajectories). On in the built-in scenes; off in the fit, whose settings were
    /// measured one at a time (with batches the MakeHuman gym-pose fit failed: 96.4% of
    /// the triangles within the limits and 9 vertices inside the body, against 99.9% and 0).
    pub batched_sweeps: bool,
    /// The bending hinges see a vertex in contact as heavier, as the membrane does
    /// ([`CONTACT_WEIGHT`]), so bending moves it less into the body than its free
    /// neighbours. With the true masses there the 2K shirt kept jittering after the body
    /// stopped (full stability run: the deep squat and arms overhead missed the
    /// kinetic-energy test; why this settles it is not understood, the hinges' own share
    /// of the energy gained per substep was small). On in the built-in scenes but the 20K
    /// and long-sleeve ones; off in the fit, whose settings were measured without it.
    pub contact_weighted_bending: bool,
    /// Inverse-mass factor of a vertex in body contact in the membrane sweeps (0..1; 1 =
    /// the true masses). [`CONTACT_WEIGHT`] (10× heavier) in the scenes. The fit uses 1:
    /// with the heavier contact, a frictionless shirt at rest on a body jitters (median
    /// vertex speed 0.12-0.30 m/s, against 0.02-0.03 at 1), and the fit's loop case comes
    /// back 8.4 mm off instead of 10.6 (median of 9 sizes; README, Fitting).
    pub contact_weight: f32,
    /// Mesh body: a vertex whose nearest body vertex switches to one facing away from the
    /// one it had (normals more than 90° apart) while it is inside that new one's plane
    /// keeps the surface it had: it has gone into a limb, and the far side would push it
    /// out through the limb (history-based: a fast arm then does not carry the cloth
    /// across itself). Measured, quick stability run: the deep squat passes at 5 of 9
    /// garment sizes against 0 (cloth under the armpit went over the top of the arm as
    /// it came forward, and the shirt was thrown off); see README, Solver. On in
    /// `on_avatar`; scenes turn it off for garments that need leg colliders
    /// ([`crate::scene::Scene::cloth_settings`]), and `tshirt-20k-walk` keeps it off.
    pub keep_contact_side: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            dt: 1.0 / 30.0,
            substeps: 4,
            max_substeps: 16,
            iterations: 2,
            gravity: [0.0, -9.81, 0.0],
            strain_limit: [-0.1, 0.1],
            membrane_stiffness: 0.5,
            membrane: Membrane::Triangles,
            bending_stiffness: 0.05,
            damping: 0.8,
            friction: 0.4,
            thickness: 0.004,
            self_collision: false,
            self_radius: 0.5,
            shock: 0.0,
            limit_rounds: 4,
            max_speed: 50.0,
            last_word: LastWord::Contact,
            substep_friction: false,
            coarse_vertices: 0,
            batched_sweeps: false,
            contact_weighted_bending: false,
            contact_weight: CONTACT_WEIGHT,
            keep_contact_side: false,
        }
    }
}

impl SolverSettings {
    /// Settings for a garment on the skinned avatar (the built-in scenes): the edge
    /// membrane, 16 substeps of two sweeps and friction 0.8. Measured on the walking
    /// avatar (2K T-shirt, 90 frames): the shirt stays on the body, where the defaults
    /// (triangle membrane, 4×2 sweeps, friction 0.4) let it slide off within 1.5 s.
    /// Two sweeps, not one: with one, a shirt that had settled for even one frame left
    /// 800 of its 4,094 triangles over the limit for the frame-end limit in mid-stride,
    /// and the 2K walk cost 8 to 10.5 ms/frame median (p95 16 to 21 ms) depending on the
    /// start; with two, 4.7 ms (p95 5.5 ms) from every start tried.
    pub fn on_avatar() -> SolverSettings {
        SolverSettings {
            membrane: Membrane::Edges,
            membrane_stiffness: 1.0,
            // Edge constraints alone crumple under load (measured on a hanging 2K sheet:
            // stretch 1.5 with bending 0.05, 0.08 with 0.5).
            bending_stiffness: 0.5,
            last_word: LastWord::Strain,
            friction: 0.8,
            substeps: 16,
            max_substeps: 64,
            iterations: 2,
            batched_sweeps: true,
            contact_weighted_bending: true,
            keep_contact_side: true,
            ..SolverSettings::default()
        }
    }

    /// Clamps absurd values into a safe range; returns the names of the fields clamped.
    pub fn sanitized(mut self) -> (SolverSettings, Vec<&'static str>) {
        let mut c = Vec::new();
        let d = SolverSettings::default();
        macro_rules! fix {
            ($f:ident, $ok:expr) => {
                if !$ok(self.$f) {
                    self.$f = d.$f;
                    c.push(stringify!($f));
                }
            };
        }
        fix!(dt, |v: f32| v.is_finite() && v > 0.0 && v <= 0.5);
        fix!(substeps, |v: u32| (1..=256).contains(&v));
        fix!(iterations, |v: u32| (1..=256).contains(&v));
        fix!(membrane_stiffness, |v: f32| (0.0..=1.0).contains(&v));
        fix!(bending_stiffness, |v: f32| (0.0..=1.0).contains(&v));
        fix!(damping, |v: f32| v.is_finite() && v >= 0.0);
        fix!(friction, |v: f32| v.is_finite() && v >= 0.0);
        fix!(thickness, |v: f32| v.is_finite() && (0.0..0.1).contains(&v));
        fix!(self_radius, |v: f32| v.is_finite() && v > 0.0 && v < 2.0);
        fix!(shock, |v: f32| (0.0..=1.0).contains(&v));
        fix!(contact_weight, |v: f32| v > 0.0 && v <= 1.0);
        fix!(limit_rounds, |v: u32| v <= 1000);
        fix!(max_speed, |v: f32| v.is_finite() && v > 0.0);
        fix!(coarse_vertices, |v: u32| v == 0
            || (50..=1_000_000).contains(&v));
        fix!(gravity, |v: [f32; 3]| v.iter().all(|x| x.is_finite()));
        fix!(strain_limit, |v: [f32; 2]| v[0].is_finite()
            && v[1].is_finite()
            && v[0] < 0.0
            && v[0] > -0.9
            && v[1] > 0.0
            && v[1] < 10.0);
        if self.max_substeps < self.substeps {
            self.max_substeps = self.substeps;
            c.push("max_substeps");
        }
        (self, c)
    }
}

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
/// The coarse level's stretch cap as a share of the upper strain limit. Walking 20K
/// shirt, 24 frames: at 1 (+10%) a third of the area ended over the limit, at 0.5 up to
/// 10% on some frames; at 0.25 and 0.1 most frames ended within it, a few at 0.1-0.6%.
const COARSE_STRETCH: f32 = 0.25;
/// Rest triangles with 2·area / (longest edge)² below this are slivers, left out of the
/// solver (an equilateral triangle is 0.87; the procedural garments' worst is 0.05).
pub const MIN_QUALITY: f32 = 1e-3;
/// Farthest a garment vertex may be from its nearest body vertex and still be tested
/// against it (m): deep enough for any penetration a frame can make, near enough that a
/// vertex hanging free is not tested against a far surface's tangent plane.
const DEEP_REACH: f32 = 0.1;

/// The pipeline stages, in order; `stages_ran` reports which ones executed.
pub const STAGES: [&str; 8] = [
    "predict",
    "collide_body",
    "project_constraints",
    "collide_self",
    "update_velocities",
    "measure_strain",
    "coarse_level",
    "fine_level",
];

/// Accumulated time per stage (seconds) and call counts.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimers {
    pub seconds: [f64; 8],
    pub calls: [u64; 8],
}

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
    hinges: Vec<Hinge>,
    /// Every mesh edge with its material rest length (top-down order): the stretch/shear
    /// distance constraints.
    edges: Vec<[u32; 2]>,
    edge_rest: Vec<f32>,
    /// The same edges and the hinges (as pairs d, c) in batches of four, for
    /// `batched_sweeps` (empty otherwise).
    edge_batches: distance::Batches,
    hinge_batches: distance::Batches,
    /// Positions, with the contact weights (w_solve) in the fourth lane, in the batched
    /// layout during the sweeps; `padded_w`: the true masses, for hinges that do not see
    /// contact.
    padded: distance::Padded,
    padded_w: Vec<f32>,
    /// Edges whose length can let a thin capsule pass between their ends.
    long_edges: Vec<[u32; 2]>,
    /// (η1, η2) per triangle from the last `measure_strain`.
    pub eta: Vec<[f32; 2]>,
    pub settings: SolverSettings,
    pub timers: StageTimers,
    pub stages_ran: [bool; 8],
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
    grid: MeshGrid,
    mesh_p0: Vec<Vec3>,
    mesh_p1: Vec<Vec3>,
    mesh_n: Vec<Vec3>,
    /// Per cloth vertex: nearest body-mesh vertex (MAX: none), searched on the grid at
    /// a frame's first substep and followed by a greedy walk over `mesh_adj` after that.
    mesh_near: Vec<u32>,
    /// Per vertex: the body point and normal its substep's first contact pass used
    /// ([`NO_PLANE`]: none); the sweeps' passes (same body, same substep fraction) read
    /// them here, in vertex order and without branches ([`Cloth::push_out_planes`]).
    mesh_plane: Vec<(Vec3, Vec3)>,
    /// Per vertex: where its last walk to the nearest body vertex was asked from, and
    /// by how much that walk's result won ([`collision::walk_nearest_margin`]; 0: walk
    /// again). Valid within a frame.
    walk_from: Vec<Vec3>,
    walk_margin: Vec<f32>,
    /// Body-mesh vertex adjacency (CSR), rebuilt when the body mesh's topology changes.
    mesh_adj_start: Vec<u32>,
    mesh_adj: Vec<u32>,
    mesh_tri_count: usize,
    /// True in a frame's first substep: the nearest body vertex is searched on the grid.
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
    mesh_cell: f32,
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
    /// Builds the simulation state of `g` (fabric density kg/m²).
    pub fn new(g: &Garment, density: f32, settings: SolverSettings) -> Cloth {
        let (settings, mut clamped) = settings.sanitized();
        let density = if density.is_finite() && density > 0.0 {
            density
        } else {
            0.15
        };
        let n = g.positions.len();
        // Gauss-Seidel order: top to bottom (by initial height), so one sweep carries the
        // support of a hanging garment (shoulders) down to the hem.
        // Slivers (rest quality under MIN_QUALITY) are left out of the solver: their F is
        // ill-conditioned (a 1e-4 sliver reads η = 2900 after a 0.1 mm wobble, and the
        // strain limit then flings its corners). Their edges stay, held by the triangles
        // beside them; their area, a 1e-4 share, is lost to the masses.
        let mut order: Vec<u32> = (0..g.triangles.len() as u32)
            .filter(|&t| {
                TriRest::new(g.tri_uv[t as usize]).is_some_and(|r| r.quality >= MIN_QUALITY)
            })
            .collect();
        let degenerate_triangles = g.triangles.len() - order.len();
        // The built shape, not where the garment happens to be: a fitted garment's order
        // and bending rest are those of the garment as made.
        let built = g.built_shape();
        let height = |t: u32| {
            let tri = g.triangles[t as usize];
            tri.iter().map(|&i| built[i as usize].y).sum::<f32>()
        };
        order.sort_by(|&a, &b| height(b).total_cmp(&height(a)));
        let mut tris = Vec::with_capacity(order.len());
        let mut rest = Vec::with_capacity(order.len());
        let mut uvs: Vec<[Vec2; 3]> = Vec::with_capacity(order.len());
        for &t in &order {
            let t = t as usize;
            tris.push(g.triangles[t]);
            rest.push(TriRest::new(g.tri_uv[t]).unwrap());
            uvs.push(g.tri_uv[t]);
        }
        let mut mass = vec![0.0f32; n];
        for (t, r) in tris.iter().zip(&rest) {
            for &i in t {
                mass[i as usize] += r.area * density / 3.0;
            }
        }
        let w = mass
            .iter()
            .map(|&m| if m > 0.0 { 1.0 / m } else { 0.0 })
            .collect();
        // Edges → triangles, for hinges and long edges (build time only). The slivers
        // count here: an edge only they had (on a border) stays a constraint.
        let (mut etris, mut euvs) = (tris.clone(), uvs.clone());
        for (t, tri) in g.triangles.iter().enumerate() {
            if TriRest::new(g.tri_uv[t]).is_some_and(|r| r.quality < MIN_QUALITY) {
                etris.push(*tri);
                euvs.push(g.tri_uv[t]);
            }
        }
        let (tris_all, uvs) = (etris, euvs);
        let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(tris_all.len() * 3);
        for (t, tri) in tris_all.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                edges.push((a.min(b), a.max(b), t as u32));
            }
        }
        edges.sort_unstable();
        let mut hinges = Vec::new();
        let mut lens = Vec::new();
        let mut edge_list = Vec::new();
        let mut i = 0;
        while i < edges.len() {
            let mut j = i + 1;
            while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
                j += 1;
            }
            let (a, b, t1) = edges[i];
            let len = {
                let tri = tris_all[t1 as usize];
                let ka = tri.iter().position(|&v| v == a).unwrap();
                let kb = tri.iter().position(|&v| v == b).unwrap();
                uvs[t1 as usize][ka].distance(uvs[t1 as usize][kb])
            };
            lens.push(len);
            edge_list.push([a, b]);
            if j - i == 2 {
                let t2 = edges[i + 1].2;
                if let Some(mut h) = flat_hinge(a, b, &tris_all, &uvs, t1 as usize, t2 as usize) {
                    // Bending keeps the garment's built dihedral (seams, the shoulder line,
                    // round tubes); a flat pattern's built shape is flat. Unfolding built
                    // folds to the flat material distance would fight the strain limits,
                    // since a cross-edge distance can also be met by stretching.
                    let across = built[h.c as usize].distance(built[h.d as usize]);
                    if across > 1e-9 && across < h.rest {
                        h.rest = across;
                    }
                    hinges.push(h);
                }
            }
            i = j;
        }
        let mean_edge = if lens.is_empty() {
            0.01
        } else {
            lens.iter().sum::<f32>() / lens.len() as f32
        };
        let self_col = settings.self_collision.then(|| {
            self_collision::SelfCollision::new(n, &tris, settings.self_radius * mean_edge)
        });
        // Only where the garment is well over the coarse level's size.
        let want_coarse =
            settings.coarse_vertices > 0 && 2 * n > 3 * settings.coarse_vertices as usize;
        let coarse = want_coarse
            .then(|| {
                let stretch = COARSE_STRETCH * settings.strain_limit[1];
                coarse::CoarseLevel::new(g, settings.coarse_vertices as usize, stretch)
            })
            .and_then(|r| r.map_err(|e| eprintln!("coarse level not built: {e}")).ok());
        if want_coarse && coarse.is_none() {
            clamped.push("coarse_vertices");
        }
        let ntri = tris.len();
        let mut vert_tri_start = vec![0u32; n + 1];
        for t in &tris {
            for &i in t {
                vert_tri_start[i as usize + 1] += 1;
            }
        }
        for i in 0..n {
            vert_tri_start[i + 1] += vert_tri_start[i];
        }
        let mut fill = vert_tri_start.clone();
        let mut vert_tris = vec![0u32; ntri * 3];
        for (k, t) in tris.iter().enumerate() {
            for &i in t {
                vert_tris[fill[i as usize] as usize] = k as u32;
                fill[i as usize] += 1;
            }
        }
        let mut edge_order: Vec<usize> = (0..edge_list.len()).collect();
        let ey = |e: &[u32; 2]| built[e[0] as usize].y + built[e[1] as usize].y;
        edge_order.sort_by(|&a, &b| ey(&edge_list[b]).total_cmp(&ey(&edge_list[a])));
        let edge_order = interleave(&edge_order, |k| edge_list[k]);
        let hinge_order: Vec<usize> = (0..hinges.len()).collect();
        let hinges: Vec<Hinge> = interleave(&hinge_order, |k| [hinges[k].c, hinges[k].d])
            .into_iter()
            .map(|k| hinges[k])
            .collect();
        let edges: Vec<[u32; 2]> = edge_order.iter().map(|&k| edge_list[k]).collect();
        let edge_rest: Vec<f32> = edge_order.iter().map(|&k| lens[k]).collect();
        let (edge_batches, hinge_batches) =
            if settings.batched_sweeps && settings.membrane == Membrane::Edges {
                let pairs: Vec<[u32; 2]> = hinges.iter().map(|h| [h.d, h.c]).collect();
                let rest: Vec<f32> = hinges.iter().map(|h| h.rest).collect();
                (
                    distance::Batches::new(&edges, &edge_rest, n),
                    distance::Batches::new(&pairs, &rest, n),
                )
            } else {
                Default::default()
            };
        let long_edges = edge_list
            .iter()
            .zip(&lens)
            .filter(|(_, &l)| l > 0.025)
            .map(|(e, _)| *e)
            .collect();
        Cloth {
            x: g.positions.clone(),
            v: vec![Vec3::ZERO; n],
            w,
            tris,
            tri_source: order,
            rest,
            hinges,
            edges,
            edge_rest,
            edge_batches,
            hinge_batches,
            padded: distance::Padded::default(),
            padded_w: Vec::new(),
            long_edges,
            eta: vec![[1.0, 1.0]; ntri],
            settings,
            timers: StageTimers::default(),
            stages_ran: [false; 8],
            nan_rollbacks: 0,
            clamped_settings: clamped,
            bad_collider_frames: 0,
            speed_clamps: 0,
            degenerate_triangles,
            x0: g.positions.clone(),
            contact: vec![(0.0, Vec3::ZERO, Vec3::ZERO); n],
            last_good_x: g.positions.clone(),
            last_good_v: vec![Vec3::ZERO; n],
            pre_final: vec![Vec3::ZERO; n],
            self_col,
            coarse,
            driver: None,
            caps0: Vec::new(),
            caps1: Vec::new(),
            near: vec![0; n],
            grid: MeshGrid::default(),
            mesh_p0: Vec::new(),
            mesh_p1: Vec::new(),
            mesh_n: Vec::new(),
            mesh_near: vec![u32::MAX; n],
            mesh_plane: vec![NO_PLANE; n],
            walk_from: vec![Vec3::ZERO; n],
            walk_margin: vec![0.0; n],
            mesh_adj_start: Vec::new(),
            mesh_adj: Vec::new(),
            mesh_tri_count: usize::MAX,
            grid_search: true,
            mesh_only: false,
            nsub: 1,
            limit_left: 0,
            rigid_jumps: 0,
            global: limit::GlobalLimit::default(),
            mesh_cell: 0.03,
            counts: CollisionCounts::default(),
            mean_edge,
            w_solve: vec![0.0; n],
            vert_tri_start,
            vert_tris,
            stamp: vec![0; ntri],
            stamp_gen: 0,
            active: Vec::with_capacity(ntri),
            next_active: Vec::with_capacity(ntri),
            last_substep: false,
        }
    }

    /// Garment `g` shown on the simulation of `coarse`, the same garment at fewer
    /// vertices, through `emb` (each of `g`'s vertices on a triangle of `coarse`; see
    /// [`embedded`]).
    pub fn embedded(
        g: &Garment,
        coarse: Garment,
        emb: crate::garment::resample::Embedding,
        density: f32,
        settings: SolverSettings,
    ) -> Cloth {
        let mut c = Cloth::new(g, density, settings);
        c.driver = Some(Box::new(embedded::Driver::new(
            coarse, emb, density, c.settings,
        )));
        c
    }

    pub fn vertex_count(&self) -> usize {
        self.x.len()
    }

    pub fn mean_edge(&self) -> f32 {
        self.mean_edge
    }

    /// Names of the stages that ran at least once.
    pub fn stage_names(&self) -> Vec<&'static str> {
        STAGES
            .iter()
            .zip(self.stages_ran)
            .filter(|(_, r)| *r)
            .map(|(s, _)| *s)
            .collect()
    }

    fn time<R>(&mut self, stage: usize, f: impl FnOnce(&mut Self) -> R) -> R {
        let t = Instant::now();
        let r = f(self);
        self.timers.seconds[stage] += t.elapsed().as_secs_f64();
        self.timers.calls[stage] += 1;
        self.stages_ran[stage] = true;
        r
    }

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
    fn follow_rigid_jump(&mut self, prev: &Colliders, cur: &Colliders) -> Option<Colliders> {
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

    fn prepare_mesh(&mut self, prev: &Colliders, cur: &Colliders) {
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
    fn broad_phase(&mut self, prev: &Colliders, cur: &Colliders, ncap: usize, dt: f32) {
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
    fn nearest_body_vertex(&mut self, i: usize, q: Vec3) -> Option<u32> {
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
    fn push_out_planes(&mut self) -> u64 {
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
    fn substep_friction(&mut self) {
        let mu = self.settings.friction;
        let resting = self.settings.thickness;
        for ((x, x0), &(depth, n, disp)) in self.x.iter_mut().zip(&self.x0).zip(&self.contact) {
            if depth > 0.0 && depth < resting {
                collision::apply_friction(x, *x0, n, disp, depth, mu);
            }
        }
    }

    /// Long edges over thin capsules: push both ends out where the edge's midsection pierces.
    fn collide_edges(&mut self) {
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

    /// Stage 3: Gauss-Seidel sweeps: membrane + strain limit, bending, body contact.
    pub fn project_constraints(&mut self, s1: f32) {
        let lim = self.settings.strain_limit;
        let lo = 1.0 + lim[0];
        let hi = 1.0 + lim[1];
        let k_mem = self.settings.membrane_stiffness;
        let k_bend = self.settings.bending_stiffness;
        let batched = !self.edge_batches.is_empty();
        let bend_on_contact = self.settings.contact_weighted_bending;
        if batched && k_bend > 0.0 && !bend_on_contact {
            distance::padded_weights(&self.w, &mut self.padded_w);
        }
        for it in 0..self.settings.iterations {
            if batched {
                // Contact changed w_solve since the last sweep: the contact weights travel
                // with the positions.
                self.padded.load_weighted(&self.x, &self.w_solve);
                distance::project_lane_weights(&mut self.padded, &self.edge_batches, k_mem);
            } else {
                match self.settings.membrane {
                    Membrane::Triangles => project_triangles(
                        &mut self.x,
                        &self.w_solve,
                        &self.tris,
                        &self.rest,
                        lo,
                        hi,
                        k_mem,
                    ),
                    Membrane::Edges => project_edges(
                        &mut self.x,
                        &self.w_solve,
                        &self.edges,
                        &self.edge_rest,
                        k_mem,
                    ),
                }
            }
            if let Some(c) = &mut self.coarse {
                if batched {
                    self.padded.store(&mut self.x);
                }
                // Its own stage, inside project_constraints' timer: taken off there so
                // that the shares add up.
                let t = Instant::now();
                c.correct(&mut self.x, &self.w);
                let dt = t.elapsed().as_secs_f64();
                self.timers.seconds[6] += dt;
                self.timers.seconds[2] -= dt;
                self.timers.calls[6] += 1;
                self.stages_ran[6] = true;
                if batched {
                    self.padded.load_weighted(&self.x, &self.w_solve);
                }
            }
            if k_bend > 0.0 {
                if batched && bend_on_contact {
                    distance::project_lane_weights(&mut self.padded, &self.hinge_batches, k_bend);
                } else if batched {
                    distance::project(
                        &mut self.padded,
                        &self.padded_w,
                        &self.hinge_batches,
                        k_bend,
                    );
                } else {
                    let w = if bend_on_contact {
                        &self.w_solve
                    } else {
                        &self.w
                    };
                    project_hinges(&mut self.x, w, &self.hinges, k_bend);
                }
            }
            if batched {
                self.padded.store(&mut self.x);
            }
            // Contact last in each sweep, so the sweep ends collision-free; the last
            // sweep first re-limits strain on the violating triangles and their
            // neighbours until none is left (bounded), so both hold at the end.
            if it + 1 == self.settings.iterations {
                self.limit_strain_active(self.settings.limit_rounds);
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
    fn neighbourhood(&mut self, seed: &[u32], rings: u32) -> Vec<u32> {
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
    fn limit_rounds_from_active(&mut self, rounds: u32) -> usize {
        let lim = self.settings.strain_limit;
        let (lo, hi) = (1.0 + lim[0], 1.0 + lim[1]);
        let (lo_t, hi_t) = (
            lo + 0.002 * lim[0].abs().min(0.5),
            hi - 0.002 * lim[1].min(0.5),
        );
        let tol = 1e-4;
        let shock = self.settings.shock;
        for _ in 0..rounds {
            if self.active.is_empty() {
                break;
            }
            self.active.sort_unstable(); // solver order: top to bottom
            for &k in &self.active {
                let k = k as usize;
                project_one_biased(
                    &mut self.x,
                    &self.w_solve,
                    &self.tris[k],
                    &self.rest[k],
                    lo_t,
                    hi_t,
                    0.0,
                    shock,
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

    /// Stage 4: self-collision.
    pub fn collide_self(&mut self) {
        if let Some(sc) = &mut self.self_col {
            self.counts.self_contacts += sc.solve(&mut self.x, &self.x0, &self.w);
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

    /// Vertices deeper than `tol` inside the body ([`Colliders::depth_inside`]).
    pub fn penetrating_vertices(&self, c: &Colliders, tol: f32) -> usize {
        self.x.iter().filter(|&&x| c.depth_inside(x) > tol).count()
    }
}

/// Reorders `order` (constraints between vertex pairs) so that no constraint shares a
/// vertex with the [`INTERLEAVE_GAP`] before it, taking each from the next
/// [`INTERLEAVE_WINDOW`] of the original order (which stays roughly as it was: top to
/// bottom). Consecutive Gauss-Seidel projections on a shared vertex wait for each other
/// (sqrt and divide latency); independent ones overlap.
/// The body a frame moves between: `prev` → `cur` where both are valid and alike; else
/// `cur` held still, or, when `cur` is bad too, the last body held (nothing to collide
/// against is worse than a frame of stale body). `true`: a bad frame, to be counted.
fn usable_colliders<'a>(
    prev: &'a Colliders,
    cur: &'a Colliders,
) -> (&'a Colliders, &'a Colliders, bool) {
    if prev.is_valid() && cur.is_valid() && prev.capsules.len() == cur.capsules.len() {
        (prev, cur, false)
    } else if cur.is_valid() {
        (cur, cur, true)
    } else {
        (prev, prev, true)
    }
}

fn interleave(order: &[usize], pair: impl Fn(usize) -> [u32; 2]) -> Vec<usize> {
    let mut out = Vec::with_capacity(order.len());
    let mut pending: std::collections::VecDeque<usize> = std::collections::VecDeque::new();
    let mut next = 0;
    while out.len() < order.len() {
        while pending.len() < INTERLEAVE_WINDOW && next < order.len() {
            pending.push_back(order[next]);
            next += 1;
        }
        let recent = &out[out.len().saturating_sub(INTERLEAVE_GAP)..];
        let free = |k: usize| {
            let [a, b] = pair(k);
            recent.iter().all(|&r: &usize| {
                let [c, d] = pair(r);
                a != c && a != d && b != c && b != d
            })
        };
        let pick = pending.iter().position(|&k| free(k)).unwrap_or(0);
        if let Some(k) = pending.remove(pick) {
            out.push(k);
        }
    }
    out
}

const INTERLEAVE_WINDOW: usize = 32;
const INTERLEAVE_GAP: usize = 3;

/// A walk is skipped while the query moved less than this share of its margin: half
/// would be exact in exact arithmetic; the rest covers rounding.
pub(crate) const WALK_SKIP: f32 = 0.45;

/// A vertex without a body plane: its signed distance to it is NaN, which
/// [`Cloth::push_out_planes`] takes as no contact.
const NO_PLANE: (Vec3, Vec3) = (Vec3::NAN, Vec3::ZERO);

/// Stretch/shear: Gauss-Seidel distance constraints on every edge toward its material
/// rest length (PBD with stiffness `k` per sweep; small substeps make it stiff).
fn project_edges(x: &mut [Vec3], w: &[f32], edges: &[[u32; 2]], rest: &[f32], k: f32) {
    for (e, &l0) in edges.iter().zip(rest) {
        project_pair(x, w, e[0] as usize, e[1] as usize, l0, k);
    }
}

/// Bending as distance constraints across each hinge, one at a time (see [`distance`]
/// for the batched sweep).
fn project_hinges(x: &mut [Vec3], w: &[f32], hinges: &[Hinge], k_bend: f32) {
    for hg in hinges {
        project_pair(x, w, hg.d as usize, hg.c as usize, hg.rest, k_bend);
    }
}

/// One distance constraint: i and j moved toward `l0` apart by the share `k`, in
/// proportion to their inverse masses.
#[inline(always)]
fn project_pair(x: &mut [Vec3], w: &[f32], i: usize, j: usize, l0: f32, k: f32) {
    let ws = w[i] + w[j];
    if ws <= 0.0 {
        return;
    }
    let d = x[j] - x[i];
    let l = d.length();
    if l < 1e-9 {
        return;
    }
    let corr = d * (k * (l - l0) / (l * ws));
    x[i] += corr * w[i];
    x[j] -= corr * w[j];
}

/// The membrane + strain-limit kernel (Gauss-Seidel over triangles).
#[allow(clippy::too_many_arguments)]
fn project_triangles(
    x: &mut [Vec3],
    w: &[f32],
    tris: &[[u32; 3]],
    rest: &[TriRest],
    lo: f32,
    hi: f32,
    k_mem: f32,
) {
    for (t, r) in tris.iter().zip(rest) {
        project_one(x, w, t, r, lo, hi, k_mem);
    }
}

/// One triangle: F' = U clamp(Σ) Vᵀ pulled toward the rotation by `k_mem`, positions
/// rebuilt about the mass-weighted centroid. Pinned corners (w = 0) do not move.
#[inline(always)]
fn project_one(x: &mut [Vec3], w: &[f32], t: &[u32; 3], r: &TriRest, lo: f32, hi: f32, k_mem: f32) {
    project_one_biased(x, w, t, r, lo, hi, k_mem, 0.0)
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn project_one_biased(
    x: &mut [Vec3],
    w: &[f32],
    t: &[u32; 3],
    r: &TriRest,
    lo: f32,
    hi: f32,
    k_mem: f32,
    shock: f32,
) {
    let (i0, i1, i2) = (t[0] as usize, t[1] as usize, t[2] as usize);
    let (p0, p1, p2) = (x[i0], x[i1], x[i2]);
    let (f0, f1) = r.deformation(p1 - p0, p2 - p0);
    let (s1, s2, v1) = strain::svd32(f0, f1);
    let c1 = s1.clamp(lo, hi);
    let c2 = s2.clamp(lo, hi);
    let t1 = c1 + k_mem * (1.0 - c1);
    let t2 = c2 + k_mem * (1.0 - c2);
    if (t1 - s1).abs() < 1e-6 && (t2 - s2).abs() < 1e-6 {
        return;
    }
    if s1 < 1e-6 {
        return; // collapsed to a point: nothing to orient by
    }
    let v2 = v1.perp();
    // U columns: u1 = F v1 / σ1, u2 = F v2 / σ2 (or ⟂ u1 when σ2 vanishes).
    let fv1 = f0 * v1.x + f1 * v1.y;
    let fv2 = f0 * v2.x + f1 * v2.y;
    let u1 = fv1 / s1;
    let mut u2 = fv2 - u1 * u1.dot(fv2);
    let l2 = u2.length();
    u2 = if l2 > 1e-7 * s1 {
        u2 / l2
    } else {
        u1.any_orthonormal_vector()
    };
    // F' = t1 u1 v1ᵀ + t2 u2 v2ᵀ; goal_i = c + F' (X_i - X̄), mass-weighted.
    let a1 = u1 * t1;
    let a2 = u2 * t2;
    let fp = |m: Vec2| a1 * (v1.dot(m)) + a2 * (v2.dot(m));
    let (w0, w1, w2) = (w[i0], w[i1], w[i2]);
    let m0 = if w0 > 0.0 { 1.0 / w0 } else { 1e8 };
    let m1 = if w1 > 0.0 { 1.0 / w1 } else { 1e8 };
    let m2 = if w2 > 0.0 { 1.0 / w2 } else { 1e8 };
    let mt = 1.0 / (m0 + m1 + m2);
    let c = (p0 * m0 + p1 * m1 + p2 * m2) * mt;
    let xb = (r.x1 * m1 + r.x2 * m2) * mt;
    let (g0, g1, g2) = (c + fp(-xb), c + fp(r.x1 - xb), c + fp(r.x2 - xb));
    // Shock propagation along gravity: shift the goal shape (a rigid translation, so the
    // shape is unchanged) toward keeping the highest corner in place, so a top-down sweep
    // carries a hanging garment's support to the hem instead of halving it per row.
    let shift = if shock > 0.0 && r.quality > 0.25 {
        let (gt, xt) = if p0.y >= p1.y && p0.y >= p2.y {
            (g0, p0)
        } else if p1.y >= p2.y {
            (g1, p1)
        } else {
            (g2, p2)
        };
        // Only where the support is pulled down by the hanging cloth (a stretched
        // triangle whose top corner would be dragged downward).
        let d = gt - xt;
        if s1 > hi && d.y < 0.0 {
            d * shock
        } else {
            Vec3::ZERO
        }
    } else {
        Vec3::ZERO
    };
    if w0 > 0.0 {
        x[i0] = g0 - shift;
    }
    if w1 > 0.0 {
        x[i1] = g1 - shift;
    }
    if w2 > 0.0 {
        x[i2] = g2 - shift;
    }
}

/// The flat rest distance between the vertices opposite edge (a, b) of triangles t1, t2:
/// t2's chart is laid next to t1's across the shared edge.
fn flat_hinge(
    a: u32,
    b: u32,
    tris: &[[u32; 3]],
    uvs: &[[Vec2; 3]],
    t1: usize,
    t2: usize,
) -> Option<Hinge> {
    let find = |t: usize, v: u32| tris[t].iter().position(|&q| q == v);
    let other = |t: usize| tris[t].iter().copied().find(|&q| q != a && q != b);
    let (c, d) = (other(t1)?, other(t2)?);
    let (a1, b1, c1) = (
        uvs[t1][find(t1, a)?],
        uvs[t1][find(t1, b)?],
        uvs[t1][find(t1, c)?],
    );
    let (a2, b2, d2) = (
        uvs[t2][find(t2, a)?],
        uvs[t2][find(t2, b)?],
        uvs[t2][find(t2, d)?],
    );
    let e1 = b1 - a1;
    let e2 = b2 - a2;
    let (l1, l2) = (e1.length(), e2.length());
    if l1 < 1e-9 || l2 < 1e-9 {
        return None;
    }
    // d in t2's edge frame: along-edge and across-edge coordinates.
    let dir2 = e2 / l2;
    let rel = d2 - a2;
    let along = rel.dot(dir2) * (l1 / l2);
    let across = rel.perp_dot(dir2).abs();
    let dir1 = e1 / l1;
    let nrm = dir1.perp();
    // c is on one side of the edge in t1's chart: put d on the other.
    let side_c = (c1 - a1).dot(nrm);
    let dpos = a1 + dir1 * along - nrm * side_c.signum() * across;
    let rest = c1.distance(dpos);
    (rest.is_finite() && rest > 1e-9).then_some(Hinge { c, d, rest })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hinge_of_a_flat_square_has_the_diagonal_as_rest_length() {
        let g = crate::garment::procedural::sheet(2, 1.0, Vec3::ZERO);
        let c = Cloth::new(&g, 0.2, SolverSettings::default());
        assert_eq!(c.hinges.len(), 1);
        assert!((c.hinges[0].rest - 2f32.sqrt()).abs() < 1e-5);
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
        let rests = |c: &Cloth| {
            c.hinges
                .iter()
                .map(|h| (h.c, h.d, h.rest))
                .collect::<Vec<_>>()
        };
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
                assert!(plain.edges.iter().any(|e| e[0] == a && e[1] == b));
            }
        }
        assert!(plain.w.iter().all(|w| w.is_finite() && *w > 0.0));
    }

    #[test]
    fn a_shirts_edges_and_hinges_go_into_nearly_full_batches_of_four_where_asked() {
        use crate::garment::procedural::{build, GarmentKind};
        use crate::garment::Grade;
        use crate::measurements::{Measurements, Preset};
        let m = Measurements::preset(Preset::Standard);
        let g = build(GarmentKind::Tshirt, Grade::M, &m, 2000).unwrap();
        let c = Cloth::new(&g, 0.15, SolverSettings::on_avatar());
        let edges = c.edge_batches.pairs().count();
        let hinges = c.hinge_batches.pairs().count();
        assert_eq!((edges, hinges), (c.edges.len(), c.hinges.len()));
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
        let plain = SolverSettings {
            batched_sweeps: false,
            ..SolverSettings::on_avatar()
        };
        let c = Cloth::new(&g, 0.15, plain);
        assert!(c.edge_batches.is_empty() && c.hinge_batches.is_empty());
    }

    #[test]
    fn absurd_settings_are_clamped_and_named() {
        let s = SolverSettings {
            dt: f32::NAN,
            iterations: 0,
            coarse_vertices: 10,
            ..Default::default()
        };
        let (s, c) = s.sanitized();
        assert_eq!(s.dt, 1.0 / 30.0);
        assert_eq!(s.coarse_vertices, 0);
        assert!(c.contains(&"dt") && c.contains(&"iterations") && c.contains(&"coarse_vertices"));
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
            let s = SolverSettings {
                substep_friction: true,
                ..SolverSettings::on_avatar()
            };
            let mut c = Cloth::new(&g, 0.2, s);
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
            let j = plain.mesh_near[i];
            if j == u32::MAX || plain.w[i] == 0.0 {
                continue;
            }
            let (p, n) = plain.mesh_plane[i];
            let sd = (plain.x[i] - p).dot(n);
            if sd < th {
                let depth = th - sd;
                plain.x[i] += n * depth;
                plain.w_solve[i] = plain.w[i] * plain.settings.contact_weight;
                let j = j as usize;
                let disp = (plain.mesh_p1[j] - plain.mesh_p0[j]) / plain.nsub as f32;
                plain.contact[i] = (depth, n, disp);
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
        let g = crate::garment::procedural::sheet(30, 1.0, Vec3::ZERO);
        let with = |coarse_vertices| {
            let s = SolverSettings {
                coarse_vertices,
                ..Default::default()
            };
            Cloth::new(&g, 0.2, s)
        };
        // 900 vertices: a 600-vertex level is not worth it, a 300-vertex one is.
        let (big, small) = (with(600), with(300));
        assert!(big.coarse.is_none() && big.clamped_settings.is_empty());
        assert!(small.coarse.as_ref().is_some_and(|c| c.vertices <= 300));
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
            project_one(&mut x, &w, &[0, 1, 2], &r, 0.9, 1.1, 0.0);
            let (s1, s2) = strain::principal_stretches(&r, x[0], x[1], x[2]);
            assert!(s1 <= 1.1 + 1e-3 && s2 >= 0.9 - 1e-3, "{s1} {s2}");
        }
    }
}
