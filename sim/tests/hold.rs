//! PD holds the default pose with zero actions when the gains are stiff enough, and the robot
//! falls without gains; torques are clipped to the effort limits.

use vms_robot::{Robot, G1_DOF};
use vms_sim::hold::{hold, stand_gains};
use vms_sim::{Engine, Gains, PdController, WorldConfig};

const ENGINES: [Engine; 2] = [Engine::Articulated, Engine::Rapier];

fn config(engine: Engine) -> WorldConfig {
    WorldConfig {
        engine,
        ..Default::default()
    }
}

#[test]
fn stiff_gains_stand_for_20_seconds() {
    let robot = Robot::g1();
    for engine in ENGINES {
        let r = hold(robot, stand_gains(robot), 20.0, &config(engine));
        assert!(!r.fell, "{engine}: {r:?}");
        assert!(
            r.start_pelvis_height - r.min_pelvis_height < 0.05,
            "{engine}: {r:?}"
        );
        assert!(r.max_tilt_deg < 10.0, "{engine}: {r:?}");
        assert_eq!(r.physics_steps, 4000);
    }
}

#[test]
fn zero_gains_fall() {
    let robot = Robot::g1();
    for engine in ENGINES {
        let r = hold(
            robot,
            Gains::from_robot(robot).scaled(0.0),
            5.0,
            &config(engine),
        );
        assert!(r.fell, "{engine}: {r:?}");
        assert!(r.seconds_upright < 2.0, "{engine}: {r:?}");
        assert!(r.min_pelvis_height < 0.45);
    }
}

/// The two engines agree on how long the training gains (which need a policy to balance) keep
/// the robot up: ≈ 1.1 s in both.
#[test]
fn engines_agree_on_the_training_gains_fall() {
    let robot = Robot::g1();
    let t: Vec<f64> = ENGINES
        .iter()
        .map(|&e| hold(robot, Gains::from_robot(robot), 5.0, &config(e)).seconds_upright)
        .collect();
    assert!(t[0] > 0.5 && t[0] < 2.0, "{t:?}");
    assert!(
        (t[0] - t[1]).abs() < 0.1,
        "articulated {} s vs rapier {} s",
        t[0],
        t[1]
    );
}

#[test]
#[allow(clippy::needless_range_loop)]
fn torques_are_scaled_by_motor_strength_then_clipped() {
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
    // Strength scales the PD torque before the clamp: a weaker motor far from its target
    // still saturates at its effort limit, and a small torque is scaled.
    pd.strength = [0.9; G1_DOF];
    let tau = pd.torques(&target, &q, &q);
    assert_eq!(tau[3], 139.0);
    let tau = pd.torques(&small, &q, &qd);
    let want = 0.9 * (robot.config.joint[3].kp * 0.01 - robot.config.joint[3].kd * 0.1);
    assert!((tau[3] - want).abs() < 1e-12);
}
