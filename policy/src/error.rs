//! Errors of the policy crate.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: invalid checkpoint: {message}", path.display())]
    Checkpoint { path: PathBuf, message: String },
    #[error("{}: observation layout mismatch: the checkpoint was trained with layout {checkpoint}, the environment has {environment}", path.display())]
    LayoutMismatch {
        path: PathBuf,
        checkpoint: String,
        environment: String,
    },
    #[error("invalid network config: {0}")]
    Config(String),
}
