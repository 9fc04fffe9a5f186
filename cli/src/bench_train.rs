//! `vms bench train`: the cost model of training a real config in one process, measured. It runs
//! the iterations of `vms train` (the same `TeacherActing`, `InProcess` transport, `PpoStage` and
//! loop) and reports samples/s and where each sample's time goes — physics and reward,
//! observations, inference, gathering the chunk, the storage (V(s), GAE), the PPO epochs — with
//! the FLOPs of the network passes and the FLOP/s they reach against this CPU's peak (its vector
//! width detected at run time).

use std::path::PathBuf;

use anyhow::Context;

use crate::cpu::{cpu_model_mhz, cpu_summary, vector_width};
use serde_json::json;
use vms_actor::collect::CollectTimes;
use vms_learner::outputs::{Iteration, Outputs};
use vms_learner::stats::IterationStats;
use vms_learner::{train_loop, BatchAssembler, PpoStage, Stage};

#[derive(clap::Args)]
pub struct TrainBench {
    /// TOML training config (as `vms train --config`).
    #[arg(long, conflicts_with = "preset")]
    config: Option<PathBuf>,
    /// Built-in config instead: `smoke` or `default`.
    #[arg(long)]
    preset: Option<String>,
    /// Iterations measured (after the warm-up).
    #[arg(long, default_value_t = 30)]
    iterations: usize,
    /// Iterations run first and not measured (allocation, first normalizer statistics).
    #[arg(long, default_value_t = 5)]
    warmup: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// The policy lag σ instead of the config's `runner.max_lag` (1: collection overlaps the
    /// update).
    #[arg(long)]
    max_lag: Option<u32>,
    #[arg(long)]
    json: bool,
}

/// The nominal f32 peak [FLOP/s] of `threads` cores at `mhz` with `lanes`-wide vectors: 2 FMA
/// units per core, 2 FLOPs per lane and FMA (None where the clock is unknown).
pub(crate) fn nominal_peak(threads: usize, mhz: Option<f64>, lanes: usize) -> Option<f64> {
    mhz.map(|m| threads as f64 * m * 1e6 * 2.0 * lanes as f64 * 2.0)
}

/// Weights (elements of 2-D parameters: the multiply-adds of a forward pass per sample) of
/// the parameters whose names start with `prefix`, and of those the first layers' (the weights
/// `[out, in]` that read the network's input, `in == input`: the backward pass computes no
/// input gradient for them).
pub(crate) fn weights(
    params: &[vms_policy::NamedParam],
    prefix: &str,
    input: usize,
) -> (usize, usize) {
    let mut all = 0;
    let mut first = 0;
    for (n, shape, _) in params {
        if n.starts_with(prefix) && shape.len() == 2 {
            all += shape[0] * shape[1];
            if shape[1] == input {
                first += shape[0] * shape[1];
            }
        }
    }
    (all, first)
}

pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

