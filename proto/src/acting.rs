//! The acting side of a work unit as both halves of training see it: it follows the policy
//! versions the learner broadcasts and turns each into chunks. The actor service drives one
//! over zenoh; `vms train`, `vms distill` and the benches drive the same one in process
//! (`vms_learner::in_process::InProcess`). The implementations are `vms_actor::acting`'s.

use crate::{EnvView, Headed, PolicyWeights};

/// Errors of an acting side, boxed (each implementation has its own error type).
pub type ActingError = Box<dyn std::error::Error + Send + Sync>;

/// A unit's envs and acting policy.
pub trait Acting {
    /// The chunk it produces (`TrajectoryChunk` for a teacher, `DaggerChunk` for a student);
    /// its header is what the service logs and meters.
    type Chunk: prost::Message + Default + Headed;
    /// Follows version `w` from now on.
    fn apply(&mut self, w: &PolicyWeights) -> Result<(), ActingError>;
    /// One chunk acted by the applied version.
    fn collect(&mut self) -> Result<Self::Chunk, ActingError>;
    /// What env 0 did during the last chunk, for the live viewer (None where the acting side
    /// does not record it).
    fn view(&mut self) -> Option<EnvView> {
        None
    }
}

/// The policy version a unit's chunk `n` (0 for the first chunk it acts) must be acted by at
/// least, when the first version it applied was `first` and the learner takes chunks up to
/// `max_lag` versions old (σ = the lag): `first + n − σ`, and `first` for the first σ + 1 chunks.
/// On-policy (σ = 0) every chunk waits for the next version; with σ = 1 the unit acts chunk
/// k + 1 with version k while the learner updates on chunk k, so collection and update overlap
/// and no chunk arrives too old to be taken.
pub fn version_for_chunk(first: u64, n: u64, max_lag: u64) -> u64 {
    first + n.saturating_sub(max_lag)
}

#[cfg(test)]
mod tests {
    use super::version_for_chunk;

    #[test]
    fn chunks_wait_for_the_version_their_lag_needs() {
        // On-policy: one chunk per version.
        let on: Vec<u64> = (0..4).map(|n| version_for_chunk(7, n, 0)).collect();
        assert_eq!(on, [7, 8, 9, 10]);
        // Lag 1: the first two chunks by the first version, then one behind.
        let lag1: Vec<u64> = (0..4).map(|n| version_for_chunk(7, n, 1)).collect();
        assert_eq!(lag1, [7, 7, 8, 9]);
    }
}
