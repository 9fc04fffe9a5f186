//! Resampling to the policy rate: frame i is at t = i / 50 s for every t ≤ (N − 1) / fps_source;
//! positions and joints are interpolated linearly, the root rotation by slerp.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use vms_robot::G1_DOF;

use crate::clip::{MotionClip, SourceMotion, POLICY_FPS};

/// Number of frames at `fps_out` covering a clip of `frames` at `fps_in`.
pub fn resampled_len(frames: usize, fps_in: f64, fps_out: f64) -> usize {
    if frames == 0 {
        return 0;
    }
    let duration = (frames - 1) as f64 / fps_in;
    (duration * fps_out + 1e-9).floor() as usize + 1
}

/// Converts a checked source clip (unit quaternions) to the internal 23-DoF form at 50 Hz.
pub fn to_policy_rate(src: &SourceMotion) -> MotionClip {
    resample(src, POLICY_FPS)
}

/// Converts a checked source clip to the internal 23-DoF form at `fps_out`.
pub fn resample(src: &SourceMotion, fps_out: f64) -> MotionClip {
    let n = src.frames();
    // Make consecutive quaternions lie in one hemisphere so that slerp takes the short way.
    let mut quats: Vec<UnitQuaternion<f64>> = Vec::with_capacity(n);
    for q in &src.root_quat_xyzw {
        let mut u = UnitQuaternion::new_normalize(Quaternion::new(q[3], q[0], q[1], q[2]));
        if let Some(prev) = quats.last() {
            if prev.coords.dot(&u.coords) < 0.0 {
                u = UnitQuaternion::new_unchecked(-u.into_inner());
            }
        }
        quats.push(u);
    }
    let joints = |t: usize| -> [f64; G1_DOF] {
        std::array::from_fn(|i| src.joints[t * src.dof + src.joint_map[i]])
    };
    let len = resampled_len(n, src.fps, fps_out);
    let mut clip = MotionClip {
        name: src.name.clone(),
        fps: fps_out,
        root_pos: Vec::with_capacity(len),
        root_rot: Vec::with_capacity(len),
        q: Vec::with_capacity(len),
        contacts: src.contacts.as_ref().map(|_| Vec::with_capacity(len)),
    };
    for i in 0..len {
        let s = i as f64 / fps_out * src.fps;
        let k = (s.floor() as usize).min(n - 2);
        let a = (s - k as f64).clamp(0.0, 1.0);
        let (p0, p1) = (
            Vector3::from(src.root_pos[k]),
            Vector3::from(src.root_pos[k + 1]),
        );
        clip.root_pos.push(p0.lerp(&p1, a));
        clip.root_rot.push(UnitQuaternion::new_normalize(
            quats[k].slerp(&quats[k + 1], a).into_inner(),
        ));
        let (q0, q1) = (joints(k), joints(k + 1));
        clip.q
            .push(std::array::from_fn(|j| q0[j] + a * (q1[j] - q0[j])));
        if let (Some(out), Some(c)) = (clip.contacts.as_mut(), src.contacts.as_ref()) {
            out.push(if a < 0.5 { c[k] } else { c[k + 1] });
        }
    }
    clip
}
