//! Scenes: body + motion + garment + fabric + solver settings + features, from TOML (serde)
//! or built in by name. What a scene does not need is not built: no leg capsules for a
//! T-shirt, no spatial hash without self-collision, no strain stage when `strain_map`
//! is off; the run reports which stages ran.
//!
//! A scene is what to run; the moving body is [`crate::motion`], the live sim's stages
//! [`crate::drive`], and the offline run frame by frame [`crate::simulate`].

use crate::cloth::{Cloth, SolverPreset, SolverSettings};
use crate::garment::frame::Axis;
use crate::garment::procedural::GarmentKind;
use crate::garment::{fabric::Fabric, FileKind, Garment, Grade, LoadOptions};
use crate::measurements::{Measurements, Preset, RestPose};
use crate::skeleton::JOINT_COUNT;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Why a scene could not be loaded or prepared.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    // The cause is in the message, so it is not also a `source` (printed twice by an
    // error chain).
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: {error}")]
    Toml {
        path: PathBuf,
        error: Box<toml::de::Error>,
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
    #[error(transparent)]
    Avatar(#[from] crate::avatar::AvatarError),
}

pub type Result<T> = std::result::Result<T, SceneError>;

/// Which avatar a scene's motion drives.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum AvatarKind {
    /// The parametric body of `preset` or `measurements`.
    #[default]
    Parametric,
    /// The MakeHuman body (`bodies/makehuman` of the assets folder) with its MPFB2
    /// `cmu_mb` rig, retargeted onto its own skeleton. Offline runs only (`tryon simulate`,
    /// `tryon bench garments`); the live sim drives the parametric body.
    MakeHuman,
}

/// `[body]` of a scene.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct BodySpec {
    pub preset: Preset,
    /// Overrides the preset.
    pub measurements: Option<Measurements>,
    /// A built-in motion on the avatar (`walk`, `turn`, `arm-swing`, `squat`,
    /// `cross-arms`, `t-pose`: their checked-in recordings), `walk-capsules` (the analytic
    /// capsule walk), `static`, or a recording file by extension: `.mcap`, `.bvh`, `.csv`
    /// (Kinect v2 CSV), `.txt` (KERAAL), the last three imported on load
    /// ([`crate::motion::source`]).
    pub motion: String,
    /// The avatar the motion drives: `parametric` (default) or `makehuman`.
    pub avatar: AvatarKind,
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
            avatar: AvatarKind::Parametric,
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
    /// vertices is downsampled to it ([`crate::garment::downsample`]), and one with under
    /// about a third of it is refined towards it
    /// ([`crate::garment::resample::refine_factor`]).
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
    /// A garment file's up axis (`x`, `y`, `z`, `-y`, ...; default: its kind's convention,
    /// `z` for Berkeley files, `y` otherwise).
    pub up: Option<String>,
    /// The axis a garment file's front faces (default: `-y` for Berkeley, `+z` otherwise).
    pub facing: Option<String>,
    /// A garment file's unit: `m`, `dm`, `cm` or `mm` (default: metres, or from a plain
    /// OBJ's size: a MakeHuman garment OBJ is in decimetres).
    pub units: Option<String>,
    /// Where a garment file is worn: `torso` (hung from the shoulders, measured in the
    /// SpineMid frame) or `legs` (from the waist, SpineBase); default: `legs` for a file
    /// named like pants, shorts, skirts or trousers, else `torso`.
    pub worn_on: Option<String>,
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
            up: None,
            facing: None,
            units: None,
            worn_on: None,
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

