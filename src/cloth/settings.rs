//! Solver settings (a scene's `[solver]` table): the membrane model, what a frame ends
//! on, and the clamps that keep absurd values out of the solver.

use super::CONTACT_WEIGHT;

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
