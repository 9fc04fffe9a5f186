//! The integration tests of `runtime/` as one test binary: each file beside this one is a module.
//! Run one file's tests with `cargo test -p vms-runtime --test runtime MODULE::`.

mod control;
mod unitree;
