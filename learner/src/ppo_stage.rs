//! The PPO teacher stage: the learning half of an iteration (rsl_rl's `alg.process_env_step` + `alg.update`),
//! independent of where the chunks come from. From one batch of trajectory chunks acted by
//! policy version v: normalize with v's statistics, V(s) for every step, time-out bootstrap
//! r += γ V(s), GAE, the PPO update, then the normalizer statistics from the batch's raw
//! observations, the episode statistics and the penalty curriculum → version v + 1, published
//! with its normalizers and penalty scale by [`PpoStage::weights`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use vms_config::symmetry::SignedPermutation;
use vms_config::{ActorConfig, PpoConfig, RunnerConfig, TrainConfig};
use vms_policy::stage_checkpoint::{self, StageMeta};
use vms_policy::{Normalizer, Policy, PolicyKind, PolicyShape};
use vms_proto::{Headed, NormalizerState, PolicyWeights, Tensor, TrajectoryChunk};

use crate::backprop::OptimizerState;
use crate::batch::ChunkSpec;
use crate::encoder::{EncoderBatch, EncoderTrainer};
use crate::episodes::{Episode, EpisodeWindow};
use crate::error::LearnerError;
use crate::history::{HistoryReplay, HistorySpec};
use crate::ppo::Ppo;
use crate::stats::IterationStats;
use crate::storage::RolloutStorage;
use crate::train_loop::Stage;

pub struct PpoStage {
    pub ppo: Ppo,
    pub config: RunnerConfig,
    pub actor_cfg: ActorConfig,
    /// Iterations done.
    pub iteration: usize,
    /// Current penalty scale s.
    pub penalty_scale: f64,
    /// Current assist scale of the root wrench (`runner.assist`; 0 when off).
    pub assist_scale: f64,
    /// Current termination slack s (`runner.termination_curriculum`; thresholds × (1 + s), 0
    /// when off).
    pub termination_slack: f64,
    /// Transitions learned from so far.
    pub samples: u64,
    /// (return, length, ended by time-out) of the last 100 finished episodes.
    recent: EpisodeWindow,
    spec: ChunkSpec,
    /// The whole training config, stored in checkpoints.
    pub full_config: serde_json::Value,
    /// The history encoder's optimizer, where the policy has one.
    pub encoder: Option<EncoderTrainer>,
    /// The mirrors of critic rows and actions, where the batch is augmented by symmetry.
    symmetry: Option<Mirror>,
}

/// Left–right mirrors of a batch's rows (`ppo.symmetry`).
#[derive(Debug, Clone)]
struct Mirror {
    critic: SignedPermutation,
    action: SignedPermutation,
}

/// What a checkpoint adds to `CheckpointMeta` for an exact resume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct TrainerState {
    rng_seed: [u8; 32],
    rng_stream: u64,
    rng_word_pos: String,
    samples: u64,
    recent: Vec<(f64, u32)>,
    /// Per recent episode, whether it ended by time-out (absent in older checkpoints).
    #[serde(default)]
    recent_timeout: Vec<bool>,
    /// `NAME.optim.safetensors` beside the weights (fused backend).
    optimizer: bool,
    /// The assist scale (absent in older checkpoints and where the assist is off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    assist_scale: Option<f64>,
    /// The termination slack (absent in older checkpoints and where the curriculum is off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    termination_slack: Option<f64>,
}

/// Where a stage is when it broadcasts: iterations done, the lag it allows, whether this is
/// the last version.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Broadcast {
    pub iteration: usize,
    pub max_lag: u32,
    pub last: bool,
}

/// A policy's parameters, normalizer statistics and version as a broadcast for `layout_hash`
/// (penalty scale 1 and no assist unless the stage sets them).
pub(crate) fn broadcast(
    p: &Policy,
    job_id: &str,
    layout_hash: &str,
    at: Broadcast,
) -> Result<PolicyWeights, LearnerError> {
    let tensors = p
        .named_params()?
        .into_iter()
        .map(|(name, shape, data)| Tensor {
            name,
            shape: shape.into_iter().map(|d| d as u32).collect(),
            data,
        })
        .collect();
    Ok(PolicyWeights {
        job_id: job_id.to_string(),
        version: p.version,
        layout_hash: layout_hash.to_string(),
        tensors,
        actor_normalizer: Some(state_of(&p.actor_norm)),
        critic_normalizer: Some(state_of(&p.critic_norm)),
        history_normalizer: p.encoder.is_some().then(|| state_of(&p.history_norm)),
        penalty_scale: 1.0,
        assist_scale: 0.0,
        termination_slack: 0.0,
        imitation_coef: 0.0,
        max_lag: at.max_lag,
        iteration: at.iteration as u64,
        last: at.last,
    })
}

