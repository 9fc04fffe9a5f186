//! The integration tests of `tests/` as one test binary (one link step instead of one per file):
//! each file beside this one is a module. Run one file's tests with
//! `cargo test -p vms-e2e --test e2e MODULE::`.

mod chaos;
mod curate;
mod distill;
mod metrics;
mod module_cycles;
mod multihost;
mod service;
mod tls;
mod view;
