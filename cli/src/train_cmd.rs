//! `vms train`: trains the PPO teacher in one process from the vectorized environment.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use vms_learner::runner::{Environment, MetricsCsv, Runner, RunnerConfig, StepBatch};
use vms_learner::tensorboard::SummaryWriter;
use vms_learner::PpoConfig;
use vms_policy::{ActorConfig, ActorKind};
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::{EnvConfig, Randomization, Reference, RsiNoise};
use vms_sim::reward::RewardTerms;
use vms_sim::vec_env::VecEnv;

#[derive(Args)]
pub struct TrainArgs {
    /// TOML config (any subset of the fields of a preset).
    #[arg(long, conflicts_with = "preset")]
    config: Option<PathBuf>,
    /// Built-in config: `smoke` (minutes on 2 cores) or `default` (paper-sized networks).
    #[arg(long)]
    preset: Option<String>,
    #[arg(long)]
    iterations: Option<usize>,
    #[arg(long)]
    out: PathBuf,
    /// Resume from a checkpoint (path without extension, e.g. runs/x/model_100).
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Where the networks run: cpu, or cuda:N in a build with `--features cuda`.
    #[arg(long)]
    device: Option<String>,
    /// Worker threads for the environments (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// The whole training configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub num_envs: usize,
    /// Reference motions: `builtin:NAME` or a dataset directory.
    pub motions: Vec<String>,
    pub runner: RunnerConfig,
    pub env: EnvConfig,
    pub actor: ActorConfig,
    pub ppo: PpoConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            num_envs: 64,
            motions: vms_motion::builtin::catalog()
                .iter()
                .map(|s| format!("builtin:{}", s.name))
                .collect(),
            runner: RunnerConfig::default(),
            env: EnvConfig::default(),
            actor: ActorConfig::default(),
            ppo: PpoConfig::default(),
        }
    }
}

impl TrainConfig {
    pub fn preset(name: &str) -> anyhow::Result<TrainConfig> {
        match name {
            "default" => Ok(TrainConfig::default()),
            // Minutes on 2 cores: a small OMoE teacher on three built-in motions, with the
            // paper's gains, rewards and observations, but without RSI noise and domain
            // randomization (the robustness machinery costs samples that a smoke run does not
            // have) and with a policy head that starts near zero (cleanrl-style).
            "smoke" => Ok(TrainConfig {
                num_envs: 64,
                motions: ["stand", "squat", "arm_swing"]
                    .iter()
                    .map(|n| format!("builtin:{n}"))
                    .collect(),
                runner: RunnerConfig {
                    steps_per_env: 24,
                    iterations: 600,
                    save_every: 100,
                    seed: 1,
                    ..RunnerConfig::default()
                },
                actor: ActorConfig {
                    kind: ActorKind::Omoe,
                    experts: 4,
                    expert_hidden: vec![128],
                    feature_dim: 64,
                    router_hidden: vec![64],
                    head_hidden: vec![64],
                    init_std: 0.3,
                    output_init_scale: 0.01,
                },
                ppo: PpoConfig {
                    learning_rate: 3e-4,
                    critic_hidden: vec![128, 64],
                    ..PpoConfig::default()
                },
                env: EnvConfig {
                    randomization: Randomization {
                        enabled: false,
                        ..Randomization::default()
                    },
                    rsi: RsiNoise::off(),
                    ..EnvConfig::default()
                },
            }),
            o => bail!("unknown preset `{o}` (smoke, default)"),
        }
    }
}

fn references(motions: &[String], robot: &'static Robot) -> anyhow::Result<Vec<Reference>> {
    let mut out = Vec::new();
    for m in motions {
        if let Some(name) = m.strip_prefix("builtin:") {
            let spec = vms_motion::builtin::catalog()
                .iter()
                .find(|s| s.name == name)
                .with_context(|| format!("motions: unknown built-in motion `{name}`"))?;
            out.push(Reference::new(
                vms_motion::builtin::generate(spec, robot)?,
                robot,
            ));
        } else {
            let ds = vms_motion::Dataset::open(std::path::Path::new(m))
                .with_context(|| format!("motions: dataset `{m}`"))?;
            for e in &ds.manifest.clips {
                out.push(Reference::new(ds.load_clip(e)?, robot));
            }
        }
    }
    if out.is_empty() {
        bail!("motions: no reference motion given");
    }
    Ok(out)
}

struct SimEnv(VecEnv);

