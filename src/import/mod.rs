//! Importers of external skeleton captures into [`PoseFrame`]s (then written as MCAP).
//!
//! - [`kinect_csv`]: Kinect v2 CSV (Microsoft LabanotationSuite): `ticks, 25 × (x,y,z,state),`
//!   with 100 ns ticks, camera space metres, state 0/1/2.
//! - [`keraal`]: KERAAL Kinect text: one line per frame, 25 × `x y z qx qy qz qw`
//!   (quaternion **x y z w**), fixed rate, no timestamps or states; an all-zero quaternion
//!   means "no orientation" (leaf joints).
//! - [`bvh`]: BVH (forward kinematics, mapped onto the 25 joints by name, resampled).

pub mod bvh;
pub mod keraal;
pub mod kinect_csv;

use crate::pose::PoseFrame;
use std::path::{Path, PathBuf};

/// Why an import failed; names the file and, where it applies, the line and field.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{path}: cannot read")]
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
    #[error("{path}: no frames")]
    Empty { path: PathBuf },
    #[error("{path}: no BVH joint found for Kinect joint(s) {missing} (joints in file: {found})")]
    MissingJoints {
        path: PathBuf,
        missing: String,
        found: String,
    },
    #[error("{path}: {what}")]
    Invalid { path: PathBuf, what: String },
}

pub type Result<T> = std::result::Result<T, ImportError>;

/// Imported frames plus their nominal rate.
#[derive(Clone, Debug)]
pub struct Imported {
    pub frames: Vec<PoseFrame>,
    pub rate_hz: f32,
}

pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|source| ImportError::Io {
        path: path.to_owned(),
        source,
    })?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

pub(crate) fn parse_f32(path: &Path, line: usize, field: &str, tok: &str) -> Result<f32> {
    tok.trim().parse::<f32>().map_err(|_| ImportError::Parse {
        path: path.to_owned(),
        line,
        what: format!("{field}: `{tok}` is not a number"),
    })
}

/// Median frame rate from timestamps (0 when fewer than two frames).
pub fn estimate_rate(frames: &[PoseFrame]) -> f32 {
    let mut d: Vec<u64> = frames
        .windows(2)
        .filter_map(|w| w[1].timestamp_ns.checked_sub(w[0].timestamp_ns))
        .filter(|&d| d > 0)
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_unstable();
    1e9 / d[d.len() / 2] as f32
}
