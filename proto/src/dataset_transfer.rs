//! A dataset moved through the coordinator's shared dataset space (artifacts `NAME/manifest.json`
//! and `NAME/<clip file>`), both ways, with one rule: the manifest is written last. A present
//! manifest therefore means a complete dataset — on the coordinator (which refuses a manifest
//! whose clips have not arrived, so no client can break the rule) and in a local copy (a
//! download interrupted half-way leaves no manifest, and `Dataset::open` refuses the folder).

use std::path::{Path, PathBuf};

use tonic::Status;

use crate::net::{get_artifact, put_artifact, Client};

/// The manifest of dataset `name` in the shared space.
pub fn manifest_name(name: &str) -> String {
    format!("{name}/manifest.json")
}

/// Why a dataset could not be moved.
#[derive(Debug, thiserror::Error)]
pub enum TransferError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{what}: {message}")]
    Manifest { what: String, message: String },
    #[error("artifact `{name}`: {}", source.message())]
    Coordinator { name: String, source: Status },
}

/// The clip files (`clips[].file`, relative to the dataset folder) that a manifest lists.
/// `what` names the manifest in errors.
pub fn manifest_files(manifest: &[u8], what: &str) -> Result<Vec<String>, TransferError> {
    let bad = |message: String| TransferError::Manifest {
        what: what.to_string(),
        message,
    };
    let v: serde_json::Value =
        serde_json::from_slice(manifest).map_err(|e| bad(format!("not JSON: {e}")))?;
    let clips = v["clips"]
        .as_array()
        .ok_or_else(|| bad("no `clips` list".into()))?;
    clips
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let f = c["file"]
                .as_str()
                .ok_or_else(|| bad(format!("clips[{i}]: no `file`")))?;
            if f.is_empty() || f.starts_with('/') || f.split('/').any(|p| p == "..") {
                return Err(bad(format!(
                    "clips[{i}].file: `{f}` is not inside the dataset"
                )));
            }
            Ok(f.to_string())
        })
        .collect()
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> TransferError + '_ {
    move |source| TransferError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn coordinator(name: &str) -> impl FnOnce(Status) -> TransferError + '_ {
    move |source| TransferError::Coordinator {
        name: name.to_string(),
        source,
    }
}

/// Uploads the dataset folder `dir` as `name`: every clip file its manifest lists, then the
/// manifest. Returns the number of clips.
pub async fn push_dataset(
    client: &mut Client,
    dir: &Path,
    name: &str,
) -> Result<usize, TransferError> {
    let manifest_path = dir.join("manifest.json");
    let manifest = std::fs::read(&manifest_path).map_err(io(&manifest_path))?;
    let files = manifest_files(&manifest, &manifest_path.display().to_string())?;
    for f in &files {
        let path = dir.join(f);
        let data = std::fs::read(&path).map_err(io(&path))?;
        let artifact = format!("{name}/{f}");
        put_artifact(client, "", &artifact, &data)
            .await
            .map_err(coordinator(&artifact))?;
    }
    let artifact = manifest_name(name);
    put_artifact(client, "", &artifact, &manifest)
        .await
        .map_err(coordinator(&artifact))?;
    Ok(files.len())
}

/// Downloads dataset `name` into the folder `dir` (created): the clip files, then the manifest.
/// Returns the number of clips.
pub async fn pull_dataset(
    client: &mut Client,
    name: &str,
    dir: &Path,
) -> Result<usize, TransferError> {
    let artifact = manifest_name(name);
    let manifest = get_artifact(client, "", &artifact)
        .await
        .map_err(coordinator(&artifact))?;
    let files = manifest_files(&manifest, &format!("artifact:{name}"))?;
    // A manifest from an earlier, interrupted download must not vouch for the new files.
    let local_manifest = dir.join("manifest.json");
    match std::fs::remove_file(&local_manifest) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(&local_manifest)(e)),
        _ => {}
    }
    for f in &files {
        let artifact = format!("{name}/{f}");
        let data = get_artifact(client, "", &artifact)
            .await
            .map_err(coordinator(&artifact))?;
        let path = dir.join(f);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        std::fs::write(&path, data).map_err(io(&path))?;
    }
    std::fs::write(&local_manifest, manifest).map_err(io(&local_manifest))?;
    Ok(files.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_manifest_lists_its_clip_files_and_nothing_outside_the_dataset() {
        let m =
            br#"{"version":1,"clips":[{"name":"a","file":"clips/a.csv"},{"file":"clips/b.npz"}]}"#;
        assert_eq!(
            manifest_files(m, "m").unwrap(),
            ["clips/a.csv", "clips/b.npz"]
        );
        for (bad, says) in [
            (&b"{"[..], "not JSON"),
            (br#"{"clips":3}"#, "no `clips`"),
            (br#"{"clips":[{"name":"a"}]}"#, "clips[0]: no `file`"),
            (br#"{"clips":[{"file":"../x.csv"}]}"#, "not inside"),
            (br#"{"clips":[{"file":"/etc/passwd"}]}"#, "not inside"),
        ] {
            let e = manifest_files(bad, "d/manifest.json")
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("d/manifest.json: ") && e.contains(says),
                "{e}"
            );
        }
    }
}
