//! Both engines' worlds match the robot model: body poses equal FK, mass, joint readback.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use vms_robot::{forward_kinematics, Robot, G1_DOF};
use vms_sim::{Engine, G1World, WorldConfig};

#[test]
fn world_poses_match_forward_kinematics() {
    for engine in [Engine::Articulated, Engine::Rapier] {
        check_poses(engine);
    }
}

fn check_poses(engine: Engine) {
    let robot = Robot::g1();
    let mut w = G1World::new(
        robot,
        &WorldConfig {
            engine,
            ..Default::default()
        },
    );
    assert_eq!(w.engine(), engine);
    assert!((w.mass() - 33.34).abs() < 0.005, "{}", w.mass());
    let (lo, hi) = robot.joint_limits();
    let q: [f64; G1_DOF] = std::array::from_fn(|i| {
        lo[i] + (hi[i] - lo[i]) * (0.2 + 0.6 * ((i * 7) % 11) as f64 / 10.0)
    });
    let root = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 1.1),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
    );
    w.set_state(&root, &q, &[0.0; 6], &[0.0; G1_DOF]);
    let (qr, _) = w.joint_state();
    for i in 0..G1_DOF {
        assert!(
            (qr[i] - q[i]).abs() < 1e-5,
            "joint {i}: {} vs {}",
            qr[i],
            q[i]
        );
    }
    let fk = forward_kinematics(&robot.model, &root, &q).unwrap();
    for (li, link) in robot.model.links.iter().enumerate() {
        let (b, in_body) = w.link_in_body()[li];
        let got = w.body_pose(b) * in_body;
        assert!(
            (got.translation.vector - fk[li].translation.vector).norm() < 1e-4,
            "{}: {:?} vs {:?}",
            link.name,
            got.translation,
            fk[li].translation
        );
        assert!(
            got.rotation.angle_to(&fk[li].rotation) < 1e-4,
            "{}",
            link.name
        );
    }
}

/// A push adds Δv to the pelvis-origin linear velocity and Δω to the angular velocity, the same
/// in both engines (rapier's root velocity is the pelvis centre-of-mass twist, converted).
#[test]
fn pushes_add_linear_and_angular_root_velocity_in_both_engines() {
    let robot = Robot::g1();
    for engine in [Engine::Articulated, Engine::Rapier] {
        let mut w = G1World::new(
            robot,
            &WorldConfig {
                engine,
                ..Default::default()
            },
        );
        let root = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 2.0),
            UnitQuaternion::from_euler_angles(0.2, -0.1, 0.5),
        );
        let v0 = [0.1, -0.2, 0.3, 0.05, -0.1, 0.2];
        w.set_state(&root, &robot.default_pose(), &v0, &[0.0; G1_DOF]);
        let (dv, dw) = (
            nalgebra::Vector3::new(0.4, -0.3, 0.0),
            nalgebra::Vector3::new(-0.5, 0.25, 0.45),
        );
        w.push_root(dv, dw);
        let (v, om) = w.root_twist();
        for k in 0..3 {
            assert!(
                (v[k] - v0[k] - dv[k]).abs() < 1e-5,
                "{engine:?} v[{k}]: {} vs {}",
                v[k],
                v0[k] + dv[k]
            );
            assert!(
                (om[k] - v0[3 + k] - dw[k]).abs() < 1e-5,
                "{engine:?} ω[{k}]: {} vs {}",
                om[k],
                v0[3 + k] + dw[k]
            );
        }
    }
}

/// The assistive root wrench acts as an external force on the whole robot: with the joints held
/// near their default pose by stiff PD, a pelvis force of the robot's weight plus a horizontal
/// 30 N floats it (height kept, x as ½ a t² with a = 30 N / m) and a yaw couple spins it up,
/// in both engines; without the wrench it falls.
#[test]
fn a_root_wrench_moves_the_whole_robot_in_both_engines() {
    use nalgebra::Vector3;
    use vms_sim::{stand_gains, PdController};
    let robot = Robot::g1();
    let t_end = 0.5;
    let steps = (t_end / vms_sim::PHYSICS_DT) as usize;
    let run = |engine: Engine, force: Vector3<f64>, torque: Vector3<f64>| {
        let mut w = G1World::new(
            robot,
            &WorldConfig {
                engine,
                ..Default::default()
            },
        );
        let root =
            Isometry3::from_parts(Translation3::new(0.0, 0.0, 3.0), UnitQuaternion::identity());
        let q0 = robot.default_pose();
        w.set_state(&root, &q0, &[0.0; 6], &[0.0; G1_DOF]);
        let pd = PdController::new(robot, stand_gains(robot));
        for _ in 0..steps {
            let (q, qd) = w.joint_state();
            w.apply_joint_torques(&pd.torques(&q0, &q, &qd));
            w.apply_root_wrench(force, torque);
            w.step();
        }
        (w.root_pose(), w.root_twist(), w.mass())
    };
    for engine in [Engine::Articulated, Engine::Rapier] {
        let mass = G1World::new(
            robot,
            &WorldConfig {
                engine,
                ..Default::default()
            },
        )
        .mass();
        let lift = Vector3::new(30.0, 0.0, mass * 9.81);
        let (p, (v, _), _) = run(engine, lift, Vector3::zeros());
        let x_want = 0.5 * 30.0 / mass * t_end * t_end;
        let z = p.translation.z;
        assert!(
            (z - 3.0).abs() < 0.02,
            "{engine:?}: floated from 3 m to {z}"
        );
        // The pelvis is above the centre of mass: the push also pitches the robot a little,
        // and the pelvis runs ahead of the centre of mass.
        let x = p.translation.x;
        assert!(
            x > x_want && x < 1.3 * x_want,
            "{engine:?}: x {x} vs {x_want}"
        );
        assert!(v.x > 0.8 * 30.0 / mass * t_end, "{engine:?}: v {v}");
        let (p, _, _) = run(engine, Vector3::zeros(), Vector3::zeros());
        let fall = 0.5 * 9.81 * t_end * t_end;
        assert!(
            (3.0 - p.translation.z - fall).abs() < 0.05,
            "{engine:?}: fell {}",
            3.0 - p.translation.z
        );
        let (_, (_, w), _) = run(engine, lift, Vector3::new(0.0, 0.0, 20.0));
        assert!(w.z > 1.0 && w.xy().norm() < 0.2 * w.z, "{engine:?}: ω {w}");
    }
}
