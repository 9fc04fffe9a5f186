//! The student stage (`[distill]` of a distillation job, paper §III-D): DAgger (Ross et al.
//! 2011). The student π_stu acts on its own observation (s_stu, g_stu: no global root position
//! or linear velocity, K steps of history); in each env and step the teacher's action is
//! executed instead with probability β (the schedule below, high early so that the student
//! first sees the teacher's state distribution); the frozen teacher π_tea labels every visited
//! state from its own privileged observation of that state, and the student regresses onto the
//! labels with L = ‖a_tea − a_stu‖² (the mean over action dimensions).

use serde::{Deserialize, Serialize};

use crate::actor::ActorConfig;
use crate::error::ConfigError;
use crate::train::TrainConfig;

/// β per iteration: `start` for the first `hold` iterations, then linear to `end` over
/// `decay` iterations, then `end`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BetaSchedule {
    pub start: f64,
    pub end: f64,
    pub hold: usize,
    pub decay: usize,
}

impl Default for BetaSchedule {
    fn default() -> Self {
        BetaSchedule {
            start: 1.0,
            end: 0.0,
            hold: 0,
            decay: 20,
        }
    }
}

impl BetaSchedule {
    /// β of iteration `it` (0-based).
    pub fn beta(&self, it: usize) -> f64 {
        if it < self.hold {
            return self.start;
        }
        let k = it - self.hold;
        if self.decay == 0 || k >= self.decay {
            return self.end;
        }
        self.start + (self.end - self.start) * k as f64 / self.decay as f64
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DistillConfig {
    pub iterations: usize,
    pub num_envs: usize,
    /// Steps per env per iteration (T).
    pub steps_per_env: usize,
    /// Passes over each iteration's batch.
    pub epochs: usize,
    pub minibatches: usize,
    /// Adam's learning rate on the student's actor.
    pub learning_rate: f64,
    pub max_grad_norm: f64,
    pub beta: BetaSchedule,
    /// Transitions kept for the regression: the last `buffer_iterations` iterations' batches
    /// (DAgger aggregates the data of every iteration; a window bounds the memory).
    pub buffer_iterations: usize,
    /// The student's actor; the teacher's architecture where absent.
    pub actor: Option<ActorConfig>,
    pub save_every: usize,
    pub seed: u64,
}

impl Default for DistillConfig {
    fn default() -> Self {
        DistillConfig {
            iterations: 100,
            num_envs: 64,
            steps_per_env: 24,
            epochs: 5,
            minibatches: 4,
            learning_rate: 1e-3,
            max_grad_norm: 1.0,
            beta: BetaSchedule::default(),
            buffer_iterations: 4,
            actor: None,
            save_every: 50,
            seed: 1,
        }
    }
}

/// The config of a `DISTILL_STUDENT` job, as the coordinator stores it and every unit reads
/// it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DistillJob {
    /// The teacher: `JOB_ID/model_N` (a training job's checkpoint artifact) or a checkpoint
    /// path every worker reads.
    pub teacher: String,
    /// The clips (`builtin:NAME`, `artifact:NAME`, a dataset directory); empty: the teacher's.
    /// With clusters: every cluster's clips, in order.
    pub motions: Vec<String>,
    pub distill: DistillConfig,
    /// The many-teacher route: each cluster's clips labelled by its own teacher (`teacher` is
    /// then the first cluster's, whose env the student takes). Empty: one teacher for all.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clusters: Vec<crate::teachers::TeacherCluster>,
}

impl DistillConfig {
    /// A distillation config from TOML (any subset of the fields; unknown ones are refused,
    /// named `distill.FIELD`).
    pub fn from_toml(text: &str) -> Result<DistillConfig, ConfigError> {
        crate::toml_text::parse(text, "distill")
    }

