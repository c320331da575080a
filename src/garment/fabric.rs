//! Fabrics: density and stiffness, from the Berkeley `Materials/*.json` (ArcSim format).
//!
//! ArcSim stores `density` (kg/m²), `stretching` (6 rows × 4 sampled stiffness values;
//! columns 0 and 2 are the warp and weft moduli at increasing strain) and `bending`
//! (rows of sampled bending stiffness, N·m). The mapping to this solver's per-sweep
//! stiffness fractions, documented and monotone:
//! - `membrane_stiffness` = k / (k + 600) with k = mean of columns 0 and 2 of the first
//!   (small-strain) stretching row (gray-interlock k≈630 → 0.51; denim → ~0.8);
//! - `bending_stiffness` = clamp(b / 2e-5 × 0.02, 0.005, 0.5) with b the mean of the
//!   bending table (gray-interlock → ~0.06).
//!
//! The strain limits stay the scene's: they are what the fit is judged by.

use super::{GarmentError, Result};
use crate::cloth::SolverSettings;
use std::path::Path;

/// A fabric: density (kg/m²) and the solver stiffness fractions it maps to.
#[derive(Clone, Debug, PartialEq)]
pub struct Fabric {
    pub name: String,
    pub density: f32,
    /// Per-sweep membrane stiffness fraction (None: keep the scene's).
    pub membrane_stiffness: Option<f32>,
    /// Per-sweep bending stiffness fraction (None: keep the scene's).
    pub bending_stiffness: Option<f32>,
}

impl Default for Fabric {
    /// A cotton jersey T-shirt fabric, 150 g/m²; stiffness from the scene.
    fn default() -> Self {
        Fabric {
            name: "default-jersey".into(),
            density: 0.15,
            membrane_stiffness: None,
            bending_stiffness: None,
        }
    }
}

#[derive(serde::Deserialize)]
struct ArcSimMaterial {
    density: f32,
    stretching: Vec<Vec<f32>>,
    bending: Vec<Vec<f32>>,
}

impl Fabric {
    pub fn load(path: &Path) -> Result<Fabric> {
        let text = std::fs::read_to_string(path).map_err(|error| GarmentError::Io {
            path: path.into(),
            error,
        })?;
        let m: ArcSimMaterial = serde_json::from_str(&text).map_err(|e| GarmentError::Parse {
            path: path.into(),
            line: e.line(),
            what: e.to_string(),
        })?;
        let invalid = |what: &str| GarmentError::Invalid {
            path: path.into(),
            what: what.into(),
        };
        if !(m.density.is_finite() && m.density > 0.0 && m.density < 5.0) {
            return Err(invalid(
                "`density` must be a positive number of kg/m² below 5",
            ));
        }
        let row = m
            .stretching
            .first()
            .filter(|r| r.len() >= 3)
            .ok_or_else(|| invalid("`stretching` needs rows of at least 3 values"))?;
        let k = 0.5 * (row[0] + row[2]);
        let bend: Vec<f32> = m.bending.iter().flatten().copied().collect();
        if !(k.is_finite() && k > 0.0) || bend.is_empty() || bend.iter().any(|b| !b.is_finite()) {
            return Err(invalid(
                "`stretching`/`bending` must hold finite positive values",
            ));
        }
        let b = bend.iter().sum::<f32>() / bend.len() as f32;
        Ok(Fabric {
            name: path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            density: m.density,
            membrane_stiffness: Some(k / (k + 600.0)),
            bending_stiffness: Some((b / 2e-5 * 0.02).clamp(0.005, 0.5)),
        })
    }

    /// Writes the fabric's bending stiffness into solver settings (its stretch stiffness
    /// is reported but not used: the membrane is stiff up to the strain limits).
    pub fn apply(&self, s: &mut SolverSettings) {
        if let Some(b) = self.bending_stiffness {
            s.bending = b;
        }
    }
}