fn state_of(n: &Normalizer) -> NormalizerState {
    NormalizerState {
        mean: n.mean.clone(),
        var: n.var.clone(),
        count: n.count,
        clip: n.clip,
    }
}

/// The env-weighted mean of a named figure list over the chunks (by position; names from the
/// first chunk that has each).
fn weighted_mean(
    chunks: &[TrajectoryChunk],
    pick: impl Fn(&TrajectoryChunk) -> &Vec<vms_proto::RewardTerm>,
) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = Vec::new();
    let total_envs: f64 = chunks.iter().map(|c| c.head().num_envs as f64).sum();
    for c in chunks {
        let w = c.head().num_envs as f64 / total_envs;
        for (k, term) in pick(c).iter().enumerate() {
            match out.get_mut(k) {
                Some(e) => e.1 += w * term.mean,
                None => out.push((term.name.clone(), w * term.mean)),
            }
        }
    }
    out
}

fn optim_path(base: &Path) -> PathBuf {
    base.with_extension("optim.safetensors")
}

/// The chunk spec (layout, sizes, history) every chunk of a teacher run with `cfg` has.
pub fn chunk_spec(cfg: &TrainConfig) -> ChunkSpec {
    let l = vms_config::g1_layouts(&cfg.env);
    ChunkSpec {
        layout_hash: l.hash(),
        actor_dim: l.teacher_dim(),
        critic_dim: l.critic_dim(),
        action_dim: vms_config::G1_DOF,
        steps: cfg.runner.steps_per_env,
        history: cfg.encoder.enabled.then(|| HistorySpec {
            steps: l.params.history,
            features: l.history_features(),
        }),
        reference_actions: cfg.ppo.reference_actions(),
    }
}

impl PpoStage {
    /// PPO on an actor of `actor_cfg` over the chunks of `spec`, without a history encoder.
    pub fn new(
        spec: ChunkSpec,
        actor_cfg: ActorConfig,
        ppo_cfg: PpoConfig,
        config: RunnerConfig,
        full_config: serde_json::Value,
    ) -> Result<PpoStage, LearnerError> {
        let shape = PolicyShape {
            actor: actor_cfg,
            critic_hidden: ppo_cfg.critic_hidden.clone(),
            actor_dim: spec.actor_dim,
            critic_dim: spec.critic_dim,
            action_dim: spec.action_dim,
            encoder: None,
        };
        Self::build(spec, shape, ppo_cfg, config, full_config)
    }

    /// The teacher of a training config: its networks (the history encoder where
    /// `cfg.encoder` is on), PPO, runner and chunk spec; checkpoints carry `cfg`.
    pub fn from_config(cfg: &TrainConfig) -> Result<PpoStage, LearnerError> {
        let full = serde_json::to_value(cfg).expect("plain data");
        let shape = vms_policy::shape_of(cfg, PolicyKind::Teacher);
        let mut stage = Self::build(
            chunk_spec(cfg),
            shape,
            cfg.ppo.clone(),
            cfg.runner.clone(),
            full,
        )?;
        if cfg.ppo.symmetry {
            let critic = vms_config::symmetry::critic_mirror(&vms_config::g1_layouts(&cfg.env))
                .map_err(|e| LearnerError::Batch(e.to_string()))?;
            stage.set_symmetry(critic, vms_config::symmetry::g1_joint_mirror())?;
        }
        Ok(stage)
    }

    /// Augments every batch with its transitions' mirrors: `critic` maps a critic row (its
    /// first `actor_dim` values the actor row), `action` an action. Refused where the sizes
    /// differ from the chunks' or the policy has a history encoder.
    pub fn set_symmetry(
        &mut self,
        critic: SignedPermutation,
        action: SignedPermutation,
    ) -> Result<(), LearnerError> {
        if critic.len() != self.spec.critic_dim || action.len() != self.spec.action_dim {
            return Err(LearnerError::Batch(format!(
                "ppo.symmetry: mirrors of {} / {} values for critic rows of {} and actions of {}",
                critic.len(),
                action.len(),
                self.spec.critic_dim,
                self.spec.action_dim
            )));
        }
        if self.spec.history.is_some() {
            return Err(LearnerError::Batch(
                "ppo.symmetry: the history encoder's windows have no mirror yet".into(),
            ));
        }
        self.symmetry = Some(Mirror { critic, action });
        Ok(())
    }

