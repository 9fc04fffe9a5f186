//! Rollout workers. [`collect`] turns an environment batch and a policy into a
//! [`vms_proto::TrajectoryChunk`] — the one path by which experience reaches the learner, in
//! `vms train` (in process) and in the service (over zenoh). [`motions`] resolves a job's motion
//! entries; [`service`] is the stateless actor process (register, lease a work unit, follow the
//! job's policy weights, publish chunks, heartbeat).

pub mod acting;
pub mod collect;
pub mod curate;
pub mod curation;
pub mod dagger;
pub mod environment;
pub mod error;
pub mod eval_run;
pub mod eval_unit;
pub mod evaluate;
pub mod experts;
pub mod export;
pub mod fetch;
pub mod loaded;
pub mod metrics;
pub mod motions;
pub mod service;
pub mod weights;

pub use collect::Collector;
pub use environment::{Environment, SimEnv, StepBatch};
pub use error::ActorError;
