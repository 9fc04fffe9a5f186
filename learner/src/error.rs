//! Errors of the learner: the networks, checkpoints, metrics files and event files.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum LearnerError {
    #[error(transparent)]
    Policy(#[from] vms_policy::PolicyError),
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: invalid event file: {message}", path.display())]
    EventFile { path: PathBuf, message: String },
    #[error("{}: invalid checkpoint: {message}", path.display())]
    Checkpoint { path: PathBuf, message: String },
    #[error("batch: {0}")]
    Batch(String),
}
