use std::path::PathBuf;

/// What can go wrong reading, recording, drawing or serving rollouts.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A recording that is not what `vms eval --record` writes (names the file and the field).
    #[error("{path}: {field}: {message}")]
    Format {
        path: PathBuf,
        field: String,
        message: String,
    },
    #[error(transparent)]
    Actor(#[from] vms_actor::ActorError),
    #[error("{0}")]
    Input(String),
    #[error("drawing {path}: {message}")]
    Draw { path: PathBuf, message: String },
}

impl ViewError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> ViewError {
        ViewError::Io {
            path: path.into(),
            source,
        }
    }
    pub fn format(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> ViewError {
        ViewError::Format {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }
}
