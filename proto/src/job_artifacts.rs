//! A job's artifacts (checkpoints, metrics, event files, reports) downloaded into a folder, as
//! `vms fetch` and `vms local` bring them home.

use std::path::Path;

use crate::dataset_transfer::TransferError;
use crate::net::{get_artifact, Client};

/// The iterations N of a job's checkpoints, from its `model_N.json` artifacts (the JSON is
/// uploaded after the weights), in the order the job lists them.
pub fn checkpoint_iterations(job: &crate::Job) -> Vec<u64> {
    job.artifacts
        .iter()
        .filter_map(|a| {
            a.name
                .strip_prefix("model_")?
                .strip_suffix(".json")?
                .parse::<u64>()
                .ok()
        })
        .collect()
}

/// Downloads every artifact of `job` into `out` (names with `/` become subfolders); returns
/// their names.
pub async fn pull_job(
    client: &mut Client,
    job: &str,
    out: &Path,
) -> Result<Vec<String>, TransferError> {
    let coordinator = |name: &str| {
        let name = name.to_string();
        move |source| TransferError::Coordinator { name, source }
    };
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| TransferError::Io { path, source }
    };
    let j = client
        .get_job(crate::GetJobRequest {
            job_id: job.to_string(),
        })
        .await
        .map_err(coordinator(job))?
        .into_inner();
    std::fs::create_dir_all(out).map_err(io(out))?;
    let mut names = Vec::new();
    for a in &j.artifacts {
        let data = get_artifact(client, job, &a.name)
            .await
            .map_err(coordinator(&format!("{job}/{}", a.name)))?;
        if a.name.starts_with('/') || a.name.split('/').any(|p| p == "..") {
            return Err(TransferError::Manifest {
                what: format!("job {job}"),
                message: format!("artifact `{}` is not inside the job", a.name),
            });
        }
        let path = out.join(&a.name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        std::fs::write(&path, data).map_err(io(&path))?;
        names.push(a.name.clone());
    }
    Ok(names)
}
