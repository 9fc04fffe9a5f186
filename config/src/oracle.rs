//! The oracle's verdict in dataset curation (paper §III-A): from the evaluated clips, those the
//! oracle policy completed often enough stay; each other clip gets an exclusion.

use crate::curate::Exclusion;
use crate::eval::{ClipResult, Metrics};

/// The oracle's verdict on evaluated clips: the indices of those it completed in at least
/// `min_success` of their rollouts, and an exclusion for each of the others.
pub fn oracle_verdicts(
    indices: &[usize],
    clips: &[ClipResult],
    min_success: f64,
) -> (Vec<usize>, Vec<Exclusion>) {
    let mut kept = Vec::new();
    let mut excluded = Vec::new();
    for (&i, clip) in indices.iter().zip(clips) {
        let m = Metrics::of(&clip.rollouts);
        if m.success_rate + 1e-12 >= min_success {
            kept.push(i);
        } else {
            excluded.push(Exclusion {
                clip: clip.name.clone(),
                index: i,
                reason: "oracle".into(),
                value: m.success_rate,
                threshold: min_success,
                message: format!(
                    "the oracle completed {:.0} % of {} rollout(s) (E_mpkpe {:.1} mm), below {:.0} %",
                    100.0 * m.success_rate,
                    m.rollouts,
                    m.e_mpkpe_mm,
                    100.0 * min_success
                ),
            });
        }
    }
    (kept, excluded)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::RolloutStats;

    #[test]
    fn the_oracle_keeps_clips_at_or_above_min_success() {
        let clip = |name: &str, ok: &[bool]| ClipResult {
            name: name.into(),
            frames: 3,
            rollouts: ok
                .iter()
                .map(|&s| RolloutStats {
                    frames: 2,
                    success: s,
                    ..Default::default()
                })
                .collect(),
        };
        let clips = [
            clip("all", &[true, true]),
            clip("half", &[true, false]),
            clip("none", &[false, false]),
        ];
        let (kept, ex) = oracle_verdicts(&[4, 7, 9], &clips, 0.5);
        assert_eq!(kept, [4, 7]);
        assert_eq!(ex.len(), 1);
        assert_eq!(
            (ex[0].clip.as_str(), ex[0].reason.as_str()),
            ("none", "oracle")
        );
        assert_eq!((ex[0].value, ex[0].threshold), (0.0, 0.5));
        let (kept, ex) = oracle_verdicts(&[4, 7, 9], &clips, 1.0);
        assert_eq!(kept, [4]);
        assert_eq!(ex.len(), 2);
    }
}
