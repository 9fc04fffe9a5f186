//! Near-duplicate clips: the same motion reached twice (a pickle and the CSV derived from it,
//! one capture retargeted into two libraries), whose resampled 50 Hz trajectories agree within a
//! tolerance though their bytes, names and even frame counts differ (a 29.97 fps pickle and
//! its 30 fps CSV end a frame apart). The import skips them unless told to keep them, and
//! curation excludes them (`vms_config::curate::StaticFilters::near_duplicate_*`).

use crate::clip::MotionClip;

/// Largest RMS joint-angle difference of a near-duplicate [rad].
pub const NEAR_DUPLICATE_Q_RAD: f64 = 0.05;
/// Largest RMS root-position difference of a near-duplicate [m].
pub const NEAR_DUPLICATE_ROOT_M: f64 = 0.05;

/// How far two clips are apart over their common frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Frames compared (the shorter clip's).
    pub frames: usize,
    /// RMS over frames and joints of q_a − q_b [rad].
    pub rms_q_rad: f64,
    /// RMS over frames of ‖p_a − p_b‖ (root positions) [m].
    pub rms_root_m: f64,
}

impl std::fmt::Display for Similarity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "joints {:.4} rad and root {:.1} mm RMS apart over {} frames",
            self.rms_q_rad,
            1e3 * self.rms_root_m,
            self.frames
        )
    }
}

/// Whether clips of `na` and `nb` frames can be near-duplicates: both non-empty and within 2
/// frames or 2 % of each other, whichever is more.
pub fn comparable_lengths(na: usize, nb: usize) -> bool {
    na.min(nb) > 0 && na.abs_diff(nb) <= 2.max(na.max(nb) / 50)
}

/// The distance of two clips at the same rate, when their lengths are comparable
/// ([`comparable_lengths`]); `None` otherwise.
pub fn compare(a: &MotionClip, b: &MotionClip) -> Option<Similarity> {
    let (na, nb) = (a.frames(), b.frames());
    let n = na.min(nb);
    if !comparable_lengths(na, nb) || (a.fps - b.fps).abs() > 1e-6 {
        return None;
    }
    let (mut sq, mut sp) = (0.0, 0.0);
    for t in 0..n {
        sq += a.q[t]
            .iter()
            .zip(&b.q[t])
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>();
        sp += (a.root_pos[t] - b.root_pos[t]).norm_squared();
    }
    let s = Similarity {
        frames: n,
        rms_q_rad: (sq / (n * a.q[0].len()) as f64).sqrt(),
        rms_root_m: (sp / n as f64).sqrt(),
    };
    (s.rms_q_rad.is_finite() && s.rms_root_m.is_finite()).then_some(s)
}

/// `compare`, when the clips are within `q_rad` and `root_m` of each other.
pub fn near_duplicate(
    a: &MotionClip,
    b: &MotionClip,
    q_rad: f64,
    root_m: f64,
) -> Option<Similarity> {
    compare(a, b).filter(|s| s.rms_q_rad <= q_rad && s.rms_root_m <= root_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};
    use vms_robot::G1_DOF;

    fn clip(frames: usize, phase: f64, dz: f64) -> MotionClip {
        MotionClip {
            name: "c".into(),
            fps: 50.0,
            root_pos: (0..frames)
                .map(|t| Vector3::new(0.01 * t as f64, 0.0, 0.8 + dz))
                .collect(),
            root_rot: vec![UnitQuaternion::identity(); frames],
            q: (0..frames)
                .map(|t| [(0.1 * t as f64 + phase).sin(); G1_DOF])
                .collect(),
            contacts: None,
        }
    }

    #[test]
    fn the_same_motion_a_frame_shorter_is_a_near_duplicate_and_another_is_not() {
        let a = clip(300, 0.0, 0.0);
        let s = near_duplicate(
            &a,
            &clip(299, 0.0, 0.0),
            NEAR_DUPLICATE_Q_RAD,
            NEAR_DUPLICATE_ROOT_M,
        )
        .unwrap();
        assert_eq!((s.frames, s.rms_q_rad, s.rms_root_m), (299, 0.0, 0.0));
        // A small lag (0.02 rad RMS) and 1 cm of height: still the same motion.
        let s = near_duplicate(
            &a,
            &clip(300, 0.03, 0.01),
            NEAR_DUPLICATE_Q_RAD,
            NEAR_DUPLICATE_ROOT_M,
        )
        .unwrap();
        assert!(
            s.rms_q_rad > 0.01 && (s.rms_root_m - 0.01).abs() < 1e-12,
            "{s}"
        );
        // Another motion (a quarter period apart), a clip 10 cm higher, a much shorter clip.
        assert!(near_duplicate(&a, &clip(300, 1.5, 0.0), 0.05, 0.05).is_none());
        assert!(near_duplicate(&a, &clip(300, 0.0, 0.1), 0.05, 0.05).is_none());
        assert!(compare(&a, &clip(200, 0.0, 0.0)).is_none());
        assert!(compare(&a, &clip(0, 0.0, 0.0)).is_none());
        assert!(s.to_string().contains("over 300 frames"), "{s}");
    }
}
