//! Errors of the coordinator, and their gRPC status codes.

#[derive(Debug, thiserror::Error)]
pub enum CoordinatorError {
    #[error("job store {path}: {source}")]
    Store {
        path: String,
        #[source]
        source: rusqlite::Error,
    },
    #[error("artifact store: {0}")]
    Artifacts(#[from] object_store::Error),
    #[error("{0}")]
    NotFound(String),
    #[error("{0}")]
    Invalid(String),
    #[error("{0}")]
    Precondition(String),
    #[error("serving: {0}")]
    Transport(#[from] tonic::transport::Error),
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

impl From<CoordinatorError> for tonic::Status {
    fn from(e: CoordinatorError) -> tonic::Status {
        match e {
            CoordinatorError::NotFound(m) => tonic::Status::not_found(m),
            CoordinatorError::Invalid(m) => tonic::Status::invalid_argument(m),
            CoordinatorError::Precondition(m) => tonic::Status::failed_precondition(m),
            other => tonic::Status::internal(other.to_string()),
        }
    }
}