    fn build(
        spec: ChunkSpec,
        shape: PolicyShape,
        ppo_cfg: PpoConfig,
        config: RunnerConfig,
        full_config: serde_json::Value,
    ) -> Result<PpoStage, LearnerError> {
        if shape.encoder.as_ref().map(|e| (e.steps, e.features))
            != spec.history.map(|h| (h.steps, h.features))
        {
            return Err(LearnerError::Batch(
                "the chunks' history does not match the policy's encoder".into(),
            ));
        }
        let actor_cfg = shape.actor.clone();
        let encoder_cfg = shape.encoder.as_ref().map(|e| e.config.clone());
        let ppo = Ppo::with_shape(
            shape,
            ppo_cfg,
            config.seed,
            vms_policy::parse_device(&config.device)?,
        )?;
        let encoder = match encoder_cfg {
            Some(c) => Some(EncoderTrainer::new(&ppo.policy, c, config.seed)?),
            None => None,
        };
        let [penalty_scale, assist_scale, termination_slack] = config.initial_curricula();
        Ok(PpoStage {
            ppo,
            penalty_scale,
            assist_scale,
            termination_slack,
            config,
            actor_cfg,
            iteration: 0,
            samples: 0,
            recent: EpisodeWindow::default(),
            spec,
            full_config,
            encoder,
            symmetry: None,
        })
    }

