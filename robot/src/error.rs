//! Errors of the robot crate: a bad URDF or config names the file and the element.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{origin}: invalid URDF: {message}")]
    Urdf { origin: String, message: String },
    #[error("{origin}: invalid robot config: {message}")]
    Config { origin: String, message: String },
    #[error("unknown link `{0}`")]
    UnknownLink(String),
    #[error("unknown joint `{0}`")]
    UnknownJoint(String),
    #[error("expected {expected} joint angles, got {found}")]
    DofMismatch { expected: usize, found: usize },
    #[error("inverse kinematics: {0}")]
    Ik(String),
}
