//! The wire contract of VMS, package `vms.v1`: the gRPC `Coordinator` service (jobs, workers,
//! leases, artifacts) and the messages that travel over zenoh (`TrajectoryChunk` on
//! `vms/<job>/rollout/<actor>`, `PolicyWeights` on `vms/<job>/policy`). Everything that crosses
//! a process is one of these prost messages.

#[allow(clippy::all, missing_docs)]
pub mod v1 {
    tonic::include_proto!("vms.v1");
}

/// The encoded `FileDescriptorSet` of `vms.v1`, for gRPC server reflection.
pub const FILE_DESCRIPTOR_SET: &[u8] = tonic::include_file_descriptor_set!("vms_v1_descriptor");

pub use v1::*;

pub mod acting;

#[cfg(feature = "net")]
pub mod dataset_transfer;
#[cfg(feature = "net")]
pub mod metrics;
#[cfg(feature = "net")]
pub mod net;
#[cfg(feature = "net")]
pub mod tls;

impl JobKind {
    /// Jobs run by actors alone (evaluation shards; no learner unit): each actor unit ends on
    /// its own with `CompleteWork`.
    pub fn actors_only(self) -> bool {
        matches!(self, JobKind::Evaluate | JobKind::CurateDataset)
    }
}

/// zenoh key on which actor `actor` of job `job` publishes its trajectory chunks.
pub fn rollout_key(job: &str, actor: &str) -> String {
    format!("vms/{job}/rollout/{actor}")
}

/// zenoh key expression matching every rollout of job `job`.
pub fn rollout_key_all(job: &str) -> String {
    format!("vms/{job}/rollout/*")
}

/// zenoh key (publisher and queryable) of job `job`'s policy weights.
pub fn policy_key(job: &str) -> String {
    format!("vms/{job}/policy")
}
