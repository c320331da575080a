//! The avatar (paper §4): a rest mesh, its rig and skin weights, posed by scaled LBS.
//!
//! - [`body`]: the parametric body built from [`Measurements`] around
//!   `Measurements::rest_joints` (feet on y = 0, facing +Z, left at +X, metres).
//! - [`rig`]: bones, skin weights, automatic weights and the Kinect → rig mapping tables.
//! - [`lbs`]: scaled linear blend skinning (Eq. 3-6), [`lbs::Skinner`].
//! - [`collision`]: the collision body (capsules + decimated mesh) for chosen body parts.
//! - [`makehuman`], [`io`]: real bodies (MakeHuman base mesh + MPFB2 rigs, glTF `.glb`, OBJ).
//! - [`measure`]: closedness checks and girths measured back on a mesh.

pub mod body;
pub mod collision;
pub mod io;
pub mod lbs;
pub mod makehuman;
pub mod measure;
pub mod rig;

use crate::geometry::TriMesh;
use crate::measurements::Measurements;
pub use rig::{Rig, SkinWeights};

/// A skinnable body: rest mesh, rig, weights and, for parametric bodies, what it was built from.
#[derive(Clone, Debug)]
pub struct Avatar {
    /// Rest-pose mesh (outward winding).
    pub mesh: TriMesh,
    pub rig: Rig,
    /// One entry per mesh vertex.
    pub weights: SkinWeights,
    pub measurements: Option<Measurements>,
}

/// Why an avatar could not be built, loaded or saved.
#[derive(Debug, thiserror::Error)]
pub enum AvatarError {
    #[error(transparent)]
    Measurements(#[from] crate::measurements::MeasurementError),
    #[error(transparent)]
    Assets(#[from] crate::assets::AssetError),
    #[error("{path}: {why}")]
    Io { path: String, why: String },
    #[error("{path}: malformed {what}: {why}")]
    Malformed {
        path: String,
        what: &'static str,
        why: String,
    },
    #[error("{path}: the mesh has no rig (no skin / bones); a rig is needed to animate an avatar. Use a skinned glTF (.glb), the MakeHuman body, or the parametric body")]
    NoRig { path: String },
    #[error("the rig has no bone mapped to the Kinect joint SpineBase, so a pose stream cannot drive it")]
    NoRootMapping,
    #[error("invalid parameter `{field}`: {why}")]
    Parameter { field: &'static str, why: String },
    #[error("the body could not be built: {0}")]
    Build(String),
}

pub type Result<T> = std::result::Result<T, AvatarError>;

impl Avatar {
    /// Checks the invariants every avatar keeps: one weight row per vertex, bone indices in
    /// range, weights finite, non-negative and summing to 1, triangle indices in range.
    pub fn check(&self) -> Result<()> {
        let n = self.mesh.positions.len();
        if self.weights.len() != n {
            return Err(AvatarError::Build(format!(
                "{} weight rows for {} vertices",
                self.weights.len(),
                n
            )));
        }
        if let Some(t) = self
            .mesh
            .triangles
            .iter()
            .find(|t| t.iter().any(|&i| i as usize >= n))
        {
            return Err(AvatarError::Build(format!(
                "triangle {t:?} indexes past {n} vertices"
            )));
        }
        let nb = self.rig.bones.len();
        if nb == 0 || nb > u16::MAX as usize {
            return Err(AvatarError::Build(format!("{nb} bones")));
        }
        for (i, b) in self.rig.bones.iter().enumerate() {
            if b.parent.is_some_and(|p| p >= i) || (i > 0 && b.parent.is_none()) {
                return Err(AvatarError::Build(format!(
                    "bone `{}`: bones must be sorted parents first with a single root",
                    b.name
                )));
            }
        }
        for (v, (j, w)) in self
            .weights
            .joints
            .iter()
            .zip(&self.weights.weights)
            .enumerate()
        {
            let s: f32 = w.iter().sum();
            if w.iter().any(|x| !x.is_finite() || *x < 0.0) || (s - 1.0).abs() > 1e-4 {
                return Err(AvatarError::Build(format!(
                    "vertex {v}: weights {w:?} are not normalised"
                )));
            }
            if (1..4).any(|k| w[k] > w[k - 1]) {
                return Err(AvatarError::Build(format!(
                    "vertex {v}: weights {w:?} are not sorted largest first"
                )));
            }
            if j.iter().zip(w).any(|(&b, &x)| x > 0.0 && b as usize >= nb) {
                return Err(AvatarError::Build(format!(
                    "vertex {v}: bone index past {nb} bones"
                )));
            }
        }
        Ok(())
    }
}
