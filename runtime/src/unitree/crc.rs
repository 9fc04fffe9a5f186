//! The message CRC the G1's firmware checks: the message laid out as its C struct (natural
//! alignment, little-endian), taken as 32-bit words, all but the last (the `crc` field itself)
//! run MSB first through CRC-32 with polynomial 0x04C11DB7, initial value 0xFFFFFFFF and no
//! reflection or final XOR — CRC-32/MPEG-2 of the words' big-endian bytes (the `crc` crate's
//! `CRC_32_MPEG_2`). A command with a wrong CRC is dropped by the robot; a state with a wrong CRC
//! is dropped here.

use crc::{Crc, CRC_32_MPEG_2};

use super::hg::{LowCmd, LowState};

const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_MPEG_2);

/// The C-struct image of a message, built field by field.
struct Image(Vec<u8>);

impl Image {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn pad(&mut self, n: usize) {
        self.0.extend(std::iter::repeat_n(0, n));
    }
    fn u32(&mut self, v: u32) {
        self.0.extend(v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.0.extend(v.to_le_bytes());
    }
    fn i16(&mut self, v: i16) {
        self.0.extend(v.to_le_bytes());
    }

    /// CRC of every word but the last.
    fn crc(&self) -> u32 {
        debug_assert_eq!(self.0.len() % 4, 0);
        let mut d = CRC32.digest();
        for w in self.0[..self.0.len() - 4].chunks_exact(4) {
            d.update(&[w[3], w[2], w[1], w[0]]);
        }
        d.finalize()
    }
}

/// The CRC of a `LowCmd_` (its C struct: 1,004 bytes).
pub fn low_cmd_crc(c: &LowCmd) -> u32 {
    let mut b = Image(Vec::with_capacity(1004));
    b.u8(c.mode_pr);
    b.u8(c.mode_machine);
    b.pad(2);
    for m in &c.motor_cmd {
        b.u8(m.mode);
        b.pad(3);
        for v in [m.q, m.dq, m.tau, m.kp, m.kd] {
            b.f32(v);
        }
        b.u32(m.reserve);
    }
    for v in c.reserve {
        b.u32(v);
    }
    b.u32(c.crc);
    debug_assert_eq!(b.0.len(), 1004);
    b.crc()
}

/// The CRC of a `LowState_` (its C struct: 2,092 bytes).
pub fn low_state_crc(s: &LowState) -> u32 {
    let mut b = Image(Vec::with_capacity(2092));
    for v in s.version {
        b.u32(v);
    }
    b.u8(s.mode_pr);
    b.u8(s.mode_machine);
    b.pad(2);
    b.u32(s.tick);
    let imu = &s.imu_state;
    for v in imu
        .quaternion
        .iter()
        .chain(&imu.gyroscope)
        .chain(&imu.accelerometer)
        .chain(&imu.rpy)
    {
        b.f32(*v);
    }
    b.i16(imu.temperature);
    b.pad(2);
    for m in &s.motor_state {
        b.u8(m.mode);
        b.pad(3);
        for v in [m.q, m.dq, m.ddq, m.tau_est] {
            b.f32(v);
        }
        b.i16(m.temperature[0]);
        b.i16(m.temperature[1]);
        b.f32(m.vol);
        for v in m.sensor {
            b.u32(v);
        }
        b.u32(m.motorstate);
        for v in m.reserve {
            b.u32(v);
        }
    }
    for v in s.wireless_remote {
        b.u8(v);
    }
    for v in s.reserve {
        b.u32(v);
    }
    b.u32(s.crc);
    debug_assert_eq!(b.0.len(), 2092);
    b.crc()
}
