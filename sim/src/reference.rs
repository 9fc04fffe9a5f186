//! A reference clip as an episode tracks it: the clip with its derived tracks (velocities,
//! keybody poses), its frames as kinematic states, and where its start frames belong above the
//! ground.

use nalgebra::Isometry3;
use vms_motion::{MotionClip, MotionTrack};
use vms_robot::{Robot, G1_DOF};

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

    /// Moves `root` vertically so that the body at joints `q` has its lowest point where frame
    /// `t` means it to be: on the floor in contact frames (a clip that floats or sinks starts
    /// standing, not dropping or buried), at the frame's clearance above the clip's own floor in
    /// flight. `buf` holds one pose per link.
    pub fn place(
        &self,
        t: usize,
        robot: &Robot,
        root: &mut Isometry3<f64>,
        q: &[f64; G1_DOF],
        buf: &mut [Isometry3<f64>],
    ) {
        vms_robot::forward_kinematics_into(&robot.model, root, q, buf).expect("23 joints");
        let lowest = vms_robot::lowest_point_z(&robot.model, buf);
        root.translation.vector.z += self.clearance(t) - lowest;
    }
}

/// A reference frame whose lowest point is within this height of its clip's floor [m] is a
/// contact frame: an episode that starts there starts on the ground.
pub const START_CONTACT_Z: f64 = 0.05;
