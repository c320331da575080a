//! Solver settings (a scene's `[solver]` table): ten numbers, and named presets that a
//! scene picks. What used to be switched on and off per scene kind is fixed in the
//! solver, chosen by measurement (docs/solver.md).

use serde::{Deserialize, Serialize};

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// The frame's time step (s): a stream's frames may come at any other interval, the
    /// substeps keep their length (`dt / substeps`) and their number follows the time.
    pub dt: f32,
    /// Substeps per `dt` (at least; more where a capsule body moves fast).
    pub substeps: u32,
    /// Constraint sweeps per substep.
    pub iterations: u32,
    pub gravity: [f32; 3],
    /// Strain limits (lo, hi) on η − 1, e.g. [-0.1, 0.1].
    pub strain_limit: [f32; 2],
    /// Share (0..1) per sweep of the bending correction across each interior edge.
    pub bending: f32,
    /// Velocity damping, 1/s.
    pub damping: f32,
    /// Coulomb friction against the body.
    pub friction: f32,
    /// Cloth thickness (offset from the body surface), metres.
    pub thickness: f32,
    /// Self-collision on/off.
    pub self_collision: bool,
}

/// Named settings a scene, the fit or a benchmark picks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SolverPreset {
    /// A garment on a moving body at interactive rate: 16 substeps of two sweeps per
    /// 1/30 s frame.
    Realtime,
    /// The garment fitted onto a body (quasi-static): 24 substeps of six sweeps,
    /// velocity halving every frame.
    Fit,
    /// Converged: four times the substeps and sweeps of `realtime` (the error
    /// reference of `bench accuracy`).
    Reference,
}

impl SolverPreset {
    pub const ALL: [SolverPreset; 3] = [
        SolverPreset::Realtime,
        SolverPreset::Fit,
        SolverPreset::Reference,
    ];
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings::preset(SolverPreset::Realtime)
    }
}

impl SolverSettings {
    /// The settings of `p`.
    pub fn preset(p: SolverPreset) -> SolverSettings {
        let realtime = SolverSettings {
            dt: 1.0 / 30.0,
            substeps: 16,
            iterations: 2,
            gravity: [0.0, -9.81, 0.0],
            strain_limit: [-0.1, 0.1],
            // Edge constraints alone crumple under load (measured on a hanging 2K sheet:
            // stretch 1.5 with bending 0.05, 0.08 with 0.5).
            bending: 0.5,
            damping: 0.8,
            friction: 0.8,
            thickness: 0.004,
            self_collision: false,
        };
        match p {
            SolverPreset::Realtime => realtime,
            SolverPreset::Fit => SolverSettings {
                // Measured through the fit pipeline (standard → slim, T-shirt M, 1,386
                // vertices): 24 substeps of 6 sweeps kept 99.97% of the triangles within
                // the limits and the area within +0.3%; 4 x 2 let a hanging shirt sag
                // 15 cm (+10% area).
                substeps: 24,
                iterations: 6,
                // A fit is quasi-static: velocity halves every frame (the scenes' 0.8/s
                // take 26 frames), so the drape depends less on where it started (a
                // garment moved 3 mm before the fit ended 4.0-6.5 mm RMS from the unmoved
                // fit, against 8.3-9.2 at 0.8/s).
                damping: 20.0,
                ..realtime
            },
            SolverPreset::Reference => SolverSettings {
                substeps: 64,
                iterations: 8,
                ..realtime
            },
        }
    }

    /// The settings a body in motion is simulated with (the built-in scenes).
    pub fn on_avatar() -> SolverSettings {
        SolverSettings::preset(SolverPreset::Realtime)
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
        fix!(bending, |v: f32| (0.0..=1.0).contains(&v));
        fix!(damping, |v: f32| v.is_finite() && v >= 0.0);
        fix!(friction, |v: f32| v.is_finite() && v >= 0.0);
        fix!(thickness, |v: f32| v.is_finite() && (0.0..0.1).contains(&v));
        fix!(gravity, |v: [f32; 3]| v.iter().all(|x| x.is_finite()));
        fix!(strain_limit, |v: [f32; 2]| v[0].is_finite()
            && v[1].is_finite()
            && v[0] < 0.0
            && v[0] > -0.9
            && v[1] > 0.0
            && v[1] < 10.0);
        (self, c)
    }
}
