//! Where a clip's floor is, from its foot contacts: which foot is in stance at each frame, the
//! clip's stance level (the height its soles rest at), and a slow per-frame correction where that
//! level drifts inside the clip. Grounding (`crate::ground`, `vms motion import --ground`) and
//! the start placement of an episode (`vms_sim::Reference`) use this one rule.
//!
//! The rule (soles z_f(t) and foot speeds v_f(t) from [`MotionTrack`]):
//! 1. a foot is *slow* at frame t when v_f(t) < [`STANCE_SPEED`];
//! 2. a foot is *in stance* at t when t lies in a run of at least [`STANCE_MIN_S`] seconds of
//!    consecutive slow frames of that foot: a foot resting on the ground stays still, a foot in
//!    flight is slow for a few frames at most (at a jump's apex its vertical speed passes 0.25 m/s
//!    within about 0.05 s), and a single noisy frame breaks a run instead of making one;
//! 3. the floor sample of a frame with a foot in stance is the lowest sole in stance, s(t) =
//!    min_{f in stance} z_f(t) (a foot held still in the air over a supporting one is not the
//!    floor); the clip's floor level L is the median of s(t);
//! 4. the per-frame floor f(t) is the median of s within ±[`DRIFT_WINDOW_S`] seconds of t where
//!    that window holds at least [`DRIFT_MIN_SAMPLES`] samples, else L, then smoothed by a moving
//!    average over ±[`DRIFT_SMOOTH_S`] seconds: a retargeted clip whose feet sink through the
//!    floor or rise above it (a retargeting artifact: real soles in stance stay on the ground) is
//!    followed, and the correction changes slowly;
//! 5. a frame is a *flight* frame only when no foot is in stance.
//!
//! The minimum of the lowest point over all frames (the previous rule) is not used anywhere: a
//! single frame whose foot dips under the floor made every ordinary standing frame look like
//! flight.

use crate::track::MotionTrack;

/// A foot slower than this is a stance candidate [m/s].
pub const STANCE_SPEED: f64 = 0.25;
/// Shortest run of slow frames that is a stance [s].
pub const STANCE_MIN_S: f64 = 0.1;
/// Half-width of the window of the per-frame floor's median [s].
pub const DRIFT_WINDOW_S: f64 = 0.5;
/// Fewest floor samples a window needs for its own floor (else the clip's level).
pub const DRIFT_MIN_SAMPLES: usize = 10;
/// Half-width of the moving average that smooths the per-frame floor [s].
pub const DRIFT_SMOOTH_S: f64 = 0.25;

/// The floor of one clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    /// L: the clip's stance level [m] (the median stance sole height).
    pub level: f64,
    /// f(t): the floor under each frame [m] (L where the clip's floor does not drift).
    pub per_frame: Vec<f64>,
    /// Whether each foot [left, right] is in stance at each frame.
    pub stance: Vec<[bool; 2]>,
}

/// What [`Floor::report`] says of a clip (`vms motion inspect`, `vms curate`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FloorReport {
    /// −L: the constant shift of the root height that puts the clip's stance level on z = 0 [m].
    pub offset_m: f64,
    /// Largest |f(t) − L|: how far the floor drifts inside the clip [m].
    pub drift_m: f64,
    /// Fraction of frames with at least one foot in stance.
    pub stance_fraction: f64,
    /// The lowest body point above the floor, z_low(t) − f(t): 10th, 50th, 90th percentile [m].
    pub lowest_p10_m: f64,
    pub lowest_p50_m: f64,
    pub lowest_p90_m: f64,
    /// Where an episode started at frame 0 puts the lowest body point above the ground [m]: 0
    /// unless frame 0 is a flight frame.
    pub frame0_drop_m: f64,
    /// Fraction of frames where a start would put the lowest body point more than 1 cm above
    /// the ground (flight frames that high).
    pub airborne_start_fraction: f64,
}

/// The `p`-quantile (0 … 1, nearest rank) of `v` (sorted in place); NaN for no values.
fn quantile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * p).round() as usize;
    v[i.min(v.len() - 1)]
}