pub fn run(b: TrainBench) -> anyhow::Result<()> {
    anyhow::ensure!(b.iterations > 0, "--iterations must be at least 1");
    let mut cfg = crate::train_cmd::load_config(b.config.as_deref(), b.preset.as_deref(), None)?;
    if let Some(l) = b.max_lag {
        cfg.runner.max_lag = l;
        cfg.validate().context("--max-lag")?;
    }
    let pool = crate::train_cmd::pool(b.threads)?;
    let m = pool.install(|| -> anyhow::Result<Measured> {
        let out = tempfile::tempdir().context("a temporary folder for the run's outputs")?;
        let mut learn = PpoStage::from_config(&cfg)?;
        let precision = learn.ppo.precision;
        tracing::info!("products in {} ({})", precision.name(), cpu_summary());
        let params = learn.ppo.policy.named_params()?;
        let shape = learn.ppo.policy.shape.clone();
        let mut transport = crate::train_cmd::teacher_in_process(&cfg, 0, "bench")?;
        let acting = transport.shared();
        let lag = cfg.runner.max_lag as u64;
        let mut batches = BatchAssembler::new(learn.spec().clone(), 1, lag);
        let mut stats: Vec<IterationStats> = Vec::new();
        let stop = vms_worker::CancellationToken::new();
        let total = b.warmup + b.iterations;
        let mut wall = std::time::Instant::now();
        let mut outputs = Outputs::create(
            out.path(),
            "bench",
            false,
            usize::MAX,
            total,
            |it: Iteration<'_, PpoStage>| {
                let i = it.stage.iteration();
                if i == b.warmup {
                    // From here on (an overlapped run's acting side may be into its next chunk:
                    // the times count what it collects after this point, per sample).
                    acting.with(|a| a.collector().times = CollectTimes::default());
                    wall = std::time::Instant::now();
                } else if i > b.warmup {
                    stats.push(it.stats.clone());
                }
                Ok(())
            },
        )?;
        train_loop::run(
            &mut learn,
            &mut batches,
            &mut transport,
            &mut outputs,
            "bench",
            total,
            &stop,
        )?;
        drop(outputs);
        let wall_s = wall.elapsed().as_secs_f64();
        let times = acting.with(|a| a.collector().times);
        drop(transport);
        Ok(Measured {
            threads: rayon::current_num_threads(),
            wall_s,
            stats,
            times,
            params,
            shape,
            precision,
        })
    })?;
    report(&b, &cfg, &m)
}

/// What a run measured.
struct Measured {
    threads: usize,
    /// Wall time of the measured iterations.
    wall_s: f64,
    stats: Vec<IterationStats>,
    times: CollectTimes,
    params: Vec<vms_policy::NamedParam>,
    shape: vms_policy::PolicyShape,
    /// The products' number format (`ppo.precision` on this CPU).
    precision: vms_policy::fused::Precision,
}

