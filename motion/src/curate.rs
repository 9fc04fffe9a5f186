//! The static filters of curation (paper §III-A: "static checks first"): the import warnings
//! as measured figures against thresholds (`vms_config::curate::StaticFilters`). A clip that
//! breaks one is excluded before any oracle rollout, with the first broken filter as its reason
//! (in the order below) and every broken one in its message.

use vms_config::curate::{Exclusion, StaticFilters};
use vms_robot::{Robot, G1_DOF};

use crate::clip::MotionClip;
use crate::track::MotionTrack;
use crate::validate::{ROOT_SPEED_SPIKE, VELOCITY_SPIKE_FACTOR};

/// The figures the filters look at.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StaticFigures {
    pub root_jump_m: f64,
    pub joint_jump_rad: f64,
    pub joint_limit_rad: f64,
    pub velocity_spike_frames: usize,
    pub ground_penetration_m: f64,
    pub frames: usize,
}

/// Measures a (50 Hz) clip.
pub fn figures(clip: &MotionClip, track: &MotionTrack, robot: &Robot) -> StaticFigures {
    let mut f = StaticFigures {
        frames: clip.frames(),
        ..Default::default()
    };
    for t in 1..clip.frames() {
        f.root_jump_m = f
            .root_jump_m
            .max((clip.root_pos[t] - clip.root_pos[t - 1]).norm());
        for j in 0..G1_DOF {
            f.joint_jump_rad = f
                .joint_jump_rad
                .max((clip.q[t][j] - clip.q[t - 1][j]).abs());
        }
    }
    let (lo, hi) = robot.joint_limits();
    for q in &clip.q {
        for j in 0..G1_DOF {
            f.joint_limit_rad = f.joint_limit_rad.max((lo[j] - q[j]).max(q[j] - hi[j]));
        }
    }
    let vlim: Vec<f64> = (0..G1_DOF)
        .map(|j| robot.model.dof_joint(j).limit.velocity)
        .collect();
    f.velocity_spike_frames = (0..clip.frames())
        .filter(|&t| {
            track.root_lin_vel[t].norm() > ROOT_SPEED_SPIKE
                || (0..G1_DOF).any(|j| track.q_vel[t][j].abs() > VELOCITY_SPIKE_FACTOR * vlim[j])
        })
        .count();
    f.ground_penetration_m = track.lowest_z.iter().fold(0.0f64, |d, &z| d.max(-z));
    f
}

/// The exclusion of a clip, if it breaks a filter (`index` 0: the caller knows the clip's place).
pub fn check(
    clip: &MotionClip,
    track: &MotionTrack,
    robot: &Robot,
    filters: &StaticFilters,
) -> Option<Exclusion> {
    let f = figures(clip, track, robot);
    let tests: [(&str, f64, f64, &str); 6] = [
        (
            "too_short",
            filters.min_frames as f64 - f.frames as f64,
            0.0,
            "frames short of the minimum",
        ),
        (
            "root_jump",
            f.root_jump_m,
            filters.root_jump_m,
            "m root jump between frames",
        ),
        (
            "joint_limit",
            f.joint_limit_rad,
            filters.joint_limit_rad,
            "rad past a joint limit",
        ),
        (
            "joint_jump",
            f.joint_jump_rad,
            filters.joint_jump_rad,
            "rad joint jump between frames",
        ),
        (
            "velocity_spike",
            f.velocity_spike_frames as f64,
            filters.velocity_spike_frames as f64,
            "frames with velocity spikes",
        ),
        (
            "ground_penetration",
            f.ground_penetration_m,
            filters.ground_penetration_m,
            "m below the ground",
        ),
    ];
    let broken: Vec<&(&str, f64, f64, &str)> = tests.iter().filter(|t| t.1 > t.2).collect();
    let first = broken.first()?;
    let message = broken
        .iter()
        .map(|(name, v, th, what)| format!("{name}: {v:.3} {what} (threshold {th})"))
        .collect::<Vec<_>>()
        .join("; ");
    Some(Exclusion {
        clip: clip.name.clone(),
        index: 0,
        reason: first.0.to_string(),
        value: if first.0 == "too_short" {
            f.frames as f64
        } else {
            first.1
        },
        threshold: if first.0 == "too_short" {
            filters.min_frames as f64
        } else {
            first.2
        },
        message,
    })
}
