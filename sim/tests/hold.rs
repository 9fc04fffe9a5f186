//! PD holds the default pose with zero actions when the gains are stiff enough, and the robot
//! falls without gains; torques are clipped to the effort limits.

use vms_robot::{Robot, G1_DOF};
use vms_sim::hold::{hold, stand_gains};
use vms_sim::{Gains, PdController, WorldConfig};

#[test]
fn stiff_gains_stand_for_20_seconds() {
    let robot = Robot::g1();
    let r = hold(robot, stand_gains(robot), 20.0, &WorldConfig::default());
    assert!(!r.fell, "{r:?}");
    assert!(r.start_pelvis_height - r.min_pelvis_height < 0.05, "{r:?}");
    assert!(r.max_tilt_deg < 10.0, "{r:?}");
    assert_eq!(r.physics_steps, 4000);
}

#[test]
fn zero_gains_fall() {
    let robot = Robot::g1();
    let r = hold(
        robot,
        Gains::from_robot(robot).scaled(0.0),
        5.0,
        &WorldConfig::default(),
    );
    assert!(r.fell, "{r:?}");
    assert!(r.seconds_upright < 2.0, "{r:?}");
    assert!(r.min_pelvis_height < 0.45);
}

#[test]
#[allow(clippy::needless_range_loop)]
fn torques_are_clipped_and_scaled_by_motor_strength() {
    let robot = Robot::g1();
    let mut pd = PdController::new(robot, Gains::from_robot(robot));
    let q = [0.0; G1_DOF];
    let target = [10.0; G1_DOF]; // huge error: every joint saturates
    let tau = pd.torques(&target, &q, &q);
    for i in 0..G1_DOF {
        assert_eq!(tau[i], robot.model.dof_joint(i).limit.effort, "joint {i}");
    }
    let small: [f64; G1_DOF] = [0.01; G1_DOF];
    let qd = [0.1; G1_DOF];
    let tau = pd.torques(&small, &q, &qd);
    for i in 0..G1_DOF {
        let want = robot.config.joint[i].kp * 0.01 - robot.config.joint[i].kd * 0.1;
        assert!((tau[i] - want).abs() < 1e-12);
    }
    pd.strength = [0.9; G1_DOF];
    let tau = pd.torques(&target, &q, &q);
    assert!((tau[3] - 0.9 * 139.0).abs() < 1e-9);
}
