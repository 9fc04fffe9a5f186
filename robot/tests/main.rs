//! The integration tests of `robot/` as one test binary (one link step instead of one per file):
//! each file beside this one is a module. Run one file's tests with
//! `cargo test -p vms-robot --test robot MODULE::`.

mod g1_model;
