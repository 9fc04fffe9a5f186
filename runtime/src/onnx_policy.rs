//! An exported policy (`vms export --onnx`) run by tract: the ONNX graph from the raw
//! observation row to the action mean (normalization inside), and the file's `metadata_props`,
//! of which the runtime reads `vms.obs_spec`.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use tract_onnx::prelude::*;

use crate::control::Policy;
use crate::error::RuntimeError;

type Plan = Arc<TypedRunnableModel>;

/// A policy read from an ONNX file.
pub struct OnnxPolicy {
    plan: Plan,
    dim: usize,
    /// The file's metadata (`vms.*` keys).
    pub metadata: HashMap<String, String>,
}

fn err(path: &Path, e: impl std::fmt::Display) -> RuntimeError {
    RuntimeError::Policy(format!("{}: {e}", path.display()))
}

impl OnnxPolicy {
    /// Loads `path`, for one row of `vms.obs_dim` values at a time.
    pub fn load(path: &Path) -> Result<OnnxPolicy, RuntimeError> {
        let onnx = tract_onnx::onnx();
        let proto = onnx.proto_model_for_path(path).map_err(|e| err(path, e))?;
        let metadata: HashMap<String, String> = proto
            .metadata_props
            .iter()
            .map(|p| (p.key.clone(), p.value.clone()))
            .collect();
        let dim: usize = metadata
            .get("vms.obs_dim")
            .and_then(|d| d.parse().ok())
            .ok_or_else(|| {
                err(
                    path,
                    "no vms.obs_dim in its metadata (not a `vms export` file?)",
                )
            })?;
        let plan = onnx
            .model_for_proto_model(&proto)
            .and_then(|m| m.with_input_fact(0, f32::fact([1, dim]).into()))
            .and_then(|m| m.into_optimized())
            .and_then(|m| m.into_runnable())
            .map_err(|e| err(path, e))?;
        Ok(OnnxPolicy {
            plan,
            dim,
            metadata,
        })
    }

    /// The parsed `vms.obs_spec`.
    pub fn obs_spec(&self) -> Result<serde_json::Value, RuntimeError> {
        let text = self.metadata.get("vms.obs_spec").ok_or_else(|| {
            RuntimeError::Spec("the file has no vms.obs_spec (exported by an older vms?)".into())
        })?;
        serde_json::from_str(text).map_err(|e| RuntimeError::Spec(format!("vms.obs_spec: {e}")))
    }

    /// The action mean for one row.
    pub fn mean(&self, row: &[f32]) -> Result<Vec<f32>, RuntimeError> {
        if row.len() != self.dim {
            return Err(RuntimeError::Policy(format!(
                "a row of {} values, the policy reads {}",
                row.len(),
                self.dim
            )));
        }
        let x = Tensor::from_shape(&[1, self.dim], row)
            .map_err(|e| RuntimeError::Policy(e.to_string()))?;
        let out = self
            .plan
            .run(tvec!(x.into()))
            .map_err(|e| RuntimeError::Policy(e.to_string()))?;
        let a = out[0]
            .to_plain_array_view::<f32>()
            .map_err(|e| RuntimeError::Policy(e.to_string()))?;
        Ok(a.iter().copied().collect())
    }
}

impl Policy for OnnxPolicy {
    fn act(&mut self, row: &[f32]) -> Result<Vec<f32>, String> {
        self.mean(row).map_err(|e| e.to_string())
    }
}
