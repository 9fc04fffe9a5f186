//! Dataset curation as plain data (paper §III-A): the static filters a clip must pass before the
//! oracle sees it, with their thresholds, what an excluded clip is reported with, and the config
//! of a `CURATE_DATASET` job. The filters run in vms-motion (`vms_motion::curate`).

use serde::{Deserialize, Serialize};

/// Thresholds of the static checks (the import warnings as filters). A clip is excluded when a
/// figure exceeds its threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StaticFilters {
    /// Largest excursion of any joint past its URDF limit [rad].
    pub joint_limit_rad: f64,
    /// Largest jump of the root position between consecutive 50 Hz frames [m] (a teleport).
    pub root_jump_m: f64,
    /// Largest jump of any joint angle between consecutive 50 Hz frames [rad].
    pub joint_jump_rad: f64,
    /// Most frames with a velocity spike (a joint faster than 1.5× its velocity limit, or the
    /// root faster than 10 m/s: `vms_motion::validate`'s import warning).
    pub velocity_spike_frames: usize,
    /// Deepest point of the body below the ground [m].
    pub ground_penetration_m: f64,
    /// Shortest clip [frames at 50 Hz]: a clip needs steps to be evaluated.
    pub min_frames: usize,
}

impl Default for StaticFilters {
    fn default() -> Self {
        StaticFilters {
            joint_limit_rad: 0.2,
            root_jump_m: 0.1,
            joint_jump_rad: 0.5,
            velocity_spike_frames: 5,
            ground_penetration_m: 0.05,
            min_frames: 10,
        }
    }
}

/// Why a clip is out of the curated set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Exclusion {
    pub clip: String,
    /// The clip's position in the source dataset (reports list exclusions in this order).
    #[serde(default)]
    pub index: usize,
    /// `joint_limit`, `root_jump`, `joint_jump`, `velocity_spike`, `ground_penetration`,
    /// `too_short` or `oracle`.
    pub reason: String,
    /// The measured figure and the threshold it broke (oracle: success rate and min_success).
    pub value: f64,
    pub threshold: f64,
    pub message: String,
}

/// The curation report (`curation_report.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurationReport {
    pub source: String,
    pub output: String,
    pub checkpoint: String,
    pub min_success: f64,
    pub filters: StaticFilters,
    pub clips_in: usize,
    pub clips_kept: usize,
    pub kept: Vec<String>,
    pub excluded: Vec<Exclusion>,
}

/// The oracle's verdict on evaluated clips: the indices of those it completed in at least
/// `min_success` of their rollouts, and an exclusion for each of the others.
pub fn oracle_verdicts(
    indices: &[usize],
    clips: &[crate::eval::ClipResult],
    min_success: f64,
) -> (Vec<usize>, Vec<Exclusion>) {
    let mut kept = Vec::new();
    let mut excluded = Vec::new();
    for (&i, clip) in indices.iter().zip(clips) {
        let m = crate::eval::Metrics::of(&clip.rollouts);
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
    use crate::eval::{ClipResult, RolloutStats};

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