/// The longest gravity vector a scene may ask for (m/s²), about 10 g.
pub const MAX_GRAVITY: f32 = 100.0;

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
        let text = std::fs::read_to_string(path).map_err(|error| SceneError::Io {
            path: path.into(),
            error,
        })?;
        let toml_err = |error| SceneError::Toml {
            path: path.into(),
            error: Box::new(error),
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
        if let Ok(crate::motion::source::MotionSpec::File { path: p, .. }) =
            crate::motion::source::MotionSpec::parse(&s.body.motion)
        {
            if p.is_relative() && !p.exists() {
                let found = crate::assets::resolve_relative(&p, Some(base));
                let p = if found.exists() { found } else { base.join(&p) };
                s.body.motion = p.to_string_lossy().into_owned();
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
        // Named by its file, which the user can open (the `name` field may be anything).
        s.validate().map_err(|e| match e {
            SceneError::Field { field, what, .. } => SceneError::Field {
                scene: path.display().to_string(),
                field,
                what,
            },
            e => e,
        })?;
        Ok(s)
    }

    /// Refuses numbers no run can use, naming the field and its bound: a gravity of 1e30
    /// would step to NaN and roll back every frame, and the solver would otherwise reset
    /// an out-of-range setting to its default with no more than a note in the report.
    pub fn validate(&self) -> Result<()> {
        let v = &self.solver;
        let bad = |field: &'static str, what: String| Err(self.field_error(field, what));
        let within = |x: f32, lo: f32, hi: f32| x.is_finite() && (lo..=hi).contains(&x);
        if !(1..=100_000).contains(&self.frames) {
            return bad("frames", format!("{} is outside 1..=100000", self.frames));
        }
        // Sizes the garment's buffers (a procedural garment is cut at it, a file is
        // downsampled to it): the procedural garment's own bounds.
        if !(100..=60_000).contains(&self.garment.vertices) {
            return bad(
                "garment.vertices",
                format!("{} is outside 100..=60000", self.garment.vertices),
            );
        }
        if !(v.dt.is_finite() && v.dt > 0.0 && v.dt <= 0.5) {
            return bad("solver.dt", format!("{} s is outside (0, 0.5] s", v.dt));
        }
        for (field, n) in [
            ("solver.substeps", v.substeps),
            ("solver.iterations", v.iterations),
        ] {
            if !(1..=256).contains(&n) {
                return bad(field, format!("{n} is outside 1..=256"));
            }
        }
        // In f64: the length of [0, -1e30, 0] overflows f32.
        let g = v.gravity.map(f64::from);
        let g_len = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(g_len.is_finite() && g_len <= MAX_GRAVITY as f64) {
            return bad(
                "solver.gravity",
                format!(
                    "{:?} is {g_len:.3e} m/s² long, at most {MAX_GRAVITY} m/s² (about 10 g)",
                    v.gravity
                ),
            );
        }
        let [lo, hi] = v.strain_limit;
        if !(lo.is_finite() && hi.is_finite() && lo > -0.9 && lo < 0.0 && hi > 0.0 && hi < 10.0) {
            return bad(
                "solver.strain_limit",
                format!("[{lo}, {hi}] is not [lo, hi] with -0.9 < lo < 0 < hi < 10"),
            );
        }
        for (field, x, lo, hi) in [
            ("solver.bending", v.bending, 0.0, 1.0),
            ("solver.damping", v.damping, 0.0, 1000.0),
            ("solver.friction", v.friction, 0.0, 10.0),
        ] {
            if !within(x, lo, hi) {
                return bad(field, format!("{x} is outside {lo}..={hi}"));
            }
        }
        if !(v.thickness.is_finite() && (0.0..0.1).contains(&v.thickness)) {
            return bad(
                "solver.thickness",
                format!("{} m is outside 0..0.1 m", v.thickness),
            );
        }
        Ok(())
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

    /// The motion `[body] motion` names.
    pub fn motion(&self) -> Result<crate::motion::source::MotionSpec> {
        crate::motion::source::MotionSpec::parse(&self.body.motion)
            .map_err(|e| self.field_error("body.motion", e.to_string()))
    }

    /// How `[garment] file` is read: its `up`, `facing` and `units`, and the MakeHuman body
    /// a `.mhclo` is bound to (`body.file` where given).
    pub fn load_options(&self) -> Result<LoadOptions> {
        let axis = |field: &'static str, v: &Option<String>| -> Result<Option<Axis>> {
            v.as_deref()
                .filter(|s| *s != "auto")
                .map(|s| {
                    Axis::parse(s).ok_or_else(|| {
                        self.field_error(field, format!("`{s}` is not one of x, -x, y, -y, z, -z"))
                    })
                })
                .transpose()
        };
        let units = self
            .garment
            .units
            .as_deref()
            .filter(|s| *s != "auto")
            .map(|s| {
                crate::garment::frame::parse_units(s).ok_or_else(|| {
                    self.field_error(
                        "garment.units",
                        format!("`{s}` is not one of m, dm, cm, mm"),
                    )
                })
            })
            .transpose()?;
        Ok(LoadOptions {
            body: self.body.file.clone(),
            up: axis("garment.up", &self.garment.up)?,
            front: axis("garment.facing", &self.garment.facing)?,
            metres_per_unit: units,
        })
    }

    /// Whether the garment is worn on the legs (pants, shorts, a skirt): hung from the
    /// waist and measured in the SpineBase frame, rather than from the shoulders (tops and
    /// dresses, SpineMid).
    pub fn legwear(&self) -> Result<bool> {
        match self.garment.worn_on.as_deref() {
            Some("legs") => return Ok(true),
            Some("torso") => return Ok(false),
            None | Some("auto") => {}
            Some(other) => {
                return Err(self.field_error(
                    "garment.worn_on",
                    format!("`{other}` is not one of torso, legs"),
                ))
            }
        }
        Ok(match &self.garment.file {
            Some(f) => legwear_by_name(f),
            None => matches!(
                GarmentKind::parse(&self.garment.kind),
                Some(GarmentKind::Pants | GarmentKind::Skirt)
            ),
        })
    }

    /// `garment_source` in reports: procedural, berkeley, makehuman or file.
    pub fn garment_source(&self) -> &'static str {
        match &self.garment.file {
            None => "procedural",
            Some(f) => {
                let s = f.to_string_lossy().to_ascii_lowercase();
                if s.ends_with(".mhclo") {
                    "makehuman"
                } else if s.contains("berkeley") {
                    "berkeley"
                } else {
                    "file"
                }
            }
        }
    }

    /// Builds or loads the garment, on the parametric body of the scene's measurements.
    pub fn garment(&self) -> Result<Garment> {
        let rest = self.measurements()?.rest_joints(RestPose::A);
        self.garment_on(&rest, None, AvatarKind::Parametric)
    }

    /// Builds or loads the garment and puts it on a body of rest skeleton `rest` and rest
    /// mesh `mesh` (`avatar`: which body that is). A procedural garment is cut for the scene's
    /// measurements (on another body, moved with its anchor joint); a garment file is read
    /// in its frame ([`Scene::load_options`]), downsampled to `garment.vertices`, and hung
    /// on the body ([`place_on_body`]), except a garment fitted by tryon, a `.mhclo` on
    /// the MakeHuman body it is bound to, or any garment on a `body.file` mesh.
    pub fn garment_on(
        &self,
        rest: &[Vec3; JOINT_COUNT],
        mesh: Option<&crate::geometry::TriMesh>,
        avatar: AvatarKind,
    ) -> Result<Garment> {
        let m = self.measurements()?;
        let legwear = self.legwear()?;
        if let Some(f) = &self.garment.file {
            let loaded = crate::garment::load_with(f, &self.load_options()?)?;
            let mut g = loaded.garment;
            if g.vertex_count() > self.garment.vertices {
                g = crate::garment::downsample::downsample(&g, self.garment.vertices)?;
            } else if let Some(k) =
                crate::garment::resample::refine_factor(g.vertex_count(), self.garment.vertices)
            {
                // A coarse file (Berkeley's `coarse/` meshes are made to be refined): each
                // triangle split into k² in material space, so its rest state is exact.
                g = crate::garment::resample::subdivide(&g, k).0;
            }
            let bound = loaded.kind == FileKind::Mhclo && avatar == AvatarKind::MakeHuman;
            if self.body.file.is_none() && loaded.kind.needs_placing() && !bound {
                place_on_body(&mut g, rest, mesh, legwear);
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
        let mut g = crate::garment::procedural::build(kind, grade, &m, self.garment.vertices)?;
        let cut_for = m.rest_joints(RestPose::A);
        let a = crate::bench::body_measure::anchor_joint(legwear).index();
        let shift = rest[a] - cut_for[a];
        if shift != Vec3::ZERO {
            for p in g.positions.iter_mut().chain(g.built.iter_mut()) {
                *p += shift;
            }
        }
        Ok(g)
    }

    /// Legwear's waistband against the rest body `mesh` (skeleton `rest`) it was put on,
    /// with the rest the solver holds it to ([`crate::fit::ease`]).
    pub fn waist_ease(
        &self,
        g: &Garment,
        rest: &[Vec3; JOINT_COUNT],
        mesh: &crate::geometry::TriMesh,
    ) -> Option<crate::fit::ease::WaistEase> {
        let uv = crate::cloth::build::sewable_rest(g, self.solver.strain_limit);
        let axis = crate::fit::ease::spine_axis(rest);
        crate::fit::ease::waist_ease(g, &uv, mesh, axis, self.solver.thickness)
    }

    /// The ease of legwear on this scene's body at rest (builds the avatar and the
    /// garment): `None` for tops and where there is no avatar.
    pub fn waist_ease_at_rest(&self) -> Result<Option<crate::fit::ease::WaistEase>> {
        if !self.legwear()? || self.body.file.is_some() {
            return Ok(None);
        }
        let (avatar, rest) = self.avatar(crate::avatar::body::DEFAULT_VERTICES)?;
        let g = self.garment_on(&rest, Some(&avatar.mesh), self.body.avatar)?;
        Ok(self.waist_ease(&g, &rest, &avatar.mesh))
    }

    /// What to tell a user whose garment's band `e` is too small for this scene's body.
    pub fn too_small(&self, e: &crate::fit::ease::WaistEase) -> String {
        format!(
            "scene `{}`: the garment's waistband ({:.3} m at rest) is {:.0}% smaller than the \
             body where it sits ({:.3} m with the cloth's thickness): it must stretch that \
             much just to go on, more than half the ±{:.0}% limit, so moving will stretch it \
             past the limit or press it into the body; try a body it fits (a smaller [body] \
             preset or measurements) or a larger garment",
            self.name,
            e.band_m,
            -100.0 * e.ease,
            e.body_m,
            100.0 * self.solver.strain_limit[1],
        )
    }

    /// The avatar of `[body] avatar` and the rest skeleton its motion is retargeted onto.
    pub fn avatar(&self, vertices: usize) -> Result<(crate::avatar::Avatar, [Vec3; JOINT_COUNT])> {
        Ok(match self.body.avatar {
            AvatarKind::Parametric => {
                let m = self.measurements()?;
                let a = crate::avatar::body::build_parametric(&m, RestPose::A, vertices)?;
                (a, m.rest_joints(RestPose::A))
            }
            AvatarKind::MakeHuman => {
                let dir = crate::avatar::makehuman::default_dir()?;
                let a = crate::avatar::makehuman::load(
                    &dir,
                    crate::avatar::makehuman::MakeHumanRig::CmuMb,
                )?;
                let rest = a.rig.kinect_rest_joints();
                (a, rest)
            }
        })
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
        let (g, c) = if self.garment.refine == 1 {
            let c = Cloth::new(&g, fabric.density, settings);
            (g, c)
        } else {
            let (fine, emb) = crate::garment::resample::subdivide(&g, self.garment.refine);
            let c = Cloth::embedded(&fine, g, emb, fabric.density, settings);
            (fine, c)
        };
        // Settings the solver reset (a fabric's bending out of range, say): said here as
        // well as in the run's report.
        if !c.clamped_settings.is_empty() {
            eprintln!(
                "warning: scene `{}`: solver settings {} out of their safe range, reset to the defaults",
                self.name,
                c.clamped_settings.join(", ")
            );
        }
        Ok((g, c))
    }
}

pub use crate::garment::place::{legwear_by_name, place_on_body, waist_height, WAIST_ABOVE_PELVIS};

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
