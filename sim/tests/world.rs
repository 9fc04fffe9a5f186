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
