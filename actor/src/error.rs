//! Errors of the actor crate.

#[derive(Debug, thiserror::Error)]
pub enum ActorError {
    #[error(transparent)]
    Policy(#[from] vms_policy::PolicyError),
    #[error("motions: {0}")]
    Motion(String),
    #[error("policy weights: {0}")]
    Weights(String),
    #[error("coordinator: {0}")]
    Coordinator(#[from] tonic::Status),
    #[error("coordinator connection: {0}")]
    Connect(#[from] tonic::transport::Error),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("job config: {0}")]
    Config(String),
    #[error("{0}")]
    Acting(vms_proto::acting::ActingError),
    #[error("interrupted")]
    Interrupted,
}
