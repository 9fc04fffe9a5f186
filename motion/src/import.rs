//! The import pipeline of one file: read → check → resample to 50 Hz → derive tracks by FK →
//! physical warnings.

use std::path::{Path, PathBuf};

use vms_robot::Robot;

use crate::clip::{MotionClip, MotionFormat, SourceMotion};
use crate::error::{MotionError, Warning, WarningKind};
use crate::loaded::LoadedMotion;
use crate::readers::{read_file, ReadOptions};
use crate::resample::to_policy_rate;
use crate::track::MotionTrack;
use crate::validate::{check_source, physical_warnings};

/// Imports every clip of one file.
pub fn load_file(
    path: &Path,
    options: &ReadOptions,
    robot: &Robot,
) -> Result<Vec<LoadedMotion>, MotionError> {
    let (sources, reader_warnings) = read_file(path, options)?;
    sources
        .into_iter()
        .map(|s| from_source(path, s, reader_warnings.clone(), options.ground, robot))
        .collect()
}

/// Checks, resamples, grounds (with `ground`: [`crate::ground`]) and derives one source clip.
pub fn from_source(
    path: &Path,
    mut source: SourceMotion,
    mut warnings: Vec<Warning>,
    ground: bool,
    robot: &Robot,
) -> Result<LoadedMotion, MotionError> {
    warnings.extend(check_source(path, &mut source)?);
    let mut clip = to_policy_rate(&source);
    if ground {
        if let Some(f) = crate::ground::ground(&mut clip, robot) {
            let r = f.report(&[]);
            if r.offset_m.abs() >= 1e-4 || r.drift_m >= 1e-4 {
                warnings.push(Warning {
                    kind: WarningKind::Grounded,
                    count: clip.frames(),
                    message: format!(
                        "root height shifted by {:+.1} mm (the feet's stance level; the floor drifts by up to {:.1} mm inside the clip) so that stance soles rest on the ground",
                        r.offset_m * 1000.0,
                        r.drift_m * 1000.0
                    ),
                });
            }
        }
    }
    Ok(from_clip(
        path,
        source.format,
        source.fps,
        source.frames(),
        source.dof,
        clip,
        warnings,
        robot,
    ))
}

/// Derives the tracks and physical warnings of a clip already at the policy rate.
#[allow(clippy::too_many_arguments)]
pub fn from_clip(
    path: &Path,
    format: MotionFormat,
    source_fps: f64,
    source_frames: usize,
    source_dof: usize,
    clip: MotionClip,
    mut warnings: Vec<Warning>,
    robot: &Robot,
) -> LoadedMotion {
    let track = MotionTrack::new(&clip, robot);
    warnings.extend(physical_warnings(&clip, &track, robot));
    LoadedMotion {
        source_path: path.to_path_buf(),
        format,
        source_fps,
        source_frames,
        source_dof,
        clip,
        track,
        warnings,
    }
}

/// Expands files and directories (recursively, sorted by name) into motion files. Directory
/// symlinks are followed, but one that leads back into a directory being walked (a loop, such
/// as `loop -> .`) is skipped with a warning, and a file reached a second time (through another
/// link) is listed once: no walk hangs and nothing is imported twice.
pub fn collect_inputs(paths: &[PathBuf]) -> Result<Vec<PathBuf>, MotionError> {
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for p in paths {
        let meta = std::fs::metadata(p).map_err(|source| MotionError::Io {
            path: p.clone(),
            source,
        })?;
        if !meta.is_dir() {
            out.push(p.clone());
            continue;
        }
        for entry in walkdir::WalkDir::new(p)
            .follow_links(true)
            .sort_by_file_name()
        {
            let e = match entry {
                Ok(e) => e,
                Err(err) => {
                    let at = err.path().unwrap_or(p).to_path_buf();
                    if let Some(ancestor) = err.loop_ancestor() {
                        tracing::warn!(
                            "{}: a symlink loop back to {} (skipped)",
                            at.display(),
                            ancestor.display()
                        );
                        continue;
                    }
                    if err.depth() == 0 {
                        return Err(MotionError::Io {
                            path: at,
                            source: err
                                .into_io_error()
                                .unwrap_or_else(|| std::io::Error::other("unreadable")),
                        });
                    }
                    tracing::warn!("{}: {err} (skipped)", at.display());
                    continue;
                }
            };
            if !e.file_type().is_file() || !crate::readers::is_motion_file(e.path()) {
                continue;
            }
            let key = std::fs::canonicalize(e.path()).unwrap_or_else(|_| e.path().to_path_buf());
            if seen.insert(key) {
                out.push(e.into_path());
            } else {
                tracing::warn!("{}: the same file again (listed once)", e.path().display());
            }
        }
    }
    Ok(out)
}

/// Why an import wrote nothing.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("no motion files found in the given paths")]
    NoInputs,
    #[error("{} of {total} input files are invalid; nothing was written (use --skip-invalid to import the rest):\n{}", errors.len(), errors.iter().map(|e| format!("  {e}")).collect::<Vec<_>>().join("\n"))]
    Invalid {
        errors: Vec<MotionError>,
        total: usize,
    },
    #[error(transparent)]
    Input(#[from] MotionError),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
}

/// What an import did.
#[derive(Debug)]
pub struct ImportReport {
    pub files: usize,
    /// Files skipped as invalid (only with `skip_invalid`).
    pub skipped: Vec<MotionError>,
    pub summary: crate::dataset::WriteSummary,
    /// The imported clips' names and warnings.
    pub warnings: Vec<(String, Vec<Warning>)>,
}

/// Imports files and directories into the dataset at `out`. Every input is read and checked
/// before anything is written; if any is invalid the import fails listing every bad file and
/// writes nothing, unless `skip_invalid`.
pub fn import_paths(
    paths: &[PathBuf],
    out: &Path,
    options: &ReadOptions,
    skip_invalid: bool,
    robot: &Robot,
    mut progress: impl FnMut(&Path),
) -> Result<ImportReport, ImportError> {
    let files = collect_inputs(paths)?;
    if files.is_empty() {
        return Err(ImportError::NoInputs);
    }
    let mut motions = Vec::new();
    let mut errors = Vec::new();
    for f in &files {
        progress(f);
        match load_file(f, options, robot) {
            Ok(m) => motions.extend(m),
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() && !skip_invalid {
        return Err(ImportError::Invalid {
            errors,
            total: files.len(),
        });
    }
    let mut dataset = crate::dataset::Dataset::open_or_new(out, robot)?;
    let summary = dataset.add(&motions, options.keep_near_duplicates)?;
    Ok(ImportReport {
        files: files.len(),
        skipped: errors,
        summary,
        warnings: motions
            .iter()
            .map(|m| (m.clip.name.clone(), m.warnings.clone()))
            .collect(),
    })
}
