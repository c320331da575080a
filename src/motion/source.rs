//! A scene's `[body] motion`: a built-in name or a recording file, turned into the MCAP
//! pose recording the avatar is replayed on ([`crate::drive::AvatarMotion`]).
//!
//! - Built-in synthetic motions by name: `walk`, `turn`, `arm-swing`, `squat`,
//!   `cross-arms`, `t-pose` (their checked-in recordings, `recordings/NAME.mcap`;
//!   synthesised the same way when a build has no `recordings/` folder).
//! - `walk-capsules` (the analytic capsule walk) and `static` (the rest pose): no avatar.
//! - A file, by its extension: `.mcap` (a pose recording), `.bvh` (BVH, forward kinematics
//!   onto the 25 Kinect joints, resampled at 30 Hz), `.csv` (Kinect v2 CSV,
//!   LabanotationSuite), `.txt` (KERAAL Kinect text, 30 Hz). The last three are imported on
//!   load with [`crate::import`] and go through the same cleaning and retargeting as a
//!   recording (through a temporary MCAP file that is removed once read).

use crate::import::ImportError;
use crate::recording::{RecordingError, RecordingMeta};
use crate::synth::Motion;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The rate imported captures without their own timestamps (BVH resampling, KERAAL) get:
/// the Kinect's.
pub const IMPORT_RATE_HZ: f32 = 30.0;

/// Why a motion could not be named or loaded.
#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    #[error("`{value}` is not a built-in motion ({names}) nor a recording file (.mcap, .bvh, .csv = Kinect v2 CSV, .txt = KERAAL)")]
    Unknown { value: String, names: String },
    #[error("{path}: no such motion file")]
    Missing { path: PathBuf },
    #[error("{path}: `.{ext}` is not a motion file extension (.mcap, .bvh, .csv = Kinect v2 CSV, .txt = KERAAL)")]
    Extension { path: PathBuf, ext: String },
    #[error(transparent)]
    Import(#[from] ImportError),
    #[error(transparent)]
    Recording(#[from] RecordingError),
}

pub type Result<T> = std::result::Result<T, MotionError>;

/// The formats of a motion file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotionFormat {
    Mcap,
    Bvh,
    KinectCsv,
    Keraal,
}

impl MotionFormat {
    /// By extension (case-insensitive): mcap, bvh, csv, txt.
    pub fn from_path(path: &Path) -> Option<MotionFormat> {
        let ext = path.extension()?.to_string_lossy().to_ascii_lowercase();
        Some(match ext.as_str() {
            "mcap" => MotionFormat::Mcap,
            "bvh" => MotionFormat::Bvh,
            "csv" => MotionFormat::KinectCsv,
            "txt" => MotionFormat::Keraal,
            _ => return None,
        })
    }

    /// The name reports use (`motion_source`).
    pub fn source(self) -> &'static str {
        match self {
            MotionFormat::Mcap => "mcap",
            MotionFormat::Bvh => "bvh",
            MotionFormat::KinectCsv => "kinect-csv",
            MotionFormat::Keraal => "keraal",
        }
    }
}

/// What `[body] motion` names.
#[derive(Clone, Debug, PartialEq)]
pub enum MotionSpec {
    /// A built-in synthetic motion on the avatar.
    Synthetic(Motion),
    /// The analytic capsule walk (no avatar).
    WalkCapsules,
    /// The capsule body standing still (no avatar).
    Static,
    /// A recording or capture file on the avatar.
    File { path: PathBuf, format: MotionFormat },
}

impl MotionSpec {
    /// A built-in name, or a path with a motion file extension (the file is looked for
    /// when the motion is loaded). Anything else is refused, naming what is accepted.
    pub fn parse(value: &str) -> Result<MotionSpec> {
        match value {
            "walk-capsules" => return Ok(MotionSpec::WalkCapsules),
            "static" => return Ok(MotionSpec::Static),
            _ => {}
        }
        if let Ok(m) = value.parse::<Motion>() {
            return Ok(MotionSpec::Synthetic(m));
        }
        let path = PathBuf::from(value);
        match (MotionFormat::from_path(&path), path.extension()) {
            (Some(format), _) => Ok(MotionSpec::File { path, format }),
            (None, Some(ext)) if value.contains('/') || value.contains('.') => {
                Err(MotionError::Extension {
                    ext: ext.to_string_lossy().into_owned(),
                    path,
                })
            }
            _ => Err(MotionError::Unknown {
                value: value.into(),
                names: Self::names().join(", "),
            }),
        }
    }

