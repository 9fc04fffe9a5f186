//! Validation. [`check_source`] rejects what cannot be a motion (too few frames, NaN/inf, zero or
//! far-from-unit quaternions) with an error naming the row/column or field/frame, and
//! renormalizes slightly-off quaternions with a warning. [`physical_warnings`] counts what a
//! motion can have but a robot cannot do: joint-limit violations, velocity spikes
//! (discontinuities) and ground penetration of the lowest body point.

use std::path::Path;

use vms_robot::{Robot, G1_DOF};

use crate::clip::{MotionClip, Part, SourceMotion};
use crate::error::{MotionError, Warning, WarningKind};
use crate::track::MotionTrack;

/// |‖q‖ − 1| above this is renormalized with a warning.
pub const QUAT_RENORM_TOL: f64 = 1e-3;
/// |‖q‖ − 1| above this is an error.
pub const QUAT_MAX_DEVIATION: f64 = 0.1;
/// Joint positions this far beyond a limit [rad] count as a violation.
pub const JOINT_LIMIT_TOL: f64 = 1e-3;
/// A joint speed above this multiple of its URDF velocity limit counts as a spike.
pub const VELOCITY_SPIKE_FACTOR: f64 = 1.5;
/// A root speed above this [m/s] counts as a spike.
pub const ROOT_SPEED_SPIKE: f64 = 10.0;
/// The lowest body point below this height [m] counts as ground penetration.
pub const GROUND_PENETRATION_TOL: f64 = -0.02;

/// Checks a source clip and normalizes its quaternions in place.
/// The source frame rates a clip may have [Hz]: from 1 Hz (slower is no motion capture) to
/// 1,000 Hz (the fastest optical systems); outside it a hostile or broken fps would make the
/// resampled clip enormous (fps → 0) or a single frame (fps → ∞).
pub const SOURCE_FPS_RANGE: [f64; 2] = [1.0, 1000.0];

pub fn check_source(path: &Path, m: &mut SourceMotion) -> Result<Vec<Warning>, MotionError> {
    let frames = m.frames();
    if frames < 2 {
        return Err(MotionError::invalid(
            path,
            "file",
            format!("a motion needs at least 2 frames, found {frames}"),
        ));
    }
    let [lo, hi] = SOURCE_FPS_RANGE;
    if !(m.fps.is_finite() && (lo..=hi).contains(&m.fps)) {
        return Err(MotionError::invalid(
            path,
            "fps",
            format!("frame rate {} is outside {lo}–{hi} Hz", m.fps),
        ));
    }
    if m.root_quat_xyzw.len() != frames || m.joints.len() != frames * m.dof {
        return Err(MotionError::invalid(
            path,
            "file",
            "root position, rotation and joint arrays disagree on the frame count",
        ));
    }
    if m.dof != 23 && m.dof != 29 {
        return Err(MotionError::invalid(
            path,
            "file",
            format!("expected 23 or 29 joints, found {}", m.dof),
        ));
    }
    for t in 0..frames {
        for k in 0..3 {
            if !m.root_pos[t][k].is_finite() {
                return Err(MotionError::invalid(
                    path,
                    m.locator.describe(Part::RootPos, t, k),
                    format!("root position {} is not finite", m.root_pos[t][k]),
                ));
            }
        }
        for k in 0..4 {
            if !m.root_quat_xyzw[t][k].is_finite() {
                return Err(MotionError::invalid(
                    path,
                    m.locator.describe(Part::RootQuat, t, k),
                    format!(
                        "root quaternion component {} is not finite",
                        m.root_quat_xyzw[t][k]
                    ),
                ));
            }
        }
        for j in 0..m.dof {
            let v = m.joints[t * m.dof + j];
            if !v.is_finite() {
                return Err(MotionError::invalid(
                    path,
                    m.locator.describe(Part::Joint, t, j),
                    format!("joint position {v} is not finite"),
                ));
            }
        }
    }
    let mut renormalized = 0;
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for t in 0..frames {
        let q = &mut m.root_quat_xyzw[t];
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        if n < 1e-6 {
            return Err(MotionError::invalid(
                path,
                m.locator.describe_frame(Part::RootQuat, t),
                "zero root quaternion",
            ));
        }
        if (n - 1.0).abs() > QUAT_MAX_DEVIATION {
            return Err(MotionError::invalid(
                path,
                m.locator.describe_frame(Part::RootQuat, t),
                format!("root quaternion is far from unit norm (|q| = {n:.4})"),
            ));
        }
        if (n - 1.0).abs() > QUAT_RENORM_TOL {
            renormalized += 1;
            lo = lo.min(n);
            hi = hi.max(n);
        }
        for c in q.iter_mut() {
            *c /= n;
        }
    }
    let mut warnings = Vec::new();
    if renormalized > 0 {
        warnings.push(Warning {
            kind: WarningKind::QuatRenormalized,
            count: renormalized,
            message: format!("renormalized {renormalized} of {frames} root quaternions (|q| from {lo:.4} to {hi:.4})"),
        });
    }
    Ok(warnings)
}

