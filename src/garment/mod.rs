//! Garments: a triangle mesh with world positions and a rest state in material space.
//!
//! The rest state is per triangle: the 2D pattern (material) coordinates of its three
//! corners, in metres. A vertex on a seam belongs to triangles of two panels, each with
//! its own chart, so material coordinates are stored per corner, not per vertex. Where a
//! source has no pattern (a plain OBJ, a MakeHuman garment), each triangle's rest shape
//! is its own 3D shape laid flat ([`Garment::from_rest_shape`]).
//!
//! Sources: [`procedural`] (built here, no data needed), [`obj`] (plain OBJ and the
//! Berkeley Garment Library), [`mhclo`] (MakeHuman garments bound to `base.obj`),
//! [`fabric`] (Berkeley `Materials/*.json`), [`resample`] (downsample / refine with the
//! fine↔coarse embedding).

pub mod downsample;
pub mod fabric;
pub mod frame;
pub mod mhclo;
pub mod obj;
pub mod place;
pub mod procedural;
pub mod resample;

use crate::geometry::TriMesh;
use frame::{Axis, FileFrame};
use glam::{Vec2, Vec3};
use std::path::{Path, PathBuf};

/// Why a garment (or fabric) could not be read or built.
#[derive(Debug, thiserror::Error)]
pub enum GarmentError {
    // The cause is in the message, so it is not also a `source` (printed twice by an
    // error chain).
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}:{line}: {what}")]
    Parse {
        path: PathBuf,
        line: usize,
        what: String,
    },
    #[error("{path}: {what}")]
    Invalid { path: PathBuf, what: String },
    #[error("garment `{name}`: {what}")]
    Build { name: String, what: String },
}

pub type Result<T> = std::result::Result<T, GarmentError>;

/// Garment size. Girths grow 6 cm and lengths 3% per step from M (the reference body).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Grade {
    S,
    M,
    L,
    XL,
}

impl Grade {
    /// Steps from M: S = -1, M = 0, L = 1, XL = 2.
    pub fn step(self) -> f32 {
        match self {
            Grade::S => -1.0,
            Grade::M => 0.0,
            Grade::L => 1.0,
            Grade::XL => 2.0,
        }
    }
    pub fn parse(s: &str) -> Option<Grade> {
        match s.to_ascii_uppercase().as_str() {
            "S" => Some(Grade::S),
            "M" => Some(Grade::M),
            "L" => Some(Grade::L),
            "XL" => Some(Grade::XL),
            _ => None,
        }
    }
}

/// A garment mesh: world positions plus the material-space rest state.
#[derive(Clone, Debug, Default)]
pub struct Garment {
    pub name: String,
    /// World positions, metres, Y up.
    pub positions: Vec<Vec3>,
    /// Counter-clockwise (outward) triangles, dense u32 indices.
    pub triangles: Vec<[u32; 3]>,
    /// Material coordinates of each triangle's corners (metres, pattern space).
    pub tri_uv: Vec<[Vec2; 3]>,
    /// What an OBJ writes as `vt`, per corner and the same for every corner of a vertex
    /// within a panel (so a file splits vertices only along seams): the pattern's (u, v)
    /// in metres for a garment with a pattern, the source's texture coordinates for a
    /// MakeHuman garment. It differs from `tri_uv` where the rest shape is not the flat
    /// pattern (an eased yoke or sleeve cap keeps its placed shape). Empty: `tri_uv`.
    pub texture_uv: Vec<[Vec2; 3]>,
    /// Panel index of each triangle (into `panels`).
    pub tri_panel: Vec<u16>,
    /// Panel names (front, back, sleeve-left, ...).
    pub panels: Vec<String>,
    /// The garment's built (sewn) 3D shape, one point per vertex, where it differs from
    /// `positions`: with the material coordinates, its rest state. Its dihedral angles
    /// (seams, the shoulder line, round tubes) are what bending keeps. Empty: the
    /// positions are the built shape (a garment as made). A fit moves `positions` and
    /// keeps this, so folds a garment took on one body are not baked into its bending
    /// rest on the next.
    pub built: Vec<Vec3>,
}

