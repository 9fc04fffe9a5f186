//! BeyondMimic-style `.npz` (from its `csv_to_npz.py`): `fps`, `joint_pos` (T, 29) in the Isaac
//! Lab articulation order (breadth-first), `body_pos_w` (T, B, 3) and `body_quat_w` (T, B, 4,
//! **wxyz**) whose body 0 is the pelvis. Joint velocities and the other bodies are re-derived by
//! VMS from the resampled clip, so they are not read.

use std::fs::File;
use std::io::{BufReader, Cursor, Read};
use std::path::Path;

use npyz::NpyFile;
use vms_robot::g1::G1_ISAACLAB29_TO_23;

use crate::clip::{Locator, MotionFormat, SourceMotion};
use crate::error::MotionError;

/// An `.npz` is a zip archive of `.npy` files, one per array (stored or deflated, as
/// `numpy.savez` / `savez_compressed` write them): the archive is read with `zip` (deflate only)
/// and each member with `npyz`.
type Archive = zip::ZipArchive<BufReader<File>>;

/// The longest `.npy` header read [bytes] (numpy's own reader refuses longer ones by default):
/// a hostile length (a v2 header of 0xffffffff bytes) is refused before anything is allocated.
pub const MAX_NPY_HEADER: usize = 10_000;
/// The deepest bracket nesting of a `.npy` header read (a plain array's header is a dict with a
/// shape tuple: 2): deeper headers are refused before the header parser, whose time grows
/// exponentially with the nesting, sees them.
pub const MAX_NPY_HEADER_DEPTH: usize = 4;

