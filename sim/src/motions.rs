//! Motion resolution: a config's `motions` entries (`builtin:NAME`, a dataset directory, or
//! `artifact:NAME` fetched into a local directory beforehand) → the reference clips of the envs.
//! Computation only (no service): `vms train`, the actors and the Python binding resolve the
//! same entries the same way.

use std::path::{Path, PathBuf};

use vms_config::MotionSource;
use vms_robot::Robot;

use crate::env::Reference;
use crate::error::SimError;

/// The references of `motions`; `artifact:NAME` entries are read from `artifact_dir(NAME)`.
/// Errors name the entry (`motions[i]`) and the file or clip at fault.
pub fn references(
    motions: &[String],
    robot: &'static Robot,
    artifact_dir: &dyn Fn(&str) -> Option<PathBuf>,
) -> Result<Vec<Reference>, SimError> {
    let mut out = Vec::new();
    for (i, m) in motions.iter().enumerate() {
        match MotionSource::parse(m) {
            MotionSource::Builtin(name) => {
                let spec = vms_motion::builtin::find(&name)
                    .map_err(|e| SimError::Motion(format!("motions[{i}]: {e}")))?;
                let clip = vms_motion::builtin::generate(spec, robot)
                    .map_err(|e| SimError::Motion(format!("motions[{i}] `{m}`: {e}")))?;
                out.push(Reference::new(clip, robot));
            }
            MotionSource::Dataset(dir) => load_dataset(Path::new(&dir), i, robot, &mut out)?,
            MotionSource::Artifact(name) => {
                let dir = artifact_dir(&name).ok_or_else(|| {
                    SimError::Motion(format!("motions[{i}]: artifact `{name}` not available"))
                })?;
                load_dataset(&dir, i, robot, &mut out)?
            }
        }
    }
    if out.is_empty() {
        return Err(SimError::Motion("no reference motion given".into()));
    }
    Ok(out)
}

fn load_dataset(
    dir: &Path,
    i: usize,
    robot: &'static Robot,
    out: &mut Vec<Reference>,
) -> Result<(), SimError> {
    let ds = vms_motion::Dataset::open(dir)
        .map_err(|e| SimError::Motion(format!("motions[{i}] `{}`: {e}", dir.display())))?;
    for e in &ds.manifest.clips {
        let clip = ds
            .load_clip(e)
            .map_err(|e| SimError::Motion(format!("motions[{i}] `{}`: {e}", dir.display())))?;
        out.push(Reference::new(clip, robot));
    }
    Ok(())
}
