//! TensorBoard scalars: an `events.out.tfevents.*` file that `tensorboard --logdir DIR` reads.
//!
//! The file is a sequence of TFRecords — `u64 length`, `u32 masked_crc32c(length)`, `data`,
//! `u32 masked_crc32c(data)`, little-endian, masked = ((crc >> 15) | (crc << 17)) + 0xa282ead8 —
//! whose data are `tensorflow.Event` protobufs: first `file_version = "brain.Event:2"`, then one
//! event per (step, scalars) with a `Summary` of `simple_value`s. Only the fields written here are
//! declared (wire-compatible with TensorFlow's `event.proto` and `summary.proto`).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use prost::Message;

use crate::error::LearnerError;

/// `tensorflow.Event` (the fields used here).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Event {
    #[prost(double, tag = "1")]
    pub wall_time: f64,
    #[prost(int64, tag = "2")]
    pub step: i64,
    #[prost(string, optional, tag = "3")]
    pub file_version: Option<String>,
    #[prost(message, optional, tag = "5")]
    pub summary: Option<Summary>,
}

/// `tensorflow.Summary`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Summary {
    #[prost(message, repeated, tag = "1")]
    pub value: Vec<SummaryValue>,
}

/// `tensorflow.Summary.Value` with a `simple_value`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct SummaryValue {
    #[prost(string, tag = "1")]
    pub tag: String,
    #[prost(float, optional, tag = "2")]
    pub simple_value: Option<f32>,
}

fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

/// Appends scalars to a new event file in a log directory.
pub struct SummaryWriter {
    file: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
}

fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

impl SummaryWriter {
    /// Creates `dir/events.out.tfevents.{unix seconds}.{host}` and writes the version record.
    pub fn create(dir: &Path) -> Result<SummaryWriter, LearnerError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| LearnerError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let host = std::env::var("HOSTNAME").unwrap_or_else(|_| "vms".into());
        let t = now();
        let mut path = dir.join(format!("events.out.tfevents.{}.{host}", t as u64));
        // Two writers in the same second (a resume right after a stop) get distinct files.
        let mut k = 1;
        while path.exists() {
            path = dir.join(format!("events.out.tfevents.{}.{host}.{k}", t as u64));
            k += 1;
        }
        let file = std::fs::File::create(&path).map_err(io(&path))?;
        let mut w = SummaryWriter {
            file: std::io::BufWriter::new(file),
            path,
        };
        w.write_event(&Event {
            wall_time: t,
            step: 0,
            file_version: Some("brain.Event:2".into()),
            summary: None,
        })?;
        Ok(w)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write_event(&mut self, e: &Event) -> Result<(), LearnerError> {
        let data = e.encode_to_vec();
        let len = (data.len() as u64).to_le_bytes();
        let mut rec = Vec::with_capacity(data.len() + 16);
        rec.extend_from_slice(&len);
        rec.extend_from_slice(&masked_crc(&len).to_le_bytes());
        rec.extend_from_slice(&data);
        rec.extend_from_slice(&masked_crc(&data).to_le_bytes());
        let path = self.path.clone();
        self.file
            .write_all(&rec)
            .and_then(|_| self.file.flush())
            .map_err(|source| LearnerError::Io { path, source })
    }

    /// Writes one event holding every `(tag, value)` at `step` (non-finite values are skipped).
    pub fn add_scalars(
        &mut self,
        step: i64,
        scalars: &[(String, f64)],
    ) -> Result<(), LearnerError> {
        let value = scalars
            .iter()
            .filter(|(_, v)| v.is_finite())
            .map(|(tag, v)| SummaryValue {
                tag: tag.clone(),
                simple_value: Some(*v as f32),
            })
            .collect();
        self.write_event(&Event {
            wall_time: now(),
            step,
            file_version: None,
            summary: Some(Summary { value }),
        })
    }
}

/// Reads every scalar `(tag, step, value)` of an event file, checking both CRCs of every record.
pub fn read_scalars(path: &Path) -> Result<Vec<(String, i64, f32)>, LearnerError> {
    let bad = |message: String| LearnerError::EventFile {
        path: path.to_path_buf(),
        message,
    };
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|source| LearnerError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    let mut out = Vec::new();
    let mut at = 0usize;
    let u32_at = |b: &[u8], i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    while at < bytes.len() {
        if bytes.len() - at < 12 {
            return Err(bad(format!("truncated record header at byte {at}")));
        }
        let len_bytes = &bytes[at..at + 8];
        if u32_at(&bytes, at + 8) != masked_crc(len_bytes) {
            return Err(bad(format!("bad length CRC at byte {at}")));
        }
        let len = u64::from_le_bytes(len_bytes.try_into().expect("8 bytes")) as usize;
        let start = at + 12;
        if bytes.len() < start + len + 4 {
            return Err(bad(format!("truncated record at byte {at}")));
        }
        let data = &bytes[start..start + len];
        if u32_at(&bytes, start + len) != masked_crc(data) {
            return Err(bad(format!("bad data CRC at byte {at}")));
        }
        let e = Event::decode(data).map_err(|e| bad(format!("record at byte {at}: {e}")))?;
        if let Some(s) = e.summary {
            for v in s.value {
                if let Some(x) = v.simple_value {
                    out.push((v.tag, e.step, x));
                }
            }
        }
        at = start + len + 4;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value() {
        // CRC-32C("123456789") = 0xE3069283 (RFC 3720), the checksum TensorFlow uses.
        assert_eq!(crc32c::crc32c(b"123456789"), 0xE306_9283);
    }

    #[test]
    fn scalars_round_trip_and_corruption_is_detected() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = SummaryWriter::create(dir.path()).unwrap();
        w.add_scalars(
            1,
            &[
                ("Train/mean_reward".into(), 0.5),
                ("Loss/kl".into(), f64::NAN),
            ],
        )
        .unwrap();
        w.add_scalars(2, &[("Train/mean_reward".into(), 0.75)])
            .unwrap();
        let path = w.path().to_path_buf();
        drop(w);
        let s = read_scalars(&path).unwrap();
        assert_eq!(
            s,
            vec![
                ("Train/mean_reward".to_string(), 1, 0.5),
                ("Train/mean_reward".to_string(), 2, 0.75)
            ]
        );
        let mut bytes = std::fs::read(&path).unwrap();
        let n = bytes.len();
        bytes[n - 6] ^= 0xff;
        std::fs::write(&path, &bytes).unwrap();
        let err = read_scalars(&path).unwrap_err().to_string();
        assert!(err.contains("CRC"), "{err}");
    }
}