    /// The rollout storage of a batch (chunks of equal steps; envs side by side in chunk order),
    /// normalized with the current statistics, with V(s), bootstrapped rewards and GAE; the
    /// batch's mean reward before bootstrapping; and with a history encoder, the actor rows
    /// x = [ŝ, ẑ] (ẑ = E(ĥ) of the chunks' histories) and the encoder's batch.
    pub fn storage(
        &self,
        chunks: &[TrajectoryChunk],
    ) -> Result<(RolloutStorage, f64, Option<EncoderBatch>), LearnerError> {
        let s = &self.spec;
        let (ad, cd, a, t_len) = (s.actor_dim, s.critic_dim, s.action_dim, s.steps);
        let input_dim = self.ppo.policy.shape.input_dim();
        let n: usize = chunks.iter().map(|c| c.head().num_envs as usize).sum();
        if n == 0 {
            return Err(LearnerError::Batch("empty batch".into()));
        }
        let gamma = self.ppo.config.gamma;
        // The imitation term of this iteration's update reads a_ref of every chunk (a chunk
        // acted by an earlier version was acted under a c_im at least as large: it has them).
        let imitation =
            s.reference_actions && self.ppo.config.imitation_weight(self.iteration) > 0.0;
        if imitation {
            if let Some(c) = chunks.iter().find(|c| c.reference_actions.is_empty()) {
                return Err(LearnerError::Batch(format!(
                    "the chunk of unit {} carries no reference_actions while the imitation term \
                     is on (iteration {})",
                    c.head().unit,
                    self.iteration
                )));
            }
        }
        let policy = &self.ppo.policy;
        let mut st = RolloutStorage::new(t_len, n, input_dim, cd, a);
        let mut reward_sum = 0.0f64;
        let mut c_rows = Vec::with_capacity(n * cd);
        // The raw critic rows of the whole batch, for their mirrors.
        let mut raw = Vec::new();
        let mut replays: Vec<HistoryReplay> = match s.history {
            Some(h) => chunks.iter().map(|c| HistoryReplay::new(c, h)).collect(),
            None => Vec::new(),
        };
        let mut enc = s.history.map(|_| EncoderBatch::default());
        let physics = self
            .ppo
            .policy
            .shape
            .encoder
            .as_ref()
            .map_or(0, |e| e.latent);
        for t in 0..t_len {
            c_rows.clear();
            let mut rewards = Vec::with_capacity(n);
            let mut truncated = Vec::with_capacity(n);
            for c in chunks {
                let ne = c.head().num_envs as usize;
                let r = t * ne..(t + 1) * ne;
                c_rows.extend_from_slice(&c.critic_obs[r.start * cd..r.end * cd]);
                st.actions
                    .extend_from_slice(&c.actions[r.start * a..r.end * a]);
                st.means.extend_from_slice(&c.means[r.start * a..r.end * a]);
                if imitation {
                    st.reference_actions
                        .extend_from_slice(&c.reference_actions[r.start * a..r.end * a]);
                }
                st.log_probs.extend_from_slice(&c.log_probs[r.clone()]);
                for _ in 0..ne {
                    st.stds.extend_from_slice(&c.stds);
                }
                rewards.extend_from_slice(&c.rewards[r.clone()]);
                truncated.extend(c.truncated[r.clone()].iter().map(|&x| x != 0));
                st.dones.extend(
                    c.terminated[r.clone()]
                        .iter()
                        .zip(&c.truncated[r])
                        .map(|(&a, &b)| a != 0 || b != 0),
                );
            }
            if self.symmetry.is_some() {
                raw.extend_from_slice(&c_rows);
            }
            let mut a_rows: Vec<f32> = c_rows
                .chunks_exact(cd)
                .flat_map(|row| row[..ad].iter().copied())
                .collect();
            policy.actor_norm.normalize(&mut a_rows);
            let mut cn = c_rows.clone();
            policy.critic_norm.normalize(&mut cn);
            if let Some(b) = enc.as_mut() {
                // x = [ŝ, ẑ]: the latents of the windows the actors read, by the encoder of
                // this version; z = the normalized physics at the head of the privileged block.
                let h0 = b.histories.len();
                for r in replays.iter_mut() {
                    b.histories.extend_from_slice(r.step(t));
                }
                let z = policy.latents(&b.histories[h0..], n)?;
                a_rows = a_rows
                    .chunks_exact(ad)
                    .zip(z.chunks_exact(physics))
                    .flat_map(|(o, zr)| o.iter().chain(zr).copied())
                    .collect();
                b.latents.extend(z);
                for row in cn.chunks_exact(cd) {
                    b.targets.extend_from_slice(&row[ad..ad + physics]);
                }
            }
            let values = policy.values_normalized(&cn, n)?;
            for (e, r) in rewards.iter_mut().enumerate() {
                reward_sum += *r as f64;
                // Time-outs bootstrap from the value (rsl_rl): r += γ V(s).
                if truncated[e] {
                    *r += gamma * values[e];
                }
            }
            st.actor_obs.extend(a_rows);
            st.critic_obs.extend(cn);
            st.rewards.extend(rewards);
            st.values.extend(values);
        }
        let mut last: Vec<f32> = chunks
            .iter()
            .flat_map(|c| c.bootstrap_obs.iter().copied())
            .collect();
        policy.critic_norm.normalize(&mut last);
        let last_values = policy.values_normalized(&last, n)?;
        st.compute_returns(&last_values, gamma, self.ppo.config.lambda);
        if let Some(m) = &self.symmetry {
            self.mirror_into(&mut st, &raw, m)?;
        }
        Ok((st, reward_sum / (n * t_len) as f64, enc))
    }

    /// Appends the mirror of every transition of `st` (raw critic rows `raw`): the mirrored
    /// rows normalized as the originals are, the mirrored actions and labels, the original's
    /// V_old, return and advantage (rsl_rl's data augmentation), and — so that the mirrored
    /// rows' importance ratios are honest whatever σ's asymmetry — μ_old, σ_old and log π_old
    /// of the pre-update policy at the mirrored state: μ(s̃) by one forward pass, σ unpermuted,
    /// log N(ã | μ(s̃), σ). (Reusing the original's log π_old with a permuted σ put the median
    /// mirrored log-ratio near −3.9 on the banked teacher: ~96 % of the rows clipped.) The batch
    /// is then 2T steps of the same N envs; the KL that adapts the rate stays the originals'.
    fn mirror_into(
        &self,
        st: &mut RolloutStorage,
        raw: &[f32],
        m: &Mirror,
    ) -> Result<(), LearnerError> {
        let policy = &self.ppo.policy;
        let (ad, cd) = (self.spec.actor_dim, self.spec.critic_dim);
        let rows = st.steps * st.envs;
        let mut mc = Vec::with_capacity(raw.len());
        m.critic.apply_rows(raw, &mut mc);
        let mut ma: Vec<f32> = mc
            .chunks_exact(cd)
            .flat_map(|row| row[..ad].iter().copied())
            .collect();
        policy.actor_norm.normalize(&mut ma);
        policy.critic_norm.normalize(&mut mc);
        let means = policy.mean_normalized(&ma, rows)?;
        let sigma = policy.std()?;
        st.actor_obs.extend(ma);
        st.critic_obs.extend(mc);
        let a = &m.action;
        let mirrored = |v: &mut Vec<f32>| {
            let mut out = Vec::with_capacity(v.len());
            a.apply_rows(v, &mut out);
            v.extend(out);
        };
        mirrored(&mut st.actions);
        mirrored(&mut st.reference_actions);
        let dim = a.len();
        let log_norm: f32 = sigma.iter().map(|s| s.ln()).sum::<f32>()
            + 0.5 * dim as f32 * (2.0 * std::f32::consts::PI).ln();
        for (act, mu) in st.actions[rows * dim..]
            .chunks_exact(dim)
            .zip(means.chunks_exact(dim))
        {
            let quad: f32 = act
                .iter()
                .zip(mu)
                .zip(&sigma)
                .map(|((x, m), s)| ((x - m) / s).powi(2))
                .sum();
            st.log_probs.push(-0.5 * quad - log_norm);
        }
        st.means.extend(means);
        for _ in 0..rows {
            st.stds.extend_from_slice(&sigma);
        }
        for v in [
            &mut st.values,
            &mut st.rewards,
            &mut st.advantages,
            &mut st.returns,
        ] {
            v.extend_from_within(..);
        }
        st.dones.extend_from_within(..);
        st.kl_rows = Some(rows);
        st.steps *= 2;
        Ok(())
    }
}

