//! Evaluation results as plain data (paper §IV, Table I): what one rollout measured, what one
//! clip's rollouts measured, and the report over clips. The actor computes [`RolloutStats`]; the
//! report is derived from them alone, so the coordinator merges the shards of an `EVALUATE` job
//! with this crate and no simulator.
//!
//! Counting (written once here, used everywhere):
//! - a rollout starts at frame 0 of its clip and runs to the clip's last frame F−1 unless it is
//!   terminated first; it is **successful** when it reaches the last frame without a fall (the
//!   training falls: pelvis height, tilt, end-effector height), the paper's "completes the
//!   entire sequence"; it is **strictly successful** when it is successful and the mean world-frame
//!   keybody deviation mean_k ‖p^K − p^K_ref‖ never exceeded [`STRICT_KEYBODY_DEV_M`] (PHC's
//!   criterion: drift counts there);
//! - after policy step k the robot is compared with reference frame k (k = 1 … F−1; the reset
//!   state at frame 0 is not scored, it is the reference itself up to the RSI noise);
//! - a failed rollout's errors count up to and including the step that terminated it (the
//!   paper reports success and errors side by side; the frames after a fall have no robot state
//!   to compare);
//! - a clip's error mean is the mean over every scored frame of its rollouts, its std the std
//!   over rollouts of each rollout's mean (Table I's "mean ± std" over sampled rollouts);
//! - the aggregate over clips likewise: the mean over every scored frame of every rollout of
//!   every clip, the std over all rollouts.

use serde::{Deserialize, Serialize};

/// The strict success criterion's bound on the mean world-frame keybody deviation [m] (PHC).
pub const STRICT_KEYBODY_DEV_M: f64 = 0.5;

/// Sums of the per-frame tracking errors of one rollout.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ErrorSums {
    /// Σ E_mpkpe over scored frames [mm]: mean keybody position error relative to the root.
    pub mpkpe_mm: f64,
    /// Σ E_mpjpe [rad]: mean absolute joint position error.
    pub mpjpe_rad: f64,
    /// Σ E_pos [mm]: global root position error.
    pub pos_mm: f64,
    /// Σ E_vel [m/s]: root linear velocity error.
    pub vel_mps: f64,
}

impl ErrorSums {
    pub fn add(&mut self, o: &ErrorSums) {
        self.mpkpe_mm += o.mpkpe_mm;
        self.mpjpe_rad += o.mpjpe_rad;
        self.pos_mm += o.pos_mm;
        self.vel_mps += o.vel_mps;
    }
    fn scaled(&self, s: f64) -> [f64; 4] {
        [
            self.mpkpe_mm * s,
            self.mpjpe_rad * s,
            self.pos_mm * s,
            self.vel_mps * s,
        ]
    }
    pub fn is_finite(&self) -> bool {
        [self.mpkpe_mm, self.mpjpe_rad, self.pos_mm, self.vel_mps]
            .iter()
            .all(|x| x.is_finite())
    }
}

/// Which termination thresholds (`EnvConfig::termination`) a step exceeded; the step that ends
/// a failed rollout exceeds at least one, and can exceed several at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FallCauses {
    /// |z − z_ref| of the root beyond `root_height_dev`.
    pub root_height: bool,
    /// The z of the projected gravity farther than `tilt_dev` from the reference's.
    pub tilt: bool,
    /// `keybody = "world"`: a keybody farther than `keybody_dev` from its world reference.
    pub keybody: bool,
    /// `keybody = "end_effector_height"`: a hand's or ankle's height farther than
    /// `end_effector_height_dev` from its reference's.
    #[serde(default)]
    pub end_effector: bool,
    /// A non-finite root position: the simulation diverged.
    pub non_finite: bool,
}

impl FallCauses {
    /// Names of [`FallCauses::flags`], in order.
    pub const NAMES: [&'static str; 5] = [
        "root_height",
        "tilt",
        "keybody",
        "end_effector",
        "non_finite",
    ];

    /// [root_height, tilt, keybody, end_effector, non_finite] in [`FallCauses::NAMES`] order.
    pub fn flags(&self) -> [bool; 5] {
        [
            self.root_height,
            self.tilt,
            self.keybody,
            self.end_effector,
            self.non_finite,
        ]
    }

    /// Whether any threshold was exceeded (the episode terminates).
    pub fn any(&self) -> bool {
        self.root_height || self.tilt || self.keybody || self.end_effector || self.non_finite
    }
}

