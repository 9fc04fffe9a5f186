//! The Unitree G1 robot for VMS: its 23-DoF description, URDF loading, forward kinematics,
//! keybody Jacobians and inverse kinematics.
//!
//! Conventions used everywhere inside VMS:
//! - world frame z-up, metres, radians;
//! - quaternions are `nalgebra::UnitQuaternion`, whose storage order is **xyzw** (i, j, k, w);
//! - the joint order is the 23-DoF order of [`G1_JOINT_NAMES`] (PBHC / ASAP / GMT order);
//! - a root twist is `[v; ω]`, world-frame linear velocity of the root origin then world-frame
//!   angular velocity; generalized coordinates are (root pose, q).

pub mod error;
pub mod g1;
pub mod ik;
pub mod kinematics;
pub mod model;
pub mod urdf;

pub use error::RobotError;
pub use g1::{
    G1Config, JointActuation, Keybody, Robot, G1_DOF, G1_JOINT_NAMES, G1_WRIST_JOINT_NAMES,
};
pub use ik::{IkOptions, IkReport, IkTarget};
pub use kinematics::{
    center_of_mass, forward_kinematics, forward_kinematics_into, lowest_point_z, point_jacobian,
};
pub use model::{Collision, Inertial, Joint, JointKind, JointLimit, Link, RobotModel, Shape};
