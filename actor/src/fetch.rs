//! What a work unit fetches from the coordinator before it runs: the checkpoint a job names and
//! the `artifact:NAME` datasets of its motions, into this actor's cache directory
//! (`$TMPDIR/vms-actor-WORKER/`, removed when the actor stops).

use std::path::PathBuf;

use vms_proto::net::Client;

use crate::error::ActorError;

/// A checkpoint as a job names it, local: fetched into this actor's cache when it is a job's
/// artifact.
pub async fn fetch_checkpoint(
    client: &mut Client,
    c: &str,
    worker: &str,
) -> Result<PathBuf, ActorError> {
    let cache = cache_dir(worker).join("checkpoints");
    vms_worker::fetch_checkpoint(client, c, &cache)
        .await
        .map_err(|e| ActorError::Config(e.to_string()))
}

/// Downloads every `artifact:NAME` dataset of `motions` into a cache directory of this actor
/// (`vms_proto::dataset_transfer::pull_dataset`: the manifest written last); returns (NAME,
/// directory) pairs.
pub async fn fetch_datasets(
    client: &mut Client,
    motions: &[String],
    worker: &str,
) -> Result<Vec<(String, PathBuf)>, ActorError> {
    use vms_proto::dataset_transfer::{pull_dataset, TransferError};
    let mut out = Vec::new();
    for m in motions {
        let vms_config::MotionSource::Artifact(name) = vms_config::MotionSource::parse(m) else {
            continue;
        };
        let dir = cache_dir(worker).join(&name);
        pull_dataset(client, &name, &dir)
            .await
            .map_err(|e| match e {
                TransferError::Coordinator { source, .. } => ActorError::Coordinator(source),
                e => ActorError::Motion(format!("artifact:{name}: {e}")),
            })?;
        out.push((name, dir));
    }
    Ok(out)
}

/// This actor's cache of fetched checkpoints and datasets: `$TMPDIR/vms-actor-WORKER`.
pub fn cache_dir(worker: &str) -> PathBuf {
    std::env::temp_dir().join(format!("vms-actor-{worker}"))
}

/// Removes the cache of worker `worker` (nothing to do when it fetched nothing).
pub fn remove_cache(worker: &str) {
    let dir = cache_dir(worker);
    match std::fs::remove_dir_all(&dir) {
        Ok(()) => tracing::info!(dir = %dir.display(), "removed the actor's cache"),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => tracing::warn!(dir = %dir.display(), "could not remove the actor's cache: {e}"),
    }
}
