//! Scenes: body + motion + garment + fabric + solver settings + features, from TOML (serde)
//! or built in by name. What a scene does not need is not built: no leg capsules for a
//! T-shirt, no spatial hash without self-collision, no strain stage when `strain_map`
//! is off; the run reports which stages ran.
//!
//! A scene is what to run; the moving body is [`crate::motion`], the live sim's stages
//! [`crate::drive`], and the offline run frame by frame [`crate::simulate`].

use crate::cloth::{Cloth, SolverPreset, SolverSettings};
use crate::garment::procedural::GarmentKind;
use crate::garment::{fabric::Fabric, Garment, Grade};
use crate::measurements::{Measurements, Preset, RestPose};
use crate::skeleton::Joint;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Why a scene could not be loaded or prepared.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Toml {
        path: PathBuf,
        source: Box<toml::de::Error>,
    },
    #[error("unknown built-in scene `{0}` (see `tryon simulate --list-scenes`)")]
    Unknown(String),
    #[error("scene `{scene}`: field `{field}`: {what}")]
    Field {
        scene: String,
        field: &'static str,
        what: String,
    },
    #[error(transparent)]
    Garment(#[from] crate::garment::GarmentError),
}

pub type Result<T> = std::result::Result<T, SceneError>;

/// `[body]` of a scene.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct BodySpec {
    pub preset: Preset,
    /// Overrides the preset.
    pub measurements: Option<Measurements>,
    /// "walk" (the parametric avatar moved by the checked-in walk recording),
    /// "walk-capsules" (the analytic capsule walk) or "static".
    pub motion: String,
    /// Leg capsules; default: only when the garment covers the legs.
    pub legs: Option<bool>,
    /// A body mesh (OBJ; MakeHuman `base.obj` is read in decimetres) used as a static
    /// mesh collider instead of the capsule body.
    pub file: Option<PathBuf>,
}

impl Default for BodySpec {
    fn default() -> Self {
        BodySpec {
            preset: Preset::Standard,
            measurements: None,
            motion: "walk".into(),
            legs: None,
            file: None,
        }
    }
}

/// `[garment]` of a scene.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct GarmentSpec {
    /// tshirt | long-sleeve | pants | skirt (procedural), ignored when `file` is set.
    pub kind: String,
    pub grade: String,
    /// Target vertex count: a procedural garment is cut at it, a garment file with more
    /// vertices is downsampled to it ([`crate::garment::downsample`]).
    pub vertices: usize,
    /// A garment file: Berkeley combined OBJ, `-m.obj` (paired with `-w.obj`), MakeHuman
    /// `.mhclo`, or a plain OBJ.
    pub file: Option<PathBuf>,
    /// "default" or a Berkeley `Materials/*.json` file.
    pub fabric: String,
    /// Shown refined: every simulated triangle split into `refine`² (1: as simulated).
    /// The solver runs on the garment at `vertices`; the refined mesh follows it exactly
    /// and gets its own body contact and strain limit ([`crate::cloth::embedded`]), so
    /// it ends each frame outside the body and within the limits at its own resolution.
    /// Folds finer than the simulated mesh are left out.
    pub refine: u32,
}

impl Default for GarmentSpec {
    fn default() -> Self {
        GarmentSpec {
            kind: "tshirt".into(),
            grade: "M".into(),
            vertices: 2000,
            file: None,
            fabric: "default".into(),
            refine: 1,
        }
    }
}

/// Optional features.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct Features {
    pub self_collision: bool,
    pub strain_map: bool,
    /// The sim starts the default garment (procedural T-shirt, grade M) the way a try-on
    /// session does: made for the standard body and fitted onto the user's avatar by the
    /// paper's pipeline (`fit::fit_default_scene`), rather than cut for the user's body.
    /// Only where the user's measurements differ from the standard body's.
    pub fit_start: bool,
}

impl Default for Features {
    fn default() -> Self {
        Features {
            self_collision: false,
            strain_map: true,
            fit_start: true,
        }
    }
}

/// A scene file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct Scene {
    pub name: String,
    pub frames: usize,
    pub body: BodySpec,
    pub garment: GarmentSpec,
    pub solver: SolverSettings,
    pub features: Features,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            name: "scene".into(),
            frames: 90,
            body: BodySpec::default(),
            garment: GarmentSpec::default(),
            solver: SolverSettings::on_avatar(),
            features: Features::default(),
        }
    }
}

/// Names of the built-in scenes.
pub const BUILTIN: &[&str] = &[
    "tshirt-walk",
    "tshirt-walk-self",
    "tshirt-20k-walk",
    "tshirt-20k-embedded",
    "tshirt-300-static",
    "long-sleeve-walk",
    "pants-walk",
    "skirt-walk",
];

