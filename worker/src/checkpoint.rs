//! A checkpoint as a job names it, made local: a path this host reads, or a job's artifact.

use std::path::{Path, PathBuf};

use tonic::Status;
use vms_proto::net::{get_artifact, Client};

/// Why a checkpoint named by a job could not be made local.
#[derive(Debug, thiserror::Error)]
pub enum FetchError {
    #[error("checkpoint `{0}`: not a file here and not JOB_ID/NAME")]
    Name(String),
    #[error("checkpoint `{name}`: {source}")]
    Coordinator { name: String, source: Status },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// The local base path of a checkpoint as jobs name it: `c` itself when this host has
/// `c.json` (or `c` is the `.json`), else the artifact `JOB_ID/NAME` (its `.safetensors`, then
/// its `.json`, the file a reader takes as the sign of a whole checkpoint) downloaded into
/// `cache/JOB_ID/`.
pub async fn fetch_checkpoint(
    client: &mut Client,
    c: &str,
    cache: &Path,
) -> Result<PathBuf, FetchError> {
    let local = Path::new(c);
    if local.with_extension("json").is_file() {
        return Ok(local.to_path_buf());
    }
    let (job, name) = c
        .split_once('/')
        .ok_or_else(|| FetchError::Name(c.to_string()))?;
    let dir = cache.join(job);
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| FetchError::Io { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    for ext in ["safetensors", "json"] {
        let file = format!("{name}.{ext}");
        let data =
            get_artifact(client, job, &file)
                .await
                .map_err(|source| FetchError::Coordinator {
                    name: c.to_string(),
                    source,
                })?;
        let path = dir.join(&file);
        std::fs::write(&path, data).map_err(io(&path))?;
    }
    Ok(dir.join(name))
}
