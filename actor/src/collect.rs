//! `collect`: T steps of an environment batch under one policy version → one
//! [`TrajectoryChunk`] (rsl_rl's `alg.act` + `env.step`, without the learning half). The
//! chunk holds what PPO needs — raw critic observations (the actor observation is their
//! prefix), actions, behaviour log-probabilities, μ and σ, rewards, terminated and truncated
//! flags, the bootstrap observation, and for a policy with a history encoder the K-step
//! histories it read — and what replays any episode: per env the seed, motion, start frame
//! and randomized physics of the episode it is in.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vms_policy::Policy;
use vms_proto::{
    ChunkHeader, EpisodeEnd, EpisodeStart, PolicyWeights, RewardTerm, TrajectoryChunk,
};

use crate::environment::{Environment, EpisodeRecord};
use crate::error::ActorError;

/// Who a chunk comes from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChunkSource {
    pub job_id: String,
    pub actor_id: String,
    pub lease_id: String,
    pub unit: u32,
}

impl ChunkSource {
    /// The source of a run's only unit, collected in the learner's process (`vms train`,
    /// `vms distill`, benches): job `job`, actor and lease `in-process`, unit 0.
    pub fn in_process(job: &str) -> ChunkSource {
        ChunkSource {
            job_id: job.to_string(),
            actor_id: "in-process".into(),
            lease_id: "in-process".into(),
            unit: 0,
        }
    }

    /// The header of this source's chunk `sequence`: `steps` steps of `num_envs` envs acted
    /// by policy `version` on observations of layout `layout_hash`.
    pub fn header(
        &self,
        sequence: u64,
        version: u64,
        layout_hash: String,
        num_envs: usize,
        steps: usize,
    ) -> ChunkHeader {
        ChunkHeader {
            job_id: self.job_id.clone(),
            actor_id: self.actor_id.clone(),
            lease_id: self.lease_id.clone(),
            sequence,
            policy_version: version,
            layout_hash,
            unit: self.unit,
            num_envs: num_envs as u32,
            steps: steps as u32,
        }
    }
}

/// Where a collector's time went, summed over its chunks since the last [`Collector::times`]
/// reset (wall seconds unless said otherwise).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CollectTimes {
    /// Whole `collect` calls.
    pub total_s: f64,
    /// The acting policy's forward pass and sampling.
    pub inference_s: f64,
    /// The env batch's steps (physics, reward, observations, resets).
    pub step_s: f64,
    /// CPU seconds of physics and reward, summed over the envs.
    pub physics_cpu_s: f64,
    /// CPU seconds of observation building, summed over the envs.
    pub observation_cpu_s: f64,
    /// Transitions collected.
    pub transitions: u64,
}

pub struct Collector<E: Environment> {
    pub env: E,
    /// The acting policy (a copy of the learner's, version `policy.version`).
    pub policy: Policy,
    pub source: ChunkSource,
    /// Sequence number of the next chunk.
    pub sequence: u64,
    /// Penalty scale s of the current policy version.
    pub penalty_scale: f64,
    /// Assist scale of the root wrench with the current policy version (0: none).
    pub assist_scale: f64,
    /// Termination slack s with the current policy version (0: the thresholds as configured).
    pub termination_slack: f64,
    rng: ChaCha8Rng,
    layout_hash: String,
    tally: EpisodeTally,
    /// Whether chunks carry a_ref (`reference_actions`): only a job whose imitation term is on
    /// reads them.
    reference_actions: bool,
    /// c_im of the update these chunks go into (the weights' `imitation_coef`; 1 until weights
    /// say otherwise): a_ref is computed and sent only while it is above 0, not after the term
    /// has been annealed to 0.
    imitation_coef: f64,
    /// Where the time went (for `vms bench train`).
    pub times: CollectTimes,
    /// Env 0's steps since the last [`Collector::take_view`], where the live view is on.
    view: Option<Vec<vms_proto::ViewStep>>,
}

/// The running return and length of every env's episode, closed into an [`EpisodeEnd`] when it
/// ends (and the next episode's [`EpisodeStart`] recorded when it begins within the chunk).
pub(crate) struct EpisodeTally {
    returns: Vec<f64>,
    lengths: Vec<u32>,
}

impl EpisodeTally {
    pub(crate) fn new(n: usize) -> EpisodeTally {
        EpisodeTally {
            returns: vec![0.0; n],
            lengths: vec![0; n],
        }
    }

