//! Readers: one per file format, each converting at the edge to a [`SourceMotion`] with
//! quaternions in xyzw order and a map from the source joint order to the VMS 23-DoF order.

pub mod csv;
pub mod npz;
pub mod pickle;
pub mod pkl;

use std::path::Path;

use crate::clip::{QuatOrder, SourceMotion};
use crate::error::{MotionError, Warning};

/// Options for reading and loading source files.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReadOptions {
    /// Quaternion order of CSV files (pickles and npz files have a fixed order).
    pub quat_order: QuatOrder,
    /// After resampling, shift each clip's root height so that its stance soles rest on the
    /// floor ([`crate::ground`], by the feet's stance level); off keeps the heights as the file
    /// has them.
    pub ground: bool,
    /// On import into a dataset, keep a clip that nearly repeats one already there or imported
    /// with it ([`crate::similarity`]); off (the default) skips it and reports it.
    pub keep_near_duplicates: bool,
}

/// Reads every clip in a file (a PBHC pickle may hold several), with reader warnings.
pub fn read_file(
    path: &Path,
    options: &ReadOptions,
) -> Result<(Vec<SourceMotion>, Vec<Warning>), MotionError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("csv") => csv::read(path, options.quat_order).map(|(m, w)| (vec![m], w)),
        Some("pkl") | Some("pickle") | Some("joblib") => pkl::read(path).map(|m| (m, Vec::new())),
        Some("npz") => npz::read(path).map(|m| (vec![m], Vec::new())),
        _ => Err(MotionError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// True if `path` has an extension that [`read_file`] understands.
pub fn is_motion_file(path: &Path) -> bool {
    matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref(),
        Some("csv" | "pkl" | "pickle" | "joblib" | "npz")
    )
}

/// File stem as the clip name.
pub(crate) fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "clip".into())
}
