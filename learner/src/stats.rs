//! What the on-policy loop reports: one iteration's figures ([`IterationStats`] for the PPO
//! teacher, [`DistillStats`] for the DAgger student; CSV rows and TensorBoard scalars with
//! rsl_rl's tags) and `metrics.csv` ([`MetricsCsv`]). The loop itself is `crate::train_loop`.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::encoder::EncoderStats;
use crate::error::LearnerError;
use crate::ppo::UpdateStats;

/// One iteration's figures (one row of metrics.csv).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct IterationStats {
    pub iteration: usize,
    /// Transitions (env steps) in this iteration's batch.
    pub transitions: u64,
    pub samples_per_s: f64,
    /// Mean per-step reward over the batch.
    pub mean_reward: f64,
    /// Mean return and length of the episodes that ended recently (last 100).
    pub mean_episode_return: f64,
    pub mean_episode_length: f64,
    /// Fraction of those episodes that ended by time-out (the clip's end) rather than by
    /// termination: what the penalty curriculum follows.
    pub timeout_fraction: f64,
    pub update: UpdateStats,
    pub mean_std: f64,
    /// Penalty scale s used during this iteration's rollout.
    pub penalty_scale: f64,
    /// Assist scale of the root wrench during this iteration's rollout (0: none).
    pub assist_scale: f64,
    /// Termination slack s during this iteration's rollout: thresholds × (1 + s) (0: none).
    pub termination_slack: f64,
    /// Wall time of the rollout (acting + stepping) and of the PPO update [s].
    pub collect_s: f64,
    pub learn_s: f64,
    /// Of `learn_s`: the storage (normalization, V(s), bootstrap, GAE) and the PPO epochs [s].
    pub storage_s: f64,
    pub ppo_s: f64,
    pub terms: Vec<(String, f64)>,
    /// The tracking errors of the batch's steps (E_mpkpe [mm], E_mpjpe [rad], E_pos [mm],
    /// E_vel [m/s]; the acting policy with its exploration noise, from the sampled starts).
    pub errors: Vec<(String, f64)>,
    /// Per clip, the probability that an episode starts in it (the actors' mean; adaptive
    /// motion sampling).
    pub sampling: Vec<(String, f64)>,
    /// The history encoder's loss and per-field errors (policies with an encoder).
    pub encoder: Option<EncoderStats>,
}

impl IterationStats {
    /// The figures as TensorBoard scalars, tagged as rsl_rl tags them.
    pub fn scalars(&self) -> Vec<(String, f64)> {
        let u = &self.update;
        let mut v: Vec<(String, f64)> = [
            ("Train/mean_reward", self.mean_reward),
            ("Train/mean_episode_return", self.mean_episode_return),
            ("Train/mean_episode_length", self.mean_episode_length),
            ("Train/timeout_fraction", self.timeout_fraction),
            ("Loss/surrogate", u.surrogate_loss),
            ("Loss/value_function", u.value_loss),
            ("Loss/entropy", u.entropy),
            ("Loss/kl", u.kl),
            ("Loss/clip_fraction", u.clip_fraction),
            ("Loss/clip_fraction_mirror", u.clip_fraction_mirror),
            ("Loss/grad_norm", u.grad_norm),
            ("Loss/learning_rate", u.learning_rate),
            ("Loss/imitation", u.imitation_loss),
            ("Loss/imitation_coef", u.imitation_coef),
            ("Policy/mean_noise_std", self.mean_std),
            ("Train/penalty_scale", self.penalty_scale),
            ("Train/assist_scale", self.assist_scale),
            ("Train/termination_slack", self.termination_slack),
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
        v.extend(
            self.errors
                .iter()
                .map(|(n, x)| (format!("Metrics/error_{n}"), *x)),
        );
        v.extend(
            self.sampling
                .iter()
                .map(|(n, x)| (format!("Sampling/{n}"), *x)),
        );
        if let Some(e) = &self.encoder {
            v.extend(e.scalars());
        }
        v
    }
}

/// metrics.csv: a header row then one row per iteration.
pub struct MetricsCsv {
    file: std::fs::File,
    path: PathBuf,
    wrote_header: bool,
}

impl MetricsCsv {
    pub fn create(path: &Path, append: bool) -> Result<MetricsCsv, LearnerError> {
        let exists = append && path.exists();
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(append)
            .write(true)
            .truncate(!append)
            .open(path)
            .map_err(|source| LearnerError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(MetricsCsv {
            file,
            path: path.to_path_buf(),
            wrote_header: exists,
        })
    }

    pub fn write(&mut self, s: &IterationStats) -> Result<(), LearnerError> {
        use std::io::Write;
        let io = |source| LearnerError::Io {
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
                "timeout_fraction",
            ]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
            h.extend(
                [
                    "imitation_coef",
                    "imitation_loss",
                    "assist_scale",
                    "termination_slack",
                ]
                .map(String::from),
            );
            h.extend(s.terms.iter().map(|(n, _)| format!("term_{n}")));
            h.extend(s.errors.iter().map(|(n, _)| format!("error_{n}")));
            if let Some(e) = &s.encoder {
                h.push("encoder_loss".into());
                for f in &e.fields {
                    h.push(format!("encoder_{}_relative_mse", f.name));
                    h.push(format!("encoder_{}_rmse", f.name));
                }
            }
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
            format!("{:.4}", s.timeout_fraction),
        ];
        row.push(format!("{:.5}", s.update.imitation_coef));
        row.push(format!("{:.6}", s.update.imitation_loss));
        row.push(format!("{:.4}", s.assist_scale));
        row.push(format!("{:.4}", s.termination_slack));
        row.extend(s.terms.iter().map(|(_, v)| format!("{v:.6}")));
        row.extend(s.errors.iter().map(|(_, v)| format!("{v:.5}")));
        if let Some(e) = &s.encoder {
            row.push(format!("{:.6}", e.loss));
            for f in &e.fields {
                row.push(format!("{:.5}", f.relative()));
                row.push(format!("{:.6}", f.rmse));
            }
        }
        writeln!(self.file, "{}", row.join(",")).map_err(io)
    }

