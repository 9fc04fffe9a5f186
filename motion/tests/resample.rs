//! Resampling to 50 Hz against hand-computed values, and derived velocities.

use nalgebra::{UnitQuaternion, Vector3};
use vms_motion::clip::{Locator, MotionFormat, SourceMotion};
use vms_motion::resample::{resample, resampled_len, to_policy_rate};
use vms_motion::MotionTrack;
use vms_robot::{Robot, G1_DOF};

/// 4 frames at 30 Hz: joint 0 = frame index, root x = 0.3·frame, yaw = 30°·frame.
fn source() -> SourceMotion {
    let n = 4;
    SourceMotion {
        name: "ramp".into(),
        format: MotionFormat::Csv,
        fps: 30.0,
        root_pos: (0..n).map(|i| [0.3 * i as f64, 0.0, 0.8]).collect(),
        root_quat_xyzw: (0..n)
            .map(|i| {
                let q = UnitQuaternion::from_euler_angles(0.0, 0.0, (30.0 * i as f64).to_radians());
                [q.i, q.j, q.k, q.w]
            })
            .collect(),
        joints: (0..n)
            .flat_map(|i| (0..G1_DOF).map(move |j| if j == 0 { i as f64 } else { 0.01 * j as f64 }))
            .collect(),
        dof: G1_DOF,
        joint_map: std::array::from_fn(|i| i),
        contacts: None,
        locator: Locator::Csv {
            quat_cols: [3, 4, 5, 6],
        },
    }
}

#[test]
fn frame_count_covers_every_t_up_to_the_source_duration() {
    // (N − 1)/fps = 0.1 s → t = 0, 0.02, …, 0.1 → 6 frames
    assert_eq!(resampled_len(4, 30.0, 50.0), 6);
    // GMT squat: 304 frames at 60 Hz = 5.05 s → floor(252.5) + 1
    assert_eq!(resampled_len(304, 60.0, 50.0), 253);
    // PBHC Hooks_punch: 175 frames at 30 Hz = 5.8 s → 291 (exact multiple, no rounding loss)
    assert_eq!(resampled_len(175, 30.0, 50.0), 291);
    assert_eq!(resampled_len(2, 50.0, 50.0), 2);
}

#[test]
fn linear_and_slerp_interpolation_by_hand() {
    let c = to_policy_rate(&source());
    assert_eq!(c.frames(), 6);
    assert_eq!(c.fps, 50.0);
    // frame i at t = i/50 → source position s = 30 t = 0.6 i
    for (i, s) in [0.0, 0.6, 1.2, 1.8, 2.4, 3.0].iter().enumerate() {
        assert!(
            (c.q[i][0] - s).abs() < 1e-12,
            "frame {i}: {} vs {s}",
            c.q[i][0]
        );
        assert!((c.q[i][5] - 0.05).abs() < 1e-12);
        assert!((c.root_pos[i].x - 0.3 * s).abs() < 1e-12);
        let yaw = c.root_rot[i].euler_angles().2;
        assert!(
            (yaw - (30.0 * s).to_radians()).abs() < 1e-12,
            "frame {i}: yaw {yaw}"
        );
    }
    // identity when the rates match
    let mut src = source();
    src.fps = 50.0;
    let same = resample(&src, 50.0);
    assert_eq!(same.frames(), 4);
    assert_eq!(same.q[2][0], 2.0);
}

#[test]
fn slerp_takes_the_short_way_across_a_sign_flip() {
    let mut src = source();
    // the same rotations with alternating quaternion signs
    for (i, q) in src.root_quat_xyzw.iter_mut().enumerate() {
        if i % 2 == 1 {
            *q = q.map(|c| -c);
        }
    }
    let c = to_policy_rate(&src);
    let yaw = c.root_rot[1].euler_angles().2;
    assert!((yaw - 18f64.to_radians()).abs() < 1e-12);
}

#[test]
fn derived_velocities_by_central_differences() {
    let robot = Robot::g1();
    let c = to_policy_rate(&source());
    let tr = MotionTrack::new(&c, robot);
    // root x moves 0.3 m per 1/30 s = 9 m/s; yaw turns 30° per 1/30 s = 900°/s
    for t in 0..c.frames() {
        assert!(
            (tr.root_lin_vel[t] - Vector3::new(9.0, 0.0, 0.0)).norm() < 1e-9,
            "{t}"
        );
        assert!(
            (tr.root_ang_vel[t] - Vector3::new(0.0, 0.0, 900f64.to_radians())).norm() < 1e-6,
            "{t}"
        );
        assert!((tr.q_vel[t][0] - 30.0).abs() < 1e-9);
    }
    // keybody local positions are invariant to the root motion when q is constant in those joints
    let k = robot
        .keybody_names()
        .iter()
        .position(|n| *n == "head")
        .unwrap();
    assert!((tr.keybody_pos_local[0][k] - tr.keybody_pos_local[5][k]).norm() < 1e-12);
    assert_eq!(tr.keybody_pos[0].len(), robot.keybodies.len());
}

#[test]
fn real_clip_frame_is_the_lerp_of_its_rows() {
    let Some(p) = vms_testutil::reference("motions/TeleHuman_PBHC/Side_kick.csv") else {
        return;
    };
    let rows: Vec<Vec<f64>> = std::fs::read_to_string(&p)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let c = vms_motion::load_file(&p, &Default::default(), Robot::g1())
        .unwrap()
        .remove(0)
        .clip;
    // frame 4 → t = 0.08 s → source 2.4: 0.6·row2 + 0.4·row3
    for j in 0..G1_DOF {
        let want = 0.6 * rows[2][7 + j] + 0.4 * rows[3][7 + j];
        assert!((c.q[4][j] - want).abs() < 1e-12);
    }
    let want_z = 0.6 * rows[2][2] + 0.4 * rows[3][2];
    assert!((c.root_pos[4].z - want_z).abs() < 1e-12);
}
