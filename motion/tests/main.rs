//! The integration tests of `motion/` as one test binary (one link step instead of one per file):
//! each file beside this one is a module. Run one file's tests with
//! `cargo test -p vms-motion --test motion MODULE::`.

mod builtin;
mod curate;
mod dataset;
mod floors;
mod hostile;
mod open;
mod pickle_fixtures;
mod readers;
mod resample;
mod validation;
