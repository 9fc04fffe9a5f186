//! A reference clip as an episode tracks it: the clip with its derived tracks (velocities,
//! keybody poses), its frames as kinematic states, and where its start frames belong above the
//! ground.

use vms_motion::{MotionClip, MotionTrack};
use vms_robot::Robot;

use crate::state::KinState;

/// A reference clip with its derived tracks.
#[derive(Debug, Clone)]
pub struct Reference {
    pub clip: MotionClip,
    pub track: MotionTrack,
}

impl Reference {
    pub fn new(clip: MotionClip, robot: &Robot) -> Reference {
        let track = MotionTrack::new(&clip, robot);
        Reference { clip, track }
    }
    pub fn frame(&self, t: usize) -> KinState {
        KinState::from_reference(&self.clip, &self.track, t)
    }

    /// The clip's own floor: the lowest body point over all its frames [m] (≠ 0 where a
    /// retargeted clip floats above the ground or dips under it).
    pub fn floor_z(&self) -> f64 {
        self.track
            .lowest_z
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }

    /// Where frame `t`'s lowest body point belongs at an episode start [m above the ground]: 0
    /// when it is within `START_CONTACT_Z` of the clip's floor (its feet are meant to be on
    /// the ground), else its height above that floor (a hop stays a hop).
    pub fn clearance(&self, t: usize) -> f64 {
        let floor = self.floor_z();
        let above = self.track.lowest_z.get(t).map_or(0.0, |z| z - floor);
        if above.is_finite() && above > START_CONTACT_Z {
            above
        } else {
            0.0
        }
    }
}

/// A reference frame whose lowest point is within this height of its clip's floor [m] is a
/// contact frame: an episode that starts there starts on the ground.
pub const START_CONTACT_Z: f64 = 0.05;
