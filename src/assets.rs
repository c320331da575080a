//! Where the optional assets are: the MakeHuman CC0 body and clothes, the UC Berkeley
//! Garment Library and real captures. None of them ship with the project; a user points
//! `tryon` at their own copy with `--assets DIR` or the `TRYON_ASSETS` environment
//! variable (`--assets` wins). Every built-in default runs without them.
//!
//! Layout under DIR (each folder as its publisher ships it):
//!
//! | folder | what |
//! |---|---|
//! | `bodies/makehuman/` | `base.obj` (hm08, decimetres), `rig.cmu_mb.json`, `weights.cmu_mb.json`, ... |
//! | `garments/berkeley/` | `Garments/{tshirt,pants,...}/{coarse,isotropic}/*.obj`, `Materials/*.json` |
//! | `garments/makehuman/` | `<name>/<name>.obj` + `<name>.mhclo` |
//! | `mocap/bvh/` | `cmu/*.bvh`, `makehuman_poses/*.bvh` |
//! | `mocap/kinect_v2/` | `labanotation/*.csv`, `keraal/*.txt` |

use std::path::{Path, PathBuf};
use std::sync::RwLock;

/// The environment variable naming the assets folder.
pub const ENV: &str = "TRYON_ASSETS";

static OVERRIDE: RwLock<Option<PathBuf>> = RwLock::new(None);

/// Sets the assets folder for this process (`--assets DIR`), over `TRYON_ASSETS`. Also
/// exported as `TRYON_ASSETS`, so child processes (`tryon demo`'s stages) find the same.
pub fn set_root(dir: &Path) {
    *OVERRIDE.write().unwrap_or_else(|p| p.into_inner()) = Some(dir.to_path_buf());
    // Called from `main` before any thread is started.
    std::env::set_var(ENV, dir);
}

/// The assets folder: `--assets`, else `TRYON_ASSETS`; `None` when neither is set.
pub fn root() -> Option<PathBuf> {
    if let Some(d) = OVERRIDE.read().unwrap_or_else(|p| p.into_inner()).clone() {
        return Some(d);
    }
    std::env::var_os(ENV)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// `rel` under the assets folder, if that folder is set and the path exists there.
pub fn find(rel: impl AsRef<Path>) -> Option<PathBuf> {
    let p = root()?.join(rel);
    p.exists().then_some(p)
}

/// `rel` under the assets folder (whether or not it exists), or an error that says how to
/// point `tryon` at the assets.
pub fn require(rel: impl AsRef<Path>) -> Result<PathBuf, AssetError> {
    let rel = rel.as_ref();
    match root() {
        None => Err(AssetError {
            what: rel.display().to_string(),
            looked: None,
        }),
        Some(r) => {
            let p = r.join(rel);
            if p.exists() {
                Ok(p)
            } else {
                Err(AssetError {
                    what: rel.display().to_string(),
                    looked: Some(p),
                })
            }
        }
    }
}

/// A path relative to a scene file: next to the file first, then under the assets folder.
/// Absolute paths and paths that exist as given are returned unchanged.
pub fn resolve_relative(path: &Path, base_dir: Option<&Path>) -> PathBuf {
    if path.is_absolute() || path.exists() {
        return path.to_path_buf();
    }
    if let Some(b) = base_dir {
        let p = b.join(path);
        if p.exists() {
            return p;
        }
    }
    find(path).unwrap_or_else(|| path.to_path_buf())
}

/// The MakeHuman body's folder (`bodies/makehuman` under the assets folder).
pub fn makehuman_body_dir() -> Result<PathBuf, AssetError> {
    require("bodies/makehuman")
}

/// An asset that is not there, with where it was looked for.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{}", self.message())]
pub struct AssetError {
    /// The asset's path relative to the assets folder.
    pub what: String,
    /// Where it was looked for (`None`: no assets folder is set).
    pub looked: Option<PathBuf>,
}

impl AssetError {
    fn message(&self) -> String {
        match &self.looked {
            None => format!(
                "`{}` needs the assets folder: pass --assets DIR or set {ENV}=DIR (see README, Assets)",
                self.what
            ),
            Some(p) => format!(
                "`{}` is not in the assets folder (looked for {})",
                self.what,
                p.display()
            ),
        }
    }
}

/// Why a test or benchmark leaves out the runs that need `rel`: `None` when it is there.
pub fn skip_reason(rel: &str) -> Option<String> {
    match require(rel) {
        Ok(_) => None,
        Err(e) => Some(e.to_string()),
    }
}
