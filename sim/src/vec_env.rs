//! Vectorized environments: N [`TrackingEnv`]s stepped in parallel (rayon) with auto-reset.
//! Deterministic for a seed whatever the thread count: env i's k-th episode is seeded by
//! `episode_seed(seed, i, k)`, and each env owns its random state.
//!
//! Batches are row-major `f32` (env-major): teacher/critic/student observations (N × dim),
//! rewards, terminated and truncated flags (N), the 12 reward terms (N × 12) and the tracking
//! errors.

use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use vms_robot::{Robot, G1_DOF};

use crate::env::{EnvConfig, Reference, StepResult, TrackingEnv};
use crate::reward::RewardTerms;
use crate::sampling::MotionSampler;

/// Seed of env `env`'s `episode`-th episode (SplitMix64 of the three).
pub fn episode_seed(seed: u64, env: usize, episode: u64) -> u64 {
    let mut z = seed
        ^ (env as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ episode.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// `n` actions uniform in [-0.1, 0.1] from a 64-bit LCG advanced in `seed`: the benchmarks'
/// actions (`vms bench sim`, the Python binding's `step_in_rust`), the same stream in both.
pub fn benchmark_actions(seed: &mut u64, n: usize) -> Vec<f32> {
    (0..n)
        .map(|_| {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((*seed >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.2
        })
        .collect()
}

/// Time spent per phase of the last `step` [s], summed over envs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhaseTimes {
    pub physics_and_reward: Duration,
    pub observation: Duration,
}

pub struct VecEnv {
    /// The environments (read access for tools and timings: the teacher and critic batches are
    /// the rows cached by `new` and `step`, so an env changed directly shows there only after
    /// the next `step`).
    pub envs: Vec<TrackingEnv>,
    seed: u64,
    episodes: Vec<u64>,
    /// Per env, the result of the last step (before any auto-reset).
    pub last: Vec<StepResult>,
    /// Per env, the critic observation of its current state (its first `teacher_dim` values are
    /// the teacher observation), written in the same parallel pass as the step.
    critic_rows: Vec<Vec<f32>>,
    /// Adaptive episode starts (`[env.sampling] adaptive`); None: uniform.
    sampler: Option<MotionSampler>,
    names: Vec<String>,
    /// Whether `step` keeps the critic observation of each finished env's last state
    /// ([`VecEnv::final_obs`]) before it resets the env.
    keep_final: bool,
    /// Per env, that observation where its episode ended in the last step.
    final_rows: Vec<Option<Vec<f32>>>,
}

impl VecEnv {
    pub fn new(
        robot: &'static Robot,
        refs: Arc<Vec<Reference>>,
        config: EnvConfig,
        n: usize,
        seed: u64,
    ) -> VecEnv {
        let envs: Vec<TrackingEnv> = (0..n)
            .into_par_iter()
            .map(|i| {
                TrackingEnv::new(
                    robot,
                    refs.clone(),
                    config.clone(),
                    episode_seed(seed, i, 0),
                )
            })
            .collect();
        let critic_rows = envs
            .par_iter()
            .map(|e| {
                let mut row = Vec::new();
                e.critic_obs(&mut row);
                row
            })
            .collect();
        let sampler = config
            .sampling
            .adaptive
            .then(|| MotionSampler::new(&refs, &config.sampling, config.policy_dt()));
        VecEnv {
            envs,
            seed,
            episodes: vec![0; n],
            last: Vec::new(),
            critic_rows,
            sampler,
            names: refs.iter().map(|r| r.clip.name.clone()).collect(),
            keep_final: false,
            final_rows: vec![None; n],
        }
    }

    /// Keep (or not) the critic observation of every finished env's last state before its
    /// reset (gymnasium's `final_obs`; off by default, as training bootstraps time-outs from
    /// V(s) of the step before, rsl_rl's rule).
    pub fn set_keep_final_obs(&mut self, on: bool) {
        self.keep_final = on;
    }

    /// Per env, the critic observation of the state its episode ended in during the last
    /// `step` (None where it did not end, or where [`VecEnv::set_keep_final_obs`] is off).
    pub fn final_obs(&self) -> &[Option<Vec<f32>>] {
        &self.final_rows
    }

    /// Sets the penalty factor s of every env's reward (see `RewardConfig::penalty_scale`).
    pub fn set_penalty_scale(&mut self, scale: f64) {
        for e in &mut self.envs {
            e.config.reward.penalty_scale = scale;
        }
    }

    /// Sets the assist scale s of every env's root wrench (see `vms_config::assist`; 0: off).
    pub fn set_assist_scale(&mut self, scale: f64) {
        for e in &mut self.envs {
            e.assist_scale = scale;
        }
    }

    /// Sets the termination curriculum's s of every env: thresholds × (1 + s) (0: as
    /// configured).
    pub fn set_termination_slack(&mut self, slack: f64) {
        for e in &mut self.envs {
            e.termination_slack = slack;
        }
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Steps every env with its action (N × 23, row-major) and auto-resets the finished ones.
    /// Returns the time spent in physics + rewards and in building observations (summed over
    /// envs).
    pub fn step(&mut self, actions: &[f32]) -> PhaseTimes {
        assert_eq!(
            actions.len(),
            self.envs.len() * G1_DOF,
            "actions must be N × 23"
        );
        let seed = self.seed;
        let adaptive = self.sampler.is_some();
        let keep_final = self.keep_final;
        // (result, physics + reward time, observation time, (motion, frame) where it ended).
        type Stepped = (StepResult, Duration, Duration, Option<(usize, usize)>);
        let results: Vec<Stepped> = self
            .envs
            .par_iter_mut()
            .zip(self.episodes.par_iter_mut())
            .zip(self.critic_rows.par_iter_mut())
            .zip(self.final_rows.par_iter_mut())
            .enumerate()
            .map(|(i, (((env, ep), row), last_row))| {
                let t0 = Instant::now();
                let a: [f64; G1_DOF] = std::array::from_fn(|j| actions[i * G1_DOF + j] as f64);
                let r = env.step(&a);
                let mut ended = None;
                *last_row = None;
                if r.terminated() || r.truncated {
                    ended = Some((env.episode.motion, env.frame()));
                    if keep_final {
                        let mut fin = Vec::new();
                        env.critic_obs(&mut fin);
                        *last_row = Some(fin);
                    }
                    if !adaptive {
                        *ep += 1;
                        env.reset(episode_seed(seed, i, *ep));
                    }
                }
                let t1 = Instant::now();
                if ended.is_none() || !adaptive {
                    env.critic_obs(row);
                }
                let obs = t1.elapsed();
                env.timing.observation += obs;
                (r, t1 - t0, obs, ended)
            })
            .collect();
        if let Some(sampler) = self.sampler.as_mut() {
            // In env order, whatever the threads: the terminations, then the restarts drawn
            // from the updated law.
            let mut starts: Vec<Option<(u64, usize, usize)>> = vec![None; results.len()];
            for (r, _, _, ended) in &results {
                if let (true, Some((m, f))) = (r.terminated(), ended) {
                    sampler.record_failure(*m, *f);
                }
            }
            sampler.end_step();
            for (i, (_, _, _, ended)) in results.iter().enumerate() {
                if ended.is_some() {
                    self.episodes[i] += 1;
                    let s = episode_seed(seed, i, self.episodes[i]);
                    let u = episode_seed(s, usize::MAX, 0x5A3F);
                    let (m, f) = sampler.sample(
                        (u >> 11) as f64 / (1u64 << 53) as f64,
                        (u & 0xFFFF_FFFF) as f64 / (1u64 << 32) as f64,
                    );
                    starts[i] = Some((s, m, f));
                }
            }
            self.envs
                .par_iter_mut()
                .zip(self.critic_rows.par_iter_mut())
                .zip(starts.par_iter())
                .for_each(|((env, row), start)| {
                    if let Some((s, m, f)) = *start {
                        // The sampler draws only valid starts; a refusal falls back to uniform.
                        if env.reset_at(s, m, f).is_err() {
                            env.reset(s);
                        }
                        env.critic_obs(row);
                    }
                });
        }
        let mut times = PhaseTimes::default();
        self.last = results
            .into_iter()
            .map(|(r, t, obs, _)| {
                times.physics_and_reward += t;
                times.observation += obs;
                r
            })
            .collect();
        times
    }

    /// Per clip (by name), the probability that an episode starts in it: the adaptive law, or
    /// 1/M each when starts are uniform.
    pub fn sampling_weights(&self) -> Vec<(String, f64)> {
        let w = match &self.sampler {
            Some(s) => s.motion_weights(),
            None => vec![1.0 / self.names.len().max(1) as f64; self.names.len()],
        };
        self.names.iter().cloned().zip(w).collect()
    }

    /// Teacher observations, N × teacher_dim (the leading part of each critic row).
    pub fn teacher_obs(&self) -> Vec<f32> {
        let Some(first) = self.envs.first() else {
            return Vec::new();
        };
        let dim = first.layouts().teacher_dim();
        let mut out = Vec::with_capacity(dim * self.envs.len());
        for row in &self.critic_rows {
            out.extend_from_slice(&row[..dim]);
        }
        out
    }
    /// Critic observations, N × critic_dim.
    pub fn critic_obs(&self) -> Vec<f32> {
        self.critic_rows.concat()
    }
    /// Student observations, N × student_dim.
    pub fn student_obs(&self) -> Vec<f32> {
        self.gather(|e, o| e.student_obs(o))
    }
    /// K-step proprioceptive histories, N × K·F (the student state block).
    pub fn history_obs(&self) -> Vec<f32> {
        self.gather(|e, o| e.history_obs(o))
    }
    /// Teacher observations with their histories behind, N × (teacher_dim + K·F).
    pub fn teacher_history_obs(&self) -> Vec<f32> {
        self.gather(|e, o| e.teacher_history_obs(o))
    }

    /// Each env writes its row straight into the batch (one scratch buffer per rayon job, no
    /// per-env allocation or concatenation).
    fn gather(&self, f: impl Fn(&TrackingEnv, &mut Vec<f32>) + Sync) -> Vec<f32> {
        let Some(first) = self.envs.first() else {
            return Vec::new();
        };
        let mut row = Vec::new();
        f(first, &mut row);
        let dim = row.len();
        let mut out = vec![0.0f32; dim * self.envs.len()];
        out[..dim].copy_from_slice(&row);
        out[dim..]
            .par_chunks_mut(dim.max(1))
            .zip(self.envs[1..].par_iter())
            .for_each_init(
                || Vec::with_capacity(dim),
                |buf, (chunk, e)| {
                    f(e, buf);
                    chunk.copy_from_slice(buf);
                },
            );
        out
    }

    /// Every env's [`TrackingEnv::reference_action`], N × 23.
    pub fn reference_actions(&self) -> Vec<f32> {
        self.envs
            .iter()
            .flat_map(|e| e.reference_action().map(|x| x as f32))
            .collect()
    }

    pub fn rewards(&self) -> Vec<f32> {
        self.last.iter().map(|r| r.reward as f32).collect()
    }
    pub fn terminated(&self) -> Vec<bool> {
        self.last.iter().map(|r| r.terminated()).collect()
    }
    pub fn truncated(&self) -> Vec<bool> {
        self.last.iter().map(|r| r.truncated).collect()
    }
    /// Reward terms, N × 12 in [`RewardTerms::NAMES`] order.
    pub fn terms(&self) -> Vec<f32> {
        self.last
            .iter()
            .flat_map(|r| r.terms.values().map(|v| v as f32))
            .collect()
    }
    /// The tracking errors of the last step averaged over the envs, in
    /// [`crate::env::TrackingErrors::NAMES`] order.
    pub fn mean_errors(&self) -> [f64; 4] {
        let n = self.last.len().max(1) as f64;
        let mut m = [0.0; 4];
        for r in &self.last {
            for (a, v) in m.iter_mut().zip(r.errors.values()) {
                *a += v / n;
            }
        }
        m
    }

    pub fn mean_terms(&self) -> RewardTerms {
        let n = self.last.len().max(1) as f64;
        let mut m = [0.0; 12];
        for r in &self.last {
            for (a, v) in m.iter_mut().zip(r.terms.values()) {
                *a += v / n;
            }
        }
        RewardTerms {
            root_pos: m[0],
            root_vel: m[1],
            root_rot: m[2],
            keybody_pos: m[3],
            keybody_vel: m[4],
            keybody_rot: m[5],
            action_rate: m[6],
            feet_slip: m[7],
            torque_limits: m[8],
            joint_limits: m[9],
            joint_vel: m[10],
            joint_acc: m[11],
        }
    }
}
