//! Grounding: one constant height shift Δz of the root for a whole clip, so that the clip's lowest
//! body point over all frames, min_t z_low(t), touches the floor (z = 0): the height fix of the
//! PBHC / ASAP motion library. Clips retargeted with another floor or foot model than the G1's
//! collision geometry put the feet under the floor (or above it) in every frame, and a reference
//! foot 8 cm under the floor asks the policy for a root height that it cannot reach. A constant
//! shift keeps jumps, crouches and the root's path as they are.

use crate::clip::MotionClip;

/// Δz = −min_t z_low(t) [m], the shift that grounds a clip whose lowest body point per frame is
/// `lowest_z`; `None` for no frames or a non-finite height.
pub fn ground_offset(lowest_z: &[f64]) -> Option<f64> {
    let low = lowest_z.iter().copied().fold(f64::INFINITY, f64::min);
    (low.is_finite() && lowest_z.iter().all(|z| z.is_finite())).then_some(-low)
}

/// Adds `dz` to the root height p_z of every frame.
pub fn shift_root_height(clip: &mut MotionClip, dz: f64) {
    for p in &mut clip.root_pos {
        p.z += dz;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_offset_lifts_the_deepest_frame_to_the_floor() {
        assert_eq!(ground_offset(&[0.01, -0.08, -0.03]), Some(0.08));
        assert_eq!(ground_offset(&[0.05, 0.02]), Some(-0.02));
        assert_eq!(ground_offset(&[]), None);
        assert_eq!(ground_offset(&[0.0, f64::NAN]), None);
    }
}
