//! The static half of curation on loaded references: each candidate clip either passes the
//! static filters (`vms_motion::curate`) and goes on to the oracle, or is excluded with its
//! place in the clip list. Shared by `vms curate` and the actors' `CURATE_DATASET` units.

use vms_config::curate::{Exclusion, StaticFilters};
use vms_robot::Robot;
use vms_sim::env::Reference;

/// Splits `candidates` (indices into `refs`) into those that pass `filters` and the
/// exclusions of the others.
pub fn screen(
    refs: &[Reference],
    candidates: impl IntoIterator<Item = usize>,
    robot: &Robot,
    filters: &StaticFilters,
) -> (Vec<usize>, Vec<Exclusion>) {
    let mut pass = Vec::new();
    let mut excluded = Vec::new();
    for i in candidates {
        let r = &refs[i];
        match vms_motion::curate::check(&r.clip, &r.track, robot, filters) {
            Some(ex) => excluded.push(Exclusion { index: i, ..ex }),
            None => pass.push(i),
        }
    }
    (pass, excluded)
}
