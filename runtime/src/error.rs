//! The runtime's errors: a spec it cannot follow, a policy that fails, a back end that fails.

#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// The export's observation spec lacks a field or has one this runtime cannot follow.
    #[error("observation spec: {0}")]
    Spec(String),
    /// The policy failed or returned something other than 23 finite actions.
    #[error("policy: {0}")]
    Policy(String),
    /// The robot back end failed.
    #[error("robot: {0}")]
    Robot(String),
}
