//! The student stage's learning half (paper §III-D): DAgger's aggregated regression. From the
//! [`DaggerChunk`]s of one iteration (states visited under the β-mixed policy, each labelled by
//! the frozen teacher): the student's action error on them before any update (the DAgger
//! figure: how far the student still is from the teacher on its own state distribution), the
//! student's observation statistics, then epochs × minibatches of Adam steps on
//! L = mean ‖a_tea − μ_stu(ŝ_stu)‖² over the last `buffer_iterations` iterations' data →
//! student version v + 1. The acting half is `vms_actor::dagger`.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use candle_core::{Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vms_config::DistillConfig;
use vms_policy::checkpoint::PolicyKind;
use vms_policy::stage_checkpoint::{self, StageMeta};
use vms_policy::{LoadedPolicy, Policy};
use vms_proto::{DaggerChunk, Headed, PolicyWeights};

use crate::batch::{Chunk, DistillSpec};
use crate::episodes::{Episode, EpisodeWindow};
use crate::error::LearnerError;
use crate::ppo::clip_grad_norm;
use crate::ppo_stage::{broadcast, Broadcast};
use crate::stats::DistillStats;
use crate::train_loop::Stage;

/// What a student checkpoint adds to `CheckpointMeta`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct DistillState {
    /// The teacher checkpoint the student was distilled from.
    teacher: String,
    distill: DistillConfig,
    samples: u64,
    recent: Vec<u32>,
}

pub struct Distill {
    /// The student: actor on the student observation, the teacher's critic.
    pub student: Policy,
    pub config: DistillConfig,
    /// Iterations done.
    pub iteration: usize,
    /// Transitions learned from so far.
    pub samples: u64,
    /// The training config the student's checkpoints carry (the teacher's env, the student's
    /// actor).
    pub train_config: serde_json::Value,
    /// The teacher checkpoint (recorded in the student's checkpoints).
    pub teacher: String,
    spec: DistillSpec,
    vars: Vec<Var>,
    opt: AdamW,
    /// (raw student observations, teacher actions) of the last iterations.
    buffer: VecDeque<(Vec<f32>, Vec<f32>)>,
    recent: EpisodeWindow,
    rng: ChaCha8Rng,
}

impl Distill {
    pub fn new(
        student: Policy,
        spec: DistillSpec,
        config: DistillConfig,
        train_config: serde_json::Value,
        teacher: String,
    ) -> Result<Distill, LearnerError> {
        if student.shape.actor_dim != spec.student_dim
            || student.shape.action_dim != spec.action_dim
        {
            return Err(LearnerError::Batch(format!(
                "the student maps {} → {} values, the distillation has {} → {}",
                student.shape.actor_dim,
                student.shape.action_dim,
                spec.student_dim,
                spec.action_dim
            )));
        }
        // The actor's mean network; log σ plays no part in the regression.
        let mut named: Vec<(String, Var)> = student
            .vars
            .data()
            .lock()
            .expect("var map lock")
            .iter()
            .filter(|(n, _)| n.starts_with("actor.") && n.as_str() != "actor.log_std")
            .map(|(n, v)| (n.clone(), v.clone()))
            .collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let vars: Vec<Var> = named.into_iter().map(|(_, v)| v).collect();
        let opt = AdamW::new(
            vars.clone(),
            ParamsAdamW {
                lr: config.learning_rate,
                weight_decay: 0.0,
                ..Default::default()
            },
        )?;
        Ok(Distill {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            student,
            config,
            iteration: 0,
            samples: 0,
            train_config,
            teacher,
            spec,
            vars,
            opt,
            buffer: VecDeque::new(),
            recent: EpisodeWindow::default(),
        })
    }