/// How many failed rollouts exceeded each termination threshold at the step that ended them
/// (a rollout can count under several).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TerminationCounts {
    /// Rollouts that did not complete their clip.
    pub failed: usize,
    pub root_height: usize,
    pub tilt: usize,
    pub keybody: usize,
    #[serde(default)]
    pub end_effector: usize,
    pub non_finite: usize,
}

impl TerminationCounts {
    /// Counts one rollout (nothing for a successful one).
    pub fn add(&mut self, r: &RolloutStats) {
        if r.success {
            return;
        }
        let c = &r.terminated_by;
        self.failed += 1;
        self.root_height += usize::from(c.root_height);
        self.tilt += usize::from(c.tilt);
        self.keybody += usize::from(c.keybody);
        self.end_effector += usize::from(c.end_effector);
        self.non_finite += usize::from(c.non_finite);
    }
}

/// One rollout of one clip.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RolloutStats {
    /// Scored frames (policy steps taken): F−1 for a successful rollout.
    pub frames: usize,
    pub success: bool,
    /// The episode seed (the rollout replays exactly from it).
    pub seed: u64,
    pub errors: ErrorSums,
    /// The thresholds the terminating step exceeded (none for a successful rollout).
    #[serde(default)]
    pub terminated_by: FallCauses,
    /// The largest mean world-frame keybody deviation mean_k ‖p^K − p^K_ref‖ over the scored
    /// frames [m] (the strict criterion's measure).
    #[serde(default)]
    pub max_keybody_dev_m: f64,
}

impl RolloutStats {
    /// Successful, and the mean keybody deviation never above [`STRICT_KEYBODY_DEV_M`].
    pub fn strict_success(&self) -> bool {
        self.success && self.max_keybody_dev_m <= STRICT_KEYBODY_DEV_M
    }
}

/// Every rollout of one clip (what an evaluation shard returns per clip).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ClipResult {
    pub name: String,
    /// Frames of the clip at 50 Hz.
    pub frames: usize,
    pub rollouts: Vec<RolloutStats>,
}

/// Mean and std of one error.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
}

/// The paper's metrics over a set of rollouts (one clip, or every clip).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Metrics {
    /// Fraction of rollouts that completed the whole sequence without a fall, in [0, 1].
    pub success_rate: f64,
    /// Fraction of rollouts that did so with the mean world-frame keybody deviation never above
    /// [`STRICT_KEYBODY_DEV_M`] (PHC's criterion), in [0, 1].
    #[serde(default)]
    pub success_rate_strict: f64,
    pub e_mpkpe_mm: f64,
    pub e_mpkpe_mm_std: f64,
    pub e_mpjpe_rad: f64,
    pub e_mpjpe_rad_std: f64,
    pub e_pos_mm: f64,
    pub e_pos_mm_std: f64,
    pub e_vel_mps: f64,
    pub e_vel_mps_std: f64,
    pub rollouts: usize,
    /// Scored frames over every rollout.
    pub scored_frames: usize,
    /// What ended the failed rollouts.
    #[serde(default)]
    pub terminations: TerminationCounts,
}

impl Metrics {
    /// The metrics of `rollouts` (see the module comment for how they count).
    pub fn of<'a>(rollouts: impl IntoIterator<Item = &'a RolloutStats>) -> Metrics {
        let rollouts: Vec<&RolloutStats> = rollouts.into_iter().collect();
        let n = rollouts.len();
        let mut total = ErrorSums::default();
        let mut frames = 0usize;
        let mut successes = 0usize;
        let mut strict = 0usize;
        let mut terminations = TerminationCounts::default();
        // Per-rollout means (rollouts without a scored frame have none).
        let mut means: Vec<[f64; 4]> = Vec::with_capacity(n);
        for r in &rollouts {
            total.add(&r.errors);
            frames += r.frames;
            successes += usize::from(r.success);
            strict += usize::from(r.strict_success());
            terminations.add(r);
            if r.frames > 0 {
                means.push(r.errors.scaled(1.0 / r.frames as f64));
            }
        }
        let mean = if frames > 0 {
            total.scaled(1.0 / frames as f64)
        } else {
            [0.0; 4]
        };
        let mut std = [0.0; 4];
        if means.len() > 1 {
            for (j, s) in std.iter_mut().enumerate() {
                let m = means.iter().map(|x| x[j]).sum::<f64>() / means.len() as f64;
                let var = means.iter().map(|x| (x[j] - m).powi(2)).sum::<f64>()
                    / (means.len() - 1) as f64;
                *s = var.sqrt();
            }
        }
        Metrics {
            success_rate: if n > 0 {
                successes as f64 / n as f64
            } else {
                0.0
            },
            success_rate_strict: if n > 0 { strict as f64 / n as f64 } else { 0.0 },
            e_mpkpe_mm: mean[0],
            e_mpkpe_mm_std: std[0],
            e_mpjpe_rad: mean[1],
            e_mpjpe_rad_std: std[1],
            e_pos_mm: mean[2],
            e_pos_mm_std: std[2],
            e_vel_mps: mean[3],
            e_vel_mps_std: std[3],
            rollouts: n,
            scored_frames: frames,
            terminations,
        }
    }
}

