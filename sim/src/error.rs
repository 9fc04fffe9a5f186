//! Errors of the environment API for requests that can be wrong (an episode asked for at a
//! motion or frame that does not exist).

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("no such episode: {0}")]
    Episode(String),
    /// An analysis asked for with nothing to analyse (no clip, no step).
    #[error("invalid request: {0}")]
    Request(String),
    /// A `motions` entry that resolves to no clip (unknown built-in, unreadable dataset).
    #[error("{0}")]
    Motion(String),
}
