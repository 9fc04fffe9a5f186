//! Motion pickles: PBHC / ASAP / PHC motion-lib joblib dumps
//! (`{name: {root_trans_offset, root_rot (xyzw), dof (T,23), fps, [contact_mask]}}`, possibly
//! zlib- or gzip-compressed) and GMT / GMR pickles (`{fps, root_pos, root_rot (xyzw), dof_pos
//! (T,23|29), ...}`). Parsed natively by [`super::pickle`].

use std::io::Read;
use std::path::Path;

use vms_robot::g1::G1_29_TO_23;

use super::pickle::{self, NdArray, Value};
use crate::clip::{Locator, MotionFormat, SourceMotion};
use crate::error::MotionError;

pub fn read(path: &Path) -> Result<Vec<SourceMotion>, MotionError> {
    let raw = std::fs::read(path).map_err(|source| MotionError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bytes = decompress(path, raw)?;
    if bytes.is_empty() {
        return Err(MotionError::invalid(path, "file", "empty file"));
    }
    if bytes[0] != 0x80 {
        return Err(MotionError::invalid(
            path,
            "file",
            "not a pickle (protocol 2 or later expected)",
        ));
    }
    let value = pickle::parse(&bytes).map_err(|e| match e {
        pickle::PickleError::Truncated(at) => MotionError::invalid(
            path,
            "file",
            format!("truncated pickle (ends at byte {at})"),
        ),
        other => MotionError::invalid(path, "file", other.to_string()),
    })?;
    let Value::Dict(items) = &value else {
        return Err(MotionError::invalid(
            path,
            "file",
            format!("expected a dict at the top level, found {}", value.kind()),
        ));
    };
    if value.get("dof_pos").is_some() || value.get("root_pos").is_some() {
        return Ok(vec![gmt(path, &value, super::stem(path))?]);
    }
    if value.get("root_trans_offset").is_some() {
        return Ok(vec![pbhc(path, &value, super::stem(path), "")?]);
    }
    let mut out = Vec::new();
    let many = items.len() > 1;
    for (k, v) in items {
        let key = k.as_str().unwrap_or("?");
        if v.get("root_trans_offset").is_none() {
            return Err(MotionError::invalid(path, format!("key {key}"), "not a motion: expected GMT fields (root_pos, root_rot, dof_pos) or PBHC fields (root_trans_offset, root_rot, dof)"));
        }
        let name = if many {
            let base = key.rsplit('/').next().unwrap_or(key);
            format!("{}/{}", super::stem(path), base)
        } else {
            super::stem(path)
        };
        out.push(pbhc(path, v, name, &format!("{key}."))?);
    }
    if out.is_empty() {
        return Err(MotionError::invalid(
            path,
            "file",
            "the pickle holds no motion",
        ));
    }
    Ok(out)
}

/// The most bytes a compressed joblib file may inflate to (2 GiB): the inflation streams and
/// stops there, so that a small file of zeros cannot take the machine's memory.
pub const MAX_DECOMPRESSED_BYTES: u64 = 2 << 30;

/// Inflates `r` into memory, refusing more than `limit` bytes.
fn inflate_bounded(mut r: impl Read, limit: u64) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    (&mut r)
        .take(limit + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("corrupt compressed joblib file: {e}"))?;
    if out.len() as u64 > limit {
        return Err(format!(
            "the compressed joblib file inflates to more than {limit} bytes (the limit)"
        ));
    }
    Ok(out)
}

fn decompress(path: &Path, raw: Vec<u8>) -> Result<Vec<u8>, MotionError> {
    let err = |m: String| MotionError::invalid(path, "file", m);
    match raw.as_slice() {
        [0x78, b, ..] if (0x78u16 * 256 + *b as u16).is_multiple_of(31) => {
            inflate_bounded(flate2::read::ZlibDecoder::new(&raw[..]), MAX_DECOMPRESSED_BYTES)
                .map_err(err)
        }
        [0x1f, 0x8b, ..] => {
            inflate_bounded(flate2::read::GzDecoder::new(&raw[..]), MAX_DECOMPRESSED_BYTES)
                .map_err(err)
        }
        [b'Z', b'F', ..] => Err(MotionError::invalid(path, "file", "legacy joblib (< 0.10) compressed format is not supported; re-save with a current joblib")),
        _ => Ok(raw),
    }
}

fn array<'a>(
    path: &Path,
    d: &'a Value,
    field: &str,
    prefix: &str,
) -> Result<&'a NdArray, MotionError> {
    match d.get(field) {
        Some(Value::Array(a)) => Ok(a),
        Some(other) => Err(MotionError::invalid(
            path,
            format!("field {prefix}{field}"),
            format!("expected a numeric array, found {}", other.kind()),
        )),
        None => Err(MotionError::invalid(
            path,
            format!("field {prefix}{field}"),
            "missing",
        )),
    }
}

fn columns(path: &Path, a: &NdArray, field: &str, cols: &[usize]) -> Result<(), MotionError> {
    if a.shape.len() != 2 || !cols.contains(&a.shape[1]) {
        return Err(MotionError::invalid(
            path,
            format!("field {field}"),
            format!(
                "expected shape (frames, {}), found {:?}",
                cols.iter()
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(" or "),
                a.shape
            ),
        ));
    }
    Ok(())
}

