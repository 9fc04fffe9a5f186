//! A policy read back from a checkpoint for acting outside training: `vms_policy::loaded`,
//! with this crate's error, and what evaluation needs of it (the observation its actor reads,
//! the header of its report).

use std::path::Path;

use vms_config::eval::EvalHeader;
use vms_config::ObservationKind;
pub use vms_policy::loaded::{checkpoint_base, LoadedPolicy};
use vms_policy::PolicyKind;

use crate::error::ActorError;
use crate::evaluate::EvalOptions;

/// Loads the checkpoint at `path` onto the CPU.
pub fn load_policy(path: &Path) -> Result<LoadedPolicy, ActorError> {
    Ok(vms_policy::load(path)?)
}

/// The observation a checkpoint's actor reads.
pub fn observation_of(policy: &LoadedPolicy) -> ObservationKind {
    match (policy.kind(), policy.policy.shape.encoder.is_some()) {
        (PolicyKind::Teacher, false) => ObservationKind::Teacher,
        (PolicyKind::Teacher, true) => ObservationKind::TeacherHistory,
        (PolicyKind::Student, _) => ObservationKind::Student,
    }
}

impl EvalOptions {
    /// The header of a report of `policy` evaluated with these options (`checkpoint` as
    /// given).
    pub fn header(&self, policy: &LoadedPolicy, checkpoint: &str) -> EvalHeader {
        EvalHeader {
            checkpoint: checkpoint.to_string(),
            policy_version: policy.meta.policy_version,
            policy_kind: policy.kind().name().into(),
            rollouts_per_clip: self.rollouts,
            randomize: self.randomize,
            seed: self.seed,
        }
    }
}
