//! The integration tests of `cli/` as one test binary (one link step instead of one per file):
//! each file beside this one is a module. Run one file's tests with
//! `cargo test -p vms --test cli MODULE::`.

mod cli;
mod sim2sim;
mod view;
