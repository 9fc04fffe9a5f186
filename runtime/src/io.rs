//! What a robot gives and takes each control tick, behind one small trait: the state a G1's low
//! level reports (joint positions and velocities, the pelvis IMU's orientation and angular
//! velocity, and — in a simulator or with a state estimator — the root's position and linear
//! velocity) and the per-joint command its motor drivers track (q*, q̇*, kp, kd, τ_ff: Unitree's
//! `MotorCmd_` fields). Back ends: [`crate::SimRobot`] (the project's engine, in process).

use std::time::Duration;

use nalgebra::{UnitQuaternion, Vector3};
use vms_robot::G1_DOF;

use crate::error::RuntimeError;

/// One state report of the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// When it was measured, on the back end's clock (time since it started).
    pub stamp: Duration,
    /// Joint positions q [rad], the 23-DoF order.
    pub q: [f64; G1_DOF],
    /// Joint velocities q̇ [rad/s].
    pub q_vel: [f64; G1_DOF],
    /// The root (pelvis) orientation R in the world (the IMU's quaternion).
    pub root_rot: UnitQuaternion<f64>,
    /// The root's angular velocity in its own frame [rad/s] (the IMU's gyroscope).
    pub gyro: Vector3<f64>,
    /// The root's position p in the world [m], where known (simulators, state estimators): the
    /// teacher's observation needs it, the student's does not.
    pub root_pos: Option<Vector3<f64>>,
    /// The root's linear velocity v in the world [m/s], where known.
    pub root_lin_vel: Option<Vector3<f64>>,
}

/// How the motors are driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandMode {
    /// PD tracking of the targets.
    Track,
    /// Damping only (kp = 0): the safe state a controller falls back to and stops in.
    Damping,
}

/// One command for all joints: τ_j = kp_j (q*_j − q_j) + kd_j (q̇*_j − q̇_j) + τ_ff,j, clipped to
/// the joint's effort limit by the driver.
#[derive(Debug, Clone, PartialEq)]
pub struct JointCommand {
    pub mode: CommandMode,
    pub q: [f64; G1_DOF],
    pub q_vel: [f64; G1_DOF],
    pub kp: [f64; G1_DOF],
    pub kd: [f64; G1_DOF],
    pub tau: [f64; G1_DOF],
}

impl JointCommand {
    /// Damping at `kd` on every joint, no position gain, no feed-forward.
    pub fn damping(kd: f64) -> JointCommand {
        JointCommand {
            mode: CommandMode::Damping,
            q: [0.0; G1_DOF],
            q_vel: [0.0; G1_DOF],
            kp: [0.0; G1_DOF],
            kd: [kd; G1_DOF],
            tau: [0.0; G1_DOF],
        }
    }
}

/// A robot a controller drives: read the newest state, send a command.
pub trait RobotIo {
    /// The newest state report, or `None` when none has arrived yet.
    fn read(&mut self) -> Result<Option<RobotState>, RuntimeError>;
    /// Sends a command; it holds until the next one.
    fn send(&mut self, command: &JointCommand) -> Result<(), RuntimeError>;
    /// The back end's clock (what `RobotState::stamp` is measured on).
    fn now(&self) -> Duration;
}