/// Reads and checks a member's `.npy` preamble and header (magic, version, header length and
/// nesting within bounds) and returns a reader that yields the member from its first byte again.
fn checked_npy<R: Read>(mut member: R) -> Result<impl Read, String> {
    let mut head = vec![0u8; 8];
    member
        .read_exact(&mut head)
        .map_err(|e| format!("not an .npy array: {e}"))?;
    if &head[..6] != b"\x93NUMPY" {
        return Err("not an .npy array (no \\x93NUMPY magic)".into());
    }
    // The header length: u16 in version 1, u32 in versions 2 and 3 (little-endian).
    let width = match head[6] {
        1 => 2,
        2 | 3 => 4,
        v => return Err(format!("npy format version {v} unknown (1, 2 or 3)")),
    };
    let mut b = [0u8; 4];
    member
        .read_exact(&mut b[..width])
        .map_err(|e| format!("npy header length: {e}"))?;
    head.extend_from_slice(&b[..width]);
    let len = u32::from_le_bytes(b) as usize;
    if len > MAX_NPY_HEADER {
        return Err(format!(
            "npy header of {len} bytes (at most {MAX_NPY_HEADER} are read)"
        ));
    }
    let at = head.len();
    head.resize(at + len, 0);
    member
        .read_exact(&mut head[at..])
        .map_err(|e| format!("npy header truncated: {e}"))?;
    let (mut depth, mut deepest) = (0usize, 0usize);
    for &c in &head[at..] {
        match c {
            b'{' | b'(' | b'[' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            b'}' | b')' | b']' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    if deepest > MAX_NPY_HEADER_DEPTH {
        return Err(format!(
            "npy header nested {deepest} deep (at most {MAX_NPY_HEADER_DEPTH})"
        ));
    }
    Ok(Cursor::new(head).chain(member))
}

fn read_array(
    path: &Path,
    npz: &mut Archive,
    name: &str,
) -> Result<(Vec<usize>, Vec<f64>), MotionError> {
    let bad = |m: String| MotionError::invalid(path, format!("field {name}"), m);
    let member = match npz.by_name(&npyz::npz::file_name_from_array_name(name)) {
        Ok(m) => m,
        Err(zip::result::ZipError::FileNotFound) => return Err(bad("missing".into())),
        Err(e) => return Err(bad(e.to_string())),
    };
    // What the archive says the member inflates to: the array's bytes must fit in it.
    let member_bytes = member.size();
    let file = NpyFile::new(checked_npy(member).map_err(bad)?).map_err(|e| bad(e.to_string()))?;
    let shape: Vec<usize> = file
        .shape()
        .iter()
        .map(|&d| usize::try_from(d).ok())
        .collect::<Option<_>>()
        .ok_or_else(|| bad(format!("shape {:?} cannot be addressed", file.shape())))?;
    let item = file.dtype().num_bytes().unwrap_or(8) as u64;
    let array_bytes = shape
        .iter()
        .try_fold(item, |n, &d| n.checked_mul(d as u64))
        .ok_or_else(|| {
            bad(format!(
                "shape {shape:?} has more elements than can be addressed"
            ))
        })?;
    if array_bytes > member_bytes {
        return Err(bad(format!(
            "its header declares {array_bytes} bytes of shape {shape:?}, the member holds \
             {member_bytes}"
        )));
    }
    let dtype = file
        .dtype()
        .descr()
        .trim_matches(|c| c == '\'' || c == '"')
        .to_string();
    let data: Vec<f64> = match dtype.as_str() {
        "<f8" => file.into_vec::<f64>().map_err(|e| bad(e.to_string()))?,
        "<f4" => file
            .into_vec::<f32>()
            .map_err(|e| bad(e.to_string()))?
            .into_iter()
            .map(f64::from)
            .collect(),
        "<i8" => file
            .into_vec::<i64>()
            .map_err(|e| bad(e.to_string()))?
            .into_iter()
            .map(|v| v as f64)
            .collect(),
        "<i4" => file
            .into_vec::<i32>()
            .map_err(|e| bad(e.to_string()))?
            .into_iter()
            .map(f64::from)
            .collect(),
        other => return Err(bad(format!("unsupported dtype {other}"))),
    };
    Ok((shape, data))
}

pub fn read(path: &Path) -> Result<SourceMotion, MotionError> {
    let file = File::open(path).map_err(|source| MotionError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut npz = Archive::new(BufReader::new(file)).map_err(|e| {
        MotionError::invalid(path, "file", format!("not a readable npz archive: {e}"))
    })?;
    let (_, fps) = read_array(path, &mut npz, "fps")?;
    let fps = *fps
        .first()
        .ok_or_else(|| MotionError::invalid(path, "field fps", "empty"))?;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(MotionError::invalid(
            path,
            "field fps",
            format!("frame rate {fps} is not a positive number"),
        ));
    }
    let (js, joints) = read_array(path, &mut npz, "joint_pos")?;
    if js.len() != 2 || js[1] != 29 {
        return Err(MotionError::invalid(
            path,
            "field joint_pos",
            format!("expected shape (frames, 29) in Isaac Lab joint order, found {js:?}"),
        ));
    }
    let (ps, pos) = read_array(path, &mut npz, "body_pos_w")?;
    let (qs, quat) = read_array(path, &mut npz, "body_quat_w")?;
    if ps.len() != 3 || ps[2] != 3 || ps[1] == 0 {
        return Err(MotionError::invalid(
            path,
            "field body_pos_w",
            format!("expected shape (frames, bodies, 3), found {ps:?}"),
        ));
    }
    if qs.len() != 3 || qs[2] != 4 || qs[1] == 0 {
        return Err(MotionError::invalid(
            path,
            "field body_quat_w",
            format!("expected shape (frames, bodies, 4), found {qs:?}"),
        ));
    }
    let frames = js[0];
    if ps[0] != frames || qs[0] != frames {
        return Err(MotionError::invalid(path, "file", format!("arrays disagree on the frame count: joint_pos {frames}, body_pos_w {}, body_quat_w {}", ps[0], qs[0])));
    }
    let (bp, bq) = (ps[1] * 3, qs[1] * 4);
    let root_pos = (0..frames)
        .map(|t| [pos[t * bp], pos[t * bp + 1], pos[t * bp + 2]])
        .collect();
    // wxyz → xyzw
    let root_quat_xyzw = (0..frames)
        .map(|t| {
            [
                quat[t * bq + 1],
                quat[t * bq + 2],
                quat[t * bq + 3],
                quat[t * bq],
            ]
        })
        .collect();
    Ok(SourceMotion {
        name: super::stem(path),
        format: MotionFormat::Npz,
        fps,
        root_pos,
        root_quat_xyzw,
        joints,
        dof: 29,
        joint_map: G1_ISAACLAB29_TO_23,
        contacts: None,
        locator: Locator::Fields {
            root_pos: "body_pos_w[:, 0]".into(),
            root_quat: "body_quat_w[:, 0]".into(),
            joints: "joint_pos".into(),
        },
    })
}