/// One clip's line of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClipReport {
    pub name: String,
    pub frames: usize,
    /// Duration of the clip [s] at 50 Hz.
    pub duration_s: f64,
    #[serde(flatten)]
    pub metrics: Metrics,
}

/// The evaluation report (`vms eval --json`, the `EVALUATE` job's `eval.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    #[serde(flatten)]
    pub header: EvalHeader,
    /// The aggregate over every clip.
    #[serde(flatten)]
    pub metrics: Metrics,
    pub clips: Vec<ClipReport>,
}

/// Policy rate of every clip [Hz] (motions are resampled to it on import).
pub const EVAL_RATE_HZ: f64 = 50.0;

impl EvalReport {
    /// The report of `clips` (in the order given).
    pub fn new(header: EvalHeader, clips: &[ClipResult]) -> EvalReport {
        let all = Metrics::of(clips.iter().flat_map(|c| c.rollouts.iter()));
        EvalReport {
            header,
            metrics: all,
            clips: clips
                .iter()
                .map(|c| ClipReport {
                    name: c.name.clone(),
                    frames: c.frames,
                    duration_s: c.frames.saturating_sub(1) as f64 / EVAL_RATE_HZ,
                    metrics: Metrics::of(&c.rollouts),
                })
                .collect(),
        }
    }
}

impl Metrics {
    /// `success %, strict success %, E_mpkpe mm, E_mpjpe rad, E_pos mm, E_vel m/s` as Table I
    /// cells (mean ± std).
    pub fn table_cells(&self) -> [String; 6] {
        [
            format!("{:.1}", 100.0 * self.success_rate),
            format!("{:.1}", 100.0 * self.success_rate_strict),
            format!("{:.1} ± {:.1}", self.e_mpkpe_mm, self.e_mpkpe_mm_std),
            format!("{:.3} ± {:.3}", self.e_mpjpe_rad, self.e_mpjpe_rad_std),
            format!("{:.1} ± {:.1}", self.e_pos_mm, self.e_pos_mm_std),
            format!("{:.3} ± {:.3}", self.e_vel_mps, self.e_vel_mps_std),
        ]
    }
}