impl Garment {
    /// A garment whose rest state is its own 3D shape: each triangle laid flat isometrically.
    pub fn from_rest_shape(name: &str, positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Self {
        let tri_uv = triangles
            .iter()
            .map(|t| flatten_triangle(t.map(|i| positions[i as usize])))
            .collect();
        let n = triangles.len();
        Garment {
            name: name.to_string(),
            positions,
            triangles,
            tri_uv,
            texture_uv: Vec::new(),
            tri_panel: vec![0; n],
            panels: vec!["surface".into()],
            built: Vec::new(),
        }
    }

    /// The built shape ([`Garment::built`]): `built` where set, else the positions.
    pub fn built_shape(&self) -> &[Vec3] {
        if self.built.len() == self.positions.len() {
            &self.built
        } else {
            &self.positions
        }
    }

    /// A copy at `positions` (same vertices) that keeps this garment's built shape: a
    /// garment moved, draped or fitted, not re-made.
    pub fn moved_to(&self, positions: Vec<Vec3>) -> Garment {
        Garment {
            name: self.name.clone(),
            positions,
            triangles: self.triangles.clone(),
            tri_uv: self.tri_uv.clone(),
            texture_uv: self.texture_uv.clone(),
            tri_panel: self.tri_panel.clone(),
            panels: self.panels.clone(),
            built: self.built_shape().to_vec(),
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Signed material-space area of triangle `t` (positive for the pattern's orientation).
    pub fn material_area_of(&self, t: usize) -> f32 {
        let [a, b, c] = self.tri_uv[t];
        0.5 * (b - a).perp_dot(c - a)
    }

    /// Total material-space (pattern) area, m².
    pub fn material_area(&self) -> f32 {
        (0..self.triangles.len())
            .map(|t| self.material_area_of(t).abs())
            .sum()
    }

    /// Vertex masses from material area × fabric density (kg/m²), a third of each triangle.
    pub fn vertex_masses(&self, density: f32) -> Vec<f32> {
        let mut m = vec![0.0; self.positions.len()];
        for (t, tri) in self.triangles.iter().enumerate() {
            let a = self.material_area_of(t).abs() * density / 3.0;
            for &i in tri {
                m[i as usize] += a;
            }
        }
        m
    }

    /// The world mesh (for collision, output, rendering).
    pub fn to_trimesh(&self) -> TriMesh {
        TriMesh {
            positions: self.positions.clone(),
            triangles: self.triangles.clone(),
        }
    }

    /// Checks indices, finiteness and degenerate rest triangles; names the first problem.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| {
            Err(GarmentError::Build {
                name: self.name.clone(),
                what,
            })
        };
        if self.positions.is_empty() || self.triangles.is_empty() {
            return bad("no vertices or no triangles".into());
        }
        if self.tri_uv.len() != self.triangles.len() || self.tri_panel.len() != self.triangles.len()
        {
            return bad("per-triangle arrays have the wrong length".into());
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return bad(format!("vertex {i} is not finite"));
        }
        if !self.built.is_empty() && self.built.len() != self.positions.len() {
            return bad(format!(
                "the built shape has {} points for {} vertices",
                self.built.len(),
                self.positions.len()
            ));
        }
        if let Some(i) = self.built.iter().position(|p| !p.is_finite()) {
            return bad(format!("built-shape point {i} is not finite"));
        }
        let n = self.positions.len() as u32;
        for (t, tri) in self.triangles.iter().enumerate() {
            if tri.iter().any(|&i| i >= n) {
                return bad(format!("triangle {t} indexes past {n} vertices"));
            }
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                return bad(format!("triangle {t} repeats a vertex"));
            }
            let a = self.material_area_of(t);
            if !(a.is_finite() && a.abs() > 1e-12) {
                return bad(format!(
                    "triangle {t} has a degenerate rest shape (area {a})"
                ));
            }
        }
        Ok(())
    }

    /// Removes triangles with a repeated vertex or a degenerate rest shape.
    pub fn drop_degenerate(&mut self) {
        let keep: Vec<bool> = (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangles[t];
                a != b && b != c && a != c && self.material_area_of(t).abs() > 1e-12
            })
            .collect();
        let mut k = keep.iter();
        self.triangles.retain(|_| *k.next().unwrap());
        let mut k = keep.iter();
        self.tri_uv.retain(|_| *k.next().unwrap());
        let mut k = keep.iter();
        self.tri_panel.retain(|_| *k.next().unwrap());
        if self.texture_uv.len() == keep.len() {
            let mut k = keep.iter();
            self.texture_uv.retain(|_| *k.next().unwrap());
        } else {
            self.texture_uv.clear();
        }
    }

