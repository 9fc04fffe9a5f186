//! Evaluation rollouts (paper §IV): every listed clip from frame 0 to its last frame, R rollouts
//! each, deterministic actions (the Gaussian's mean), the training termination; per rollout the
//! summed tracking errors, the scored frames and whether it completed (see `vms_config::eval`
//! for how frames count). The same function serves `vms eval`, the `EVALUATE` and
//! `CURATE_DATASET` jobs (each actor evaluates its shard of clips) and the student.
//!
//! Rollouts run B at a time in parallel (rayon), one env per rollout, so a batch of rollouts
//! makes one batched policy call per step. Every rollout's seed is
//! `episode_seed(seed, clip index, rollout)`: a clip's rollouts are the same whichever shard or
//! batch evaluates them.

use std::sync::Arc;

use rayon::prelude::*;
use vms_config::eval::{ClipResult, ErrorSums, RolloutStats};
use vms_config::{EnvConfig, RsiNoise};
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::{Reference, TrackingEnv};
use vms_sim::vec_env::episode_seed;

use crate::error::ActorError;

/// Which observation the policy reads (defined in vms-config, shared with the runtime).
pub use vms_config::ObservationKind;

/// A policy's deterministic action from its observation rows (n × dim → n × 23).
pub type ActFn<'a> = dyn Fn(&[f32], usize) -> Result<Vec<f32>, ActorError> + Sync + 'a;

/// What moves the robot.
pub enum Driver<'a> {
    /// A policy's deterministic action from its observation rows (n × dim → n × 23).
    Policy {
        observation: ObservationKind,
        act: &'a ActFn<'a>,
    },
    /// Kinematic replay of the reference shifted by `shift` frames (`TrackingEnv::step_replay`):
    /// 0 must score zero errors and full success, 1 the errors between consecutive frames.
    Replay { shift: isize },
    /// PD tracking of the reference joints, no policy (`TrackingEnv::reference_action`): the
    /// baseline that shows what a policy adds (balance, root tracking).
    PdBaseline,
}

/// How to evaluate.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// The training env config (termination, horizon, history, randomization as trained).
    pub env: EnvConfig,
    /// Rollouts per clip (R).
    pub rollouts: usize,
    /// On: domain randomization and pushes with the config's ranges (Table III unless the
    /// config changed them), enabled even where training had them off, and the config's RSI
    /// noise (Table III's where the config has none). Off: nominal physics, no pushes, the
    /// exact reference state at frame 0.
    pub randomize: bool,
    pub seed: u64,
    /// Rollouts stepped together.
    pub batch: usize,
}

impl EvalOptions {
    /// The env config the rollouts run with: the training config's, with the falls of the
    /// success criterion (pelvis height, tilt, end-effector height: `keybody =
    /// "end_effector_height"`, whatever the training used) and the randomization chosen.
    pub fn env_config(&self) -> EnvConfig {
        let mut c = self.env.clone();
        c.termination.keybody = vms_config::KeybodyTermination::EndEffectorHeight;
        if self.randomize {
            c.randomization.enabled = true;
            if c.rsi == RsiNoise::off() {
                c.rsi = RsiNoise::default();
            }
        } else {
            c.randomization.enabled = false;
            c.rsi = RsiNoise::off();
        }
        c
    }
}

/// One moment of one rollout, as [`evaluate_observed`] shows it: the env right after its reset
/// (`step: None`) or right after a step (`step: Some`, with that step's result; `ended` when the
/// rollout stops there).
pub struct Observed<'e> {
    /// Index of the clip in `refs`.
    pub clip: usize,
    /// Rollout number r of that clip (0 … R − 1).
    pub rollout: usize,
    pub env: &'e TrackingEnv,
    pub step: Option<&'e vms_sim::env::StepResult>,
    /// The rollout ends at this step (a fall, or the clip's last frame).
    pub ended: bool,
}

/// Evaluates the clips `clips` (indices into `refs`) and returns one result per clip in that
/// order. `progress` is called with the number of rollouts finished so far after each batch;
/// when it returns false the evaluation stops with [`ActorError::Interrupted`].
pub fn evaluate(
    robot: &'static Robot,
    refs: Arc<Vec<Reference>>,
    clips: &[usize],
    opts: &EvalOptions,
    driver: &Driver,
    progress: &mut dyn FnMut(usize) -> bool,
) -> Result<Vec<ClipResult>, ActorError> {
    evaluate_observed(robot, refs, clips, opts, driver, progress, &mut |_| {})
}

