//! The end of a `CURATE_DATASET` job: from the merged shards, the clips the oracle completed
//! often enough (success rate ≥ min_success) and that passed the static filters make a new
//! dataset artifact. Its manifest is the source's with the excluded entries left out (every
//! kept entry, content hash included, verbatim), its clip files are copies of the source's; the
//! manifest is written last, so a dataset artifact never names a file that is missing. The
//! report lists every excluded clip with its reason and figures.

use bytes::Bytes;
use tonic::Status;
use vms_config::curate::{CurateJob, CurationReport, Exclusion};
use vms_config::eval::EvalShard;
use vms_config::oracle::oracle_verdicts;

use crate::artifacts::Artifacts;

/// What curation wrote: the report and the shared artifacts (name, size) to register.
pub struct Curated {
    pub report: CurationReport,
    pub written: Vec<(String, u64)>,
}

/// Writes the curated dataset `c.output` from `c.source` and the shards' results.
pub async fn write_curated(
    artifacts: &Artifacts,
    c: &CurateJob,
    checkpoint: &str,
    shards: &[EvalShard],
) -> Result<Curated, Status> {
    let source_manifest = artifacts
        .get("", &format!("{}/manifest.json", c.source))
        .await?;
    let mut manifest: serde_json::Value = serde_json::from_slice(&source_manifest)
        .map_err(|e| Status::internal(format!("{}/manifest.json: {e}", c.source)))?;
    let entries = manifest["clips"]
        .as_array()
        .cloned()
        .ok_or_else(|| Status::internal(format!("{}/manifest.json: no clips", c.source)))?;
    let mut kept_idx = Vec::new();
    // The static filters' exclusions, then the oracle's.
    let mut excluded: Vec<Exclusion> = shards.iter().flat_map(|s| s.excluded.clone()).collect();
    for s in shards {
        let (kept, out) = oracle_verdicts(&s.indices, &s.clips, c.min_success);
        kept_idx.extend(kept);
        excluded.extend(out);
    }
    if kept_idx.len() + excluded.len() != entries.len() {
        return Err(Status::internal(format!(
            "the shards account for {} of the {} clips of `{}`",
            kept_idx.len() + excluded.len(),
            entries.len(),
            c.source
        )));
    }
    kept_idx.sort_unstable();
    excluded.sort_by_key(|e| e.index);
    let mut written = Vec::new();
    let mut kept_entries = Vec::with_capacity(kept_idx.len());
    let mut kept_names = Vec::with_capacity(kept_idx.len());
    for &i in &kept_idx {
        let e = entries
            .get(i)
            .ok_or_else(|| Status::internal(format!("clip index {i} out of range")))?;
        let file = e["file"]
            .as_str()
            .ok_or_else(|| Status::internal(format!("{}: clip {i} has no file", c.source)))?;
        let data = artifacts.get("", &format!("{}/{file}", c.source)).await?;
        let name = format!("{}/{file}", c.output);
        let size = artifacts.put("", &name, data).await?;
        written.push((name, size));
        kept_names.push(e["name"].as_str().unwrap_or_default().to_string());
        kept_entries.push(e.clone());
    }
    manifest["clips"] = serde_json::Value::Array(kept_entries);
    let bytes = Bytes::from(
        serde_json::to_vec_pretty(&manifest).map_err(|e| Status::internal(e.to_string()))?,
    );
    let name = format!("{}/manifest.json", c.output);
    let size = artifacts.put("", &name, bytes).await?;
    written.push((name, size));
    Ok(Curated {
        report: CurationReport {
            source: c.source.clone(),
            output: c.output.clone(),
            checkpoint: checkpoint.to_string(),
            min_success: c.min_success,
            filters: c.filters.clone(),
            clips_in: entries.len(),
            clips_kept: kept_idx.len(),
            kept: kept_names,
            excluded,
        },
        written,
    })
}