    /// The `vt` of each corner ([`Garment::texture_uv`], else `tri_uv`).
    pub fn obj_uv(&self) -> &[[Vec2; 3]] {
        if self.texture_uv.len() == self.triangles.len() {
            &self.texture_uv
        } else {
            &self.tri_uv
        }
    }

    /// Removes vertices no triangle uses (keeps order).
    pub fn drop_unused_vertices(&mut self) {
        let mut used = vec![u32::MAX; self.positions.len()];
        let mut next = 0u32;
        for t in &mut self.triangles {
            for i in t.iter_mut() {
                if used[*i as usize] == u32::MAX {
                    used[*i as usize] = next;
                    next += 1;
                }
                *i = used[*i as usize];
            }
        }
        let mut p = vec![Vec3::ZERO; next as usize];
        for (old, &new) in used.iter().enumerate() {
            if new != u32::MAX {
                p[new as usize] = self.positions[old];
            }
        }
        self.positions = p;
    }
}

/// What kind of garment file was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// MakeHuman `.mhclo`, bound to `base.obj`.
    Mhclo,
    /// A garment written by tryon (`tryon fit`): on a tryon body already.
    Tryon,
    /// Berkeley `-m.obj` + `-w.obj`.
    BerkeleyPair,
    /// An OBJ whose per-corner `vt` are material coordinates (Berkeley's `NAME.obj`).
    BerkeleyCombined,
    /// Any other OBJ: its rest state is its own shape.
    Plain,
}

impl FileKind {
    /// `garment_source` in reports: makehuman, berkeley or file.
    pub fn source(self) -> &'static str {
        match self {
            FileKind::Mhclo => "makehuman",
            FileKind::BerkeleyPair | FileKind::BerkeleyCombined => "berkeley",
            FileKind::Tryon | FileKind::Plain => "file",
        }
    }

    /// Whether the garment still has to be put on the body (not bound to it or fitted).
    pub fn needs_placing(self) -> bool {
        !matches!(self, FileKind::Tryon)
    }
}

/// How to read a garment file; `None`: the file kind's convention (or, for the unit of a
/// plain OBJ, its size: [`frame::detect_units`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// The MakeHuman `base.obj` a `.mhclo` is bound to (default: `bodies/makehuman/base.obj`
    /// under the assets folder).
    pub body: Option<PathBuf>,
    pub up: Option<Axis>,
    pub front: Option<Axis>,
    pub metres_per_unit: Option<f32>,
}

/// A garment read from a file, in tryon's frame, with what was read.
#[derive(Clone, Debug)]
pub struct LoadedGarment {
    pub garment: Garment,
    pub kind: FileKind,
    /// The file's frame as used (stated or by convention).
    pub frame: FileFrame,
}

/// Loads a garment file by its kind ([`load_with`], every convention by default).
pub fn load(path: &Path, body: Option<&Path>) -> Result<Garment> {
    let o = LoadOptions {
        body: body.map(Path::to_path_buf),
        ..Default::default()
    };
    Ok(load_with(path, &o)?.garment)
}

