//! Explicit PD actuation: τ = s · clip(kp (q* − q) − kd q̇, ±τ_max), applied at every physics
//! step, with q* = q_default + scale · a held over the policy step.

use vms_robot::{Robot, G1_DOF};

/// PD gains per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// kp [N m/rad].
    pub kp: [f64; G1_DOF],
    /// kd [N m s/rad].
    pub kd: [f64; G1_DOF],
}

impl Gains {
    /// The robot config's (training) gains.
    pub fn from_robot(robot: &Robot) -> Gains {
        Gains {
            kp: std::array::from_fn(|i| robot.config.joint[i].kp),
            kd: std::array::from_fn(|i| robot.config.joint[i].kd),
        }
    }
    pub fn scaled(mut self, s: f64) -> Gains {
        self.kp.iter_mut().for_each(|k| *k *= s);
        self.kd.iter_mut().for_each(|k| *k *= s);
        self
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct PdController {
    pub gains: Gains,
    /// Effort limits τ_max [N m].
    pub effort: [f64; G1_DOF],
    /// Motor strength s (randomized in [0.9, 1.1]).
    pub strength: [f64; G1_DOF],
}

impl PdController {
    pub fn new(robot: &Robot, gains: Gains) -> PdController {
        PdController {
            gains,
            effort: std::array::from_fn(|i| robot.model.dof_joint(i).limit.effort),
            strength: [1.0; G1_DOF],
        }
    }

    /// Joint torques for target q*, position q and velocity q̇.
    pub fn torques(
        &self,
        target: &[f64; G1_DOF],
        q: &[f64; G1_DOF],
        qd: &[f64; G1_DOF],
    ) -> [f64; G1_DOF] {
        std::array::from_fn(|i| {
            let raw = self.gains.kp[i] * (target[i] - q[i]) - self.gains.kd[i] * qd[i];
            self.strength[i] * raw.clamp(-self.effort[i], self.effort[i])
        })
    }
}
