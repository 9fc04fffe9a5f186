//! Grounding: the root height of every frame shifted by −f(t), the floor under that frame
//! (`crate::floor`: the stance level of the clip's feet, with a slow per-frame correction where it
//! drifts), so that the soles of stance frames rest on z = 0. Clips retargeted with another floor
//! or foot model than the G1's collision geometry put the feet under the floor (or above it), and
//! a reference foot 8 cm under the floor asks the policy for a root height that it cannot reach.
//! The shift is constant where the floor does not drift, so jumps, crouches and the root's path
//! stay as they are; a clip's lowest point over all frames plays no part (one noisy dip would make
//! the whole clip float).

use vms_robot::Robot;

use crate::clip::MotionClip;
use crate::floor::Floor;
use crate::track::MotionTrack;

/// Adds `dz` to the root height p_z of every frame.
pub fn shift_root_height(clip: &mut MotionClip, dz: f64) {
    for p in &mut clip.root_pos {
        p.z += dz;
    }
}

/// Grounds `clip` in place by its floor (see the module comment) and returns that floor, as it
/// was before the shift; `None` (the clip unchanged) where it has none (no frames, or a
/// non-finite height).
pub fn ground(clip: &mut MotionClip, robot: &Robot) -> Option<Floor> {
    let floor = Floor::estimate(&MotionTrack::new(clip, robot), clip.fps)?;
    for (p, f) in clip.root_pos.iter_mut().zip(&floor.per_frame) {
        p.z -= f;
    }
    Some(floor)
}

/// The clip JSON that `vms motion inspect --json` prints and the MuJoCo scripts read
/// (`bench/sim2sim_mujoco.py`): the clip's series (`MotionClip::series_json`) with its floor's
/// (`floor_z`, f(t), and `flight`, from [`Floor::estimate`]; 0 and no flight where it has none).
pub fn clip_json(clip: &MotionClip, robot: &Robot) -> serde_json::Value {
    let n = clip.frames();
    match Floor::estimate(&MotionTrack::new(clip, robot), clip.fps) {
        Some(f) => {
            let flight: Vec<bool> = (0..f.stance.len()).map(|t| f.flight(t)).collect();
            clip_json_with_floor(clip, &f.per_frame, &flight)
        }
        None => clip_json_with_floor(clip, &vec![0.0; n], &vec![false; n]),
    }
}

/// A clip's series ([`MotionClip::series_json`]) with a given floor series beside them:
/// `floor_z` = f(t) [m] and `flight` (no foot in stance at frame t). [`clip_json`] estimates
/// them; `vms sim2sim` passes the grounded references' (f = 0, their own flight frames).
pub fn clip_json_with_floor(
    clip: &MotionClip,
    floor_z: &[f64],
    flight: &[bool],
) -> serde_json::Value {
    let mut v = clip.series_json();
    if let Some(o) = v.as_object_mut() {
        o.insert("floor_z".into(), serde_json::json!(floor_z));
        o.insert("flight".into(), serde_json::json!(flight));
    }
    v
}