    /// The config of a job: the TOML text (the defaults where empty), then an iteration
    /// override, validated.
    pub fn resolve(
        toml_text: Option<&str>,
        iterations: Option<i64>,
    ) -> Result<DistillConfig, ConfigError> {
        let mut c = match toml_text {
            Some(t) => DistillConfig::from_toml(t)?,
            None => DistillConfig::default(),
        };
        if let Some(n) = iterations {
            if n <= 0 {
                return Err(ConfigError::new(
                    "iterations",
                    format!("must be positive, got {n}"),
                ));
            }
            c.iterations = n as usize;
        }
        c.validate()?;
        Ok(c)
    }

    /// The training config the student acts under and its checkpoints carry: the teacher's
    /// env (observations, randomization, termination), this stage's actor (the teacher's
    /// where absent), `motions` (the teacher's where empty) and env count.
    pub fn student_config(&self, teacher: &TrainConfig, motions: &[String]) -> TrainConfig {
        let mut tc = teacher.clone();
        if let Some(a) = &self.actor {
            tc.actor = a.clone();
        }
        if !motions.is_empty() {
            tc.motions = motions.to_vec();
        }
        tc.num_envs = self.num_envs;
        tc
    }

    /// Checks every field; the error names it (`distill.FIELD`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = [
            ("iterations", self.iterations),
            ("num_envs", self.num_envs),
            ("steps_per_env", self.steps_per_env),
            ("epochs", self.epochs),
            ("minibatches", self.minibatches),
            ("buffer_iterations", self.buffer_iterations),
            ("save_every", self.save_every),
        ];
        for (name, v) in positive {
            if v == 0 {
                return Err(ConfigError::new(
                    format!("distill.{name}"),
                    "must be at least 1",
                ));
            }
        }
        if self.minibatches > self.num_envs * self.steps_per_env {
            return Err(ConfigError::new(
                "distill.minibatches",
                format!(
                    "{} minibatches of a batch of {} transitions",
                    self.minibatches,
                    self.num_envs * self.steps_per_env
                ),
            ));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(ConfigError::new(
                "distill.learning_rate",
                "must be a positive number",
            ));
        }
        if !(self.max_grad_norm.is_finite() && self.max_grad_norm > 0.0) {
            return Err(ConfigError::new(
                "distill.max_grad_norm",
                "must be a positive number",
            ));
        }
        for (name, b) in [("start", self.beta.start), ("end", self.beta.end)] {
            if !(0.0..=1.0).contains(&b) {
                return Err(ConfigError::new(
                    format!("distill.beta.{name}"),
                    format!("{b} is not a probability in [0, 1]"),
                ));
            }
        }
        if let Some(a) = &self.actor {
            if a.kind != crate::ActorKind::Mlp && a.experts == 0 {
                return Err(ConfigError::new(
                    "distill.actor.experts",
                    "a mixture needs at least 1 expert",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_holds_then_decays_linearly_to_its_end() {
        let b = BetaSchedule {
            start: 1.0,
            end: 0.2,
            hold: 2,
            decay: 4,
        };
        let v: Vec<f64> = (0..8).map(|i| b.beta(i)).collect();
        let want = [1.0, 1.0, 1.0, 0.8, 0.6, 0.4, 0.2, 0.2];
        for (x, w) in v.iter().zip(want) {
            assert!((x - w).abs() < 1e-12, "{v:?}");
        }
        let none = BetaSchedule {
            decay: 0,
            hold: 0,
            ..b
        };
        assert_eq!(none.beta(0), 0.2);
    }

    #[test]
    fn bad_fields_are_named() {
        let mut c = DistillConfig {
            epochs: 0,
            ..DistillConfig::default()
        };
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("distill.epochs"));
        c.epochs = 1;
        c.beta.start = 1.5;
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("distill.beta.start"));
        c.beta.start = 1.0;
        c.learning_rate = f64::NAN;
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("distill.learning_rate"));
        c.learning_rate = 1e-3;
        assert!(c.validate().is_ok());
    }
}
