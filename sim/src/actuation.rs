//! Explicit PD actuation: τ = clip(s · (kp (q* − q) − kd q̇), ±τ_max), applied at every physics
//! step, with q* = b + scale · a held over the policy step (scale per joint: [`action_scale`]). The motor strength s scales
//! the PD torque before the effort clamp (Table III): a stronger motor saturates earlier, never
//! beyond its effort limit.

use vms_config::ActionScale;
use vms_robot::{Robot, G1_DOF};

/// The fraction of a joint's effort limit a unit action asks for under `ActionScale::Effort`.
pub const EFFORT_ACTION_FRACTION: f64 = 0.25;

/// scale_j of the joint targets q*_j = b_j + scale_j · a_j [rad per unit action]: the robot's one
/// scale, or 0.25 · τmax_j / kp_j with the gains that actuate the joint.
pub fn action_scale(mode: ActionScale, robot: &Robot, gains: &Gains) -> [f64; G1_DOF] {
    match mode {
        ActionScale::Robot => [robot.config.action_scale; G1_DOF],
        ActionScale::Effort => std::array::from_fn(|j| {
            EFFORT_ACTION_FRACTION * robot.model.dof_joint(j).limit.effort / gains.kp[j]
        }),
    }
}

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
            (self.strength[i] * raw).clamp(-self.effort[i], self.effort[i])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motor_strength_scales_before_the_effort_clamp() {
        let robot = Robot::g1();
        let mut pd = PdController::new(robot, Gains::from_robot(robot));
        let (q, qd) = ([0.0; G1_DOF], [0.0; G1_DOF]);
        // Saturated: a 10 % stronger motor still stops at its effort limit.
        pd.strength = [1.1; G1_DOF];
        let tau = pd.torques(&[10.0; G1_DOF], &q, &qd);
        assert_eq!(tau, pd.effort);
        // Unsaturated: the torque is s times the PD torque.
        let small: [f64; G1_DOF] = std::array::from_fn(|i| 0.1 * pd.effort[i] / pd.gains.kp[i]);
        let tau = pd.torques(&small, &q, &qd);
        for i in 0..G1_DOF {
            let want = 1.1 * pd.gains.kp[i] * small[i];
            assert!(
                (tau[i] - want).abs() < 1e-9,
                "joint {i}: {} vs {want}",
                tau[i]
            );
        }
        // A weaker motor saturates later: 0.9 × a torque 5 % past the limit is within it.
        pd.strength = [0.9; G1_DOF];
        let over: [f64; G1_DOF] = std::array::from_fn(|i| 1.05 * pd.effort[i] / pd.gains.kp[i]);
        let tau = pd.torques(&over, &q, &qd);
        for (i, (t, e)) in tau.iter().zip(&pd.effort).enumerate() {
            assert!((t - 0.9 * 1.05 * e).abs() < 1e-9, "joint {i}");
        }
    }
}