    /// A fresh student for `teacher` (named `teacher_name` in its checkpoints): the actor
    /// `config.actor` (the teacher's where absent) on the student observation of the
    /// teacher's env, and the teacher's critic with its statistics (for a later PPO
    /// fine-tuning of the student); trained on `motions` (the teacher's where empty).
    pub fn from_teacher(
        teacher: &LoadedPolicy,
        teacher_name: String,
        config: DistillConfig,
        motions: &[String],
    ) -> Result<Distill, LearnerError> {
        if teacher.kind() != PolicyKind::Teacher {
            return Err(LearnerError::Checkpoint {
                path: teacher.base.with_extension("json"),
                message: format!(
                    "a {} checkpoint (distil from a teacher)",
                    teacher.kind().name()
                ),
            });
        }
        let tc = config.student_config(&teacher.config, motions);
        let layouts = vms_config::g1_layouts(&tc.env);
        let spec = DistillSpec {
            layout_hash: layouts.hash(),
            student_dim: layouts.student_dim(),
            action_dim: vms_config::G1_DOF,
        };
        let mut student = Policy::seeded(
            vms_policy::shape_of(&tc, PolicyKind::Student),
            candle_core::Device::Cpu,
            config.seed,
        )?;
        student.copy_params_from(&teacher.policy, "critic.")?;
        student.critic_norm = teacher.policy.critic_norm.clone();
        // The teacher's history encoder, frozen: the student reads its latent ẑ = E(ĥ).
        if student.encoder.is_some() {
            student.copy_params_from(&teacher.policy, "encoder.")?;
            student.history_norm = teacher.policy.history_norm.clone();
            student.history_norm.frozen = true;
        }
        let train_config = serde_json::to_value(&tc).expect("plain data");
        Distill::new(student, spec, config, train_config, teacher_name)
    }

    /// Refuses a chunk of another layout or size, or with non-finite values (naming what).
    pub fn check(&self, c: &DaggerChunk) -> Result<(), LearnerError> {
        Chunk::check(c, &self.spec).map_err(|m| {
            LearnerError::Batch(format!(
                "dagger chunk {}/{} of actor `{}`: {m}",
                c.head().lease_id,
                c.head().sequence,
                c.head().actor_id
            ))
        })
    }

    /// mean ‖a_tea − μ_stu(ŝ)‖² / |A| of the current student on raw observations `obs`.
    pub fn action_mse(&self, obs: &[f32], labels: &[f32]) -> Result<f64, LearnerError> {
        let rows = labels.len() / self.spec.action_dim.max(1);
        if rows == 0 {
            return Ok(0.0);
        }
        let mu = self.student.mean_action(obs, rows)?;
        Ok(mu
            .iter()
            .zip(labels)
            .map(|(m, y)| ((m - y) as f64).powi(2))
            .sum::<f64>()
            / labels.len() as f64)
    }

    /// Epochs × minibatches of Adam steps on the buffer; the mean loss of the last epoch.
    fn regress(&mut self) -> Result<f64, LearnerError> {
        let (sd, a) = (self.student.shape.input_dim(), self.spec.action_dim);
        let mut x: Vec<f32> = Vec::new();
        let mut y: Vec<f32> = Vec::new();
        for (o, l) in &self.buffer {
            // x = [ŝ_stu, ẑ] under this version's statistics (ẑ from the frozen encoder).
            x.extend(self.student.actor_inputs(o, l.len() / a)?);
            y.extend_from_slice(l);
        }
        let rows = y.len() / a;
        let mb = rows.div_ceil(self.config.minibatches).max(1);
        let dev = self.student.device().clone();
        let mut order: Vec<usize> = (0..rows).collect();
        let mut last = 0.0;
        for _ in 0..self.config.epochs {
            order.shuffle(&mut self.rng);
            let mut sum = 0.0;
            let mut count = 0;
            for idx in order.chunks(mb) {
                let xb: Vec<f32> = idx
                    .iter()
                    .flat_map(|&i| x[i * sd..(i + 1) * sd].iter().copied())
                    .collect();
                let yb: Vec<f32> = idx
                    .iter()
                    .flat_map(|&i| y[i * a..(i + 1) * a].iter().copied())
                    .collect();
                let xt = Tensor::from_slice(&xb, (idx.len(), sd), &dev)?;
                let yt = Tensor::from_slice(&yb, (idx.len(), a), &dev)?;
                let mu = self.student.actor.mean(&xt)?;
                let loss = (mu - yt)?.sqr()?.mean_all()?;
                let mut grads = loss.backward()?;
                clip_grad_norm(&mut grads, &self.vars, self.config.max_grad_norm)?;
                self.opt.step(&grads)?;
                sum += loss.to_scalar::<f32>()? as f64;
                count += 1;
            }
            last = sum / count.max(1) as f64;
        }
        self.student.weights_changed();
        Ok(last)
    }
}

impl Stage for Distill {
    type Chunk = DaggerChunk;
    type Stats = DistillStats;

    fn version(&self) -> u64 {
        self.student.version
    }

    fn iteration(&self) -> usize {
        self.iteration
    }

    fn spec(&self) -> &DistillSpec {
        &self.spec
    }

