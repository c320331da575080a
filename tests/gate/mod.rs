//! What a test needs that a machine may lack: the assets folder (`TRYON_ASSETS`) and a
//! graphics adapter. Without one, a test skips: it prints why on the terminal (past the
//! test harness's capture) and adds a line to `target/tmp/skipped-tests.txt`, which
//! `.ci/run` counts. With `TRYON_REQUIRE_ASSETS=1` (or `TRYON_REQUIRE_GPU=1`) set, as CI
//! sets them, the same test fails instead, naming the variable.
#![allow(dead_code)]

use std::io::Write;
use std::path::PathBuf;

/// An asset (a path under the assets folder), or `None` after saying why the test skips.
pub fn asset(rel: &str) -> Option<PathBuf> {
    match tryon::assets::require(rel) {
        Ok(p) => Some(p),
        Err(e) => skip("TRYON_REQUIRE_ASSETS", &e.to_string()),
    }
}

/// The assets folder, or `None` after saying why the test skips.
pub fn assets_root() -> Option<PathBuf> {
    match tryon::assets::root().filter(|d| d.is_dir()) {
        Some(d) => Some(d),
        None => skip(
            "TRYON_REQUIRE_ASSETS",
            "no assets folder (set TRYON_ASSETS to it)",
        ),
    }
}

/// Whether a graphics adapter is here (any: llvmpipe or lavapipe will do); `false` after
/// saying why the test skips.
pub fn adapter() -> bool {
    match tryon::render::gpu::probe_adapter() {
        Ok(_) => true,
        Err(e) => skip::<()>("TRYON_REQUIRE_GPU", &e.to_string()).is_some(),
    }
}

/// The skip (or, with `require` set to 1, the failure) for a missing `why`.
pub fn skip<T>(require: &str, why: &str) -> Option<T> {
    let test = std::thread::current()
        .name()
        .unwrap_or("a test")
        .to_string();
    if std::env::var(require).as_deref() == Ok("1") {
        panic!("{require}=1, and {test} cannot run: {why}");
    }
    let line = format!("skip: {test}: {why} (set {require}=1 to fail instead)");
    let _ = writeln!(std::io::stderr(), "{line}");
    let log = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("skipped-tests.txt");
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
    {
        let _ = writeln!(f, "{line}");
    }
    None
}
