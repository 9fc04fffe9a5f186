//! `vms bench learner`: PPO update throughput for the paper-sized networks. One full update
//! (E epochs of minibatch Adam steps) over a synthetic batch of N envs × T steps with the
//! teacher's input (800 = |s_tea| + |g_tea|), the critic's (851) and 23 actions; reported as
//! `transitions_per_s` = N·T / (wall time of the update). The data are random, which does not
//! change the cost: every minibatch runs the same forward, backward and Adam step.

use std::time::Instant;

use serde_json::json;
use vms_learner::{Backend, Ppo, PpoConfig, RolloutStorage, Schedule};
use vms_policy::{ActorConfig, ActorKind};
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::EnvConfig;

#[derive(clap::Args)]
pub struct LearnerBench {
    /// Actor architecture: omoe, moe or mlp.
    #[arg(long, default_value = "omoe")]
    pub arch: ActorKind,
    #[arg(long, default_value_t = 4096)]
    pub envs: usize,
    #[arg(long, default_value_t = 24)]
    pub steps: usize,
    #[arg(long, default_value_t = 5)]
    pub epochs: usize,
    #[arg(long, default_value_t = 4096)]
    pub minibatch: usize,
    /// Gradient backend: fused (the CPU default) or autodiff (candle's graph).
    #[arg(long, default_value = "fused")]
    pub backend: Backend,
    /// The products' number format: fp32, bf16 (AVX-512 BF16 only) or auto (bf16 where the CPU
    /// has it).
    #[arg(long, default_value = "auto")]
    pub precision: vms_config::PrecisionChoice,
    #[arg(long)]
    pub json: bool,
}

fn random(n: usize, rng: &mut impl rand::Rng) -> Vec<f32> {
    (0..n)
        .map(|_| rand_distr::Distribution::<f32>::sample(&rand_distr::StandardNormal, rng))
        .collect()
}

pub fn run(b: LearnerBench) -> anyhow::Result<()> {
    anyhow::ensure!(
        b.envs > 0 && b.steps > 0 && b.epochs > 0 && b.minibatch > 0,
        "--envs, --steps, --epochs and --minibatch must be at least 1"
    );
    let layouts = vms_sim::env::layouts(&EnvConfig::default(), Robot::g1());
    let (a_dim, c_dim) = (layouts.teacher_dim(), layouts.critic_dim());
    let total = b.envs * b.steps;
    anyhow::ensure!(
        b.minibatch <= total,
        "--minibatch {} exceeds the batch of {total} transitions",
        b.minibatch
    );
    let actor = ActorConfig {
        kind: b.arch,
        ..ActorConfig::default()
    };
    let cfg = PpoConfig {
        epochs: b.epochs,
        minibatches: total / b.minibatch,
        schedule: Schedule::Fixed,
        backend: b.backend,
        precision: b.precision,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(&actor, a_dim, c_dim, G1_DOF, cfg, 1)?;
    let params: usize = ppo
        .policy
        .vars
        .all_vars()
        .iter()
        .map(|v| v.elem_count())
        .sum();
    let mut rng = rand::rng();
    let mut s = RolloutStorage::new(b.steps, b.envs, a_dim, c_dim, G1_DOF);
    s.actor_obs = random(total * a_dim, &mut rng);
    s.critic_obs = random(total * c_dim, &mut rng);
    s.actions = random(total * G1_DOF, &mut rng);
    s.means = random(total * G1_DOF, &mut rng);
    s.stds = vec![1.0; total * G1_DOF];
    s.log_probs = random(total, &mut rng);
    s.values = random(total, &mut rng);
    s.rewards = random(total, &mut rng);
    s.dones = (0..total).map(|i| i % 97 == 0).collect();
    s.compute_returns(&vec![0.0; b.envs], 0.99, 0.95);
    let start = Instant::now();
    ppo.update(&s)?;
    let secs = start.elapsed().as_secs_f64();
    let steps = b.epochs * (total / b.minibatch);
    let v = json!({
        "arch": format!("{:?}", b.arch).to_lowercase(),
        "backend": format!("{:?}", b.backend).to_lowercase(),
        "precision": ppo.precision.name(),
        "cpu": crate::cpu::cpu_summary(),
        "parameters": params,
        "actor_input": a_dim,
        "critic_input": c_dim,
        "batch_transitions": total,
        "epochs": b.epochs,
        "minibatch": b.minibatch,
        "gradient_steps": steps,
        "threads": candle_core::utils::get_num_threads(),
        "update_s": secs,
        "transitions_per_s": total as f64 / secs,
        "minibatch_steps_per_s": steps as f64 / secs,
    });
    if b.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{:>5} ({}, {}; {}): {params} parameters, one update of {total} transitions ({} epochs × {} minibatches of {}) in {secs:.2} s on {} threads: {:.0} transitions/s, {:.2} minibatch steps/s",
            v["arch"].as_str().unwrap_or("?"),
            v["backend"].as_str().unwrap_or("?"),
            v["precision"].as_str().unwrap_or("?"),
            v["cpu"].as_str().unwrap_or("?"),
            b.epochs,
            total / b.minibatch,
            b.minibatch,
            v["threads"],
            total as f64 / secs,
            steps as f64 / secs
        );
    }
    Ok(())
}