impl Environment for SimEnv {
    fn num_envs(&self) -> usize {
        self.0.len()
    }
    fn actor_dim(&self) -> usize {
        self.0.envs[0].layouts.teacher_dim()
    }
    fn critic_dim(&self) -> usize {
        self.0.envs[0].layouts.critic_dim()
    }
    fn action_dim(&self) -> usize {
        G1_DOF
    }
    fn layout_hash(&self) -> String {
        self.0.envs[0].layouts.hash()
    }
    fn actor_obs(&self) -> Vec<f32> {
        self.0.teacher_obs()
    }
    fn critic_obs(&self) -> Vec<f32> {
        self.0.critic_obs()
    }
    fn set_penalty_scale(&mut self, scale: f64) {
        self.0.set_penalty_scale(scale);
    }
    fn step(&mut self, actions: &[f32]) -> StepBatch {
        self.0.step(actions);
        let m = self.0.mean_terms();
        let mut terms: Vec<(String, f64)> = RewardTerms::NAMES
            .iter()
            .zip(m.values())
            .map(|(n, v)| (n.to_string(), v))
            .collect();
        // Σ w_i r_i over the six tracking terms (per step, before Δt scaling).
        terms.push((
            "tracking_reward".into(),
            m.tracking_total(&self.0.envs[0].config.reward),
        ));
        StepBatch {
            rewards: self.0.rewards(),
            terminated: self.0.terminated(),
            truncated: self.0.truncated(),
            terms,
        }
    }
}

pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let mut cfg = match (&args.config, &args.preset) {
        (Some(path), _) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            toml::from_str::<TrainConfig>(&text)
                .with_context(|| format!("{}: invalid training config", path.display()))?
        }
        (None, Some(p)) => TrainConfig::preset(p)?,
        (None, None) => bail!("give --preset NAME or --config FILE"),
    };
    if let Some(n) = args.iterations {
        cfg.runner.iterations = n;
    }
    if let Some(d) = &args.device {
        cfg.runner.device = d.clone();
    }
    anyhow::ensure!(
        cfg.num_envs > 0 && cfg.runner.steps_per_env > 0,
        "num_envs and runner.steps_per_env must be positive"
    );
    let robot = Robot::g1();
    let refs = Arc::new(references(&cfg.motions, robot)?);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    std::fs::write(args.out.join("config.toml"), toml::to_string_pretty(&cfg)?)?;
    pool.install(|| -> anyhow::Result<()> {
        let mut env = SimEnv(VecEnv::new(robot, refs, cfg.env.clone(), cfg.num_envs, cfg.runner.seed));
        let mut runner = Runner::new(&env, cfg.actor.clone(), cfg.ppo.clone(), cfg.runner.clone(), serde_json::to_value(&cfg)?)?;
        if let Some(r) = &args.resume {
            runner.resume(r)?;
            tracing::info!("resumed from {} at iteration {}", r.display(), runner.iteration);
        }
        let mut csv = MetricsCsv::create(&args.out.join("metrics.csv"), args.resume.is_some())?;
        let mut tb = SummaryWriter::create(&args.out)?;
        let todo = cfg.runner.iterations.saturating_sub(runner.iteration);
        let bar = ProgressBar::new(todo as u64);
        bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} iterations, eta {eta}").expect("valid template"));
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        {
            let stop = stop.clone();
            ctrlc_handler(move || stop.store(true, std::sync::atomic::Ordering::SeqCst));
        }
        while runner.iteration < cfg.runner.iterations && !stop.load(std::sync::atomic::Ordering::SeqCst) {
            let s = runner.iterate(&mut env)?;
            csv.write(&s)?;
            tb.add_scalars(s.iteration as i64, &s.scalars())?;
            bar.suspend(|| {
                tracing::info!(
                    "it {:>5}  {:>6.0} samples/s (collect {:.2} s, learn {:.2} s)  reward {:>7.4}  ep len {:>6.1}  kl {:.4}  lr {:.1e}  std {:.3}  pen {:.3}  | {}",
                    s.iteration,
                    s.samples_per_s,
                    s.collect_s,
                    s.learn_s,
                    s.mean_reward,
                    s.mean_episode_length,
                    s.update.kl,
                    s.update.learning_rate,
                    s.mean_std,
                    s.penalty_scale,
                    s.terms.iter().take(6).map(|(n, v)| format!("{n} {v:.3}")).collect::<Vec<_>>().join(" ")
                )
            });
            bar.inc(1);
            if runner.iteration % cfg.runner.save_every.max(1) == 0 {
                runner.save(&args.out)?;
            }
        }
        bar.finish_and_clear();
        let base = runner.save(&args.out)?;
        tracing::info!("saved {}", base.display());
        let cols: Vec<String> = crate::plot_cmd::DEFAULT_COLUMNS.iter().map(|s| s.to_string()).collect();
        match crate::plot_cmd::plot_csv(&args.out.join("metrics.csv"), &args.out.join("curve.png"), &cols) {
            Ok(()) => tracing::info!("curve: {}", args.out.join("curve.png").display()),
            Err(e) => tracing::warn!("no curve.png: {e:#}"),
        }
        Ok(())
    })
}

/// Stops training cleanly (after the current iteration, with a checkpoint) on SIGINT/SIGTERM.
fn ctrlc_handler(f: impl Fn() + Send + 'static) {
    if let Err(e) = ctrlc::set_handler(f) {
        tracing::warn!("cannot install the Ctrl-C/SIGTERM handler: {e}");
    }
}
