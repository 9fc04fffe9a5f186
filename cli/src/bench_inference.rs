//! `vms bench inference`: the actor's forward pass and sampling as acting runs them — on the
//! fused kernels (`vms_policy::fused`, the CPU path of `Policy::act`) and, side by side, on
//! candle tensors (the path before them, still the GPU path) — for one batch of a config's envs,
//! with µs per sample, the FLOP/s reached and how far the two agree.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde_json::json;
use vms_policy::{Policy, PolicyKind};

use crate::bench_train::{median, weights};
use crate::cpu::{cpu_model_mhz, vector_width};

#[derive(clap::Args)]
pub struct InferenceBench {
    /// TOML training config (as `vms train --config`).
    #[arg(long, conflicts_with = "preset")]
    config: Option<PathBuf>,
    /// Built-in config instead: `smoke` or `default`.
    #[arg(long)]
    preset: Option<String>,
    /// Rows per call (default: the config's `num_envs`, the batch one in-process actor acts on).
    #[arg(long)]
    rows: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Seconds spent on each path.
    #[arg(long, default_value_t = 3.0)]
    seconds: f64,
    #[arg(long)]
    json: bool,
}

/// µs per call of `f`, the median of repeated calls over `seconds` (after two warm-up calls).
fn time_calls(seconds: f64, mut f: impl FnMut() -> anyhow::Result<()>) -> anyhow::Result<f64> {
    f()?;
    f()?;
    let mut calls = Vec::new();
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds || calls.len() < 5 {
        let t = Instant::now();
        f()?;
        calls.push(t.elapsed().as_secs_f64() * 1e6);
    }
    Ok(median(calls))
}

pub fn run(b: InferenceBench) -> anyhow::Result<()> {
    anyhow::ensure!(
        b.seconds.is_finite() && b.seconds > 0.0,
        "--seconds must be positive"
    );
    let cfg = crate::train_cmd::load_config(b.config.as_deref(), b.preset.as_deref(), None)?;
    let rows = b.rows.unwrap_or(cfg.num_envs);
    anyhow::ensure!(rows > 0, "--rows must be at least 1");
    let shape = vms_policy::shape_of(&cfg, PolicyKind::Teacher);
    let policy = Policy::new(shape.clone(), candle_core::Device::Cpu)?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let raw: Vec<f32> = (0..rows * shape.row_dim())
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    let x = policy.actor_inputs(&raw, rows)?;
    let pool = crate::train_cmd::pool(b.threads)?;
    let (threads, fused_us, candle_us, worst) = pool.install(|| -> anyhow::Result<_> {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let fused_us = time_calls(b.seconds, || {
            policy.act_normalized(&x, rows, &mut rng)?;
            Ok(())
        })
        .context("fused acting")?;
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let candle_us = time_calls(b.seconds, || {
            let noise = policy.draw_noise(rows, &mut rng);
            policy.sample_candle(&x, rows, &noise)?;
            Ok(())
        })
        .context("candle acting")?;
        // Agreement on one draw: the largest |fused − candle| / (1 + |candle|) over a, log π, μ.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let got = policy.act_normalized(&x, rows, &mut rng)?;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let noise = policy.draw_noise(rows, &mut rng);
        let want = policy.sample_candle(&x, rows, &noise)?;
        let worst = [
            (&got.actions, &want.actions),
            (&got.log_probs, &want.log_probs),
            (&got.means, &want.means),
        ]
        .iter()
        .flat_map(|(g, w)| g.iter().zip(w.iter()))
        .map(|(g, w)| ((g - w).abs() / (1.0 + w.abs())) as f64)
        .fold(0.0, f64::max);
        Ok((rayon::current_num_threads(), fused_us, candle_us, worst))
    })?;
    let params = policy.named_params()?;
    let (w_actor, _) = weights(&params, "actor.", shape.input_dim());
    let flops = 2.0 * w_actor as f64;
    let (ext, width) = vector_width();
    let (model, mhz) = cpu_model_mhz();
    let peak = crate::bench_train::nominal_peak(threads, mhz, width);
    let per = |us: f64| us / rows as f64;
    let gflops = |us: f64| flops * rows as f64 / (us * 1e-6) / 1e9;
    let v = json!({
        "config": b.config.as_ref().map(|p| p.display().to_string()).or(b.preset.clone()),
        "actor": format!("{:?}", shape.actor.kind),
        "rows": rows,
        "threads": threads,
        "cpu": model,
        "cpu_mhz": mhz,
        "vector": ext,
        "actor_weights": w_actor,
        "flops_per_sample": flops,
        "fused": {"us_per_call": fused_us, "us_per_sample": per(fused_us), "gflops": gflops(fused_us)},
        "candle": {"us_per_call": candle_us, "us_per_sample": per(candle_us), "gflops": gflops(candle_us)},
        "speedup": candle_us / fused_us,
        "max_relative_difference": worst,
        "peak_gflops": peak.map(|p| p / 1e9),
    });
    if b.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "{}: {:?} actor, {w_actor} weights ({:.2} MFLOP/sample), {rows} rows per call, {threads} threads, {model}, {ext}",
        v["config"].as_str().unwrap_or("?"),
        shape.actor.kind,
        flops / 1e6
    );
    for (name, us) in [("fused ", fused_us), ("candle", candle_us)] {
        println!(
            "  {name} {:>8.1} µs per call, {:>6.2} µs per sample, {:>6.1} GFLOP/s",
            us,
            per(us),
            gflops(us)
        );
    }
    println!(
        "  fused is {:.2}× candle; largest relative difference {worst:.1e}; peak {}",
        candle_us / fused_us,
        peak.map_or("unknown".into(), |p| format!(
            "{:.0} GFLOP/s at the listed clock",
            p / 1e9
        ))
    );
    Ok(())
}
