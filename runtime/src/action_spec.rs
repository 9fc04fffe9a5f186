//! What the runtime reads of an export's observation spec (`vms.obs_spec`, `vms_actor::obs_spec`):
//! which observation the policy reads, and how its action becomes joint targets (the base b of
//! q* = b + scale · a, the PD gains and effort limits it was trained with, the control rate).

use serde_json::Value;
pub use vms_config::ObservationKind;
use vms_robot::G1_DOF;

use crate::error::RuntimeError;

/// The version of the spec this runtime follows.
pub const SPEC_VERSION: u64 = 2;

/// The base b of the targets q* = b + scale · a.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionBase {
    /// The default pose.
    DefaultPos,
    /// The next reference frame's joints, q_ref(t + 1) (residual actions).
    NextReference,
}

/// The action half of the spec.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionSpec {
    pub observation: ObservationKind,
    /// Input width of the policy.
    pub dim: usize,
    pub base: ActionBase,
    /// scale_j of q*_j = b_j + scale_j · a_j, per joint.
    pub action_scale: [f64; G1_DOF],
    pub default_pos: [f64; G1_DOF],
    pub kp: [f64; G1_DOF],
    pub kd: [f64; G1_DOF],
    /// Effort limits [N m].
    pub effort_limit: [f64; G1_DOF],
    pub control_hz: f64,
}

fn joints(spec: &Value, path: &str) -> Result<[f64; G1_DOF], RuntimeError> {
    let v = &spec["action"][path];
    let a = v
        .as_array()
        .ok_or_else(|| RuntimeError::Spec(format!("action.{path}: missing")))?;
    if a.len() != G1_DOF {
        return Err(RuntimeError::Spec(format!(
            "action.{path}: {} values, expected {G1_DOF}",
            a.len()
        )));
    }
    let mut out = [0.0; G1_DOF];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| RuntimeError::Spec(format!("action.{path}: {x} is not a number")))?;
    }
    Ok(out)
}

fn number(spec: &Value, path: &str) -> Result<f64, RuntimeError> {
    spec["action"][path]
        .as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| RuntimeError::Spec(format!("action.{path}: missing or not a number")))
}

impl ActionSpec {
    /// Reads an export's `vms.obs_spec` (parsed JSON).
    pub fn from_obs_spec(spec: &Value) -> Result<ActionSpec, RuntimeError> {
        match spec["version"].as_u64() {
            Some(SPEC_VERSION) => {}
            v => {
                return Err(RuntimeError::Spec(format!(
                    "version {v:?}: this runtime follows version {SPEC_VERSION}"
                )))
            }
        }
        let observation = spec["observation"]
            .as_str()
            .and_then(ObservationKind::from_name)
            .ok_or_else(|| {
                let names = ObservationKind::ALL.map(ObservationKind::name);
                RuntimeError::Spec(format!(
                    "observation {:?} unknown (one of: {})",
                    spec["observation"].as_str(),
                    names.join(", ")
                ))
            })?;
        let base = match spec["action"]["base"].as_str() {
            Some("default_pos") => ActionBase::DefaultPos,
            Some("q_ref(t+1)") => ActionBase::NextReference,
            b => return Err(RuntimeError::Spec(format!("action.base {b:?} unknown"))),
        };
        let dim = spec["dim"]
            .as_u64()
            .ok_or_else(|| RuntimeError::Spec("dim: missing".into()))? as usize;
        Ok(ActionSpec {
            observation,
            dim,
            base,
            action_scale: joints(spec, "action_scale")?,
            default_pos: joints(spec, "default_pos")?,
            kp: joints(spec, "kp")?,
            kd: joints(spec, "kd")?,
            effort_limit: joints(spec, "effort_limit")?,
            control_hz: number(spec, "control_hz")?,
        })
    }
}