    /// The built-in names.
    pub fn names() -> Vec<&'static str> {
        let mut n: Vec<&str> = Motion::ALL.iter().map(|m| m.name()).collect();
        n.extend(["walk-capsules", "static"]);
        n
    }

    /// `motion_source` in reports: synthetic, mcap, bvh, kinect-csv or keraal.
    pub fn source(&self) -> &'static str {
        match self {
            MotionSpec::File { format, .. } => format.source(),
            _ => "synthetic",
        }
    }

    /// A short name: the built-in name or the file's stem.
    pub fn name(&self) -> String {
        match self {
            MotionSpec::Synthetic(m) => m.name().into(),
            MotionSpec::WalkCapsules => "walk-capsules".into(),
            MotionSpec::Static => "static".into(),
            MotionSpec::File { path, .. } => path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        }
    }

    /// Whether the motion moves the skinned avatar (a recording) rather than capsules.
    pub fn on_avatar(&self) -> bool {
        matches!(self, MotionSpec::Synthetic(_) | MotionSpec::File { .. })
    }

    /// Calls `f` with an MCAP pose recording of this motion: the file itself, the built-in
    /// recording, or a temporary file the capture was imported into (removed after `f`).
    /// `None` for the capsule motions.
    pub fn with_recording<T>(&self, f: impl FnOnce(&Path) -> T) -> Result<Option<T>> {
        let (frames, source) = match self {
            MotionSpec::WalkCapsules | MotionSpec::Static => return Ok(None),
            MotionSpec::Synthetic(m) => {
                let p = crate::recording::builtin_recording(m.name());
                if p.is_file() {
                    return Ok(Some(f(&p)));
                }
                let seconds = if *m == Motion::TPose { 2.0 } else { 4.0 };
                let frames = crate::synth::synthesize(
                    *m,
                    seconds,
                    IMPORT_RATE_HZ,
                    &crate::synth::SynthOptions::default(),
                );
                (frames, format!("synth {m} seconds {seconds}"))
            }
            MotionSpec::File { path, format } => {
                if !path.is_file() {
                    return Err(MotionError::Missing { path: path.clone() });
                }
                let imported = match format {
                    MotionFormat::Mcap => return Ok(Some(f(path))),
                    MotionFormat::Bvh => crate::import::bvh::import(path, IMPORT_RATE_HZ, None)?,
                    MotionFormat::KinectCsv => crate::import::kinect_csv::import(path)?,
                    MotionFormat::Keraal => crate::import::keraal::import(path, IMPORT_RATE_HZ)?,
                };
                imported.print_warnings();
                (
                    imported.frames,
                    format!("{} {}", format.source(), path.display()),
                )
            }
        };
        let tmp = TempRecording::write(&frames, &source)?;
        Ok(Some(f(&tmp.path)))
    }
}

/// An MCAP file in the temporary folder, removed when dropped.
struct TempRecording {
    path: PathBuf,
}

impl TempRecording {
    fn write(frames: &[crate::pose::PoseFrame], source: &str) -> Result<TempRecording> {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let path = std::env::temp_dir().join(format!(
            "tryon-motion-{}-{}.mcap",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let meta = RecordingMeta {
            source: source.into(),
            rate_hz: crate::import::estimate_rate(frames),
        };
        // Removed on drop even when writing fails half-way.
        let tmp = TempRecording { path };
        crate::recording::write_recording(&tmp.path, frames, &meta)?;
        Ok(tmp)
    }
}

impl Drop for TempRecording {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_names_and_files_are_told_apart_by_name_and_extension() {
        assert_eq!(
            MotionSpec::parse("squat").unwrap(),
            MotionSpec::Synthetic(Motion::Squat)
        );
        assert_eq!(MotionSpec::parse("static").unwrap(), MotionSpec::Static);
        for (f, src) in [
            ("a/b.bvh", "bvh"),
            ("x.CSV", "kinect-csv"),
            ("G3-Kinect-x.txt", "keraal"),
            ("r.mcap", "mcap"),
        ] {
            assert_eq!(MotionSpec::parse(f).unwrap().source(), src, "{f}");
        }
        let e = MotionSpec::parse("dance.fbx").unwrap_err().to_string();
        assert!(e.contains("dance.fbx") && e.contains(".fbx"), "{e}");
        let e = MotionSpec::parse("moonwalk").unwrap_err().to_string();
        assert!(e.contains("moonwalk") && e.contains("arm-swing"), "{e}");
    }

    #[test]
    fn a_missing_motion_file_is_named() {
        let s = MotionSpec::parse("/nowhere/walk.bvh").unwrap();
        let e = s.with_recording(|_| ()).unwrap_err().to_string();
        assert!(e.contains("/nowhere/walk.bvh"), "{e}");
    }
}
