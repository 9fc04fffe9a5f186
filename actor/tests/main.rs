//! The integration tests of `actor/` as one test binary (one link step instead of one per file):
//! each file beside this one is a module. Run one file's tests with
//! `cargo test -p vms-actor --test actor MODULE::`.

mod evaluate;
mod export;
mod obs_spec;
mod screen;
mod view;