fn report(b: &TrainBench, cfg: &vms_config::TrainConfig, m: &Measured) -> anyhow::Result<()> {
    let Measured {
        threads,
        wall_s,
        stats,
        times: t,
        params,
        shape,
        precision,
    } = m;
    let (threads, wall_s) = (*threads, *wall_s);
    // Collection per sample collected, learning per sample learned from (an overlapped run
    // collects one chunk more than it learns from).
    let samples = t.transitions.max(1) as f64;
    let learned = (stats.len() * cfg.num_envs * cfg.runner.steps_per_env).max(1) as f64;
    let us = |s: f64| 1e6 * s / samples;
    let us_learned = |s: f64| 1e6 * s / learned;
    let sum = |f: fn(&IterationStats) -> f64| stats.iter().map(f).sum::<f64>();
    let (storage_s, ppo_s, learn_s) = (sum(|s| s.storage_s), sum(|s| s.ppo_s), sum(|s| s.learn_s));
    let epochs = cfg.ppo.epochs.max(1) as f64;
    // The step's wall time split as its CPU time splits between physics+reward and observations.
    let cpu = t.physics_cpu_s + t.observation_cpu_s;
    let physics_share = if cpu > 0.0 {
        t.physics_cpu_s / cpu
    } else {
        1.0
    };
    let gather_s = (t.total_s - t.step_s - t.inference_s).max(0.0);
    let (w_actor, first_actor) = weights(params, "actor.", shape.input_dim());
    let (w_critic, first_critic) = weights(params, "critic.", shape.critic_dim);
    let (w_encoder, _) = weights(params, "encoder.", 0);
    // FLOPs per sample: a forward pass is 2 per weight; its backward 2 more for dW and 2 for
    // the input gradient, which the first layers do not need (the update computes none).
    let fwd_actor = 2.0 * (w_actor + w_encoder) as f64;
    let update_flops =
        (6 * (w_actor + w_critic) - 2 * (first_actor + first_critic)) as f64 * epochs;
    let (ext, width) = vector_width();
    let (model, mhz) = cpu_model_mhz();
    // Two FMA pipes of `width` f32 lanes per core (Zen 2–4, Skylake-SP and later), 2 FLOPs each.
    let peak = nominal_peak(threads, mhz, width);
    let inference_flops_s = fwd_actor * samples / t.inference_s.max(1e-12);
    let update_flops_s = update_flops * learned / ppo_s.max(1e-12);
    let v = json!({
        "config": b.config.as_ref().map(|p| p.display().to_string()).or(b.preset.clone()),
        "precision": precision.name(),
        "cpu_features": cpu_summary(),
        "envs": cfg.num_envs,
        "steps_per_env": cfg.runner.steps_per_env,
        "iterations": b.iterations,
        "warmup": b.warmup,
        "threads": threads,
        "max_lag": cfg.runner.max_lag,
        "cpu": model,
        "cpu_mhz": mhz,
        "vector": ext,
        "samples_per_s_median": median(stats.iter().map(|s| s.samples_per_s).collect()),
        "samples_per_s_overall": learned / wall_s,
        "per_sample_us": {
            "collection": us(t.total_s),
            "physics_and_reward": us(t.step_s * physics_share),
            "observations": us(t.step_s * (1.0 - physics_share)),
            "inference": us(t.inference_s),
            "gather": us(gather_s),
            "learning": us_learned(learn_s),
            "storage": us_learned(storage_s),
            "ppo": us_learned(ppo_s),
            "ppo_per_epoch": us_learned(ppo_s) / epochs,
            "normalizers_encoder_other": us_learned((learn_s - storage_s - ppo_s).max(0.0)),
        },
        "weights": {
            "actor": w_actor,
            "actor_first_layers": first_actor,
            "critic": w_critic,
            "critic_first_layers": first_critic,
            "encoder": w_encoder,
        },
        "flops_per_sample": {"inference": fwd_actor, "update_all_epochs": update_flops},
        "gflops": {
            "inference": inference_flops_s / 1e9,
            "update": update_flops_s / 1e9,
            "peak": peak.map(|p| p / 1e9),
        },
    });
    if b.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let p = &v["per_sample_us"];
    let f = |k: &str| p[k].as_f64().unwrap_or(f64::NAN);
    println!(
        "{}: {} envs × {} steps, {} iterations measured after {} ({} threads, max_lag {}, products in {}, {})",
        v["config"].as_str().unwrap_or("?"),
        cfg.num_envs,
        cfg.runner.steps_per_env,
        b.iterations,
        b.warmup,
        threads,
        cfg.runner.max_lag,
        precision.name(),
        cpu_summary()
    );
    println!(
        "samples/s: {:.0} (median of the iterations), {:.0} overall",
        v["samples_per_s_median"].as_f64().unwrap_or(f64::NAN),
        v["samples_per_s_overall"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "per sample [µs of wall time{}]:",
        if cfg.runner.max_lag > 0 {
            "; collection and learning overlap"
        } else {
            ""
        }
    );
    println!(
        "  collection {:>7.1} = physics+reward {:.1} + observations {:.1} + inference {:.1} + gather {:.1}",
        f("collection"),
        f("physics_and_reward"),
        f("observations"),
        f("inference"),
        f("gather")
    );
    println!(
        "  learning   {:>7.1} = storage (V, GAE) {:.1} + PPO {:.1} ({:.1} per epoch × {epochs}) + normalizers/encoder {:.1}",
        f("learning"),
        f("storage"),
        f("ppo"),
        f("ppo_per_epoch"),
        f("normalizers_encoder_other")
    );
    let peak_s = peak.map_or("unknown (no clock in /proc/cpuinfo)".into(), |p| {
        format!(
            "{:.0} GFLOP/s at the listed clock (boost clocks are higher)",
            p / 1e9
        )
    });
    println!(
        "networks: actor {w_actor} weights, critic {w_critic}, encoder {w_encoder}; peak {peak_s} ({threads} × {} MHz × 2 FMA × {width} f32 × 2)",
        mhz.map_or("?".into(), |m| format!("{m:.0}"))
    );
    println!(
        "  inference {:.2} MFLOP/sample at {:.1} GFLOP/s; update {:.2} MFLOP/sample ({epochs} epochs; 6 per weight, 4 in first layers) at {:.1} GFLOP/s",
        fwd_actor / 1e6,
        inference_flops_s / 1e9,
        update_flops / 1e6,
        update_flops_s / 1e9
    );
    Ok(())
}
