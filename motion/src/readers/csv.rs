//! LAFAN1-style CSV (LAFAN1-G1, BONES-SEED converted, Kimodo): no header, one frame per row,
//! `x, y, z, quaternion (4), joints` with 29 joints (36 columns, Unitree order, wrists dropped on
//! import) or 23 joints (30 columns, VMS order). Source rate 30 Hz (the convention of these files).

use std::path::Path;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use vms_robot::g1::G1_29_TO_23;

use crate::clip::{Locator, MotionFormat, QuatOrder, SourceMotion};
use crate::error::{MotionError, Warning, WarningKind};

/// Frame rate of LAFAN-style CSV files, which carry none.
pub const CSV_FPS: f64 = 30.0;

/// The longest line read [bytes]: a 36-column row of numbers is under 1 kB, and a file without
/// newlines must not be buffered whole as one record.
pub const MAX_CSV_LINE: usize = 64 << 10;

/// A reader that fails once a line grows past `limit` bytes.
struct LineBound<R> {
    inner: R,
    limit: usize,
    line: usize,
}

impl<R: std::io::Read> std::io::Read for LineBound<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            self.line = if b == b'\n' { 0 } else { self.line + 1 };
            if self.line > self.limit {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("a line longer than {} bytes (the limit)", self.limit),
                ));
            }
        }
        Ok(n)
    }
}

pub fn read(path: &Path, order: QuatOrder) -> Result<(SourceMotion, Vec<Warning>), MotionError> {
    let file = std::fs::File::open(path).map_err(|source| MotionError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut rdr = ::csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(::csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(LineBound {
            inner: std::io::BufReader::new(file),
            limit: MAX_CSV_LINE,
            line: 0,
        });
    let mut columns = None;
    let mut root_pos = Vec::new();
    let mut quat = Vec::new();
    let mut joints = Vec::new();
    let quat_cols = match order {
        QuatOrder::Xyzw => [3, 4, 5, 6],
        QuatOrder::Wxyz => [4, 5, 6, 3],
    };
    for (row, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| io_or_invalid(path, e))?;
        let n = rec.len();
        let expected = *columns.get_or_insert(n);
        if n != 30 && n != 36 {
            return Err(MotionError::invalid(
                path,
                format!("row {}", row + 1),
                format!("expected 30 columns (23 joints) or 36 columns (29 joints), found {n}"),
            ));
        }
        if n != expected {
            return Err(MotionError::invalid(
                path,
                format!("row {}", row + 1),
                format!("expected {expected} columns like row 1, found {n}"),
            ));
        }
        let mut vals = Vec::with_capacity(n);
        for (c, field) in rec.iter().enumerate() {
            let v: f64 = field.parse().map_err(|_| {
                MotionError::invalid(
                    path,
                    format!("row {}, column {}", row + 1, c + 1),
                    format!("`{field}` is not a number"),
                )
            })?;
            if !v.is_finite() {
                return Err(MotionError::invalid(
                    path,
                    format!("row {}, column {}", row + 1, c + 1),
                    format!("value {field} is not finite"),
                ));
            }
            vals.push(v);
        }
        root_pos.push([vals[0], vals[1], vals[2]]);
        quat.push([
            vals[quat_cols[0]],
            vals[quat_cols[1]],
            vals[quat_cols[2]],
            vals[quat_cols[3]],
        ]);
        joints.extend_from_slice(&vals[7..]);
    }
    let dof = columns.map(|c| c - 7).unwrap_or(23);
    let joint_map = if dof == 29 {
        G1_29_TO_23
    } else {
        std::array::from_fn(|i| i)
    };
    let mut warnings = Vec::new();
    if let Some(w) = quat_order_warning(&quat, order) {
        warnings.push(w);
    }
    let motion = SourceMotion {
        name: super::stem(path),
        format: MotionFormat::Csv,
        fps: CSV_FPS,
        root_pos,
        root_quat_xyzw: quat,
        joints,
        dof,
        joint_map,
        contacts: None,
        locator: Locator::Csv { quat_cols },
    };
    Ok((motion, warnings))
}

fn io_or_invalid(path: &Path, e: ::csv::Error) -> MotionError {
    let line = e
        .position()
        .map(|p| format!("row {}", p.line()))
        .unwrap_or_else(|| "file".into());
    match e.into_kind() {
        ::csv::ErrorKind::Io(source) => MotionError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => MotionError::invalid(path, line, format!("{other:?}")),
    }
}

/// Mean z of the root's up axis when the raw 4-tuples (already in xyzw by `order`) are read as
/// xyzw. An upright humanoid keeps its pelvis up axis near +z.
fn mean_up_z(quats: &[[f64; 4]]) -> f64 {
    let mut s = 0.0;
    let mut n = 0;
    for q in quats {
        let qq = Quaternion::new(q[3], q[0], q[1], q[2]);
        if qq.norm() > 1e-6 {
            s += (UnitQuaternion::from_quaternion(qq) * Vector3::z()).z;
            n += 1;
        }
    }
    if n == 0 {
        1.0
    } else {
        s / n as f64
    }
}

/// Warns when the data looks like it is in the other quaternion order: the pelvis is upright on
/// average under the other reading but not under the declared one.
pub fn quat_order_warning(quat_xyzw: &[[f64; 4]], order: QuatOrder) -> Option<Warning> {
    let declared = mean_up_z(quat_xyzw);
    // The other reading: declared xyzw means the file was (a,b,c,d) → other = wxyz: w=a.
    let other: Vec<[f64; 4]> = quat_xyzw
        .iter()
        .map(|q| match order {
            QuatOrder::Xyzw => [q[1], q[2], q[3], q[0]],
            QuatOrder::Wxyz => [q[3], q[0], q[1], q[2]],
        })
        .collect();
    let alt = mean_up_z(&other);
    let alt_name = match order {
        QuatOrder::Xyzw => "wxyz",
        QuatOrder::Wxyz => "xyzw",
    };
    (declared < 0.7 && alt > 0.9).then(|| Warning {
        kind: WarningKind::QuatOrder,
        count: quat_xyzw.len(),
        message: format!("the root quaternion looks like {alt_name} order (mean pelvis up·z {declared:.2} as read, {alt:.2} as {alt_name}); pass --quat-order {alt_name} if so"),
    })
}