impl Stage for PpoStage {
    type Chunk = TrajectoryChunk;
    type Stats = IterationStats;

    /// The policy version being acted (and learned from next).
    fn version(&self) -> u64 {
        self.ppo.policy.version
    }

    /// The current policy as a broadcast message.
    fn weights(
        &self,
        job_id: &str,
        max_lag: u32,
        last: bool,
    ) -> Result<PolicyWeights, LearnerError> {
        let at = Broadcast {
            iteration: self.iteration,
            max_lag,
            last,
        };
        let mut w = broadcast(&self.ppo.policy, job_id, &self.spec.layout_hash, at)?;
        w.penalty_scale = self.penalty_scale;
        w.assist_scale = self.assist_scale;
        w.termination_slack = self.termination_slack;
        w.imitation_coef = self.ppo.config.imitation_weight(self.iteration);
        Ok(w)
    }

    /// One update from a batch acted by the current version; returns the iteration's figures
    /// (`collect_s` and `samples_per_s` are the caller's to fill: it knows the collection time).
    fn update(&mut self, chunks: &[TrajectoryChunk]) -> Result<IterationStats, LearnerError> {
        let start = Instant::now();
        let (st, mean_reward, enc) = self.storage(chunks)?;
        let t_storage = start.elapsed();
        self.ppo.imitation_coef = self.ppo.config.imitation_weight(self.iteration);
        let update = self.ppo.update(&st)?;
        let t_update = start.elapsed();
        let encoder = match (self.encoder.as_mut(), &enc) {
            (Some(e), Some(b)) => Some(e.update(&self.ppo.policy, b, self.spec.actor_dim)?),
            _ => None,
        };
        // The statistics of this batch's raw observations go into the next version's normalizer.
        let (ad, cd) = (self.spec.actor_dim, self.spec.critic_dim);
        let policy = &mut self.ppo.policy;
        for c in chunks {
            let actor_rows: Vec<f32> = c
                .critic_obs
                .chunks_exact(cd)
                .flat_map(|r| r[..ad].iter().copied())
                .collect();
            policy.actor_norm.update(&actor_rows);
            policy.critic_norm.update(&c.critic_obs);
        }
        if let Some(b) = &enc {
            policy.history_norm.update(&b.histories);
        }
        policy.version += 1;
        self.iteration += 1;
        tracing::debug!(
            "learn: storage {:.3} s, PPO update {:.3} s, normalizers {:.3} s",
            t_storage.as_secs_f64(),
            (t_update - t_storage).as_secs_f64(),
            (start.elapsed() - t_update).as_secs_f64()
        );
        let transitions: usize = chunks.iter().map(|c| c.head().transitions() as usize).sum();
        self.samples += transitions as u64;
        self.recent
            .extend(chunks.iter().flat_map(|c| &c.finished).map(Episode::from));
        let w = &self.recent;
        let (er, el, timeouts) = (
            w.mean_return().unwrap_or(f64::NAN),
            w.mean_length().unwrap_or(f64::NAN),
            w.timeout_fraction().unwrap_or(f64::NAN),
        );
        // Reward terms and start probabilities: the env-weighted means over the chunks.
        let terms = weighted_mean(chunks, |c| &c.terms);
        let errors = weighted_mean(chunks, |c| &c.errors);
        let sampling = weighted_mean(chunks, |c| &c.sampling);
        let std = self.ppo.policy.std()?;
        let penalty_scale = self.penalty_scale;
        self.penalty_scale = self
            .config
            .penalty_curriculum
            .next(self.penalty_scale, timeouts);
        let assist_scale = self.assist_scale;
        self.assist_scale = self.config.assist.next(self.assist_scale, timeouts);
        let termination_slack = self.termination_slack;
        self.termination_slack = self
            .config
            .termination_curriculum
            .next(self.termination_slack, timeouts);
        Ok(IterationStats {
            iteration: self.iteration,
            transitions: transitions as u64,
            samples_per_s: f64::NAN,
            mean_reward,
            mean_episode_return: er,
            mean_episode_length: el,
            timeout_fraction: timeouts,
            update,
            mean_std: std.iter().map(|&x| x as f64).sum::<f64>() / std.len().max(1) as f64,
            penalty_scale,
            assist_scale,
            termination_slack,
            collect_s: 0.0,
            learn_s: start.elapsed().as_secs_f64(),
            storage_s: t_storage.as_secs_f64(),
            ppo_s: (t_update - t_storage).as_secs_f64(),
            terms,
            errors,
            sampling,
            encoder,
        })
    }