impl EvalReport {
    /// A Markdown table shaped like the paper's Table I: the aggregate row, then one per clip.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "Checkpoint `{}` (policy version {}, {}), {} rollout(s) per clip, randomization {}, seed {}.\n\n\
             | clip | frames | Succ. (%) ↑ | Strict succ. (%) ↑ | E_mpkpe (mm) ↓ | E_mpjpe (rad) ↓ | E_pos (mm) ↓ | E_vel (m/s) ↓ |\n\
             |---|---:|---:|---:|---:|---:|---:|---:|\n",
            self.header.checkpoint,
            self.header.policy_version,
            self.header.policy_kind,
            self.header.rollouts_per_clip,
            if self.header.randomize { "on" } else { "off" },
            self.header.seed
        );
        let row = |name: &str, frames: usize, m: &Metrics| {
            let c = m.table_cells();
            format!(
                "| {name} | {frames} | {} | {} | {} | {} | {} | {} |\n",
                c[0], c[1], c[2], c[3], c[4], c[5]
            )
        };
        let frames: usize = self.clips.iter().map(|c| c.frames).sum();
        s += &row(
            &format!("**all {} clips**", self.clips.len()),
            frames,
            &self.metrics,
        );
        for c in &self.clips {
            s += &row(&c.name, c.frames, &c.metrics);
        }
        let t = &self.metrics.terminations;
        s += &format!(
            "\nThresholds exceeded by the step that ended each of the {} failed rollout(s) \
             (one can exceed several): root height {}, tilt {}, end-effector height {}, keybody {}, non-finite state {}. \
             Strict success: no fall and the mean world-frame keybody deviation never above {} m.\n",
            t.failed, t.root_height, t.tilt, t.end_effector, t.keybody, t.non_finite, STRICT_KEYBODY_DEV_M
        );
        s
    }

    /// One CSV row per clip (header first).
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "clip,frames,duration_s,rollouts,success_rate,success_rate_strict,e_mpkpe_mm,e_mpkpe_mm_std,e_mpjpe_rad,e_mpjpe_rad_std,e_pos_mm,e_pos_mm_std,e_vel_mps,e_vel_mps_std,\
             terminated_root_height,terminated_tilt,terminated_end_effector,terminated_keybody,terminated_non_finite\n",
        );
        for c in &self.clips {
            let m = &c.metrics;
            // Names come from files: quote them for CSV.
            s += &format!(
                "\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                c.name.replace('"', "\"\""),
                c.frames,
                c.duration_s,
                m.rollouts,
                m.success_rate,
                m.success_rate_strict,
                m.e_mpkpe_mm,
                m.e_mpkpe_mm_std,
                m.e_mpjpe_rad,
                m.e_mpjpe_rad_std,
                m.e_pos_mm,
                m.e_pos_mm_std,
                m.e_vel_mps,
                m.e_vel_mps_std,
                m.terminations.root_height,
                m.terminations.tilt,
                m.terminations.end_effector,
                m.terminations.keybody,
                m.terminations.non_finite
            );
        }
        s
    }
}

/// What a report says about how it was made.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct EvalHeader {
    /// The checkpoint evaluated (as given).
    pub checkpoint: String,
    /// Its policy version.
    pub policy_version: u64,
    /// `teacher`, `student`, or `replay` (the reference itself).
    pub policy_kind: String,
    /// Rollouts per clip.
    pub rollouts_per_clip: usize,
    /// Whether domain randomization, pushes and RSI noise were on.
    pub randomize: bool,
    pub seed: u64,
}

/// The report's keys of the paper's metrics (top level and per clip; each error also with
/// `_std`).
pub const METRIC_KEYS: [&str; 6] = [
    "success_rate",
    "success_rate_strict",
    "e_mpkpe_mm",
    "e_mpjpe_rad",
    "e_pos_mm",
    "e_vel_mps",
];

/// The config of an `EVALUATE` or `CURATE_DATASET` job, as the coordinator stores it and every
/// actor of the job reads it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalJob {
    /// `JOB_ID/model_N` (a checkpoint artifact) or a checkpoint path the actors can read.
    pub checkpoint: String,
    /// The clips (empty: the checkpoint's training motions).
    pub motions: Vec<String>,
    pub rollouts: usize,
    pub randomize: bool,
    pub seed: u64,
    /// Set for `CURATE_DATASET`.
    pub curate: Option<crate::curate::CurateJob>,
}

/// The result of one shard of an `EVALUATE` (or `CURATE_DATASET`) job, as an actor uploads it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalShard {
    pub header: EvalHeader,
    /// Index of each clip in the job's full clip list (shards interleave: clip i is in shard
    /// i mod units), so that merged reports keep the input order.
    pub indices: Vec<usize>,
    pub clips: Vec<ClipResult>,
    /// Clips of the shard the static filters excluded (curation; not evaluated).
    #[serde(default)]
    pub excluded: Vec<crate::curate::Exclusion>,
}