    /// The student as a broadcast (its iteration selects β on the actors).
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
        broadcast(&self.student, job_id, &self.spec.layout_hash, at)
    }

    /// One DAgger iteration on the chunks of the current student version.
    fn update(&mut self, chunks: &[DaggerChunk]) -> Result<DistillStats, LearnerError> {
        if chunks.is_empty() {
            return Err(LearnerError::Batch("no dagger chunk to learn from".into()));
        }
        for c in chunks {
            self.check(c)?;
        }
        let t0 = std::time::Instant::now();
        let obs: Vec<f32> = chunks
            .iter()
            .flat_map(|c| c.student_obs.iter().copied())
            .collect();
        let labels: Vec<f32> = chunks
            .iter()
            .flat_map(|c| c.teacher_actions.iter().copied())
            .collect();
        let flags = chunks.iter().flat_map(|c| c.teacher_executed.iter());
        let rows = labels.len() / self.spec.action_dim;
        let teacher_fraction = flags.map(|&f| f as f64).sum::<f64>() / rows.max(1) as f64;
        let action_mse = self.action_mse(&obs, &labels)?;
        // The statistics the next version acts with, and that this update trains under.
        self.student.actor_norm.update(&obs);
        self.buffer.push_back((obs, labels));
        while self.buffer.len() > self.config.buffer_iterations {
            self.buffer.pop_front();
        }
        let loss = self.regress()?;
        self.recent
            .extend(chunks.iter().flat_map(|c| &c.finished).map(Episode::from));
        self.student.version += 1;
        self.iteration += 1;
        self.samples += rows as u64;
        let learn_s = t0.elapsed().as_secs_f64();
        Ok(DistillStats {
            iteration: self.iteration,
            transitions: rows as u64,
            beta: chunks.iter().map(|c| c.beta).sum::<f64>() / chunks.len() as f64,
            teacher_fraction,
            action_mse,
            loss,
            mean_episode_length: self.recent.mean_length().unwrap_or(0.0),
            learn_s,
            ..DistillStats::default()
        })
    }

    /// Writes `dir/model_<iteration>` (a student checkpoint) and returns its base and its files
    /// (the JSON last, the order in which to copy them).
    fn save(&self, dir: &Path) -> Result<(PathBuf, Vec<PathBuf>), LearnerError> {
        let state = DistillState {
            teacher: self.teacher.clone(),
            distill: self.config.clone(),
            samples: self.samples,
            recent: self.recent.iter().map(|e| e.length).collect(),
        };
        let stage = StageMeta {
            kind: PolicyKind::Student,
            layout_hash: self.spec.layout_hash.clone(),
            training_step: self.iteration as u64,
            learning_rate: Some(self.config.learning_rate),
            penalty_scale: None,
            trainer: Some(serde_json::to_value(&state).expect("plain data")),
            config: self.train_config.clone(),
        };
        let base = stage_checkpoint::save(dir, &self.student, stage)?;
        let files = vec![
            base.with_extension("safetensors"),
            base.with_extension("json"),
        ];
        Ok((base, files))
    }

    /// Continues from a student checkpoint (`base` without extension): weights, normalizers,
    /// version, iteration, episode statistics. The Adam moments and the DAgger buffer start
    /// afresh (the buffer refills within `buffer_iterations` iterations).
    fn resume(&mut self, base: &Path) -> Result<(), LearnerError> {
        let restore = stage_checkpoint::read(
            base,
            &self.student,
            &self.spec.layout_hash,
            PolicyKind::Student,
        )?;
        let state: DistillState = restore
            .meta
            .trainer
            .clone()
            .and_then(|v| serde_json::from_value(v).ok())
            .ok_or_else(|| LearnerError::Checkpoint {
                path: base.with_extension("json"),
                message: "no distillation state (`trainer`)".into(),
            })?;
        restore.apply(&mut self.student)?;
        self.iteration = restore.meta.training_step as usize;
        self.samples = state.samples;
        // The student's checkpoints keep the lengths only (what it reports).
        self.recent = EpisodeWindow::of(state.recent.into_iter().map(|length| Episode {
            episode_return: 0.0,
            length,
            timeout: false,
        }));
        Ok(())
    }

    fn timed(stats: &mut DistillStats, collect_s: f64, samples_per_s: f64) {
        stats.collect_s = collect_s;
        stats.samples_per_s = samples_per_s;
    }

    fn set_version(&mut self, version: u64) {
        self.student.version = version;
    }
}
