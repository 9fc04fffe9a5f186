//! Rollout workers. [`collect`] turns an environment batch and a policy into a
//! [`vms_proto::TrajectoryChunk`] and [`dagger`] into a `DaggerChunk` — the one path by which
//! experience reaches the learner; [`acting`] builds either for a unit (one seed rule), driven
//! in process by `vms train`/`vms distill` and over zenoh by [`worker`], the stateless actor
//! process (lease a unit, follow the job's policy weights, publish chunks; the lifecycle is
//! `vms_worker`'s). [`motions`] resolves a job's motion entries; [`eval_unit`], [`evaluate`]
//! and [`curate`] are the evaluation and curation side.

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
pub mod obs_spec;
pub mod teachers;
pub mod weights;
pub mod worker;

pub use collect::Collector;
pub use environment::{Environment, SimEnv, StepBatch};
pub use error::ActorError;