    /// Accounts step `t` (of `steps`) of every env.
    pub(crate) fn record(
        &mut self,
        b: &crate::environment::StepBatch,
        t: usize,
        steps: usize,
        env: &impl Environment,
        finished: &mut Vec<EpisodeEnd>,
        episodes: &mut Vec<EpisodeStart>,
    ) {
        for e in 0..self.returns.len() {
            self.returns[e] += b.rewards[e] as f64;
            self.lengths[e] += 1;
            if b.terminated[e] || b.truncated[e] {
                finished.push(EpisodeEnd {
                    env: e as u32,
                    episode_return: self.returns[e],
                    length: self.lengths[e],
                    terminated: b.terminated[e],
                });
                self.returns[e] = 0.0;
                self.lengths[e] = 0;
                if t + 1 < steps {
                    episodes.push(start(e as u32, t as u32 + 1, env.episode(e)));
                }
            }
        }
    }
}

pub(crate) fn start(env: u32, step: u32, r: EpisodeRecord) -> EpisodeStart {
    EpisodeStart {
        env,
        step,
        seed: r.seed,
        motion: r.motion as u32,
        motion_name: r.motion_name,
        start_frame: r.start_frame as u32,
        friction: r.friction,
        base_mass_offset: r.base_mass_offset,
        motor_strength: r.motor_strength,
        default_pos_offset: r.default_pos_offset,
    }
}

impl<E: Environment> Collector<E> {
    /// `seed` drives the action noise (the envs have their own seeds).
    pub fn new(env: E, policy: Policy, source: ChunkSource, seed: u64) -> Collector<E> {
        let n = env.num_envs();
        Collector {
            layout_hash: env.layout_hash(),
            env,
            policy,
            source,
            sequence: 0,
            penalty_scale: 1.0,
            assist_scale: 0.0,
            termination_slack: 0.0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            tally: EpisodeTally::new(n),
            reference_actions: true,
            imitation_coef: 1.0,
            times: CollectTimes::default(),
            view: None,
        }
    }

    /// Whether the chunks carry the envs' reference actions a_ref (on by default; a job whose
    /// imitation term is off, `ppo.imitation_coef = 0`, turns it off and its chunks are smaller).
    pub fn with_reference_actions(mut self, on: bool) -> Collector<E> {
        self.reference_actions = on;
        self
    }

    /// Whether the next chunks carry a_ref: the job reads them and its imitation term is on.
    pub fn sends_reference_actions(&self) -> bool {
        self.reference_actions && self.imitation_coef > 0.0
    }

    /// Records env 0's steps for the live viewer (see [`Collector::take_view`]).
    pub fn set_view(&mut self, on: bool) {
        self.view = on.then(Vec::new);
    }

    /// Env 0's steps since the last call (None where the view is off).
    pub fn take_view(&mut self) -> Option<Vec<vms_proto::ViewStep>> {
        self.view.as_mut().map(std::mem::take)
    }

    pub fn layout_hash(&self) -> &str {
        &self.layout_hash
    }

    /// Switches to the policy version `w` (between chunks).
    pub fn apply_weights(&mut self, w: &PolicyWeights) -> Result<(), ActorError> {
        crate::weights::apply(&mut self.policy, w, &self.layout_hash)?;
        self.penalty_scale = w.penalty_scale;
        self.assist_scale = w.assist_scale;
        self.termination_slack = w.termination_slack;
        self.imitation_coef = w.imitation_coef;
        Ok(())
    }

