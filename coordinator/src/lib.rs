//! The VMS coordinator: a gRPC server (`vms.v1.Coordinator`, plus `grpc.health.v1.Health` and
//! server reflection) over a durable job store. Jobs, their specs, states, progress, work units,
//! leases, workers and artifact references live in SQLite ([`store`]), so a restart loses
//! nothing; artifacts live in an `object_store` ([`artifacts`]). It never links the simulator or
//! the networks: a job spec is validated with `vms-config` alone.

pub mod artifacts;
pub mod curation;
pub mod error;
pub mod metrics;
pub mod server;
pub mod service;
pub mod store;

pub use error::CoordinatorError;
pub use server::{serve, ServerConfig};