/// Merges the shards of a job into one report in the input's clip order.
pub fn merge_shards(shards: &[EvalShard]) -> Option<EvalReport> {
    let header = shards.first()?.header.clone();
    let mut all: Vec<(usize, &ClipResult)> = shards
        .iter()
        .flat_map(|s| s.indices.iter().copied().zip(s.clips.iter()))
        .collect();
    all.sort_by_key(|(i, _)| *i);
    let clips: Vec<ClipResult> = all.into_iter().map(|(_, c)| c.clone()).collect();
    Some(EvalReport::new(header, &clips))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(frames: usize, success: bool, per_frame: [f64; 4]) -> RolloutStats {
        let f = frames as f64;
        RolloutStats {
            frames,
            success,
            seed: 0,
            errors: ErrorSums {
                mpkpe_mm: per_frame[0] * f,
                mpjpe_rad: per_frame[1] * f,
                pos_mm: per_frame[2] * f,
                vel_mps: per_frame[3] * f,
            },
            // A failed rollout here fell by its root height.
            terminated_by: FallCauses {
                root_height: !success,
                ..FallCauses::default()
            },
            max_keybody_dev_m: 0.1,
        }
    }

    #[test]
    fn strict_success_also_needs_the_keybodies_within_half_a_metre() {
        let ok = r(10, true, [0.0; 4]);
        let drifted = RolloutStats {
            max_keybody_dev_m: 0.51,
            ..ok
        };
        let fell = RolloutStats {
            max_keybody_dev_m: 0.0,
            ..r(3, false, [0.0; 4])
        };
        assert!(ok.strict_success() && !drifted.strict_success() && !fell.strict_success());
        let m = Metrics::of(&[ok, drifted, fell, ok]);
        assert_eq!(m.success_rate, 0.75);
        assert_eq!(m.success_rate_strict, 0.5);
        let clips = [ClipResult {
            name: "c".into(),
            frames: 11,
            rollouts: vec![ok, drifted],
        }];
        let rep = EvalReport::new(EvalHeader::default(), &clips);
        let j = serde_json::to_value(&rep).unwrap();
        assert_eq!(j["success_rate_strict"], 0.5);
        assert_eq!(j["clips"][0]["success_rate_strict"], 0.5);
        assert!(rep
            .markdown()
            .contains("| **all 1 clips** | 11 | 100.0 | 50.0 |"));
        let csv = rep.csv();
        let row = csv.lines().nth(1).unwrap();
        assert!(row.starts_with("\"c\",11,0.2,2,1,0.5,"), "{row}");
    }

    #[test]
    fn terminations_count_failed_rollouts_under_every_threshold_they_exceeded() {
        let fell = |c: FallCauses| RolloutStats {
            frames: 3,
            terminated_by: c,
            ..Default::default()
        };
        let rs = [
            r(10, true, [0.0; 4]),
            fell(FallCauses {
                root_height: true,
                tilt: true,
                ..FallCauses::default()
            }),
            fell(FallCauses {
                keybody: true,
                end_effector: true,
                ..FallCauses::default()
            }),
            fell(FallCauses {
                non_finite: true,
                ..FallCauses::default()
            }),
        ];
        let t = Metrics::of(&rs).terminations;
        assert_eq!(
            t,
            TerminationCounts {
                failed: 3,
                root_height: 1,
                tilt: 1,
                keybody: 1,
                end_effector: 1,
                non_finite: 1
            }
        );
        // The report carries them in JSON, the CSV and the Markdown summary.
        let clips = [ClipResult {
            name: "c".into(),
            frames: 11,
            rollouts: rs.to_vec(),
        }];
        let rep = EvalReport::new(EvalHeader::default(), &clips);
        let j = serde_json::to_value(&rep).unwrap();
        assert_eq!(j["terminations"]["failed"], 3);
        assert_eq!(j["clips"][0]["terminations"]["tilt"], 1);
        let csv = rep.csv();
        let (head, row) = csv.trim_end().split_once('\n').unwrap();
        assert!(head.ends_with(
            "terminated_root_height,terminated_tilt,terminated_end_effector,terminated_keybody,terminated_non_finite"
        ));
        assert!(row.ends_with(",1,1,1,1,1"), "{row}");
        assert!(rep
            .markdown()
            .contains("3 failed rollout(s) (one can exceed several): root height 1, tilt 1, end-effector height 1, keybody 1, non-finite state 1"));
        // Reports and shards written before the counts existed still read (as zero).
        let mut old = j.clone();
        old.as_object_mut().unwrap().remove("terminations");
        old["clips"][0]
            .as_object_mut()
            .unwrap()
            .remove("terminations");
        let back: EvalReport = serde_json::from_value(old).unwrap();
        assert_eq!(back.metrics.terminations, TerminationCounts::default());
        let shard = serde_json::json!({
            "header": EvalHeader::default(),
            "indices": [0],
            "clips": [{"name": "c", "frames": 3, "rollouts": [
                {"frames": 2, "success": false, "seed": 1, "errors": ErrorSums::default()}
            ]}]
        });
        let shard: EvalShard = serde_json::from_value(shard).unwrap();
        assert_eq!(
            shard.clips[0].rollouts[0].terminated_by,
            FallCauses::default()
        );
    }

    #[test]
    fn metrics_weight_frames_and_take_std_over_rollouts() {
        // Two rollouts: 10 frames at 20 mm, 30 frames at 40 mm (the second failed).
        let rs = [
            r(10, true, [20.0, 0.1, 100.0, 0.2]),
            r(30, false, [40.0, 0.3, 300.0, 0.4]),
        ];
        let m = Metrics::of(&rs);
        assert_eq!(m.success_rate, 0.5);
        assert_eq!(m.rollouts, 2);
        assert_eq!(m.scored_frames, 40);
        // Frame-weighted: (10·20 + 30·40) / 40 = 35.
        assert!((m.e_mpkpe_mm - 35.0).abs() < 1e-12);
        assert!((m.e_mpjpe_rad - 0.25).abs() < 1e-12);
        assert!((m.e_pos_mm - 250.0).abs() < 1e-9);
        assert!((m.e_vel_mps - 0.35).abs() < 1e-12);
        // Sample std of the rollout means {20, 40}: √200.
        assert!((m.e_mpkpe_mm_std - 200f64.sqrt()).abs() < 1e-9);
        assert!((m.e_pos_mm_std - 20000f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn a_single_rollout_has_zero_std_and_empty_sets_are_zero() {
        let m = Metrics::of(&[r(5, true, [1.0, 2.0, 3.0, 4.0])]);
        assert_eq!(m.e_mpkpe_mm_std, 0.0);
        assert!((m.e_vel_mps - 4.0).abs() < 1e-12);
        let e = Metrics::of(&[]);
        assert_eq!(e.success_rate, 0.0);
        assert_eq!(e.scored_frames, 0);
        // A rollout terminated at once scores no frame: it counts for success, not errors.
        let m = Metrics::of(&[r(0, false, [0.0; 4]), r(4, true, [8.0, 0.0, 0.0, 0.0])]);
        assert_eq!(m.success_rate, 0.5);
        assert!((m.e_mpkpe_mm - 8.0).abs() < 1e-12);
        assert_eq!(m.e_mpkpe_mm_std, 0.0);
    }

    #[test]
    fn shards_merge_in_input_order_with_the_aggregate_of_all() {
        let clip = |name: &str, e: f64, ok: bool| ClipResult {
            name: name.into(),
            frames: 11,
            rollouts: vec![r(10, ok, [e, 0.0, 0.0, 0.0])],
        };
        let h = EvalHeader {
            checkpoint: "c".into(),
            rollouts_per_clip: 1,
            ..Default::default()
        };
        let s0 = EvalShard {
            header: h.clone(),
            indices: vec![0, 2],
            clips: vec![clip("a", 10.0, true), clip("c", 30.0, false)],
            excluded: vec![],
        };
        let s1 = EvalShard {
            header: h,
            indices: vec![1],
            clips: vec![clip("b", 20.0, true)],
            excluded: vec![],
        };
        let rep = merge_shards(&[s1, s0]).unwrap();
        let names: Vec<&str> = rep.clips.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["a", "b", "c"]);
        assert!((rep.metrics.e_mpkpe_mm - 20.0).abs() < 1e-12);
        assert!((rep.metrics.success_rate - 2.0 / 3.0).abs() < 1e-12);
        assert!((rep.clips[0].duration_s - 0.2).abs() < 1e-12);
        // The JSON carries the exact keys at the top level and per clip.
        let v = serde_json::to_value(&rep).unwrap();
        for k in METRIC_KEYS.iter().chain(&["clips", "checkpoint"]) {
            assert!(v.get(k).is_some(), "missing key {k}");
        }
        for k in ["name", "frames", "success_rate", "e_mpkpe_mm", "e_vel_mps"] {
            assert!(v["clips"][0].get(k).is_some(), "missing clip key {k}");
        }
        assert!(merge_shards(&[]).is_none());
        let md = rep.markdown();
        assert!(
            md.contains("| **all 3 clips** | 33 | 66.7 | 66.7 | 20.0 ± 10.0 |"),
            "{md}"
        );
        assert!(md.contains("| c | 11 | 0.0 | 0.0 | 30.0 ± 0.0 |"), "{md}");
        let csv = rep.csv();
        assert_eq!(csv.lines().count(), 4);
        assert!(
            csv.lines()
                .nth(2)
                .unwrap()
                .starts_with("\"b\",11,0.2,1,1,1,20,"),
            "{csv}"
        );
    }
}
