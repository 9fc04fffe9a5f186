//! The on-policy runner (rsl_rl's `OnPolicyRunner`): collect T steps from N envs, compute GAE,
//! update PPO, log, checkpoint. It sees the environment only through [`Environment`], so the
//! same loop serves the in-process vectorized env and, later, remote actors.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use vms_policy::checkpoint::{self, CheckpointMeta};
use vms_policy::{ActorConfig, Normalizer, PolicyError};

use crate::curriculum::PenaltyCurriculum;
use crate::ppo::{Ppo, PpoConfig, UpdateStats};
use crate::storage::RolloutStorage;

/// What the runner needs from a batch of environments.
pub trait Environment {
    fn num_envs(&self) -> usize;
    fn actor_dim(&self) -> usize;
    fn critic_dim(&self) -> usize;
    fn action_dim(&self) -> usize;
    /// Hash of the observation layouts.
    fn layout_hash(&self) -> String;
    fn actor_obs(&self) -> Vec<f32>;
    fn critic_obs(&self) -> Vec<f32>;
    /// Steps every env (auto-resetting finished ones); returns per-env rewards, terminated and
    /// truncated flags, and the mean of each named reward term.
    fn step(&mut self, actions: &[f32]) -> StepBatch;
    /// Sets the factor s on the regularization penalties (see [`PenaltyCurriculum`]).
    fn set_penalty_scale(&mut self, scale: f64);
}

#[derive(Debug, Clone, Default)]
pub struct StepBatch {
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    pub terms: Vec<(String, f64)>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunnerConfig {
    /// Steps per env per iteration (T).
    pub steps_per_env: usize,
    pub iterations: usize,
    /// Save a checkpoint every this many iterations (and at the end).
    pub save_every: usize,
    pub seed: u64,
    pub penalty_curriculum: PenaltyCurriculum,
    /// Where the networks run: `cpu`, or `cuda:N` in a build with the `cuda` feature.
    pub device: String,
}

impl Default for RunnerConfig {
    fn default() -> Self {
        RunnerConfig {
            steps_per_env: 24,
            iterations: 1000,
            save_every: 100,
            seed: 1,
            penalty_curriculum: PenaltyCurriculum::default(),
            device: "cpu".into(),
        }
    }
}

/// One iteration's figures (one row of metrics.csv).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct IterationStats {
    pub iteration: usize,
    pub samples_per_s: f64,
    /// Mean per-step reward over the batch.
    pub mean_reward: f64,
    /// Mean return and length of the episodes that ended recently (last 100).
    pub mean_episode_return: f64,
    pub mean_episode_length: f64,
    pub update: UpdateStats,
    pub mean_std: f64,
    /// Penalty scale s used during this iteration's rollout.
    pub penalty_scale: f64,
    /// Wall time of the rollout (acting + stepping) and of the PPO update [s].
    pub collect_s: f64,
    pub learn_s: f64,
    pub terms: Vec<(String, f64)>,
}

impl IterationStats {
    /// The figures as TensorBoard scalars, tagged as rsl_rl tags them.
    pub fn scalars(&self) -> Vec<(String, f64)> {
        let u = &self.update;
        let mut v: Vec<(String, f64)> = [
            ("Train/mean_reward", self.mean_reward),
            ("Train/mean_episode_return", self.mean_episode_return),
            ("Train/mean_episode_length", self.mean_episode_length),
            ("Loss/surrogate", u.surrogate_loss),
            ("Loss/value_function", u.value_loss),
            ("Loss/entropy", u.entropy),
            ("Loss/kl", u.kl),
            ("Loss/clip_fraction", u.clip_fraction),
            ("Loss/grad_norm", u.grad_norm),
            ("Loss/learning_rate", u.learning_rate),
            ("Policy/mean_noise_std", self.mean_std),
            ("Train/penalty_scale", self.penalty_scale),
            ("Perf/samples_per_s", self.samples_per_s),
            ("Perf/collection_time", self.collect_s),
            ("Perf/learning_time", self.learn_s),
        ]
        .into_iter()
        .map(|(k, x)| (k.to_string(), x))
        .collect();
        v.extend(
            self.terms
                .iter()
                .map(|(n, x)| (format!("Episode/rew_{n}"), *x)),
        );
        v
    }
}

pub struct Runner {
    pub ppo: Ppo,
    pub actor_norm: Normalizer,
    pub critic_norm: Normalizer,
    pub config: RunnerConfig,
    pub actor_cfg: ActorConfig,
    pub iteration: usize,
    pub policy_version: u64,
    /// Current penalty scale s.
    pub penalty_scale: f64,
    episode_returns: Vec<f64>,
    episode_lengths: Vec<usize>,
    recent: std::collections::VecDeque<(f64, usize)>,
    layout_hash: String,
    /// The whole training config, stored in checkpoints.
    pub full_config: serde_json::Value,
}

