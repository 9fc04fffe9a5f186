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
pub mod job_artifacts;
#[cfg(feature = "net")]
pub mod metrics;
#[cfg(feature = "net")]
pub mod net;
#[cfg(feature = "net")]
pub mod tls;

/// The header of a chunk that carries none (refused by the learner's checks): empty fields.
static NO_HEADER: ChunkHeader = ChunkHeader {
    job_id: String::new(),
    actor_id: String::new(),
    lease_id: String::new(),
    sequence: 0,
    policy_version: 0,
    layout_hash: String::new(),
    unit: 0,
    num_envs: 0,
    steps: 0,
};

impl ChunkHeader {
    /// Env steps in the chunk (N × T).
    pub fn transitions(&self) -> u64 {
        self.num_envs as u64 * self.steps as u64
    }
}

/// A chunk message: its [`ChunkHeader`].
pub trait Headed {
    /// The header (empty fields where the message has none).
    fn head(&self) -> &ChunkHeader;
    /// The header, created where the message has none.
    fn head_mut(&mut self) -> &mut ChunkHeader;
}

impl Headed for TrajectoryChunk {
    fn head(&self) -> &ChunkHeader {
        self.header.as_ref().unwrap_or(&NO_HEADER)
    }
    fn head_mut(&mut self) -> &mut ChunkHeader {
        self.header.get_or_insert_with(ChunkHeader::default)
    }
}

impl Headed for DaggerChunk {
    fn head(&self) -> &ChunkHeader {
        self.header.as_ref().unwrap_or(&NO_HEADER)
    }
    fn head_mut(&mut self) -> &mut ChunkHeader {
        self.header.get_or_insert_with(ChunkHeader::default)
    }
}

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

/// zenoh key on which actor `actor` of job `job` publishes what its env 0 does (`EnvView`).
pub fn view_key(job: &str, actor: &str) -> String {
    format!("vms/{job}/view/{actor}")
}

/// zenoh key expression matching every actor's view of job `job`.
pub fn view_key_all(job: &str) -> String {
    format!("vms/{job}/view/*")
}

/// zenoh key (publisher and queryable) of job `job`'s policy weights.
pub fn policy_key(job: &str) -> String {
    format!("vms/{job}/policy")
}
