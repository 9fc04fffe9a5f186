//! A reference clip as an episode tracks it: the clip grounded by its feet's stance level
//! (`vms_motion::floor`: stance soles rest on z = 0, with a slow per-frame correction where the
//! clip's floor drifts), its derived tracks (velocities, keybody poses), its frames as kinematic
//! states, and where its start frames belong above the ground.

use nalgebra::Isometry3;
use vms_motion::{Floor, MotionClip, MotionTrack};
use vms_robot::{Robot, G1_DOF};

use crate::state::KinState;

/// A reference clip with its derived tracks.
#[derive(Debug, Clone)]
pub struct Reference {
    /// The clip, grounded (its root heights shifted by −f(t)).
    pub clip: MotionClip,
    pub track: MotionTrack,
    /// The floor of the clip as it came (before grounding): which foot is in stance at each
    /// frame and the shift f(t) that grounding removed.
    pub floor: Option<Floor>,
}

impl Reference {
    /// The reference of `clip`, grounded by its floor (a clip without one, i.e. with no frame,
    /// stays as it is).
    pub fn new(mut clip: MotionClip, robot: &Robot) -> Reference {
        let floor = vms_motion::ground::ground(&mut clip, robot);
        let track = MotionTrack::new(&clip, robot);
        Reference { clip, track, floor }
    }

    pub fn frame(&self, t: usize) -> KinState {
        KinState::from_reference(&self.clip, &self.track, t)
    }

    /// Whether frame `t` is a flight frame: no foot in stance (`vms_motion::floor`).
    pub fn flight(&self, t: usize) -> bool {
        self.floor.as_ref().is_some_and(|f| f.flight(t))
    }

    /// Where frame `t`'s lowest body point belongs at an episode start [m above the ground]: 0
    /// when a foot is in stance (the feet are meant to be on the ground), else the frame's
    /// height above the floor (a hop stays a hop).
    pub fn clearance(&self, t: usize) -> f64 {
        let low = self.track.lowest_z.get(t).copied().unwrap_or(0.0);
        if self.flight(t) && low.is_finite() {
            low.max(0.0)
        } else {
            0.0
        }
    }

    /// Moves `root` vertically so that the body at joints `q` has its lowest point where frame
    /// `t` means it to be: on the floor in stance frames (the RSI noise of the joints does not
    /// start it dropping or buried), at the frame's clearance in flight. `buf` holds one pose
    /// per link. Returns the vertical shift applied [m].
    pub fn place(
        &self,
        t: usize,
        robot: &Robot,
        root: &mut Isometry3<f64>,
        q: &[f64; G1_DOF],
        buf: &mut [Isometry3<f64>],
    ) -> f64 {
        vms_robot::forward_kinematics_into(&robot.model, root, q, buf).expect("23 joints");
        let lowest = vms_robot::lowest_point_z(&robot.model, buf);
        let dz = self.clearance(t) - lowest;
        root.translation.vector.z += dz;
        dz
    }
}
