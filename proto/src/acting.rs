//! The acting side of a work unit as both halves of training see it: it follows the policy
//! versions the learner broadcasts and turns each into chunks. The actor service drives one
//! over zenoh; `vms train`, `vms distill` and the benches drive the same one in process
//! (`vms_learner::in_process::InProcess`). The implementations are `vms_actor::acting`'s.

use crate::PolicyWeights;

/// Errors of an acting side, boxed (each implementation has its own error type).
pub type ActingError = Box<dyn std::error::Error + Send + Sync>;

/// What the service logs and meters of a chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkInfo {
    /// Transitions in the chunk (envs × steps).
    pub transitions: u64,
    /// The policy version that acted it.
    pub version: u64,
    /// Its sequence number within its unit.
    pub sequence: u64,
}

impl ChunkInfo {
    /// What a chunk's header says.
    pub fn of(h: &crate::ChunkHeader) -> ChunkInfo {
        ChunkInfo {
            transitions: h.transitions(),
            version: h.policy_version,
            sequence: h.sequence,
        }
    }
}

/// A unit's envs and acting policy.
pub trait Acting {
    /// The chunk it produces (`TrajectoryChunk` for a teacher, `DaggerChunk` for a student).
    type Chunk: prost::Message + Default;
    /// Follows version `w` from now on.
    fn apply(&mut self, w: &PolicyWeights) -> Result<(), ActingError>;
    /// One chunk acted by the applied version.
    fn collect(&mut self) -> Result<Self::Chunk, ActingError>;
    /// What the service logs and meters of `chunk`.
    fn info(chunk: &Self::Chunk) -> ChunkInfo;
}
