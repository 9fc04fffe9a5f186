//! Checkpoints: `NAME.safetensors` (every parameter by its VarMap name, e.g.
//! `actor.experts.0.0.weight`, `actor.log_std`, `critic.2.bias`, `encoder.conv.weight`) and `NAME.json` (architecture,
//! observation-layout hash, normalizer statistics, policy version, training step, free-form
//! config). Loading into an environment with another layout hash is an error naming both.

use std::path::{Path, PathBuf};

use candle_nn::VarMap;
use serde::{Deserialize, Serialize};

use crate::actor::ActorConfig;
use crate::error::PolicyError;
use crate::normalizer::Normalizer;

/// `runs/x/model_100`, `runs/x/model_100.json` and `runs/x/model_100.safetensors` all name the
/// checkpoint `runs/x/model_100`.
pub fn checkpoint_base(path: &Path) -> PathBuf {
    match path.extension().and_then(|e| e.to_str()) {
        Some("json" | "safetensors") => path.with_extension(""),
        _ => path.to_path_buf(),
    }
}

/// Which policy a checkpoint holds: the PPO teacher (actor on [s_tea, g_tea]) or the DAgger
/// student (actor on [s_stu, g_stu]; its critic is the teacher's, on the critic observation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PolicyKind {
    #[default]
    Teacher,
    Student,
}

impl PolicyKind {
    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Teacher => "teacher",
            PolicyKind::Student => "student",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    /// Teacher or student (checkpoints from before students existed are teachers).
    #[serde(default)]
    pub kind: PolicyKind,
    pub actor: ActorConfig,
    pub critic_hidden: Vec<usize>,
    pub actor_input: usize,
    pub critic_input: usize,
    pub action_dim: usize,
    /// Hash of the observation layouts the networks were trained on.
    pub layout_hash: String,
    pub actor_normalizer: Normalizer,
    pub critic_normalizer: Normalizer,
    /// Statistics of the raw K-step histories the history encoder reads (policies with an
    /// encoder only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub history_normalizer: Option<Normalizer>,
    /// Monotonically increasing policy version.
    pub policy_version: u64,
    pub training_step: u64,
    /// Trainer state for `--resume`: the adaptive learning rate and the penalty scale s.
    #[serde(default)]
    pub learning_rate: Option<f64>,
    #[serde(default)]
    pub penalty_scale: Option<f64>,
    /// The rest of the trainer's state for an exact resume (the learner's random stream, the
    /// optimizer-state file), as the learner writes it.
    #[serde(default)]
    pub trainer: Option<serde_json::Value>,
    /// The training config, verbatim.
    pub config: serde_json::Value,
}

fn paths(base: &Path) -> (PathBuf, PathBuf) {
    (
        base.with_extension("safetensors"),
        base.with_extension("json"),
    )
}

/// Writes `base.safetensors` and `base.json`.
pub fn save(base: &Path, vars: &VarMap, meta: &CheckpointMeta) -> Result<(), PolicyError> {
    let (w, j) = paths(base);
    vars.save(&w).map_err(|e| PolicyError::Checkpoint {
        path: w.clone(),
        message: e.to_string(),
    })?;
    let text = serde_json::to_string_pretty(meta).map_err(|e| PolicyError::Checkpoint {
        path: j.clone(),
        message: e.to_string(),
    })?;
    std::fs::write(&j, text).map_err(|source| PolicyError::Io { path: j, source })
}

/// Reads the metadata of a checkpoint and checks its layout hash against the environment's.
pub fn read_meta(base: &Path, env_layout_hash: &str) -> Result<CheckpointMeta, PolicyError> {
    let (_, j) = paths(base);
    let text = std::fs::read_to_string(&j).map_err(|source| PolicyError::Io {
        path: j.clone(),
        source,
    })?;
    let meta: CheckpointMeta =
        serde_json::from_str(&text).map_err(|e| PolicyError::Checkpoint {
            path: j.clone(),
            message: e.to_string(),
        })?;
    if meta.layout_hash != env_layout_hash {
        return Err(PolicyError::LayoutMismatch {
            path: j,
            checkpoint: meta.layout_hash,
            environment: env_layout_hash.to_string(),
        });
    }
    Ok(meta)
}

/// Loads the weights into `vars` (whose variables must already exist with the same shapes).
pub fn load_weights(base: &Path, vars: &mut VarMap) -> Result<(), PolicyError> {
    let (w, _) = paths(base);
    vars.load(&w).map_err(|e| PolicyError::Checkpoint {
        path: w,
        message: e.to_string(),
    })
}

/// The checkpoint that `path` names: a checkpoint's base path as it is (`runs/x/model_100`; a
/// trailing `.json` or `.safetensors` is dropped), or, for a directory (a run's output folder,
/// a model of `models/`), its latest whole checkpoint: the `model_N` with the largest N whose
/// `.json` and `.safetensors` are both there.
pub fn resolve(path: &Path) -> Result<PathBuf, PolicyError> {
    if !path.is_dir() {
        return Ok(checkpoint_base(path));
    }
    let entries = std::fs::read_dir(path).map_err(|source| PolicyError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut latest: Option<(u64, PathBuf)> = None;
    for entry in entries {
        let entry = entry.map_err(|source| PolicyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let name = entry.file_name();
        let Some(n) = name
            .to_str()
            .and_then(|s| s.strip_prefix("model_"))
            .and_then(|s| s.strip_suffix(".json"))
            .and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        let base = path.join(format!("model_{n}"));
        if base.with_extension("safetensors").is_file() && latest.as_ref().is_none_or(|l| n > l.0) {
            latest = Some((n, base));
        }
    }
    latest.map(|l| l.1).ok_or_else(|| PolicyError::Checkpoint {
        path: path.to_path_buf(),
        message: "no checkpoint in this directory (model_N.json with model_N.safetensors)".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_resolves_to_its_latest_whole_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let err = resolve(d).unwrap_err().to_string();
        assert!(
            err.contains(&d.display().to_string()) && err.contains("no checkpoint"),
            "{err}"
        );
        for f in [
            "model_5.json",
            "model_5.safetensors",
            "model_40.json",
            "model_40.safetensors",
            "model_40.optim.safetensors",
            // a checkpoint still being written: its weights are not there yet
            "model_100.json",
            "model_x.json",
            "notes.json",
        ] {
            std::fs::write(d.join(f), b"").unwrap();
        }
        assert_eq!(resolve(d).unwrap(), d.join("model_40"));
        std::fs::write(d.join("model_100.safetensors"), b"").unwrap();
        assert_eq!(resolve(d).unwrap(), d.join("model_100"));
        // A base path, or a file of one, names that checkpoint.
        assert_eq!(resolve(&d.join("model_5")).unwrap(), d.join("model_5"));
        assert_eq!(resolve(&d.join("model_5.json")).unwrap(), d.join("model_5"));
        assert_eq!(
            resolve(&d.join("model_5.safetensors")).unwrap(),
            d.join("model_5")
        );
    }
}
