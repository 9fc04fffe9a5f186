//! `vms curate`: dataset curation in one process (paper §III-A) — the static filters on every
//! clip of a dataset, then the oracle policy on the clips that pass; writes the curated dataset
//! (the kept entries verbatim, content hashes included, and copies of their files) with
//! `curation_report.json` (every excluded clip with its reason and figures) and `oracle_eval.json`.
//! The `CURATE_DATASET` job does the same over actors.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use clap::Args;
use vms_actor::evaluate::{evaluate, Driver, EvalOptions, Observation};
use vms_actor::loaded::load_policy;
use vms_config::curate::{CurationReport, StaticFilters};
use vms_config::eval::EvalReport;
use vms_config::oracle::oracle_verdicts;
use vms_robot::Robot;
use vms_sim::env::Reference;

use crate::eval_cmd::OnOff;

#[derive(Args)]
pub struct CurateArgs {
    /// The source dataset directory.
    dataset: PathBuf,
    /// The oracle checkpoint (path without extension).
    #[arg(long)]
    oracle: PathBuf,
    /// The curated dataset directory to write (must not hold a dataset).
    #[arg(long)]
    out: PathBuf,
    /// Lowest oracle success rate a clip keeps its place with.
    #[arg(long, default_value_t = 1.0)]
    min_success: f64,
    #[arg(long, default_value_t = 1)]
    rollouts: usize,
    #[arg(long, value_enum, default_value_t = OnOff::Off)]
    randomize: OnOff,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// TOML with thresholds of the static filters (fields of `StaticFilters`; the rest default).
    #[arg(long)]
    filters: Option<PathBuf>,
    /// Prints the curation report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: CurateArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        (0.0..=1.0).contains(&a.min_success),
        "--min-success: a rate in [0, 1], got {}",
        a.min_success
    );
    let filters: StaticFilters = match &a.filters {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            vms_config::toml_text::parse(&text, "")
                .map_err(|e| anyhow::anyhow!("{}: invalid filters: {e}", p.display()))?
        }
        None => StaticFilters::default(),
    };
    let ds = vms_motion::Dataset::open(&a.dataset)?;
    let oracle = load_policy(&a.oracle)?;
    let robot = Robot::g1();
    let mut refs = Vec::with_capacity(ds.manifest.clips.len());
    for e in &ds.manifest.clips {
        refs.push(Reference::new(ds.load_clip(e)?, robot));
    }
    let (indices, mut excluded) = vms_actor::curate::screen(&refs, 0..refs.len(), robot, &filters);
    let refs = Arc::new(refs);
    let opts = EvalOptions {
        env: oracle.config.env.clone(),
        rollouts: a.rollouts,
        randomize: a.randomize == OnOff::On,
        seed: a.seed,
        batch: 64,
    };
    let act = |obs: &[f32], n: usize| oracle.act(obs, n).map_err(vms_actor::ActorError::from);
    let driver = Driver::Policy {
        observation: Observation::of(&oracle),
        act: &act,
    };
    let bar = crate::eval_cmd::rollout_bar(indices.len() * a.rollouts, "oracle rollouts", a.json);
    let clips = evaluate(robot, refs, &indices, &opts, &driver, &mut |n| {
        bar.set_position(n as u64);
        true
    })?;
    bar.finish_and_clear();
    let (mut kept, oracle_out) = oracle_verdicts(&indices, &clips, a.min_success);
    excluded.extend(oracle_out);
    excluded.sort_by_key(|e| e.index);
    kept.sort_unstable();
    let curated = ds.write_subset(&a.out, &kept)?;
    let eval = EvalReport::new(
        opts.header(&oracle, &a.oracle.display().to_string()),
        &clips,
    );
    let report = CurationReport {
        source: a.dataset.display().to_string(),
        output: a.out.display().to_string(),
        checkpoint: a.oracle.display().to_string(),
        min_success: a.min_success,
        filters,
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
    let write = |name: &str, text: String| {
        let p = a.out.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    };
    write(
        "curation_report.json",
        serde_json::to_string_pretty(&report)?,
    )?;
    write("oracle_eval.json", serde_json::to_string_pretty(&eval)?)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "kept {} of {} clips in {}",
            report.clips_kept,
            report.clips_in,
            a.out.display()
        );
        for e in &report.excluded {
            println!("  excluded {} ({}): {}", e.clip, e.reason, e.message);
        }
    }
    Ok(())
}
