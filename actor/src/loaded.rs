//! A policy read back from a checkpoint for acting outside training (evaluation, curation's
//! oracle, the DAgger teacher, a distilled student): the training config it carries, the networks it names, its
//! weights, normalizer statistics and version. The layout hash of the checkpoint must match the
//! layouts its own config makes (a hand-edited or foreign file is refused).

use std::path::{Path, PathBuf};

use vms_config::TrainConfig;
use vms_policy::checkpoint::{self, CheckpointMeta};
use vms_policy::{Policy, PolicyKind};

use vms_config::eval::EvalHeader;

use crate::error::ActorError;
use crate::evaluate::EvalOptions;
use crate::evaluate::Observation;
use crate::service::policy_shape_of;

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
    let mut policy = Policy::new(
        policy_shape_of(&config, meta.kind),
        candle_core::Device::Cpu,
    )?;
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

impl LoadedPolicy {
    /// Teacher or student.
    pub fn kind(&self) -> PolicyKind {
        self.meta.kind
    }

    /// The observation this policy's actor reads.
    pub fn observation(&self) -> Observation {
        match self.meta.kind {
            PolicyKind::Teacher => Observation::Teacher,
            PolicyKind::Student => Observation::Student,
        }
    }

    /// The deterministic action μ(ŝ) of n raw observation rows (the evaluation driver's `act`).
    pub fn act(&self, obs: &[f32], n: usize) -> Result<Vec<f32>, ActorError> {
        Ok(self.policy.mean_action(obs, n)?)
    }

    /// `given` motions, or where none are given the ones this checkpoint was trained on.
    pub fn motions_or(&self, given: &[String]) -> Vec<String> {
        if given.is_empty() {
            self.config.motions.clone()
        } else {
            given.to_vec()
        }
    }

    /// The header of a report of this policy evaluated with `opts` (`checkpoint` as given).
    pub fn eval_header(&self, checkpoint: &str, opts: &EvalOptions) -> EvalHeader {
        EvalHeader {
            checkpoint: checkpoint.to_string(),
            policy_version: self.meta.policy_version,
            policy_kind: self.meta.kind.name().into(),
            rollouts_per_clip: opts.rollouts,
            randomize: opts.randomize,
            seed: opts.seed,
        }
    }
}
