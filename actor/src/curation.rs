//! Dataset curation in one process (paper §III-A), what `vms curate` runs: the static filters on
//! every clip of a dataset (`crate::curate::screen`), then the oracle policy's rollouts on the
//! clips that pass, then the curated dataset — the kept entries verbatim, content hashes
//! included, and copies of their files, the manifest last. The `CURATE_DATASET` job does the same
//! over actors and the coordinator.

use std::path::Path;
use std::sync::Arc;

use vms_config::curate::{CurationReport, StaticFilters};
use vms_config::eval::EvalReport;
use vms_config::oracle::oracle_verdicts;
use vms_robot::Robot;
use vms_sim::env::Reference;

use crate::error::ActorError;
use crate::evaluate::{evaluate, Driver, EvalOptions};
use crate::loaded::{load_policy, observation_of};

/// How a curation runs.
#[derive(Debug, Clone)]
pub struct CurationOptions {
    /// Lowest oracle success rate a clip keeps its place with.
    pub min_success: f64,
    /// Oracle rollouts per clip.
    pub rollouts: usize,
    /// The oracle's training randomization, pushes and RSI noise in its rollouts.
    pub randomize: bool,
    pub seed: u64,
    pub filters: StaticFilters,
}

/// Curates the dataset in `dataset` with the oracle checkpoint `oracle` into `out` (which must
/// not hold a dataset); `progress` gets the oracle rollouts done and their total. Returns the report
/// and the oracle's evaluation of the clips that passed the static filters.
pub fn curate_dataset(
    dataset: &Path,
    oracle: &Path,
    out: &Path,
    o: &CurationOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(CurationReport, EvalReport), ActorError> {
    if !(0.0..=1.0).contains(&o.min_success) {
        return Err(ActorError::Config(format!(
            "min_success: a rate in [0, 1], got {}",
            o.min_success
        )));
    }
    let motion = |e: vms_motion::dataset::DatasetError| ActorError::Motion(e.to_string());
    let ds = vms_motion::Dataset::open(dataset).map_err(motion)?;
    let policy = load_policy(oracle)?;
    let robot = Robot::g1();
    let mut refs = Vec::with_capacity(ds.manifest.clips.len());
    for e in &ds.manifest.clips {
        refs.push(Reference::new(ds.load_clip(e).map_err(motion)?, robot));
    }
    let (indices, mut excluded) = crate::curate::screen(&refs, 0..refs.len(), robot, &o.filters);
    let opts = EvalOptions {
        env: policy.config.env.clone(),
        rollouts: o.rollouts,
        randomize: o.randomize,
        seed: o.seed,
        batch: 64,
    };
    let act = |obs: &[f32], n: usize| policy.act(obs, n).map_err(ActorError::from);
    let driver = Driver::Policy {
        observation: observation_of(&policy),
        act: &act,
    };
    let total = indices.len() * o.rollouts;
    let clips = evaluate(robot, Arc::new(refs), &indices, &opts, &driver, &mut |n| {
        progress(n, total);
        true
    })?;
    let (mut kept, oracle_out) = oracle_verdicts(&indices, &clips, o.min_success);
    excluded.extend(oracle_out);
    excluded.sort_by_key(|e| e.index);
    kept.sort_unstable();
    let curated = ds.write_subset(out, &kept).map_err(motion)?;
    let eval = EvalReport::new(opts.header(&policy, &oracle.display().to_string()), &clips);
    let report = CurationReport {
        source: dataset.display().to_string(),
        output: out.display().to_string(),
        checkpoint: oracle.display().to_string(),
        min_success: o.min_success,
        filters: o.filters.clone(),
        clips_in: ds.manifest.clips.len(),
        clips_kept: kept.len(),
        kept: curated
            .manifest
            .clips
            .iter()
            .map(|c| c.name.clone())
            .collect(),
        excluded,
    };
    Ok((report, eval))
}
