//! A motion as the command line and the runtime name one: `builtin:NAME` (a built-in clip), a
//! dataset's stored clip (`DIR/clips/ID.safetensors`, as imported), or a motion file (CSV, PKL,
//! NPZ: every motion it holds, read with the given options).

use std::path::Path;

use vms_robot::{Robot, RobotError};

use crate::builtin::UnknownBuiltin;
use crate::dataset::{Dataset, DatasetError};
use crate::error::MotionError;
use crate::import::load_file;
use crate::loaded::LoadedMotion;
use crate::readers::ReadOptions;

/// Why a motion could not be opened; each names what it was given.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error(transparent)]
    Builtin(#[from] UnknownBuiltin),
    #[error("built-in clip: {0}")]
    Generate(#[from] RobotError),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error(transparent)]
    File(#[from] MotionError),
    /// `--ground` asked of a clip that is not read from a motion file.
    #[error(
        "{0}: --ground applies to motion files (built-in clips are generated on the floor, a \
         dataset's clips are read as they were imported)"
    )]
    GroundStored(String),
    /// A file that holds no motion.
    #[error("{0}: holds no motion")]
    Empty(String),
}

/// The motions `spec` names (one for a built-in or stored clip; `options` apply to motion files
/// only).
pub fn open(
    spec: &str,
    options: &ReadOptions,
    robot: &Robot,
) -> Result<Vec<LoadedMotion>, OpenError> {
    let file = Path::new(spec);
    let stored =
        spec.starts_with("builtin:") || file.extension().is_some_and(|e| e == "safetensors");
    if stored && options.ground {
        return Err(OpenError::GroundStored(spec.into()));
    }
    if let Some(name) = spec.strip_prefix("builtin:") {
        let clip = crate::builtin::generate(crate::builtin::find(name)?, robot)?;
        return Ok(vec![crate::builtin::to_loaded(clip, robot)]);
    }
    if stored {
        let (ds, entry) = Dataset::of_clip_file(file)?;
        return Ok(vec![ds.load_motion(&entry, robot)?]);
    }
    Ok(load_file(file, options, robot)?)
}

/// The first motion `spec` names, as a clip.
pub fn open_clip(
    spec: &str,
    options: &ReadOptions,
    robot: &Robot,
) -> Result<crate::MotionClip, OpenError> {
    open(spec, options, robot)?
        .into_iter()
        .next()
        .map(|m| m.clip)
        .ok_or_else(|| OpenError::Empty(spec.into()))
}
