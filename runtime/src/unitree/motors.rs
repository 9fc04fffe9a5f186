//! The G1's motor slots in the `unitree_hg` messages (Unitree's `G1JointIndex`: the 29 body
//! motors in the Unitree/MJCF joint order, `vms_robot::g1::G1_29_TO_23`) and how the 23
//! controlled joints map onto them: legs 0–11, waist 12–14, the arms' shoulders and elbows 15–18
//! and 22–25; the wrists (19–21, 26–28) are locked, held at q = 0.

use vms_robot::g1::{G1_29_TO_23, G1_JOINT_NAMES};
use vms_robot::{Robot, G1_DOF};

use crate::error::RuntimeError;

/// Body motor slots of the G1.
pub const G1_BODY_MOTORS: usize = 29;

/// Which motor slot drives each controlled joint, and which slots are held.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MotorMap {
    /// Slot of joint j (the robot model's joint order).
    pub slot: [usize; G1_DOF],
    /// Body slots no controlled joint uses (the wrists): held at q = 0.
    pub held: Vec<usize>,
}

impl MotorMap {
    /// The map of the G1; an error when the robot model's joints are not the G1's 23 in VMS's
    /// order (the slots are Unitree's for exactly those).
    pub fn g1(robot: &Robot) -> Result<MotorMap, RuntimeError> {
        let names: Vec<&str> = robot.config.joint.iter().map(|j| j.name.as_str()).collect();
        if names != G1_JOINT_NAMES {
            return Err(RuntimeError::Robot(format!(
                "the robot model's joints {names:?} are not the G1's 23 in VMS's order"
            )));
        }
        let slot = G1_29_TO_23;
        let held = (0..G1_BODY_MOTORS).filter(|s| !slot.contains(s)).collect();
        Ok(MotorMap { slot, held })
    }
}