impl Runner {
    pub fn new(
        env: &dyn Environment,
        actor_cfg: ActorConfig,
        ppo_cfg: PpoConfig,
        config: RunnerConfig,
        full_config: serde_json::Value,
    ) -> Result<Runner, PolicyError> {
        let ppo = Ppo::new_on(
            &actor_cfg,
            env.actor_dim(),
            env.critic_dim(),
            env.action_dim(),
            ppo_cfg,
            config.seed,
            vms_policy::parse_device(&config.device)?,
        )?;
        Ok(Runner {
            ppo,
            actor_norm: Normalizer::new(env.actor_dim()),
            critic_norm: Normalizer::new(env.critic_dim()),
            penalty_scale: config.penalty_curriculum.initial,
            config,
            actor_cfg,
            iteration: 0,
            policy_version: 0,
            episode_returns: vec![0.0; env.num_envs()],
            episode_lengths: vec![0; env.num_envs()],
            recent: std::collections::VecDeque::new(),
            layout_hash: env.layout_hash(),
            full_config,
        })
    }

    /// Resumes from a checkpoint (`base` without extension).
    pub fn resume(&mut self, base: &Path) -> Result<(), PolicyError> {
        let meta = checkpoint::read_meta(base, &self.layout_hash)?;
        checkpoint::load_weights(base, &mut self.ppo.vars)?;
        self.actor_norm = meta.actor_normalizer;
        self.critic_norm = meta.critic_normalizer;
        self.iteration = meta.training_step as usize;
        self.policy_version = meta.policy_version;
        if let Some(lr) = meta.learning_rate {
            self.ppo.set_learning_rate(lr);
        }
        if let Some(s) = meta.penalty_scale {
            self.penalty_scale = s;
        }
        Ok(())
    }

    /// Writes `dir/model_{iteration}.{safetensors,json}`; returns the base path.
    pub fn save(&self, dir: &Path) -> Result<PathBuf, PolicyError> {
        std::fs::create_dir_all(dir).map_err(|source| PolicyError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let base = dir.join(format!("model_{}", self.iteration));
        let critic_hidden = self.ppo.config.critic_hidden.clone();
        let meta = CheckpointMeta {
            actor: self.actor_cfg.clone(),
            critic_hidden,
            actor_input: self.actor_norm.dim(),
            critic_input: self.critic_norm.dim(),
            action_dim: self.ppo.actor.log_std.dim(0)?,
            layout_hash: self.layout_hash.clone(),
            actor_normalizer: self.actor_norm.clone(),
            critic_normalizer: self.critic_norm.clone(),
            policy_version: self.policy_version,
            training_step: self.iteration as u64,
            learning_rate: Some(self.ppo.learning_rate),
            penalty_scale: Some(self.penalty_scale),
            config: self.full_config.clone(),
        };
        checkpoint::save(&base, &self.ppo.vars, &meta)?;
        Ok(base)
    }

    /// One iteration: T steps of every env, then a PPO update.
    #[allow(clippy::needless_range_loop)] // several per-env arrays are indexed together
    pub fn iterate(&mut self, env: &mut dyn Environment) -> Result<IterationStats, PolicyError> {
        let (n, t_len) = (env.num_envs(), self.config.steps_per_env);
        let gamma = self.ppo.config.gamma;
        let mut s = RolloutStorage::new(
            t_len,
            n,
            env.actor_dim(),
            env.critic_dim(),
            env.action_dim(),
        );
        let start = Instant::now();
        let penalty_scale = self.penalty_scale;
        env.set_penalty_scale(penalty_scale);
        let mut term_sums: Vec<(String, f64)> = Vec::new();
        // Σ r over the batch as the environment gave it (before time-out bootstrapping).
        let mut reward_sum = 0.0f64;
        for _ in 0..t_len {
            let mut a_obs = env.actor_obs();
            let mut c_obs = env.critic_obs();
            self.actor_norm.update(&a_obs);
            self.critic_norm.update(&c_obs);
            self.actor_norm.normalize(&mut a_obs);
            self.critic_norm.normalize(&mut c_obs);
            let sampled = self.ppo.act(&a_obs, n)?;
            let values = self.ppo.values(&c_obs, n)?;
            let batch = env.step(&sampled.actions);
            for (k, (name, v)) in batch.terms.iter().enumerate() {
                match term_sums.get_mut(k) {
                    Some(e) => e.1 += v / t_len as f64,
                    None => term_sums.push((name.clone(), v / t_len as f64)),
                }
            }
            for e in 0..n {
                let mut r = batch.rewards[e];
                reward_sum += r as f64;
                // Time-outs bootstrap from the value (rsl_rl): r += γ V(s).
                if batch.truncated[e] {
                    r += gamma * values[e];
                }
                s.rewards.push(r);
                s.dones.push(batch.terminated[e] || batch.truncated[e]);
                self.episode_returns[e] += batch.rewards[e] as f64;
                self.episode_lengths[e] += 1;
                if batch.terminated[e] || batch.truncated[e] {
                    self.recent
                        .push_back((self.episode_returns[e], self.episode_lengths[e]));
                    if self.recent.len() > 100 {
                        self.recent.pop_front();
                    }
                    self.episode_returns[e] = 0.0;
                    self.episode_lengths[e] = 0;
                }
            }
            s.actor_obs.extend(a_obs);
            s.critic_obs.extend(c_obs);
            s.actions.extend(sampled.actions);
            s.log_probs.extend(sampled.log_probs);
            s.means.extend(sampled.means);
            s.stds.extend(sampled.stds);
            s.values.extend(values);
        }
        let mut c_obs = env.critic_obs();
        self.critic_norm.normalize(&mut c_obs);
        let last = self.ppo.values(&c_obs, n)?;
        s.compute_returns(&last, gamma, self.ppo.config.lambda);
        let mean_reward = reward_sum / s.len().max(1) as f64;
        let collect_s = start.elapsed().as_secs_f64();
        let update = self.ppo.update(&s)?;
        self.iteration += 1;
        self.policy_version += 1;
        let elapsed = start.elapsed().as_secs_f64();
        let (er, el) = if self.recent.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            let k = self.recent.len() as f64;
            (
                self.recent.iter().map(|x| x.0).sum::<f64>() / k,
                self.recent.iter().map(|x| x.1 as f64).sum::<f64>() / k,
            )
        };
        let std: Vec<f32> = self.ppo.actor.std()?.to_vec1()?;
        self.penalty_scale = self.config.penalty_curriculum.next(self.penalty_scale, el);
        Ok(IterationStats {
            iteration: self.iteration,
            samples_per_s: (n * t_len) as f64 / elapsed,
            mean_reward,
            mean_episode_return: er,
            mean_episode_length: el,
            update,
            mean_std: std.iter().map(|&x| x as f64).sum::<f64>() / std.len().max(1) as f64,
            penalty_scale,
            collect_s,
            learn_s: elapsed - collect_s,
            terms: term_sums,
        })
    }
}