impl Floor {
    /// The floor of a clip whose track is `track`, played at `fps`. `None` when the clip has
    /// no frames or a non-finite sole height.
    pub fn estimate(track: &MotionTrack, fps: f64) -> Option<Floor> {
        let n = track.sole_z.len();
        if n == 0
            || track.sole_z.iter().flatten().any(|z| !z.is_finite())
            || track.lowest_z.iter().any(|z| !z.is_finite())
        {
            return None;
        }
        let min_run = (STANCE_MIN_S * fps).round().max(1.0) as usize;
        let mut stance = vec![[false; 2]; n];
        for f in 0..2 {
            let mut t = 0;
            while t < n {
                let start = t;
                while t < n && track.foot_speed[t][f] < STANCE_SPEED {
                    t += 1;
                }
                if t - start >= min_run {
                    for s in &mut stance[start..t] {
                        s[f] = true;
                    }
                }
                t = t.max(start + 1);
            }
        }
        // s(t): the lowest sole in stance (NaN without one).
        let sample: Vec<f64> = (0..n)
            .map(|t| {
                (0..2)
                    .filter(|&f| stance[t][f])
                    .map(|f| track.sole_z[t][f])
                    .fold(f64::NAN, f64::min)
            })
            .collect();
        let mut all: Vec<f64> = sample.iter().copied().filter(|z| !z.is_nan()).collect();
        let level = if all.is_empty() {
            // No foot ever rests: the soles' low decile stands in for the floor.
            let mut soles: Vec<f64> = track.sole_z.iter().flatten().copied().collect();
            quantile(&mut soles, 0.1)
        } else {
            quantile(&mut all, 0.5)
        };
        let w = (DRIFT_WINDOW_S * fps).round().max(1.0) as usize;
        let mut buf = Vec::with_capacity(2 * w + 1);
        let median: Vec<f64> = (0..n)
            .map(|t| {
                buf.clear();
                let (a, b) = (t.saturating_sub(w), (t + w + 1).min(n));
                buf.extend(sample[a..b].iter().copied().filter(|z| !z.is_nan()));
                if buf.len() >= DRIFT_MIN_SAMPLES {
                    quantile(&mut buf, 0.5)
                } else {
                    level
                }
            })
            .collect();
        let k = (DRIFT_SMOOTH_S * fps).round() as usize;
        let per_frame = (0..n)
            .map(|t| {
                let (a, b) = (t.saturating_sub(k), (t + k + 1).min(n));
                median[a..b].iter().sum::<f64>() / (b - a) as f64
            })
            .collect();
        Some(Floor {
            level,
            per_frame,
            stance,
        })
    }

    /// Whether frame `t` is a flight frame: no foot in stance (false past the clip's end).
    pub fn flight(&self, t: usize) -> bool {
        self.stance.get(t).is_some_and(|s| !s[0] && !s[1])
    }

    /// Where frame `t`'s lowest body point belongs at an episode start [m above the ground]: 0
    /// where a foot is in stance, its height above the frame's floor in flight (a hop stays a
    /// hop; never below the ground).
    pub fn clearance(&self, t: usize, lowest_z: f64) -> f64 {
        match self.per_frame.get(t) {
            Some(f) if self.flight(t) => (lowest_z - f).max(0.0),
            _ => 0.0,
        }
    }

