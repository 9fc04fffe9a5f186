//! The integration tests of `sim/` as one test binary (one link step instead of one per file):
//! each file beside this one is a module. Run one file's tests with
//! `cargo test -p vms-sim --test sim MODULE::`.

mod articulated;
mod env;
mod hold;
mod sensitivity;
mod world;
