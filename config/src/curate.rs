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
    /// Near-duplicates (`vms_motion::similarity`): a clip whose joint angles and root
    /// positions are within these RMS distances of an earlier clip's that passed the other
    /// filters is excluded as a repeat of it [rad, m]; a negative value turns the filter off.
    pub near_duplicate_q_rad: f64,
    pub near_duplicate_root_m: f64,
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
            near_duplicate_q_rad: 0.05,
            near_duplicate_root_m: 0.05,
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
    /// `too_short`, `near_duplicate` or `oracle`.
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

/// What curation adds to an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurateJob {
    /// The source dataset artifact (`NAME` of `artifact:NAME`).
    pub source: String,
    /// The curated dataset artifact to write.
    pub output: String,
    pub min_success: f64,
    pub filters: StaticFilters,
}
