//! The integration tests of `learner/` as one test binary (one link step instead of one per file):
//! each file beside this one is a module. Run one file's tests with
//! `cargo test -p vms-learner --test learner MODULE::`.

mod backprop;
mod distill;
mod encoder;
mod learning;
mod ppo;
