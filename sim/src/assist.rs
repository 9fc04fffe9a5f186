//! The assistive root wrench (`vms_config::assist`): a spring–damper at the pelvis toward the
//! reference root, scaled by the learner's assist scale s and annealed to zero during training.
//! Evaluation never sets s, so every reported figure is of the policy alone.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use vms_config::AssistGains;

/// Where the assist pulls the pelvis: the reference root of the frame the policy step is scored
/// against (world frame; the height shifted as the episode's start was placed on the floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootTarget {
    /// p_ref [m].
    pub pos: Vector3<f64>,
    /// r_ref.
    pub rot: UnitQuaternion<f64>,
    /// v_ref, pelvis-origin velocity [m/s].
    pub lin_vel: Vector3<f64>,
    /// ω_ref [rad/s].
    pub ang_vel: Vector3<f64>,
}

/// F = s (k_p (p_ref − p) + k_d (v_ref − v)) and τ = s (k_r log(r_ref r⁻¹) + d_r (ω_ref − ω)),
/// each clamped to its largest magnitude: the force [N] and the torque about the pelvis origin
/// [N m], world axes, for the robot at `root` moving with (v, ω).
pub fn root_wrench(
    gains: &AssistGains,
    scale: f64,
    target: &RootTarget,
    root: &Isometry3<f64>,
    lin_vel: &Vector3<f64>,
    ang_vel: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let dp = target.pos - root.translation.vector;
    let dr = (target.rot * root.rotation.inverse()).scaled_axis();
    let f = (dp * gains.kp_pos + (target.lin_vel - lin_vel) * gains.kd_pos) * scale;
    let t = (dr * gains.kp_rot + (target.ang_vel - ang_vel) * gains.kd_rot) * scale;
    (
        clamp_norm(f, gains.max_force),
        clamp_norm(t, gains.max_torque),
    )
}

fn clamp_norm(x: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = x.norm();
    if n > max {
        x * (max / n)
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    #[test]
    fn the_wrench_pulls_toward_the_target_scales_and_clamps() {
        let g = AssistGains::default();
        let target = RootTarget {
            pos: Vector3::new(0.0, 0.0, 0.8),
            rot: UnitQuaternion::identity(),
            lin_vel: Vector3::zeros(),
            ang_vel: Vector3::zeros(),
        };
        let tilted = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1);
        let root = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.75), tilted);
        let (f, t) = root_wrench(
            &g,
            1.0,
            &target,
            &root,
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        assert!(
            (f - Vector3::new(0.0, 0.0, 0.05 * g.kp_pos)).norm() < 1e-9,
            "{f}"
        );
        // Tilted +0.1 rad about x: the torque rights it about −x.
        assert!(
            (t - Vector3::new(-0.1 * g.kp_rot, 0.0, 0.0)).norm() < 1e-9,
            "{t}"
        );
        let (f2, t2) = root_wrench(
            &g,
            0.5,
            &target,
            &root,
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        assert!((f2 - f * 0.5).norm() < 1e-9 && (t2 - t * 0.5).norm() < 1e-9);
        let (f0, t0) = root_wrench(
            &g,
            0.0,
            &target,
            &root,
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        assert_eq!((f0.norm(), t0.norm()), (0.0, 0.0));
        // Damping opposes the velocity error; far away the force saturates.
        let (fv, _) = root_wrench(
            &g,
            1.0,
            &target,
            &Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.8), UnitQuaternion::identity()),
            &Vector3::new(0.5, 0.0, 0.0),
            &Vector3::zeros(),
        );
        assert!(
            (fv - Vector3::new(-0.5 * g.kd_pos, 0.0, 0.0)).norm() < 1e-9,
            "{fv}"
        );
        let far = Isometry3::from_parts(Translation3::new(3.0, 0.0, 0.8), tilted);
        let (ff, _) = root_wrench(&g, 1.0, &target, &far, &Vector3::zeros(), &Vector3::zeros());
        assert!((ff.norm() - g.max_force).abs() < 1e-9 && ff.x < 0.0);
    }
}