    /// A distillation's row (`vms distill`'s columns, the header first in a new file).
    pub fn write_distill(&mut self, s: &DistillStats) -> Result<(), LearnerError> {
        use std::io::Write;
        let io = |source| LearnerError::Io {
            path: self.path.clone(),
            source,
        };
        if !self.wrote_header {
            writeln!(self.file, "{}", DistillStats::CSV_HEADER).map_err(io)?;
            self.wrote_header = true;
        }
        writeln!(self.file, "{}", s.csv_row()).map_err(io)
    }
}

/// One iteration's figures (a row of the distillation's metrics.csv).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DistillStats {
    pub iteration: usize,
    pub transitions: u64,
    /// β the batch was acted with.
    pub beta: f64,
    /// Share of the executed actions that were the teacher's.
    pub teacher_fraction: f64,
    /// mean ‖a_tea − μ_stu‖² / |A| on the batch, with the student that acted (before the update).
    pub action_mse: f64,
    /// The regression loss over the last epoch's minibatches (after the update's steps).
    pub loss: f64,
    /// Mean length of the last 100 episodes that ended [policy steps].
    pub mean_episode_length: f64,
    pub samples_per_s: f64,
    pub collect_s: f64,
    pub learn_s: f64,
}

impl DistillStats {
    pub const CSV_HEADER: &'static str = "iteration,transitions,beta,teacher_fraction,action_mse,loss,mean_episode_length,samples_per_s,collect_s,learn_s";

    /// TensorBoard scalars.
    pub fn scalars(&self) -> Vec<(String, f64)> {
        [
            ("Distill/action_mse", self.action_mse),
            ("Distill/loss", self.loss),
            ("Distill/beta", self.beta),
            ("Distill/teacher_fraction", self.teacher_fraction),
            ("Train/mean_episode_length", self.mean_episode_length),
            ("Perf/samples_per_s", self.samples_per_s),
            ("Perf/collection_time", self.collect_s),
            ("Perf/learning_time", self.learn_s),
        ]
        .into_iter()
        .map(|(k, x)| (k.to_string(), x))
        .collect()
    }

    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{:.4},{:.4},{:.6},{:.6},{:.2},{:.1},{:.3},{:.3}",
            self.iteration,
            self.transitions,
            self.beta,
            self.teacher_fraction,
            self.action_mse,
            self.loss,
            self.mean_episode_length,
            self.samples_per_s,
            self.collect_s,
            self.learn_s
        )
    }
}