/// metrics.csv: a header row then one row per iteration.
pub struct MetricsCsv {
    file: std::fs::File,
    path: PathBuf,
    wrote_header: bool,
}

impl MetricsCsv {
    pub fn create(path: &Path, append: bool) -> Result<MetricsCsv, PolicyError> {
        let exists = append && path.exists();
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(append)
            .write(true)
            .truncate(!append)
            .open(path)
            .map_err(|source| PolicyError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(MetricsCsv {
            file,
            path: path.to_path_buf(),
            wrote_header: exists,
        })
    }

    pub fn write(&mut self, s: &IterationStats) -> Result<(), PolicyError> {
        use std::io::Write;
        let io = |source| PolicyError::Io {
            path: self.path.clone(),
            source,
        };
        if !self.wrote_header {
            let mut h = vec![
                "iteration",
                "mean_reward",
                "mean_episode_length",
                "samples_per_s",
                "mean_episode_return",
                "surrogate_loss",
                "value_loss",
                "entropy",
                "kl",
                "learning_rate",
                "mean_std",
                "penalty_scale",
                "collect_s",
                "learn_s",
            ]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
            h.extend(s.terms.iter().map(|(n, _)| format!("term_{n}")));
            writeln!(self.file, "{}", h.join(",")).map_err(io)?;
            self.wrote_header = true;
        }
        let mut row = vec![
            s.iteration.to_string(),
            format!("{:.6}", s.mean_reward),
            format!("{:.3}", s.mean_episode_length),
            format!("{:.1}", s.samples_per_s),
            format!("{:.6}", s.mean_episode_return),
            format!("{:.6}", s.update.surrogate_loss),
            format!("{:.6}", s.update.value_loss),
            format!("{:.6}", s.update.entropy),
            format!("{:.6}", s.update.kl),
            format!("{:.3e}", s.update.learning_rate),
            format!("{:.6}", s.mean_std),
            format!("{:.5}", s.penalty_scale),
            format!("{:.3}", s.collect_s),
            format!("{:.3}", s.learn_s),
        ];
        row.extend(s.terms.iter().map(|(_, v)| format!("{v:.6}")));
        writeln!(self.file, "{}", row.join(",")).map_err(io)
    }
}