    /// Writes `dir/model_{iteration}.{safetensors,json}` (and `.optim.safetensors`, the Adam
    /// moments); returns the base path and the files written.
    fn save(&self, dir: &Path) -> Result<(PathBuf, Vec<PathBuf>), LearnerError> {
        std::fs::create_dir_all(dir).map_err(|source| LearnerError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let base = stage_checkpoint::base_in(dir, self.iteration as u64);
        let optim = self.ppo.optimizer_state();
        // The JSON last: whoever copies the files in this order (the learner service uploads
        // them to the artifact store) makes a checkpoint visible only once it is whole.
        let mut files = vec![base.with_extension("safetensors")];
        if let Some(o) = &optim {
            save_optimizer(&optim_path(&base), o)?;
            files.push(optim_path(&base));
        }
        files.push(base.with_extension("json"));
        let (rng_seed, rng_stream, word_pos) = self.ppo.rng_state();
        let trainer = TrainerState {
            rng_seed,
            rng_stream,
            rng_word_pos: word_pos.to_string(),
            samples: self.samples,
            recent: self
                .recent
                .iter()
                .map(|e| (e.episode_return, e.length))
                .collect(),
            recent_timeout: self.recent.iter().map(|e| e.timeout).collect(),
            optimizer: optim.is_some(),
            assist_scale: self.config.assist.enabled.then_some(self.assist_scale),
            termination_slack: self
                .config
                .termination_curriculum
                .enabled
                .then_some(self.termination_slack),
        };
        let stage = StageMeta {
            kind: PolicyKind::Teacher,
            layout_hash: self.spec.layout_hash.clone(),
            training_step: self.iteration as u64,
            learning_rate: Some(self.ppo.learning_rate),
            penalty_scale: Some(self.penalty_scale),
            trainer: Some(serde_json::to_value(&trainer).expect("plain data")),
            config: self.full_config.clone(),
        };
        stage_checkpoint::save(dir, &self.ppo.policy, stage)?;
        Ok((base, files))
    }

    /// Resumes from a checkpoint (`base` without extension): weights, normalizers, version,
    /// iteration, learning rate, penalty scale, and where saved the Adam moments and the random
    /// stream, so that the run continues as if it had not stopped.
    fn resume(&mut self, base: &Path) -> Result<(), LearnerError> {
        // Every file is read and parsed before anything changes, so a checkpoint that lacks a
        // file (a learner killed while uploading it) leaves this learner as it was.
        let restore = stage_checkpoint::read(
            base,
            &self.ppo.policy,
            &self.spec.layout_hash,
            PolicyKind::Teacher,
        )?;
        let meta = &restore.meta;
        let trainer = match &meta.trainer {
            None => None,
            Some(t) => {
                let bad = |message: String| LearnerError::Checkpoint {
                    path: base.with_extension("json"),
                    message,
                };
                let t: TrainerState =
                    serde_json::from_value(t.clone()).map_err(|e| bad(format!("trainer: {e}")))?;
                let word_pos: u128 = t
                    .rng_word_pos
                    .parse()
                    .map_err(|e| bad(format!("trainer.rng_word_pos: {e}")))?;
                let optim = match t.optimizer {
                    true => Some(load_optimizer(&optim_path(base))?),
                    false => None,
                };
                Some((t, word_pos, optim))
            }
        };
        restore.apply(&mut self.ppo.policy)?;
        self.iteration = meta.training_step as usize;
        if let Some(lr) = meta.learning_rate {
            self.ppo.set_learning_rate(lr);
        }
        if let Some(s) = meta.penalty_scale {
            self.penalty_scale = s;
        }
        if let Some((t, word_pos, optim)) = trainer {
            self.ppo.set_rng_state(t.rng_seed, t.rng_stream, word_pos);
            self.samples = t.samples;
            // A run that turns the assist on at a resume starts it at s0; one that turns it
            // off has none.
            self.assist_scale = match (self.config.assist.enabled, t.assist_scale) {
                (true, Some(s)) => s,
                (true, None) => self.config.assist.start(),
                (false, _) => 0.0,
            };
            let tc = &self.config.termination_curriculum;
            self.termination_slack = match (tc.enabled, t.termination_slack) {
                (true, Some(s)) => s,
                (true, None) => tc.start(),
                (false, _) => 0.0,
            };
            // Older checkpoints did not record how episodes ended: counted as terminations.
            self.recent = EpisodeWindow::of(t.recent.iter().enumerate().map(|(i, x)| Episode {
                episode_return: x.0,
                length: x.1,
                timeout: t.recent_timeout.get(i).copied().unwrap_or(false),
            }));
            if let Some(o) = optim {
                // false: the autodiff backend keeps candle's (private) moments, so Adam restarts.
                let _restored = self.ppo.set_optimizer_state(&o)?;
            }
        }
        Ok(())
    }

    fn iteration(&self) -> usize {
        self.iteration
    }

    fn spec(&self) -> &ChunkSpec {
        &self.spec
    }

    fn timed(stats: &mut IterationStats, collect_s: f64, samples_per_s: f64) {
        stats.collect_s = collect_s;
        stats.samples_per_s = samples_per_s;
    }

    fn set_version(&mut self, version: u64) {
        self.ppo.policy.version = version;
    }
}

fn save_optimizer(path: &Path, o: &OptimizerState) -> Result<(), LearnerError> {
    use safetensors::tensor::{Dtype, TensorView};
    let bytes = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
    let t = [o.actor_t as f32, o.critic_t as f32];
    let data = [
        ("actor.m", bytes(&o.actor_m)),
        ("actor.v", bytes(&o.actor_v)),
        ("critic.m", bytes(&o.critic_m)),
        ("critic.v", bytes(&o.critic_v)),
        ("t", bytes(&t)),
    ];
    let err = |message: String| LearnerError::Checkpoint {
        path: path.to_path_buf(),
        message,
    };
    let views: Vec<(&str, TensorView)> = data
        .iter()
        .map(|(n, b)| {
            TensorView::new(Dtype::F32, vec![b.len() / 4], b)
                .map(|v| (*n, v))
                .map_err(|e| err(e.to_string()))
        })
        .collect::<Result<_, _>>()?;
    safetensors::serialize_to_file(views, None, path).map_err(|e| err(e.to_string()))
}

fn load_optimizer(path: &Path) -> Result<OptimizerState, LearnerError> {
    let err = |message: String| LearnerError::Checkpoint {
        path: path.to_path_buf(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|source| LearnerError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let st = safetensors::SafeTensors::deserialize(&bytes).map_err(|e| err(e.to_string()))?;
    let get = |n: &str| -> Result<Vec<f32>, LearnerError> {
        let t = st.tensor(n).map_err(|e| err(format!("{n}: {e}")))?;
        Ok(t.data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    };
    let t = get("t")?;
    if t.len() != 2 {
        return Err(err("t must hold 2 values".into()));
    }
    Ok(OptimizerState {
        actor_m: get("actor.m")?,
        actor_v: get("actor.v")?,
        actor_t: t[0] as i32,
        critic_m: get("critic.m")?,
        critic_v: get("critic.v")?,
        critic_t: t[1] as i32,
    })
}
