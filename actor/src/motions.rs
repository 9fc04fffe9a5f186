//! Motion resolution: a job's `motions` entries (`builtin:NAME`, a dataset directory, or
//! `artifact:NAME` fetched into a local directory beforehand) → reference clips for the envs.

use std::path::PathBuf;

use vms_robot::Robot;
use vms_sim::env::Reference;

use crate::error::ActorError;

/// The references of `motions` ([`vms_sim::motions::references`]); `artifact:NAME` entries are
/// read from `artifact_dir(NAME)`.
pub fn references(
    motions: &[String],
    robot: &'static Robot,
    artifact_dir: &dyn Fn(&str) -> Option<PathBuf>,
) -> Result<Vec<Reference>, ActorError> {
    vms_sim::motions::references(motions, robot, artifact_dir)
        .map_err(|e| ActorError::Motion(e.to_string()))
}

/// The references of several motion clusters, in order, and the cluster of each reference
/// (the many-teacher route: cluster k's clips are labelled by teacher k).
pub fn clustered_references(
    clusters: &[Vec<String>],
    robot: &'static Robot,
    artifact_dir: &dyn Fn(&str) -> Option<PathBuf>,
) -> Result<(Vec<Reference>, Vec<usize>), ActorError> {
    let (mut refs, mut cluster_of) = (Vec::new(), Vec::new());
    for (k, motions) in clusters.iter().enumerate() {
        let r = references(motions, robot, artifact_dir)
            .map_err(|e| ActorError::Motion(format!("cluster {k}: {e}")))?;
        cluster_of.extend(std::iter::repeat_n(k, r.len()));
        refs.extend(r);
    }
    Ok((refs, cluster_of))
}

/// The references a checkpoint runs on in one process: `given` where given, else the motions
/// it was trained on (built-in clips and dataset directories; no artifacts).
pub fn of_checkpoint(
    loaded: &crate::loaded::LoadedPolicy,
    given: &[String],
    robot: &'static Robot,
) -> Result<Vec<Reference>, ActorError> {
    references(&loaded.motions_or(given), robot, &|_| None)
}

/// The `artifact_dir` of [`references`] for datasets fetched into local directories
/// ((NAME, directory) pairs).
pub fn fetched(datasets: &[(String, PathBuf)]) -> impl Fn(&str) -> Option<PathBuf> + '_ {
    move |name| {
        datasets
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, d)| d.clone())
    }
}
