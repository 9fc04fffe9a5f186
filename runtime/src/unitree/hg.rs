//! The G1's low-level messages of Unitree SDK2, IDL module `unitree_hg::msg::dds_` (what
//! `rt/lowstate` and `rt/lowcmd` carry), and `unitree_go::msg::dds_::SportModeState_` (what a
//! simulator or a state estimator publishes on `rt/sportmodestate`: the root's position and
//! velocity, which the robot's own low level does not report). Field for field as the IDL
//! declares them: they travel as XCDR1 little-endian (plain CDR, every primitive aligned to its
//! own size), and serde's derive with fixed arrays gives exactly that through rustdds's CDR
//! adapter (arrays longer than 32 through `serde-big-array`).

use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

/// Motor slots in the `unitree_hg` messages (the G1 uses the first 29).
pub const HG_MOTORS: usize = 35;

/// DDS type names, as Unitree's IDL compiler registers them.
pub const LOW_CMD_TYPE: &str = "unitree_hg::msg::dds_::LowCmd_";
pub const LOW_STATE_TYPE: &str = "unitree_hg::msg::dds_::LowState_";
pub const SPORT_STATE_TYPE: &str = "unitree_go::msg::dds_::SportModeState_";

/// One motor's command: τ = kp (q − q_m) + kd (dq − q̇_m) + tau, in the driver.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MotorCmd {
    /// 1: enabled, 0: off.
    pub mode: u8,
    /// q* [rad].
    pub q: f32,
    /// q̇* [rad/s].
    pub dq: f32,
    /// Feed-forward torque τ_ff [N m].
    pub tau: f32,
    /// kp [N m/rad].
    pub kp: f32,
    /// kd [N m s/rad].
    pub kd: f32,
    pub reserve: u32,
}

/// `rt/lowcmd`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LowCmd {
    /// Ankle (and waist) command mode: 0 = pitch/roll (PR), 1 = the two motors (AB).
    pub mode_pr: u8,
    /// The robot's type as its `LowState_` reports it; the firmware ignores a command that does
    /// not echo it.
    pub mode_machine: u8,
    #[serde(with = "BigArray")]
    pub motor_cmd: [MotorCmd; HG_MOTORS],
    pub reserve: [u32; 4],
    /// [`crate::unitree::crc::low_cmd_crc`] of the rest.
    pub crc: u32,
}

impl Default for LowCmd {
    fn default() -> Self {
        LowCmd {
            mode_pr: 0,
            mode_machine: 0,
            motor_cmd: [MotorCmd::default(); HG_MOTORS],
            reserve: [0; 4],
            crc: 0,
        }
    }
}

/// The pelvis IMU.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ImuState {
    /// Orientation of the pelvis in the world, (w, x, y, z).
    pub quaternion: [f32; 4],
    /// Angular velocity ω in the pelvis frame [rad/s].
    pub gyroscope: [f32; 3],
    /// Specific force in the pelvis frame [m/s²].
    pub accelerometer: [f32; 3],
    /// Roll, pitch, yaw [rad].
    pub rpy: [f32; 3],
    pub temperature: i16,
}

/// One motor's state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MotorState {
    pub mode: u8,
    /// q [rad].
    pub q: f32,
    /// q̇ [rad/s].
    pub dq: f32,
    /// q̈ [rad/s²].
    pub ddq: f32,
    /// Estimated torque [N m].
    pub tau_est: f32,
    pub temperature: [i16; 2],
    pub vol: f32,
    pub sensor: [u32; 2],
    pub motorstate: u32,
    pub reserve: [u32; 4],
}

/// `rt/lowstate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LowState {
    pub version: [u32; 2],
    pub mode_pr: u8,
    pub mode_machine: u8,
    /// Increments with every report (1 ms on the robot).
    pub tick: u32,
    pub imu_state: ImuState,
    #[serde(with = "BigArray")]
    pub motor_state: [MotorState; HG_MOTORS],
    #[serde(with = "BigArray")]
    pub wireless_remote: [u8; 40],
    pub reserve: [u32; 4],
    /// [`crate::unitree::crc::low_state_crc`] of the rest.
    pub crc: u32,
}

impl Default for LowState {
    fn default() -> Self {
        LowState {
            version: [0; 2],
            mode_pr: 0,
            mode_machine: 0,
            tick: 0,
            imu_state: ImuState::default(),
            motor_state: [MotorState::default(); HG_MOTORS],
            wireless_remote: [0; 40],
            reserve: [0; 4],
            crc: 0,
        }
    }
}

/// `unitree_go::msg::dds_::TimeSpec_`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeSpec {
    pub sec: i32,
    pub nanosec: u32,
}

/// `unitree_go::msg::dds_::IMUState_` (its temperature is a u8, unlike the hg one's).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct GoImuState {
    pub quaternion: [f32; 4],
    pub gyroscope: [f32; 3],
    pub accelerometer: [f32; 3],
    pub rpy: [f32; 3],
    pub temperature: u8,
}

/// `unitree_go::msg::dds_::PathPoint_`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PathPoint {
    pub t_from_start: f32,
    pub x: f32,
    pub y: f32,
    pub yaw: f32,
    pub vx: f32,
    pub vy: f32,
    pub vyaw: f32,
}

/// `rt/sportmodestate`: of its fields the runtime reads the root's position p and velocity v in
/// the world (odometry) frame.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SportModeState {
    pub stamp: TimeSpec,
    pub error_code: u32,
    pub imu_state: GoImuState,
    pub mode: u8,
    pub progress: f32,
    pub gait_type: u8,
    pub foot_raise_height: f32,
    /// p [m].
    pub position: [f32; 3],
    pub body_height: f32,
    /// v [m/s].
    pub velocity: [f32; 3],
    pub yaw_speed: f32,
    pub range_obstacle: [f32; 4],
    pub foot_force: [i16; 4],
    pub foot_position_body: [f32; 12],
    pub foot_speed_body: [f32; 12],
    pub path_point: [PathPoint; 10],
}
