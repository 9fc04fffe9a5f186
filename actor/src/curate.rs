//! The static half of curation on loaded references: each candidate clip either passes the
//! static filters (`vms_motion::curate`) and goes on to the oracle, or is excluded with its
//! place in the clip list. Shared by `vms curate` and the actors' `CURATE_DATASET` units.

use vms_config::curate::{Exclusion, StaticFilters};
use vms_robot::Robot;
use vms_sim::env::Reference;

/// Splits `candidates` (indices into `refs`) into those that pass `filters` and the
/// exclusions of the others. A candidate that passes the per-clip filters is still excluded as
/// a `near_duplicate` when it repeats an earlier clip of `refs` (lower index) that passes them:
/// every shard of a job decides the same, whichever clips it screens.
pub fn screen(
    refs: &[Reference],
    candidates: impl IntoIterator<Item = usize>,
    robot: &Robot,
    filters: &StaticFilters,
) -> (Vec<usize>, Vec<Exclusion>) {
    let check = |i: usize| vms_motion::curate::check(&refs[i].clip, &refs[i].track, robot, filters);
    let near_on = filters.near_duplicate_q_rad >= 0.0 && filters.near_duplicate_root_m >= 0.0;
    // Which clips pass the per-clip filters, computed once where the near-duplicate check
    // needs the earlier ones.
    let mut passes: Vec<Option<bool>> = vec![None; refs.len()];
    let mut pass = Vec::new();
    let mut excluded = Vec::new();
    for i in candidates {
        if let Some(ex) = check(i) {
            excluded.push(Exclusion { index: i, ..ex });
            passes[i] = Some(false);
            continue;
        }
        passes[i] = Some(true);
        let repeat = near_on
            .then(|| {
                (0..i).find_map(|j| {
                    let s = vms_motion::similarity::near_duplicate(
                        &refs[i].clip,
                        &refs[j].clip,
                        filters.near_duplicate_q_rad,
                        filters.near_duplicate_root_m,
                    )?;
                    let ok = *passes[j].get_or_insert_with(|| check(j).is_none());
                    ok.then_some((j, s))
                })
            })
            .flatten();
        match repeat {
            Some((j, s)) => excluded.push(Exclusion {
                clip: refs[i].clip.name.clone(),
                index: i,
                reason: "near_duplicate".into(),
                value: s.rms_q_rad,
                threshold: filters.near_duplicate_q_rad,
                message: format!("repeats clip {j} `{}`: {s}", refs[j].clip.name),
            }),
            None => pass.push(i),
        }
    }
    (pass, excluded)
}
