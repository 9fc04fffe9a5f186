//! `vms bench e2e`: the same training run through the service (`vms local`: coordinator,
//! learner and N actor processes over loopback zenoh) and through the in-process loop
//! (`vms train`), with the same envs and threads, one after the other; env steps/s
//! (transitions / collection time), samples/s (transitions / iteration time), the service's
//! overhead, and the bytes on the wire per transition (encoded chunks and weight broadcasts).

use std::path::Path;

use anyhow::Context;
use prost::Message;

#[derive(clap::Args)]
pub struct E2eBench {
    /// Actor processes in the service run.
    #[arg(long, default_value_t = 2)]
    actors: usize,
    /// Environments in all (split over the actors).
    #[arg(long, default_value_t = 64)]
    envs: usize,
    #[arg(long, default_value_t = 40)]
    iterations: usize,
    /// The training config the runs use (a preset; `--envs` and `--iterations` override it).
    #[arg(long, default_value = "smoke")]
    preset: String,
    #[arg(long)]
    json: bool,
}

/// Median of `samples_per_s` and of `collect_s` over the iterations after the first quarter.
fn rates(csv: &Path) -> anyhow::Result<(f64, f64)> {
    let mut r =
        csv::Reader::from_path(csv).with_context(|| format!("reading {}", csv.display()))?;
    let h = r.headers()?.clone();
    let col = |n: &str| {
        h.iter()
            .position(|c| c == n)
            .with_context(|| format!("{}: no column {n}", csv.display()))
    };
    let (sps, col_s) = (col("samples_per_s")?, col("collect_s")?);
    let rows: Vec<csv::StringRecord> = r.records().collect::<Result<_, _>>()?;
    let skip = rows.len() / 4;
    let median = |i: usize| -> f64 {
        let mut v: Vec<f64> = rows[skip..]
            .iter()
            .filter_map(|r| r.get(i)?.parse().ok())
            .collect();
        v.sort_by(|a, b| a.total_cmp(b));
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    Ok((median(sps), median(col_s)))
}

pub fn run(b: E2eBench) -> anyhow::Result<()> {
    anyhow::ensure!(
        b.actors > 0 && b.envs >= b.actors && b.iterations >= 4,
        "need --actors ≥ 1, --envs ≥ --actors, --iterations ≥ 4"
    );
    let mut cfg = vms_config::TrainConfig::preset(&b.preset)?;
    cfg.num_envs = b.envs;
    cfg.runner.iterations = b.iterations;
    cfg.runner.save_every = b.iterations;
    let dir = tempfile::tempdir()?;
    let cfg_path = dir.path().join("bench.toml");
    std::fs::write(&cfg_path, toml::to_string_pretty(&cfg)?)?;
    let transitions = (cfg.num_envs * cfg.runner.steps_per_env) as f64;

    crate::train_cmd::run(crate::train_cmd::TrainArgs {
        config: Some(cfg_path.clone()),
        preset: None,
        iterations: None,
        out: dir.path().join("in-process"),
        resume: None,
        device: None,
        threads: None,
        max_lag: None,
    })?;
    crate::local_cmd::run(crate::local_cmd::LocalArgs {
        preset: None,
        config: Some(cfg_path.clone()),
        iterations: None,
        out: dir.path().join("service"),
        actors: b.actors,
        threads: None,
        listen: None,
        zenoh_listen: None,
        lease_ttl_ms: 5000,
        max_lag: 0,
    })?;
    let (sps_in, collect_in) = rates(&dir.path().join("in-process/metrics.csv"))?;
    let (sps_svc, collect_svc) = rates(&dir.path().join("service/metrics.csv"))?;

    // Wire sizes: one actor's chunk and one weight broadcast, encoded.
    let robot = vms_robot::Robot::g1();
    let refs = std::sync::Arc::new(vms_actor::motions::references(
        &cfg.motions,
        robot,
        &|_| None,
    )?);
    let per_actor = cfg.num_envs / b.actors;
    let learn = vms_learner::PpoStage::from_config(&cfg)?;
    let mut acting = vms_actor::acting::TeacherActing::new(
        &cfg,
        refs,
        per_actor,
        vms_actor::acting::Seeds::of(1, 0),
        vms_actor::collect::ChunkSource::in_process("bench"),
    )?;
    let weights = learn.weights("bench", 0, false)?;
    use vms_learner::Stage;
    use vms_proto::acting::Acting;
    acting.apply(&weights).map_err(|e| anyhow::anyhow!("{e}"))?;
    let chunk = acting.collect().map_err(|e| anyhow::anyhow!("{e}"))?;
    let chunk_bytes = chunk.encoded_len() as f64 / (per_actor * cfg.runner.steps_per_env) as f64;
    let weights_bytes = weights.encoded_len() as f64;
    let wire = chunk_bytes + weights_bytes * b.actors as f64 / transitions;
    let overhead = 100.0 * (1.0 - sps_svc / sps_in);
    let out = serde_json::json!({
        "actors": b.actors,
        "envs": b.envs,
        "iterations": b.iterations,
        "steps_per_env": cfg.runner.steps_per_env,
        "in_process": {"samples_per_s": sps_in, "env_steps_per_s": transitions / collect_in},
        "service": {"samples_per_s": sps_svc, "env_steps_per_s": transitions / collect_svc},
        "overhead_percent": overhead,
        "chunk_bytes_per_transition": chunk_bytes,
        "weights_bytes_per_broadcast": weights_bytes,
        "wire_bytes_per_transition": wire,
    });
    if b.json {
        println!("{out}");
    } else {
        println!("{:<28} {:>14} {:>14}", "", "in-process", "service");
        println!(
            "{:<28} {:>14.0} {:>14.0}",
            "samples/s (median)", sps_in, sps_svc
        );
        println!(
            "{:<28} {:>14.0} {:>14.0}",
            "env steps/s (collection)",
            transitions / collect_in,
            transitions / collect_svc
        );
        println!("service overhead: {overhead:.1} % of throughput");
        println!("wire: {chunk_bytes:.0} B per transition in chunks + {weights_bytes:.0} B per weight broadcast per actor = {wire:.0} B per transition");
        println!(
            "at 1 Gbit/s a link carries {:.0} transitions/s ({:.1} actor hosts at this machine's rate)",
            125e6 / wire,
            125e6 / wire / (transitions / collect_svc)
        );
    }
    Ok(())
}