/// Loads a garment file by its kind and turns it into tryon's frame (metres, Y up, front
/// +Z):
/// - `.mhclo` (bound to the MakeHuman `base.obj`, decimetres → metres);
/// - a garment OBJ written by tryon (material coordinates kept, already in tryon's frame);
/// - Berkeley `-m.obj` with its `-w.obj`;
/// - an OBJ whose per-corner `vt` are material coordinates in metres (Berkeley combined:
///   the median triangle's `vt` area within a factor 2 of its world area, and the `vt`
///   not a unit texture square, or a path in the Berkeley library);
/// - otherwise a plain OBJ (Y up, front +Z; its unit from its size).
///
/// Berkeley files are Z up with the front facing −Y ([`FileFrame::BERKELEY`]). `o` states
/// the up axis, front and unit where a file differs from its kind's convention.
pub fn load_with(path: &Path, o: &LoadOptions) -> Result<LoadedGarment> {
    let s = path.to_string_lossy();
    let lower = s.to_ascii_lowercase();
    let (mut g, kind, mut fr) = if lower.ends_with(".mhclo") {
        let body = match &o.body {
            Some(b) => b.clone(),
            None => crate::assets::find("bodies/makehuman/base.obj").ok_or_else(|| {
                GarmentError::Invalid {
                    path: path.into(),
                    what: "a .mhclo garment is bound to the MakeHuman body: give its base.obj \
                           (a scene's body.file) or an assets folder with \
                           bodies/makehuman/base.obj (--assets DIR or TRYON_ASSETS)"
                        .into(),
                }
            })?,
        };
        let d = obj::read_obj(&body)?;
        (mhclo::load(path, &d)?, FileKind::Mhclo, FileFrame::TRYON)
    } else if let Some(stem) = s.strip_suffix("-m.obj") {
        let w = PathBuf::from(format!("{stem}-w.obj"));
        (
            obj::berkeley_pair_raw(path, &w)?,
            FileKind::BerkeleyPair,
            FileFrame::BERKELEY,
        )
    } else if obj::is_tryon_obj(path) {
        (obj::load_tryon(path)?, FileKind::Tryon, FileFrame::TRYON)
    } else {
        let d = obj::read_obj(path)?;
        if obj::has_material_uv(&d) || (lower.contains("berkeley") && obj::has_full_uv(&d)) {
            (
                obj::berkeley_combined_raw(path, &d)?,
                FileKind::BerkeleyCombined,
                FileFrame::BERKELEY,
            )
        } else {
            let g = obj::plain_raw(path, d)?;
            let fr = FileFrame {
                metres_per_unit: frame::detect_units(&g.positions),
                ..FileFrame::TRYON
            };
            (g, FileKind::Plain, fr)
        }
    };
    fr.up = o.up.unwrap_or(fr.up);
    fr.front = o.front.unwrap_or(fr.front);
    fr.metres_per_unit = o.metres_per_unit.unwrap_or(fr.metres_per_unit);
    if !(fr.metres_per_unit.is_finite() && fr.metres_per_unit > 0.0) {
        return Err(GarmentError::Invalid {
            path: path.into(),
            what: format!(
                "{} metres per unit is not a positive number",
                fr.metres_per_unit
            ),
        });
    }
    if !fr.apply(&mut g) {
        return Err(GarmentError::Invalid {
            path: path.into(),
            what: format!(
                "up {} and facing {} are not perpendicular",
                fr.up.name(),
                fr.front.name()
            ),
        });
    }
    g.validate()?;
    Ok(LoadedGarment {
        garment: g,
        kind,
        frame: fr,
    })
}

/// Lays a 3D triangle flat: a at the origin, b on +u; keeps all edge lengths.
pub fn flatten_triangle([a, b, c]: [Vec3; 3]) -> [Vec2; 3] {
    let e1 = b - a;
    let e2 = c - a;
    let l1 = e1.length();
    if l1 < 1e-12 {
        return [Vec2::ZERO; 3];
    }
    let u = e1 / l1;
    let x = e2.dot(u);
    let y = (e2 - u * x).length();
    [Vec2::ZERO, Vec2::new(l1, 0.0), Vec2::new(x, y)]
}