fn rows<const N: usize>(a: &NdArray) -> Vec<[f64; N]> {
    a.data
        .chunks_exact(N)
        .map(|c| std::array::from_fn(|i| c[i]))
        .collect()
}

fn fps(path: &Path, d: &Value, field: &str) -> Result<f64, MotionError> {
    let v = d
        .get("fps")
        .ok_or_else(|| MotionError::invalid(path, format!("field {field}"), "missing"))?;
    let f = v.as_f64().ok_or_else(|| {
        MotionError::invalid(
            path,
            format!("field {field}"),
            format!("expected a number, found {}", v.kind()),
        )
    })?;
    if !(f.is_finite() && f > 0.0) {
        return Err(MotionError::invalid(
            path,
            format!("field {field}"),
            format!("frame rate {f} is not a positive number"),
        ));
    }
    Ok(f)
}

fn pbhc(path: &Path, d: &Value, name: String, prefix: &str) -> Result<SourceMotion, MotionError> {
    let pos = array(path, d, "root_trans_offset", prefix)?;
    let rot = array(path, d, "root_rot", prefix)?;
    let dof = array(path, d, "dof", prefix)?;
    columns(path, pos, &format!("{prefix}root_trans_offset"), &[3])?;
    columns(path, rot, &format!("{prefix}root_rot"), &[4])?;
    columns(path, dof, &format!("{prefix}dof"), &[23, 29])?;
    let fps = fps(path, d, &format!("{prefix}fps"))?;
    let contacts = match d.get("contact_mask") {
        Some(Value::Array(c))
            if c.shape.len() == 2 && c.shape[1] == 2 && c.shape[0] == pos.shape[0] =>
        {
            Some(
                c.data
                    .chunks_exact(2)
                    .map(|x| [x[0] > 0.5, x[1] > 0.5])
                    .collect(),
            )
        }
        _ => None,
    };
    source(
        path,
        name,
        MotionFormat::PklPbhc,
        fps,
        pos,
        rot,
        dof,
        contacts,
        Locator::Fields {
            root_pos: format!("{prefix}root_trans_offset"),
            root_quat: format!("{prefix}root_rot"),
            joints: format!("{prefix}dof"),
        },
    )
}

fn gmt(path: &Path, d: &Value, name: String) -> Result<SourceMotion, MotionError> {
    let pos = array(path, d, "root_pos", "")?;
    let rot = array(path, d, "root_rot", "")?;
    let dof = array(path, d, "dof_pos", "")?;
    columns(path, pos, "root_pos", &[3])?;
    columns(path, rot, "root_rot", &[4])?;
    columns(path, dof, "dof_pos", &[23, 29])?;
    let fps = fps(path, d, "fps")?;
    source(
        path,
        name,
        MotionFormat::PklGmt,
        fps,
        pos,
        rot,
        dof,
        None,
        Locator::Fields {
            root_pos: "root_pos".into(),
            root_quat: "root_rot".into(),
            joints: "dof_pos".into(),
        },
    )
}

#[allow(clippy::too_many_arguments)]
fn source(
    path: &Path,
    name: String,
    format: MotionFormat,
    fps: f64,
    pos: &NdArray,
    rot: &NdArray,
    dof: &NdArray,
    contacts: Option<Vec<[bool; 2]>>,
    locator: Locator,
) -> Result<SourceMotion, MotionError> {
    let frames = pos.shape[0];
    if rot.shape[0] != frames || dof.shape[0] != frames {
        return Err(MotionError::invalid(path, "file", format!("arrays disagree on the frame count: root position {frames}, root rotation {}, joints {}", rot.shape[0], dof.shape[0])));
    }
    let n = dof.shape[1];
    Ok(SourceMotion {
        name,
        format,
        fps,
        root_pos: rows::<3>(pos),
        root_quat_xyzw: rows::<4>(rot),
        joints: dof.data.clone(),
        dof: n,
        joint_map: if n == 29 {
            G1_29_TO_23
        } else {
            std::array::from_fn(|i| i)
        },
        contacts,
        locator,
    })
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::inflate_bounded;

    /// Cause 7 of issue 52: a 4.7 MB zlib file of 4.5 GB of zeros was inflated whole; the
    /// inflation streams and stops at its limit (lowered here to 1 MiB) with an error naming it,
    /// and a file within the limit inflates as before.
    #[test]
    fn inflation_stops_at_its_limit() {
        let zeros = vec![0u8; 8 << 20];
        for gzip in [false, true] {
            let packed = if gzip {
                let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
                e.write_all(&zeros).unwrap();
                e.finish().unwrap()
            } else {
                let mut e =
                    flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
                e.write_all(&zeros).unwrap();
                e.finish().unwrap()
            };
            assert!(packed.len() < 64 << 10, "{}", packed.len());
            let limit = 1 << 20;
            let e = if gzip {
                inflate_bounded(flate2::read::GzDecoder::new(&packed[..]), limit)
            } else {
                inflate_bounded(flate2::read::ZlibDecoder::new(&packed[..]), limit)
            }
            .unwrap_err();
            assert!(e.contains("more than 1048576 bytes"), "{e}");
            let whole = if gzip {
                inflate_bounded(flate2::read::GzDecoder::new(&packed[..]), 8 << 20)
            } else {
                inflate_bounded(flate2::read::ZlibDecoder::new(&packed[..]), 8 << 20)
            }
            .unwrap();
            assert_eq!(whole.len(), 8 << 20);
        }
    }
}
