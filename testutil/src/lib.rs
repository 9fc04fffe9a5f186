//! The one place tests find the shared reference material (`VMS_SHARED`, default `../shared`
//! beside the repository). Where it is absent — a user's fresh clone — tests that need it skip
//! with a printed reason; everything else runs without it. [`browser`] starts headless Chromium
//! for the viewer's tests.

use std::path::{Path, PathBuf};

pub mod browser;
pub mod http;

/// The shared folder, if present.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("VMS_SHARED") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"),
    };
    dir.join("reference")
        .is_dir()
        .then(|| dir.canonicalize().unwrap_or(dir))
}

/// A path under `shared/reference/`, or `None` after printing why the calling test skips.
pub fn reference(rel: &str) -> Option<PathBuf> {
    match shared_dir() {
        Some(d) => {
            let p = d.join("reference").join(rel);
            if p.exists() {
                Some(p)
            } else {
                eprintln!("SKIP: {} not found in the shared folder", p.display());
                None
            }
        }
        None => {
            eprintln!(
                "SKIP: shared reference folder not found (set VMS_SHARED or place it at ../shared)"
            );
            None
        }
    }
}

/// Skips the calling test (returns from it) when the reference path is absent.
#[macro_export]
macro_rules! require_reference {
    ($rel:expr) => {
        match $crate::reference($rel) {
            Some(p) => p,
            None => return,
        }
    };
}
