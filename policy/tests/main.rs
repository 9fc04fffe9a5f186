//! The integration tests of `policy/` as one test binary (one link step instead of one per file):
//! each file beside this one is a module. Run one file's tests with
//! `cargo test -p vms-policy --test policy MODULE::`.

mod fused;
mod networks;
