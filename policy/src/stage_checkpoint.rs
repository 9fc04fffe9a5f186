//! A training stage's checkpoint of its policy, written and read once for both stages (the
//! PPO teacher and the DAgger student): the policy's part (weights, normalizers, history
//! normalizer, version, shape) is this module's; the stage adds its kind, step, trainer state
//! and config ([`StageMeta`]).

use std::path::{Path, PathBuf};

use crate::checkpoint::{self, CheckpointMeta, PolicyKind};
use crate::error::PolicyError;
use crate::loaded::history_norm_of;
use crate::normalizer::Normalizer;
use crate::policy::Policy;

/// What a stage adds to its policy's checkpoint.
#[derive(Debug, Clone)]
pub struct StageMeta {
    pub kind: PolicyKind,
    /// Hash of the observation layouts the stage trains on.
    pub layout_hash: String,
    /// Iterations done.
    pub training_step: u64,
    pub learning_rate: Option<f64>,
    /// The penalty curriculum's scale s (the teacher).
    pub penalty_scale: Option<f64>,
    /// The rest of the stage's state for an exact resume.
    pub trainer: Option<serde_json::Value>,
    /// The training config, verbatim.
    pub config: serde_json::Value,
}

/// The base path of the checkpoint at `training_step` in `dir`: `dir/model_<step>`.
pub fn base_in(dir: &Path, training_step: u64) -> PathBuf {
    dir.join(format!("model_{training_step}"))
}

/// Writes `policy` with `stage` as `dir/model_<step>.safetensors` then `.json` (the JSON last:
/// a reader takes it as the sign of a whole checkpoint, so a stage that writes more files
/// writes them before calling this); returns the base.
pub fn save(dir: &Path, policy: &Policy, stage: StageMeta) -> Result<PathBuf, PolicyError> {
    std::fs::create_dir_all(dir).map_err(|source| PolicyError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let base = base_in(dir, stage.training_step);
    let s = &policy.shape;
    let meta = CheckpointMeta {
        kind: stage.kind,
        actor: s.actor.clone(),
        critic_hidden: s.critic_hidden.clone(),
        actor_input: s.actor_dim,
        critic_input: s.critic_dim,
        action_dim: s.action_dim,
        layout_hash: stage.layout_hash,
        actor_normalizer: policy.actor_norm.clone(),
        critic_normalizer: policy.critic_norm.clone(),
        history_normalizer: policy
            .encoder
            .is_some()
            .then(|| policy.history_norm.clone()),
        policy_version: policy.version,
        training_step: stage.training_step,
        learning_rate: stage.learning_rate,
        penalty_scale: stage.penalty_scale,
        trainer: stage.trainer,
        config: stage.config,
    };
    checkpoint::save(&base, &policy.vars, &meta)?;
    Ok(base)
}

/// A checkpoint read and checked for a resume, not yet applied: a stage reads everything it
/// needs first (its own state too) and changes nothing until all of it parsed, so a checkpoint
/// that lacks a file leaves the stage as it was.
#[derive(Debug)]
pub struct Restore {
    base: PathBuf,
    pub meta: CheckpointMeta,
    history: Option<Normalizer>,
}

/// Reads the checkpoint at `base` for `policy`'s shape: its layout hash must be
/// `layout_hash` and its kind `kind`.
pub fn read(
    base: &Path,
    policy: &Policy,
    layout_hash: &str,
    kind: PolicyKind,
) -> Result<Restore, PolicyError> {
    let meta = checkpoint::read_meta(base, layout_hash)?;
    let json = base.with_extension("json");
    if meta.kind != kind {
        return Err(PolicyError::Checkpoint {
            path: json,
            message: format!(
                "a {} checkpoint: this stage resumes a {}'s",
                meta.kind.name(),
                kind.name()
            ),
        });
    }
    let history = history_norm_of(&policy.shape, &meta, &json)?;
    Ok(Restore {
        base: base.to_path_buf(),
        meta,
        history,
    })
}

impl Restore {
    /// Loads the weights into `policy` and sets its normalizers and version.
    pub fn apply(&self, policy: &mut Policy) -> Result<(), PolicyError> {
        checkpoint::load_weights(&self.base, &mut policy.vars)?;
        policy.weights_changed();
        if let Some(h) = &self.history {
            policy.history_norm = h.clone();
        }
        policy.actor_norm = self.meta.actor_normalizer.clone();
        policy.critic_norm = self.meta.critic_normalizer.clone();
        policy.version = self.meta.policy_version;
        Ok(())
    }
}