    /// Steps every env `steps` times with the current policy; returns the chunk.
    pub fn collect(&mut self, steps: usize) -> Result<TrajectoryChunk, ActorError> {
        let t_collect = Instant::now();
        let with_reference = self.sends_reference_actions();
        let env = &mut self.env;
        let (n, ad, cd, a) = (
            env.num_envs(),
            env.actor_dim(),
            env.critic_dim(),
            env.action_dim(),
        );
        env.set_penalty_scale(self.penalty_scale);
        env.set_assist_scale(self.assist_scale);
        env.set_termination_slack(self.termination_slack);
        let mut c = TrajectoryChunk {
            header: Some(self.source.header(
                self.sequence,
                self.policy.version,
                self.layout_hash.clone(),
                n,
                steps,
            )),
            actor_dim: ad as u32,
            critic_dim: cd as u32,
            action_dim: a as u32,
            penalty_scale: self.penalty_scale,
            assist_scale: self.assist_scale,
            termination_slack: self.termination_slack,
            imitation_coef: if with_reference {
                self.imitation_coef
            } else {
                0.0
            },
            ..TrajectoryChunk::default()
        };
        c.critic_obs.reserve(steps * n * cd);
        c.actions.reserve(steps * n * a);
        c.means.reserve(steps * n * a);
        c.episodes = (0..n).map(|e| start(e as u32, 0, env.episode(e))).collect();
        let (mut terms, mut errors) = (Vec::new(), Vec::new());
        // With a history encoder the policy's row is [s_tea, g_tea, h]; the chunk carries the
        // histories compactly (every window at step 0, then each step's newest features).
        let hd = self
            .policy
            .shape
            .encoder
            .as_ref()
            .map_or(0, |e| e.history_dim());
        let f = self.policy.shape.encoder.as_ref().map_or(0, |e| e.features);
        let w = ad + hd;
        let mut actor_rows = vec![0.0f32; n * w];
        for t in 0..steps {
            let obs = env.critic_obs();
            for (dst, src) in actor_rows.chunks_exact_mut(w).zip(obs.chunks_exact(cd)) {
                dst[..ad].copy_from_slice(&src[..ad]);
            }
            if hd > 0 {
                let h = env.history();
                if h.len() != n * hd {
                    return Err(ActorError::Config(format!(
                        "the policy's encoder reads {hd} history values per env, the envs give {}",
                        h.len() / n.max(1)
                    )));
                }
                for (dst, src) in actor_rows.chunks_exact_mut(w).zip(h.chunks_exact(hd)) {
                    dst[ad..].copy_from_slice(src);
                    c.history.extend_from_slice(&src[hd - f..]);
                }
                if t == 0 {
                    c.history_start = h;
                }
            }
            let t_act = Instant::now();
            let s = self.policy.act(&actor_rows, n, &mut self.rng)?;
            self.times.inference_s += t_act.elapsed().as_secs_f64();
            if with_reference {
                c.reference_actions.extend(env.reference_actions());
            }
            let t_step = Instant::now();
            let b = env.step(&s.actions);
            self.times.step_s += t_step.elapsed().as_secs_f64();
            if let Some(v) = &mut self.view {
                if let Some(mut st) = env.view_step(0) {
                    st.reward = b.rewards[0];
                    st.ended = b.terminated[0] || b.truncated[0];
                    st.fell = b.terminated[0];
                    v.push(st);
                }
            }
            self.times.physics_cpu_s += b.phases.physics_and_reward.as_secs_f64();
            self.times.observation_cpu_s += b.phases.observation.as_secs_f64();
            accumulate(&mut terms, &b.terms, steps);
            accumulate(&mut errors, &b.errors, steps);
            c.critic_obs.extend_from_slice(&obs);
            c.actions.extend_from_slice(&s.actions);
            c.log_probs.extend_from_slice(&s.log_probs);
            c.means.extend_from_slice(&s.means);
            c.rewards.extend_from_slice(&b.rewards);
            c.terminated.extend(b.terminated.iter().map(|&x| x as u8));
            c.truncated.extend(b.truncated.iter().map(|&x| x as u8));
            self.tally
                .record(&b, t, steps, env, &mut c.finished, &mut c.episodes);
        }
        c.sampling = env
            .sampling()
            .into_iter()
            .map(|(name, mean)| RewardTerm { name, mean })
            .collect();
        c.stds = self.policy.std()?;
        c.bootstrap_obs = env.critic_obs();
        let named = |v: Vec<(String, f64)>| {
            v.into_iter()
                .map(|(name, mean)| RewardTerm { name, mean })
                .collect()
        };
        c.terms = named(terms);
        c.errors = named(errors);
        self.sequence += 1;
        self.times.transitions += (n * steps) as u64;
        self.times.total_s += t_collect.elapsed().as_secs_f64();
        Ok(c)
    }
}

/// Adds 1/steps of each named figure of one step to the chunk's means (by position; the names
/// from the first step).
fn accumulate(means: &mut Vec<(String, f64)>, step: &[(String, f64)], steps: usize) {
    for (k, (name, v)) in step.iter().enumerate() {
        match means.get_mut(k) {
            Some(e) => e.1 += v / steps as f64,
            None => means.push((name.clone(), v / steps as f64)),
        }
    }
}