    /// The figures of a clip with this floor and lowest points `lowest_z`.
    pub fn report(&self, lowest_z: &[f64]) -> FloorReport {
        let n = self.per_frame.len().min(lowest_z.len());
        let mut above: Vec<f64> = (0..n).map(|t| lowest_z[t] - self.per_frame[t]).collect();
        let stance = self.stance.iter().filter(|s| s[0] || s[1]).count();
        FloorReport {
            offset_m: -self.level,
            drift_m: self
                .per_frame
                .iter()
                .map(|f| (f - self.level).abs())
                .fold(0.0, f64::max),
            stance_fraction: if n > 0 {
                stance as f64 / self.stance.len() as f64
            } else {
                0.0
            },
            lowest_p10_m: quantile(&mut above, 0.1),
            lowest_p50_m: quantile(&mut above, 0.5),
            lowest_p90_m: quantile(&mut above, 0.9),
            frame0_drop_m: lowest_z.first().map_or(0.0, |&z| self.clearance(0, z)),
            airborne_start_fraction: if n > 0 {
                (0..n)
                    .filter(|&t| self.clearance(t, lowest_z[t]) > 0.01)
                    .count() as f64
                    / n as f64
            } else {
                0.0
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// A track of `n` frames whose soles are at `sole(t)` with foot speeds `speed(t)` (only the
    /// fields the floor reads).
    fn track(
        n: usize,
        sole: impl Fn(usize) -> [f64; 2],
        speed: impl Fn(usize) -> [f64; 2],
    ) -> MotionTrack {
        let sole_z: Vec<[f64; 2]> = (0..n).map(&sole).collect();
        MotionTrack {
            root_lin_vel: vec![Vector3::zeros(); n],
            root_ang_vel: vec![Vector3::zeros(); n],
            q_vel: vec![[0.0; vms_robot::G1_DOF]; n],
            keybody_pos: vec![Vec::new(); n],
            keybody_rot: vec![Vec::new(); n],
            keybody_lin_vel: vec![Vec::new(); n],
            keybody_ang_vel: vec![Vec::new(); n],
            keybody_pos_local: vec![Vec::new(); n],
            keybody_rot_local: vec![Vec::new(); n],
            lowest_z: sole_z.iter().map(|s| s[0].min(s[1])).collect(),
            sole_z,
            foot_speed: (0..n).map(speed).collect(),
        }
    }

    #[test]
    fn one_dip_does_not_move_the_floor_or_make_standing_frames_flight() {
        // Standing 3 cm above z = 0, one frame dips 9 cm under it (its foot fast around it).
        let t = track(
            200,
            |t| if t == 50 { [-0.06, 0.03] } else { [0.03, 0.03] },
            |t| {
                if (49..=51).contains(&t) {
                    [2.0, 0.0]
                } else {
                    [0.0, 0.0]
                }
            },
        );
        let f = Floor::estimate(&t, 50.0).unwrap();
        assert!((f.level - 0.03).abs() < 1e-12, "{}", f.level);
        assert!((0..200).all(|i| !f.flight(i)));
        assert!((0..200).all(|i| f.clearance(i, t.lowest_z[i]) == 0.0));
        let r = f.report(&t.lowest_z);
        assert!((r.offset_m + 0.03).abs() < 1e-12);
        assert_eq!(r.frame0_drop_m, 0.0);
        assert_eq!(r.stance_fraction, 1.0);
    }

    #[test]
    fn a_jump_is_flight_and_keeps_its_height() {
        // Frames 80–99: both feet off the ground, rising to 0.2 m and moving fast.
        let air = |t: usize| (80..100).contains(&t);
        let h = |t: usize| {
            if air(t) {
                0.2 * ((t - 79) as f64 / 21.0 * std::f64::consts::PI).sin()
            } else {
                0.0
            }
        };
        let t = track(
            200,
            |t| [h(t); 2],
            |t| if air(t) { [1.0; 2] } else { [0.0; 2] },
        );
        let f = Floor::estimate(&t, 50.0).unwrap();
        assert!(f.level.abs() < 1e-12);
        assert!(f.flight(90) && !f.flight(70));
        assert!((f.clearance(90, t.lowest_z[90]) - h(90)).abs() < 1e-12);
    }

    #[test]
    fn a_drifting_floor_is_followed_slowly() {
        // The soles sink 6 cm in the first second and stay there (a retargeting artifact), the
        // feet at rest: the start is stance, the floor follows the sink.
        let n = 500;
        let z = |t: usize| -0.06 * (t as f64 / 50.0).min(1.0);
        let t = track(n, |t| [z(t); 2], |_| [0.05; 2]);
        let f = Floor::estimate(&t, 50.0).unwrap();
        assert!(
            (0..n).all(|i| (f.per_frame[i] - z(i)).abs() < 0.02),
            "{:?}",
            &f.per_frame[..5]
        );
        assert!((0..n).all(|i| !f.flight(i) && f.clearance(i, t.lowest_z[i]) < 0.01));
        assert!(f.report(&t.lowest_z).drift_m > 0.02);
        // The correction moves no faster than the sink itself (1.2 mm per frame): no velocity
        // spike in the grounded reference.
        assert!(f
            .per_frame
            .windows(2)
            .all(|w| (w[1] - w[0]).abs() <= 1.2e-3 + 1e-9));
    }

    #[test]
    fn bad_tracks_have_no_floor() {
        assert!(Floor::estimate(&track(0, |_| [0.0; 2], |_| [0.0; 2]), 50.0).is_none());
        assert!(Floor::estimate(&track(3, |_| [f64::NAN, 0.0], |_| [0.0; 2]), 50.0).is_none());
    }
}
