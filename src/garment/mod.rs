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
pub mod mhclo;
pub mod obj;
pub mod procedural;
pub mod resample;

use crate::geometry::TriMesh;
use glam::{Vec2, Vec3};
use std::path::PathBuf;

/// Why a garment (or fabric) could not be read or built.
#[derive(Debug, thiserror::Error)]
pub enum GarmentError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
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

/// Loads a garment file by its kind: `.mhclo` (needs `body`: the MakeHuman `base.obj`),
/// a fitted garment written by tryon (material coordinates kept),
/// Berkeley `-m.obj` (with its `-w.obj`), an OBJ with `vt` on every corner (Berkeley
/// combined: `vt` are material coordinates, Z up), otherwise a plain OBJ (Y up, metres).
pub fn load(path: &std::path::Path, body: Option<&std::path::Path>) -> Result<Garment> {
    let s = path.to_string_lossy();
    if s.ends_with(".mhclo") {
        let body = body.ok_or_else(|| GarmentError::Invalid {
            path: path.into(),
            what: "a .mhclo garment needs the MakeHuman base.obj as the scene's body.file".into(),
        })?;
        let d = obj::read_obj(body)?;
        return mhclo::load(path, &d.positions);
    }
    if let Some(stem) = s.strip_suffix("-m.obj") {
        let w = PathBuf::from(format!("{stem}-w.obj"));
        return obj::load_berkeley_pair(path, &w);
    }
    if obj::is_tryon_obj(path) {
        return obj::load_tryon(path);
    }
    let d = obj::read_obj(path)?;
    if !d.uvs.is_empty()
        && d.faces.iter().all(|f| f.iter().all(|c| c.1 != u32::MAX))
        && s.contains("berkeley")
    {
        return obj::load_berkeley_combined(path);
    }
    obj::load_plain(path)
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
