//! A policy read back from a checkpoint for acting outside training (evaluation, curation's
//! oracle, the DAgger teacher): the training config it carries, the networks it names, its
//! weights, normalizer statistics and version. The layout hash of the checkpoint must match the
//! layouts its own config makes (a hand-edited or foreign file is refused).

use std::path::{Path, PathBuf};

use vms_config::TrainConfig;
use vms_policy::checkpoint::{self, CheckpointMeta};
use vms_policy::Policy;

use crate::error::ActorError;
use crate::service::policy_shape;

/// A checkpoint's policy with what it was trained with.
pub struct LoadedPolicy {
    pub policy: Policy,
    pub config: TrainConfig,
    pub meta: CheckpointMeta,
    /// The checkpoint's base path (without extension).
    pub base: PathBuf,
}

/// `runs/x/model_100`, `runs/x/model_100.json` and `runs/x/model_100.safetensors` all name the
/// checkpoint `runs/x/model_100`.
pub fn checkpoint_base(path: &Path) -> PathBuf {
    match path.extension().and_then(|e| e.to_str()) {
        Some("json" | "safetensors") => path.with_extension(""),
        _ => path.to_path_buf(),
    }
}

/// Loads the checkpoint at `path` onto the CPU.
pub fn load_policy(path: &Path) -> Result<LoadedPolicy, ActorError> {
    let base = checkpoint_base(path);
    let json = base.with_extension("json");
    let bad = |m: String| ActorError::Config(format!("checkpoint {}: {m}", json.display()));
    let text = std::fs::read_to_string(&json).map_err(|e| bad(e.to_string()))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let config: TrainConfig =
        serde_json::from_value(value.get("config").cloned().unwrap_or_default())
            .map_err(|e| bad(format!("config: {e}")))?;
    let hash = vms_config::g1_layouts(&config.env).hash();
    let meta = checkpoint::read_meta(&base, &hash)?;
    let mut policy = Policy::new(policy_shape(&config), candle_core::Device::Cpu)?;
    checkpoint::load_weights(&base, &mut policy.vars)?;
    policy.actor_norm = meta.actor_normalizer.clone();
    policy.critic_norm = meta.critic_normalizer.clone();
    policy.version = meta.policy_version;
    Ok(LoadedPolicy {
        policy,
        config,
        meta,
        base,
    })
}
