//! The assistive root wrench (issue 30's "first balance" lever, after HoST's annealed pulling
//! force and residual force control): a virtual spring–damper that pulls the pelvis toward the
//! reference root pose, so that an untrained policy is not felled before it has learned anything
//! about balance, and an annealing rule that takes it away as the policy learns.
//!
//! At every physics step the env applies, at the pelvis origin (world frame),
//! F = s · (k_p (p_ref − p) + k_d (v_ref − v)) and τ = s · (k_r log(r_ref r⁻¹) + d_r (ω_ref − ω)),
//! each clamped to its largest magnitude, toward the next reference frame (the one the policy
//! step is scored against). The assist scale s ∈ [0, s₀] is the learner's: it starts at s₀ and
//! follows the fraction f of recent episodes that ended by time-out (the clip's end, not a fall):
//! s ← s − δ if f > f_up (the policy manages: take help away), s ← s + δ if f < f_down (it is
//! overwhelmed: give some back), clamped to [0, s₀]. The rule is additive so that s reaches 0
//! exactly, where the robot stands on its own; s travels with the policy's weights to the
//! actors and is saved in checkpoints. Evaluation, export and deployment never assist.

use serde::{Deserialize, Serialize};

/// The spring–damper of the assist (`[env.assist]`), at scale s = 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AssistGains {
    /// k_p, root position stiffness [N/m].
    pub kp_pos: f64,
    /// k_d, root linear damping [N s/m].
    pub kd_pos: f64,
    /// k_r, root orientation stiffness [N m/rad].
    pub kp_rot: f64,
    /// d_r, root angular damping [N m s/rad].
    pub kd_rot: f64,
    /// Largest |F| [N] (the G1's weight is ≈ 340 N).
    pub max_force: f64,
    /// Largest |τ| [N m].
    pub max_torque: f64,
}

impl Default for AssistGains {
    fn default() -> Self {
        // About a 35 kg robot: ω_n ≈ 7.6 rad/s and ζ ≈ 0.6 for the position, a sag of 0.1 m
        // holds 60 % of its weight; the orientation spring rights a 0.2 rad tilt with 80 N m.
        AssistGains {
            kp_pos: 2000.0,
            kd_pos: 300.0,
            kp_rot: 400.0,
            kd_rot: 40.0,
            max_force: 500.0,
            max_torque: 150.0,
        }
    }
}

/// The annealing rule of the assist scale (`[runner.assist]`; off by default, s = 0): the
/// time-out–following scale of [`crate::annealed_scale`].
pub type AssistCurriculum = crate::AnnealedScale;

impl AssistGains {
    /// Checks the gains; the error names the field under `prefix` (`env.assist`).
    pub fn validate(&self, prefix: &str) -> Result<(), crate::ConfigError> {
        crate::annealed_scale::non_negative(
            prefix,
            &[
                ("kp_pos", self.kp_pos),
                ("kd_pos", self.kd_pos),
                ("kp_rot", self.kp_rot),
                ("kd_rot", self.kd_rot),
                ("max_force", self.max_force),
                ("max_torque", self.max_torque),
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_numbers_name_their_field() {
        let c = AssistCurriculum {
            timeout_down: 0.9,
            ..AssistCurriculum::default()
        };
        let e = c.validate("runner.assist").unwrap_err().to_string();
        assert!(e.contains("runner.assist.timeout_down"), "{e}");
        let g = AssistGains {
            kd_rot: f64::NAN,
            ..AssistGains::default()
        };
        let e = g.validate("env.assist").unwrap_err().to_string();
        assert!(e.contains("env.assist.kd_rot"), "{e}");
        assert!(AssistGains::default().validate("env.assist").is_ok());
        assert!(AssistCurriculum::default()
            .validate("runner.assist")
            .is_ok());
    }
}
