//! The deployable control loop (issue 32, item 3): an exported policy drives a G1 through one
//! small robot I/O trait ([`RobotIo`]) at the policy's 50 Hz, reading only what the export
//! carries (the observation spec `vms.obs_spec`: observation kind, action base and scale, gains,
//! effort limits, layout sizes) and the clip it tracks. The observation is built by the
//! environment's own code (`vms_sim::obs_builder`), not a copy. [`Controller`] adds the start-up
//! ramp, the joint-limit clamp, the stale-state and fall watchdog, damping on stop, the hold past
//! the clip's end and a per-tick JSON log.
//!
//! Back ends: [`SimRobot`] (the project's engine, in process, lockstep) and [`UnitreeDds`]
//! (Unitree SDK2's `rt/lowstate` / `rt/lowcmd` over DDS: the real G1, Unitree's MuJoCo
//! simulator, any SDK2 peer). The policy runs in tract ([`OnnxPolicy`]).

pub mod action_spec;
pub mod control;
pub mod error;
pub mod io;
pub mod onnx_policy;
pub mod sim_robot;
pub mod unitree;

pub use action_spec::{ActionBase, ActionSpec, ObservationKind};
pub use control::{ControlConfig, Controller, DampingReason, Phase, Policy, Tick};
pub use error::RuntimeError;
pub use io::{CommandMode, JointCommand, RobotIo, RobotState};
pub use onnx_policy::OnnxPolicy;
pub use sim_robot::SimRobot;
pub use unitree::{UnitreeDds, UnitreeDdsConfig};