impl Scene {
    pub fn builtin(name: &str) -> Result<Scene> {
        let mut s = Scene {
            name: name.into(),
            ..Default::default()
        };
        match name {
            "tshirt-walk" => {}
            "tshirt-walk-self" => {
                s.features.self_collision = true;
                s.solver.self_collision = true;
            }
            "tshirt-20k-walk" => {
                s.garment.vertices = 20_000;
                s.frames = 60;
                // One sweep: with two the 20K walk cost 1,050 ms/frame against 237 (its
                // frame-end limit then works on more violators, not fewer, as on the 2K).
                s.solver.iterations = 1;
            }
            "tshirt-20k-embedded" => {
                // The 2K walk shown at 18.6K vertices (each triangle split in 9), with the
                // fine mesh's own contact and strain limit (`cloth::embedded`).
                s.frames = 60;
                s.garment.refine = 3;
            }
            "tshirt-300-static" => {
                s.garment.vertices = 300;
                s.body.motion = "static".into();
            }
            "long-sleeve-walk" => s.garment.kind = "long-sleeve".into(),
            "pants-walk" => s.garment.kind = "pants".into(),
            "skirt-walk" => s.garment.kind = "skirt".into(),
            _ => return Err(SceneError::Unknown(name.into())),
        }
        Ok(s)
    }

    pub fn from_file(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.into(),
            source,
        })?;
        let toml_err = |source| SceneError::Toml {
            path: path.into(),
            source: Box::new(source),
        };
        let mut table: toml::Table = toml::from_str(&text).map_err(toml_err)?;
        // A `[solver]` table picks a preset (`preset = "realtime"`, the default; see
        // `cloth::Preset`) and names the fields it changes from it.
        if let Some(toml::Value::Table(user)) = table.get("solver") {
            let mut user = user.clone();
            let preset = match user.remove("preset") {
                None => SolverPreset::Realtime,
                Some(v) => {
                    let name = v.as_str().unwrap_or_default().to_string();
                    <SolverPreset as clap::ValueEnum>::from_str(&name, true).map_err(|_| {
                        SceneError::Field {
                            scene: path.display().to_string(),
                            field: "solver.preset",
                            what: format!("`{name}` is not one of realtime, fit, reference"),
                        }
                    })?
                }
            };
            if let Ok(mut base) = toml::Table::try_from(SolverSettings::preset(preset)) {
                base.extend(user);
                table.insert("solver".into(), toml::Value::Table(base));
            }
        }
        let mut s: Scene = table.try_into().map_err(toml_err)?;
        // Relative garment/body/fabric paths: next to the scene file, then under the
        // assets folder (`--assets`, `TRYON_ASSETS`).
        let base = path.parent().unwrap_or(Path::new("."));
        for p in [&mut s.garment.file, &mut s.body.file]
            .into_iter()
            .flatten()
        {
            if p.is_relative() && !p.exists() {
                let found = crate::assets::resolve_relative(p, Some(base));
                *p = if found.exists() {
                    found
                } else {
                    base.join(&*p)
                };
            }
        }
        if s.garment.fabric != "default" && Path::new(&s.garment.fabric).is_relative() {
            let cand = crate::assets::resolve_relative(Path::new(&s.garment.fabric), Some(base));
            if cand.exists() {
                s.garment.fabric = cand.to_string_lossy().into();
            }
        }
        s.solver.self_collision |= s.features.self_collision;
        s.features.self_collision = s.solver.self_collision;
        Ok(s)
    }

    /// A built-in name or a `.toml` path; `tshirt` and `default` are `tshirt-walk`.
    pub fn resolve(name_or_path: &str) -> Result<Scene> {
        if name_or_path.ends_with(".toml") || Path::new(name_or_path).is_file() {
            Scene::from_file(Path::new(name_or_path))
        } else {
            Scene::builtin(match name_or_path {
                "tshirt" | "default" => "tshirt-walk",
                other => other,
            })
        }
    }

    /// The error for a bad value of `field` (`garment.kind`, `body.motion`, ...).
    pub fn field_error(&self, field: &'static str, what: String) -> SceneError {
        SceneError::Field {
            scene: self.name.clone(),
            field,
            what,
        }
    }

    pub fn measurements(&self) -> Result<Measurements> {
        let m = self
            .body
            .measurements
            .unwrap_or_else(|| Measurements::preset(self.body.preset));
        m.validate()
            .map_err(|e| self.field_error("body.measurements", e.to_string()))?;
        Ok(m)
    }

    /// Builds or loads the garment.
    pub fn garment(&self) -> Result<Garment> {
        let m = self.measurements()?;
        if let Some(f) = &self.garment.file {
            let mut g = crate::garment::load(f, self.body.file.as_deref())?;
            if g.vertex_count() > self.garment.vertices {
                g = crate::garment::downsample::downsample(&g, self.garment.vertices)?;
            }
            if self.body.file.is_none() && !crate::garment::obj::is_tryon_obj(f) {
                place_on_body(&mut g, &m);
            }
            return Ok(g);
        }
        let kind = GarmentKind::parse(&self.garment.kind).ok_or_else(|| {
            self.field_error(
                "garment.kind",
                format!(
                    "`{}` is not one of tshirt, long-sleeve, pants, skirt",
                    self.garment.kind
                ),
            )
        })?;
        let grade = Grade::parse(&self.garment.grade).ok_or_else(|| {
            self.field_error(
                "garment.grade",
                format!("`{}` is not one of S, M, L, XL", self.garment.grade),
            )
        })?;
        Ok(crate::garment::procedural::build(
            kind,
            grade,
            &m,
            self.garment.vertices,
        )?)
    }

    pub fn fabric(&self) -> Result<Fabric> {
        if self.garment.fabric == "default" {
            Ok(Fabric::default())
        } else {
            Ok(Fabric::load(Path::new(&self.garment.fabric))?)
        }
    }

    /// True when the sim should start from the fitted standard garment (see
    /// [`Features::fit_start`]) for a body of measurements `m`.
    pub fn fits_default_garment(&self, m: &Measurements) -> bool {
        self.features.fit_start
            && self.garment.file.is_none()
            && self.body.file.is_none()
            && GarmentKind::parse(&self.garment.kind) == Some(GarmentKind::Tshirt)
            && Grade::parse(&self.garment.grade) == Some(Grade::M)
            && *m != Measurements::preset(crate::measurements::Preset::Standard)
    }

    /// Does the garment reach the legs?
    pub fn needs_legs(&self) -> bool {
        self.body.legs.unwrap_or_else(|| {
            self.garment.file.is_some()
                || matches!(
                    GarmentKind::parse(&self.garment.kind),
                    Some(GarmentKind::Pants | GarmentKind::Skirt)
                )
        })
    }

    /// The solver settings a run of this scene uses: the `[solver]` table (its preset and
    /// the fields it names), with self-collision where the features ask for it and the
    /// fabric's bending stiffness.
    pub fn cloth_settings(&self, fabric: &Fabric) -> SolverSettings {
        let mut settings = self.solver;
        settings.self_collision |= self.features.self_collision;
        fabric.apply(&mut settings);
        settings
    }

    /// The garment shown and its simulation, for garment `g` (the scene's own, or one
    /// fitted onto the avatar): `g` itself, or `g` refined ([`GarmentSpec::refine`]) and
    /// shown on `g`'s simulation ([`Cloth::embedded`]).
    pub fn cloth(&self, g: Garment, fabric: &Fabric) -> Result<(Garment, Cloth)> {
        let settings = self.cloth_settings(fabric);
        if !(1..=8).contains(&self.garment.refine) {
            return Err(self.field_error(
                "garment.refine",
                format!("{} is outside 1..8", self.garment.refine),
            ));
        }
        if self.garment.refine == 1 {
            let c = Cloth::new(&g, fabric.density, settings);
            return Ok((g, c));
        }
        let (fine, emb) = crate::garment::resample::subdivide(&g, self.garment.refine);
        let c = Cloth::embedded(&fine, g, emb, fabric.density, settings);
        Ok((fine, c))
    }
}

