//! A policy read back from a checkpoint for acting outside training (evaluation, curation's
//! oracle, the DAgger teacher, a distilled student): the training config it carries, the
//! networks it names, its weights, normalizer statistics and version. The layout hash of the
//! checkpoint must match the layouts its own config makes (a hand-edited or foreign file is
//! refused).

use std::path::{Path, PathBuf};

use vms_config::TrainConfig;

use crate::checkpoint::{self, CheckpointMeta, PolicyKind};
use crate::encoder::EncoderShape;
use crate::error::PolicyError;
use crate::normalizer::Normalizer;
use crate::policy::{Policy, PolicyShape};

/// The networks of a `kind` policy trained with `cfg`: the actor (`cfg.actor`) reads the
/// teacher's or the student's observation (and, with `cfg.encoder` on, the latent of the
/// history encoder); the critic is always on the critic observation.
pub fn shape_of(cfg: &TrainConfig, kind: PolicyKind) -> PolicyShape {
    let l = vms_config::g1_layouts(&cfg.env);
    let encoder = cfg.encoder.enabled.then(|| EncoderShape {
        config: cfg.encoder.clone(),
        steps: l.params.history,
        features: l.history_features(),
        latent: l.physics_dim(),
        offset: match kind {
            PolicyKind::Teacher => l.teacher_dim(),
            PolicyKind::Student => 0,
        },
    });
    PolicyShape {
        encoder,
        actor: cfg.actor.clone(),
        critic_hidden: cfg.ppo.critic_hidden.clone(),
        actor_dim: match kind {
            PolicyKind::Teacher => l.teacher_dim(),
            PolicyKind::Student => l.student_dim(),
        },
        critic_dim: l.critic_dim(),
        action_dim: vms_config::G1_DOF,
    }
}

/// A checkpoint's policy with what it was trained with.
pub struct LoadedPolicy {
    pub policy: Policy,
    pub config: TrainConfig,
    pub meta: CheckpointMeta,
    /// The checkpoint's base path (without extension).
    pub base: PathBuf,
}

pub use crate::checkpoint::checkpoint_base;

/// Loads the checkpoint at `path` (a base path, one of its files, or a directory: its latest
/// checkpoint, see [`checkpoint::resolve`]) onto the CPU.
pub fn load(path: &Path) -> Result<LoadedPolicy, PolicyError> {
    let base = checkpoint::resolve(path)?;
    let json = base.with_extension("json");
    let bad = |message: String| PolicyError::Checkpoint {
        path: json.clone(),
        message,
    };
    let text = std::fs::read_to_string(&json).map_err(|e| bad(e.to_string()))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let config: TrainConfig =
        serde_json::from_value(value.get("config").cloned().unwrap_or_default())
            .map_err(|e| bad(format!("config: {e}")))?;
    let hash = vms_config::g1_layouts(&config.env).hash();
    let meta = checkpoint::read_meta(&base, &hash)?;
    let mut policy = Policy::new(shape_of(&config, meta.kind), candle_core::Device::Cpu)?;
    checkpoint::load_weights(&base, &mut policy.vars)?;
    policy.actor_norm = meta.actor_normalizer.clone();
    policy.critic_norm = meta.critic_normalizer.clone();
    if let Some(h) = history_norm_of(&policy.shape, &meta, &json)? {
        policy.history_norm = h;
    }
    policy.version = meta.policy_version;
    Ok(LoadedPolicy {
        policy,
        config,
        meta,
        base,
    })
}

/// The history statistics a checkpoint holds for a policy of `shape`: required, of the
/// encoder's size, where the shape has an encoder (None otherwise).
pub fn history_norm_of(
    shape: &PolicyShape,
    meta: &CheckpointMeta,
    json: &Path,
) -> Result<Option<Normalizer>, PolicyError> {
    let Some(e) = &shape.encoder else {
        return Ok(None);
    };
    match &meta.history_normalizer {
        Some(h) if h.dim() == e.history_dim() => Ok(Some(h.clone())),
        other => Err(PolicyError::Checkpoint {
            path: json.to_path_buf(),
            message: format!(
                "history_normalizer: {} values, the encoder reads {}",
                other.as_ref().map_or(0, |h| h.dim()),
                e.history_dim()
            ),
        }),
    }
}

impl LoadedPolicy {
    /// Teacher or student.
    pub fn kind(&self) -> PolicyKind {
        self.meta.kind
    }

    /// The deterministic action μ(ŝ) of n raw observation rows.
    pub fn act(&self, obs: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        self.policy.mean_action(obs, n)
    }

    /// `given` motions, or where none are given the ones this checkpoint was trained on.
    pub fn motions_or(&self, given: &[String]) -> Vec<String> {
        if given.is_empty() {
            self.config.motions.clone()
        } else {
            given.to_vec()
        }
    }
}