/// [`evaluate`], showing `observe` every rollout's state after its reset and after each of its
/// steps, in step order within a rollout (what `vms eval --record` and `vms view` record and
/// draw). The observer runs on the calling thread between the batch's parallel steps.
pub fn evaluate_observed(
    robot: &'static Robot,
    refs: Arc<Vec<Reference>>,
    clips: &[usize],
    opts: &EvalOptions,
    driver: &Driver,
    progress: &mut dyn FnMut(usize) -> bool,
    observe: &mut dyn FnMut(Observed),
) -> Result<Vec<ClipResult>, ActorError> {
    if opts.rollouts == 0 {
        return Err(ActorError::Config("rollouts: must be at least 1".into()));
    }
    for &c in clips {
        let r = refs
            .get(c)
            .ok_or_else(|| ActorError::Motion(format!("clip {c} of {}", refs.len())))?;
        if r.clip.frames() < 2 {
            return Err(ActorError::Motion(format!(
                "clip `{}` has {} frame(s): nothing to evaluate",
                r.clip.name,
                r.clip.frames()
            )));
        }
    }
    let config = opts.env_config();
    let jobs: Vec<(usize, usize)> = clips
        .iter()
        .flat_map(|&c| (0..opts.rollouts).map(move |r| (c, r)))
        .collect();
    let batch = opts.batch.max(1).min(jobs.len().max(1));
    let mut envs: Vec<TrackingEnv> = (0..batch)
        .into_par_iter()
        .map(|i| TrackingEnv::new(robot, refs.clone(), config.clone(), i as u64))
        .collect();
    let mut stats: Vec<RolloutStats> = Vec::with_capacity(jobs.len());
    for group in jobs.chunks(batch) {
        let envs = &mut envs[..group.len()];
        let mut out: Vec<RolloutStats> = group
            .iter()
            .map(|&(c, r)| RolloutStats {
                seed: episode_seed(opts.seed, c, r as u64),
                ..Default::default()
            })
            .collect();
        for (env, (o, &(c, _))) in envs.iter_mut().zip(out.iter().zip(group)) {
            env.reset_at(o.seed, c, 0)
                .map_err(|e| ActorError::Motion(e.to_string()))?;
        }
        for (env, &(clip, rollout)) in envs.iter().zip(group) {
            observe(Observed {
                clip,
                rollout,
                env,
                step: None,
                ended: false,
            });
        }
        let mut active: Vec<bool> = vec![true; group.len()];
        while active.iter().any(|&a| a) {
            let idx: Vec<usize> = (0..group.len()).filter(|&i| active[i]).collect();
            // The policy's actions for the active rollouts, row j for env idx[j] (none for a
            // replay or the PD baseline).
            let actions: Vec<f32> = match driver {
                Driver::Replay { .. } | Driver::PdBaseline => Vec::new(),
                Driver::Policy { observation, act } => {
                    let rows: Vec<Vec<f32>> = idx
                        .par_iter()
                        .map(|&i| {
                            let mut row = Vec::new();
                            envs[i].observation(*observation, &mut row);
                            row
                        })
                        .collect();
                    let a = act(&rows.concat(), idx.len())?;
                    if a.len() != idx.len() * G1_DOF {
                        return Err(ActorError::Config(format!(
                            "policy returned {} action values for {} rollouts",
                            a.len(),
                            idx.len()
                        )));
                    }
                    a
                }
            };
            let results: Vec<(usize, vms_sim::env::StepResult)> = envs
                .par_iter_mut()
                .enumerate()
                .filter(|(i, _)| active[*i])
                .map(|(i, env)| {
                    let r = match driver {
                        Driver::Replay { shift } => env.step_replay(*shift),
                        Driver::PdBaseline => {
                            let a = env.reference_action();
                            env.step(&a)
                        }
                        Driver::Policy { .. } => {
                            let j = idx.binary_search(&i).expect("an active env");
                            let a: [f64; G1_DOF] =
                                std::array::from_fn(|k| actions[j * G1_DOF + k] as f64);
                            env.step(&a)
                        }
                    };
                    (i, r)
                })
                .collect();
            for (i, r) in results {
                let o = &mut out[i];
                let e = ErrorSums {
                    mpkpe_mm: r.errors.mpkpe_mm,
                    mpjpe_rad: r.errors.mpjpe_rad,
                    pos_mm: r.errors.pos_mm,
                    vel_mps: r.errors.vel,
                };
                // A diverged state (terminated by the finiteness check) has no error to score.
                if e.is_finite() {
                    o.frames += 1;
                    o.errors.add(&e);
                    o.max_keybody_dev_m = o.max_keybody_dev_m.max(r.errors.keybody_dev_m);
                }
                let ended = r.terminated() || r.truncated;
                if ended {
                    active[i] = false;
                    o.success = r.truncated;
                    o.terminated_by = r.fall;
                }
                let (clip, rollout) = group[i];
                observe(Observed {
                    clip,
                    rollout,
                    env: &envs[i],
                    step: Some(&r),
                    ended,
                });
            }
        }
        stats.extend(out);
        if !progress(stats.len()) {
            return Err(ActorError::Interrupted);
        }
    }
    let mut results: Vec<ClipResult> = clips
        .iter()
        .map(|&c| ClipResult {
            name: refs[c].clip.name.clone(),
            frames: refs[c].clip.frames(),
            rollouts: Vec::with_capacity(opts.rollouts),
        })
        .collect();
    for (k, s) in stats.into_iter().enumerate() {
        results[k / opts.rollouts].rollouts.push(s);
    }
    Ok(results)
}
