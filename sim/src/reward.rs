//! Rewards (paper Table II). Tracking terms are exp(−err/σ); the hybrid objective tracks the
//! global root (position, velocity, rotation) and the root-relative keybodies (position,
//! rotation) plus keybody velocities. In `Segment` mode (the paper) the root-position and
//! keybody-position terms take the minimum discrepancy over the reference window τ ∈ [0, H]:
//! r = exp(−min_τ d(x_t, x^ref_{t+τ}) / σ). `Stepwise` uses τ = 0 only; `Global` aligns every
//! keybody to its global (world-frame) target, step-wise. Regularizers are penalties with
//! negative weights. Every term is reported, not just the sum.

use serde::Serialize;
use vms_robot::G1_DOF;

use crate::state::KinState;

pub use vms_config::{RewardConfig, TrackingMode};

/// Inputs of the regularizers at one policy step.
#[derive(Debug, Clone, PartialEq)]
pub struct RegInputs<'a> {
    pub action: &'a [f64; G1_DOF],
    pub last_action: &'a [f64; G1_DOF],
    /// Applied torques τ (last physics step) [N m].
    pub torques: &'a [f64; G1_DOF],
    pub effort: &'a [f64; G1_DOF],
    pub lower: &'a [f64; G1_DOF],
    pub upper: &'a [f64; G1_DOF],
    /// Joint accelerations q̈ [rad/s²].
    pub q_acc: &'a [f64; G1_DOF],
    /// Horizontal foot velocities [m/s] and contact flags.
    pub foot_vel_xy: [f64; 2],
    pub foot_contact: [bool; 2],
}

/// Term values before weighting: tracking terms in (0, 1], penalties ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RewardTerms {
    pub root_pos: f64,
    pub root_vel: f64,
    pub root_rot: f64,
    pub keybody_pos: f64,
    pub keybody_vel: f64,
    pub keybody_rot: f64,
    pub action_rate: f64,
    pub feet_slip: f64,
    pub torque_limits: f64,
    pub joint_limits: f64,
    pub joint_vel: f64,
    pub joint_acc: f64,
}

impl RewardTerms {
    pub const NAMES: [&'static str; 12] = [
        "root_pos",
        "root_vel",
        "root_rot",
        "keybody_pos",
        "keybody_vel",
        "keybody_rot",
        "action_rate",
        "feet_slip",
        "torque_limits",
        "joint_limits",
        "joint_vel",
        "joint_acc",
    ];
    pub fn values(&self) -> [f64; 12] {
        [
            self.root_pos,
            self.root_vel,
            self.root_rot,
            self.keybody_pos,
            self.keybody_vel,
            self.keybody_rot,
            self.action_rate,
            self.feet_slip,
            self.torque_limits,
            self.joint_limits,
            self.joint_vel,
            self.joint_acc,
        ]
    }
    /// The tracking part Σ_{w_i > 0} w_i · term_i (unscaled by Δt).
    pub fn tracking_total(&self, c: &RewardConfig) -> f64 {
        let mut d = *self;
        d.action_rate = 0.0;
        d.feet_slip = 0.0;
        d.torque_limits = 0.0;
        d.joint_limits = 0.0;
        d.joint_vel = 0.0;
        d.joint_acc = 0.0;
        d.total(c)
    }
    /// Σ w_i · term_i, with the penalties (w_i < 0) scaled by `c.penalty_scale` (the environment
    /// multiplies this by Δt when `c.scale_by_dt`).
    pub fn total(&self, c: &RewardConfig) -> f64 {
        let w = [
            c.w_root_pos,
            c.w_root_vel,
            c.w_root_rot,
            c.w_keybody_pos,
            c.w_keybody_vel,
            c.w_keybody_rot,
            c.w_action_rate,
            c.w_feet_slip,
            c.w_torque_limits,
            c.w_joint_limits,
            c.w_joint_vel,
            c.w_joint_acc,
        ];
        w.iter()
            .zip(self.values())
            .map(|(&w, v)| {
                if w < 0.0 {
                    c.penalty_scale * w * v
                } else {
                    w * v
                }
            })
            .sum()
    }
}

fn mean_sq(a: &[nalgebra::Vector3<f64>], b: &[nalgebra::Vector3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm_squared())
        .sum::<f64>()
        / a.len().max(1) as f64
}

/// Tracking terms of `robot` against the reference window `refs` (`refs[τ]` = frame t + τ,
/// τ = 0 … H; only `refs[0]` is used outside `Segment` mode).
pub fn tracking_terms(c: &RewardConfig, robot: &KinState, refs: &[KinState]) -> RewardTerms {
    let r0 = &refs[0];
    let window: &[KinState] = if c.mode == TrackingMode::Segment {
        refs
    } else {
        &refs[..1]
    };
    // d_global: root position deviation, min over the window.
    let root_pos_err = window
        .iter()
        .map(|r| (robot.root_pos - r.root_pos).norm_squared())
        .fold(f64::INFINITY, f64::min);
    // d_local: root-relative keybody positions (world positions in Global mode).
    let kb_pos_err = match c.mode {
        TrackingMode::Global => mean_sq(&robot.keybody_pos, &r0.keybody_pos),
        _ => window
            .iter()
            .map(|r| mean_sq(&robot.keybody_pos_local, &r.keybody_pos_local))
            .fold(f64::INFINITY, f64::min),
    };
    let root_rot_err = robot.root_rot.angle_to(&r0.root_rot).powi(2);
    let kb_rot_err = robot
        .keybody_rot_local
        .iter()
        .zip(&r0.keybody_rot_local)
        .map(|(a, b)| a.angle_to(b).powi(2))
        .sum::<f64>()
        / robot.keybody_rot_local.len().max(1) as f64;
    RewardTerms {
        root_pos: (-root_pos_err / c.sigma_root_pos).exp(),
        root_vel: (-(robot.root_lin_vel - r0.root_lin_vel).norm_squared() / c.sigma_root_vel).exp(),
        root_rot: (-root_rot_err / c.sigma_root_rot).exp(),
        keybody_pos: (-kb_pos_err / c.sigma_keybody_pos).exp(),
        keybody_vel: (-mean_sq(&robot.keybody_lin_vel, &r0.keybody_lin_vel) / c.sigma_keybody_vel)
            .exp(),
        keybody_rot: (-kb_rot_err / c.sigma_keybody_rot).exp(),
        ..Default::default()
    }
}

/// Adds the regularization penalties to `terms`.
pub fn regularizers(c: &RewardConfig, robot: &KinState, x: &RegInputs, terms: &mut RewardTerms) {
    terms.action_rate = x
        .action
        .iter()
        .zip(x.last_action)
        .map(|(a, b)| (a - b).powi(2))
        .sum();
    terms.feet_slip = (0..2)
        .filter(|&f| x.foot_contact[f])
        .map(|f| x.foot_vel_xy[f].powi(2))
        .sum();
    terms.torque_limits = x
        .torques
        .iter()
        .zip(x.effort)
        .map(|(t, e)| (t.abs() - c.soft_torque_limit * e).max(0.0))
        .sum();
    terms.joint_limits = (0..G1_DOF)
        .map(|j| {
            let mid = 0.5 * (x.lower[j] + x.upper[j]);
            let half = 0.5 * (x.upper[j] - x.lower[j]) * c.soft_joint_limit;
            (robot.q[j] - (mid + half)).max(0.0) + ((mid - half) - robot.q[j]).max(0.0)
        })
        .sum();
    terms.joint_vel = robot.q_vel.iter().map(|v| v * v).sum();
    terms.joint_acc = x.q_acc.iter().map(|a| a * a).sum();
}
