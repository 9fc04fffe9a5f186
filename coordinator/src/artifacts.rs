//! The artifact store: checkpoints and metrics of each job under `jobs/<job>/<name>`, datasets
//! shared by all jobs under `datasets/<name>/…` (an empty job id),
//! through the `object_store` crate — a local directory by default; an S3-compatible store on a
//! cluster is the same interface. Names are relative paths of plain characters (no `..`).

use std::sync::Arc;

use bytes::Bytes;
use object_store::local::LocalFileSystem;
use object_store::path::Path as StorePath;
use object_store::{ObjectStore, PutPayload};

use crate::error::CoordinatorError;

#[derive(Clone)]
pub struct Artifacts {
    store: Arc<dyn ObjectStore>,
}

/// Checks an artifact name: relative, `[A-Za-z0-9._-]` segments separated by `/`, no `..`.
pub fn check_name(name: &str) -> Result<(), CoordinatorError> {
    let ok = !name.is_empty()
        && name.len() <= 512
        && name.split('/').all(|seg| {
            !seg.is_empty()
                && seg != "."
                && seg != ".."
                && seg
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
        });
    if ok {
        Ok(())
    } else {
        Err(CoordinatorError::Invalid(format!(
            "artifact name `{name}`: use relative paths of [A-Za-z0-9._-] segments"
        )))
    }
}

impl Artifacts {
    /// A local directory (created if missing).
    pub fn local(dir: &std::path::Path) -> Result<Artifacts, CoordinatorError> {
        std::fs::create_dir_all(dir)?;
        Ok(Artifacts {
            store: Arc::new(LocalFileSystem::new_with_prefix(dir)?),
        })
    }

    /// `jobs/<job>/<name>`, or `datasets/<name>` for the shared dataset space (empty job id).
    fn key(job_id: &str, name: &str) -> StorePath {
        if job_id.is_empty() {
            StorePath::from(format!("datasets/{name}"))
        } else {
            StorePath::from(format!("jobs/{job_id}/{name}"))
        }
    }

    pub async fn put(
        &self,
        job_id: &str,
        name: &str,
        data: Bytes,
    ) -> Result<u64, CoordinatorError> {
        check_name(name)?;
        let n = data.len() as u64;
        self.store
            .put(&Self::key(job_id, name), PutPayload::from_bytes(data))
            .await?;
        Ok(n)
    }

    pub async fn get(&self, job_id: &str, name: &str) -> Result<Bytes, CoordinatorError> {
        check_name(name)?;
        match self.store.get(&Self::key(job_id, name)).await {
            Ok(r) => Ok(r.bytes().await?),
            Err(object_store::Error::NotFound { .. }) => Err(CoordinatorError::NotFound(format!(
                "job `{job_id}` has no artifact `{name}`"
            ))),
            Err(e) => Err(e.into()),
        }
    }
}