/// Joint-limit, velocity-spike and ground-penetration warnings of a resampled clip.
pub fn physical_warnings(clip: &MotionClip, track: &MotionTrack, robot: &Robot) -> Vec<Warning> {
    let mut out = Vec::new();
    let (lo, hi) = robot.joint_limits();
    let names = robot.model.dof_names();
    let (mut frames, mut worst, mut worst_at) = (0, 0.0f64, (0, 0));
    for (t, q) in clip.q.iter().enumerate() {
        let mut bad = false;
        for j in 0..G1_DOF {
            let excess = (lo[j] - q[j]).max(q[j] - hi[j]);
            if excess > JOINT_LIMIT_TOL {
                bad = true;
                if excess > worst {
                    worst = excess;
                    worst_at = (t, j);
                }
            }
        }
        frames += bad as usize;
    }
    if frames > 0 {
        out.push(Warning {
            kind: WarningKind::JointLimit,
            count: frames,
            message: format!(
                "{frames} frames exceed joint limits (worst: {} by {worst:.3} rad at frame {})",
                names[worst_at.1], worst_at.0
            ),
        });
    }
    let vlim: Vec<f64> = (0..G1_DOF)
        .map(|j| robot.model.dof_joint(j).limit.velocity)
        .collect();
    let (mut frames, mut worst, mut what) = (0, 0.0f64, String::new());
    for t in 0..clip.frames() {
        let mut bad = false;
        for (j, &limit) in vlim.iter().enumerate() {
            let ratio = track.q_vel[t][j].abs() / limit;
            if ratio > VELOCITY_SPIKE_FACTOR {
                bad = true;
                if ratio > worst {
                    worst = ratio;
                    what = format!(
                        "{} at {:.1} rad/s, frame {t}",
                        names[j],
                        track.q_vel[t][j].abs()
                    );
                }
            }
        }
        let speed = track.root_lin_vel[t].norm();
        if speed > ROOT_SPEED_SPIKE {
            bad = true;
            if what.is_empty() {
                what = format!("root at {speed:.1} m/s, frame {t}");
            }
        }
        frames += bad as usize;
    }
    if frames > 0 {
        out.push(Warning {
            kind: WarningKind::VelocitySpike,
            count: frames,
            message: format!(
                "{frames} frames with velocity spikes / discontinuities (worst: {what})"
            ),
        });
    }
    let below: Vec<(usize, f64)> = track
        .lowest_z
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, z)| *z < GROUND_PENETRATION_TOL)
        .collect();
    if !below.is_empty() {
        let (t, z) = below
            .iter()
            .copied()
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        out.push(Warning {
            kind: WarningKind::GroundPenetration,
            count: below.len(),
            message: format!("{} frames with the lowest body point below the ground (deepest {:.1} mm at frame {t}; grounding on import lifts the clip: `vms motion import --ground`)", below.len(), z * 1000.0),
        });
    }
    out
}