/// Places a loaded garment (from a body we do not have) on the capsule body: centred on
/// x = z = 0 and, by its bounding box, hung with its top 4 cm above the shoulders (a
/// garment reaching below the hips) or its top at the waist (pants, skirts).
pub fn place_on_body(g: &mut Garment, m: &Measurements) {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in &g.positions {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let l = m.landmarks();
    let j = m.rest_joints(RestPose::A);
    let top = if hi.y - lo.y > 0.8 * (l.waist_y - 0.05) && g.name.contains("pant")
        || g.name.contains("skirt")
        || g.name.contains("short")
    {
        l.waist_y + 0.02
    } else {
        j[Joint::ShoulderLeft.index()].y + 0.04
    };
    let shift = Vec3::new(
        -(lo.x + hi.x) * 0.5,
        top - hi.y,
        -(lo.z + hi.z) * 0.5 - 0.015,
    );
    for p in &mut g.positions {
        *p += shift;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_scene_resolves() {
        for n in BUILTIN {
            Scene::builtin(n).unwrap();
        }
        assert!(matches!(
            Scene::builtin("nope"),
            Err(SceneError::Unknown(_))
        ));
    }

    #[test]
    fn a_scene_file_with_an_unknown_field_is_refused_with_its_name() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.toml");
        std::fs::write(&p, "name = 'x'\n[solver]\nsubstepz = 3\n").unwrap();
        let e = Scene::from_file(&p).unwrap_err().to_string();
        assert!(e.contains("s.toml") && e.contains("substepz"), "{e}");
    }

    #[test]
    fn a_solver_table_changes_only_the_fields_it_names() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.toml");
        std::fs::write(&p, "name = 'x'\n[solver]\nsubsteps = 12\n").unwrap();
        let s = Scene::from_file(&p).unwrap();
        let want = SolverSettings {
            substeps: 12,
            ..SolverSettings::on_avatar()
        };
        assert_eq!(s.solver, want);
        // Without a solver table: the built-in scenes' settings.
        std::fs::write(&p, "name = 'x'\n").unwrap();
        assert_eq!(
            Scene::from_file(&p).unwrap().solver,
            SolverSettings::on_avatar()
        );
    }
}
