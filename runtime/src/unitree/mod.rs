//! Unitree SDK2: the G1's `unitree_hg` messages, their CRC, the motor slots, and the DDS back end.

pub mod crc;
pub mod dds;
pub mod hg;
pub mod motors;

pub use dds::{LinkStats, UnitreeDds, UnitreeDdsConfig};
pub use motors::{MotorMap, G1_BODY_MOTORS};
