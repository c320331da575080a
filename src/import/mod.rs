//! Importers of external skeleton captures into [`PoseFrame`]s (then written as MCAP).
//!
//! - [`kinect_csv`]: Kinect v2 CSV (Microsoft LabanotationSuite): `ticks, 25 × (x,y,z,state),`
//!   with 100 ns ticks, camera space metres, state 0/1/2.
//! - [`keraal`]: KERAAL Kinect text: one line per frame, 25 × `x y z qx qy qz qw`
//!   (quaternion **x y z w**), fixed rate, no timestamps or states; an all-zero quaternion
//!   means "no orientation" (leaf joints).
//! - [`bvh`]: BVH (forward kinematics, mapped onto the 25 joints by name, resampled).

pub mod bvh;
pub mod bvh_naming;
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
    #[error("{path}: none of the {frames} frames is a usable pose (first frame: {why})")]
    Unusable {
        path: PathBuf,
        frames: usize,
        why: String,
    },
    #[error("{path}: {frames} frames to write, at most {MAX_FRAMES} (about 9 hours at 30 Hz)")]
    TooManyFrames { path: PathBuf, frames: usize },
}

pub type Result<T> = std::result::Result<T, ImportError>;

/// The most frames an import writes: each frame is ~1 KB in memory, so this bounds an
/// import to ~1 GB whatever the file's frame time or rate claims.
pub const MAX_FRAMES: usize = 1_000_000;

/// Imported frames plus their nominal rate, and what was cleaned on the way.
#[derive(Clone, Debug)]
pub struct Imported {
    pub frames: Vec<PoseFrame>,
    pub rate_hz: f32,
    /// One line per kind of input held or cleaned (counted, naming the file); the caller
    /// prints each as `warning: ...`.
    pub warnings: Vec<String>,
}

impl Imported {
    /// Checks what every importer must hand on: at least one frame, no more than
    /// [`MAX_FRAMES`], at least one usable pose ([`PoseFrame::unusable`]); counts the
    /// unusable frames in a warning.
    pub(crate) fn checked(
        path: &Path,
        frames: Vec<PoseFrame>,
        rate_hz: f32,
        mut warnings: Vec<String>,
    ) -> Result<Imported> {
        if frames.is_empty() {
            return Err(ImportError::Empty {
                path: path.to_owned(),
            });
        }
        if frames.len() > MAX_FRAMES {
            return Err(ImportError::TooManyFrames {
                path: path.to_owned(),
                frames: frames.len(),
            });
        }
        let unusable: Vec<String> = frames.iter().filter_map(|f| f.unusable()).collect();
        if unusable.len() == frames.len() {
            return Err(ImportError::Unusable {
                path: path.to_owned(),
                frames: frames.len(),
                why: unusable[0].clone(),
            });
        }
        if !unusable.is_empty() {
            warnings.push(format!(
                "{}: {} of {} frames are not usable poses (the cleaner drops them; first: {})",
                path.display(),
                unusable.len(),
                frames.len(),
                unusable[0]
            ));
        }
        Ok(Imported {
            frames,
            rate_hz,
            warnings,
        })
    }

    /// Prints the warnings on stderr, each on a line of its own starting `warning:`.
    pub fn print_warnings(&self) {
        for w in &self.warnings {
            eprintln!("warning: {w}");
        }
    }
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

/// As [`parse_f32`], and refuses NaN and infinities (which `f32::from_str` accepts).
pub(crate) fn parse_finite(path: &Path, line: usize, field: &str, tok: &str) -> Result<f32> {
    let v = parse_f32(path, line, field, tok)?;
    if !v.is_finite() {
        return Err(ImportError::Parse {
            path: path.to_owned(),
            line,
            what: format!("{field}: `{}` is not a finite number", tok.trim()),
        });
    }
    Ok(v)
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
