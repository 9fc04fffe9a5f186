//! The articulated engine against MuJoCo (a recorded free-flight trajectory) and against the
//! physical facts a simulator must keep: the ground carries the robot's weight, bodies do not
//! sink into the ground, joint limits hold, and a diverged state ends as a fall, not a panic.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde_json::Value;
use vms_robot::{Robot, G1_DOF};
use vms_sim::{stand_gains, Engine, G1World, HoldSim, WorldConfig};

fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn articulated() -> WorldConfig {
    WorldConfig {
        engine: Engine::Articulated,
        ..Default::default()
    }
}

/// `tests/data/mujoco_free_flight.json` is MuJoCo 4.0.1's trajectory of the project's URDF
/// (written by `bench/mujoco_check.py`): 0.5 s of free flight with joint limits off under
/// torques τ_i = A sin(0.7 i + 0.05 k). The articulated engine uses the same semi-implicit
/// Euler scheme on the same equations of motion, so the two agree to rounding.
#[test]
fn free_flight_matches_mujoco() {
    let robot = Robot::g1();
    let text = include_str!("data/mujoco_free_flight.json");
    let fixture: Value = serde_json::from_str(text).expect("fixture");
    let amp = fixture["amp"].as_f64().unwrap();
    let states = fixture["states"].as_array().unwrap();
    let s0 = &states[0];
    let (p, r) = (vec_of(&s0["pos"]), vec_of(&s0["quat"]));
    let root = Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::new_normalize(Quaternion::new(r[0], r[1], r[2], r[3])),
    );
    let (v, w) = (vec_of(&s0["v"]), vec_of(&s0["w"]));
    let q: [f64; G1_DOF] = vec_of(&s0["q"]).try_into().unwrap();
    let qd: [f64; G1_DOF] = vec_of(&s0["qd"]).try_into().unwrap();
    let mut world = G1World::new(
        robot,
        &WorldConfig {
            joint_limits: false,
            ..articulated()
        },
    );
    world.set_state(&root, &q, &[v[0], v[1], v[2], w[0], w[1], w[2]], &qd);
    let mut checked = 0;
    for step in 0..=100u64 {
        if let Some(s) = states.iter().find(|s| s["step"].as_u64() == Some(step)) {
            let (q, qd) = world.joint_state();
            let (v, w) = world.root_twist();
            let pose = world.root_pose();
            let close = |got: &[f64], want: Vec<f64>, tol: f64, what: &str| {
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() < tol,
                        "step {step} {what}[{i}]: {g} vs MuJoCo {w}"
                    );
                }
            };
            close(&q, vec_of(&s["q"]), 1e-8, "q");
            close(&qd, vec_of(&s["qd"]), 1e-6, "qd");
            close(
                pose.translation.vector.as_slice(),
                vec_of(&s["pos"]),
                1e-8,
                "pos",
            );
            close(v.as_slice(), vec_of(&s["v"]), 1e-7, "v");
            close(w.as_slice(), vec_of(&s["w"]), 1e-7, "w");
            checked += 1;
        }
        let tau: [f64; G1_DOF] =
            std::array::from_fn(|i| amp * (i as f64 * 0.7 + step as f64 * 0.05).sin());
        world.apply_joint_torques(&tau);
        world.step();
    }
    assert_eq!(checked, states.len());
}

/// A world of the articulated engine without joint limits, and a pose 5 m above the ground.
fn in_the_air(robot: &'static Robot) -> (G1World, Isometry3<f64>) {
    let world = G1World::new(
        robot,
        &WorldConfig {
            joint_limits: false,
            ..articulated()
        },
    );
    let root = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 5.0),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
    );
    (world, root)
}

/// Independently of MuJoCo: in free flight with no torques, gravity is the only external force,
/// so the linear momentum falls by m g t and the angular momentum about the centre of mass stays
/// (up to the first-order integrator's drift).
#[test]
fn free_flight_keeps_momentum() {
    let robot = Robot::g1();
    let (mut world, root) = in_the_air(robot);
    let (lo, hi) = robot.joint_limits();
    let q: [f64; G1_DOF] = std::array::from_fn(|i| 0.5 * (lo[i] + hi[i]));
    let qd: [f64; G1_DOF] = std::array::from_fn(|i| ((i * 5) % 7) as f64 * 0.3 - 0.9);
    world.set_state(&root, &q, &[0.5, -0.3, 1.0, 0.4, -0.8, 0.3], &qd);
    let a = world.articulated().unwrap();
    let (p0, l0, _) = a.momentum();
    let mass = a.tree().mass();
    for _ in 0..100 {
        world.apply_joint_torques(&[0.0; G1_DOF]);
        world.step();
    }
    let (p1, l1, _) = world.articulated().unwrap().momentum();
    let dp = p1 - p0;
    let want = -mass * 9.81 * 0.5;
    assert!(
        (dp.z - want).abs() < 0.005 * want.abs(),
        "Δp_z {} vs {want}",
        dp.z
    );
    assert!(dp.xy().norm() < 0.005 * p0.norm(), "Δp_xy {dp:?} of {p0:?}");
    assert!((l1 - l0).norm() < 0.02 * l0.norm(), "L {l0:?} → {l1:?}");
}

#[test]
fn the_ground_carries_the_standing_robot() {
    let robot = Robot::g1();
    let mut sim = HoldSim::new(robot, stand_gains(robot), &articulated());
    for _ in 0..400 {
        sim.step();
    }
    let world = sim.world.articulated().expect("articulated engine");
    let weight = world.tree().mass() * 9.81;
    let f = world.ground_force;
    assert!(
        (f.z - weight).abs() < 0.02 * weight,
        "{f:?} vs weight {weight}"
    );
    assert!(f.xy().norm() < 0.02 * weight, "{f:?}");
    // Both soles rest on the ground: no body sinks more than 2 mm into it.
    let (q, _) = sim.world.joint_state();
    let poses = vms_robot::forward_kinematics(&robot.model, &sim.world.root_pose(), &q).unwrap();
    let lowest = vms_robot::lowest_point_z(&robot.model, &poses);
    assert!(lowest > -0.002 && lowest < 0.002, "lowest point {lowest}");
}

#[test]
fn a_dropped_robot_lands_without_sinking() {
    let robot = Robot::g1();
    for engine in [Engine::Articulated, Engine::Rapier] {
        let mut w = G1World::new(
            robot,
            &WorldConfig {
                engine,
                ..Default::default()
            },
        );
        let q = robot.default_pose();
        let root = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.3),
            UnitQuaternion::from_euler_angles(0.4, 0.2, 0.0),
        );
        w.set_state(&root, &q, &[0.3, 0.0, -1.0, 0.0, 0.5, 0.0], &[0.0; G1_DOF]);
        let mut poses = vec![Isometry3::identity(); robot.model.links.len()];
        let mut lowest = f64::INFINITY;
        for _ in 0..600 {
            w.apply_joint_torques(&[0.0; G1_DOF]);
            w.step();
            let (q, _) = w.joint_state();
            vms_robot::forward_kinematics_into(&robot.model, &w.root_pose(), &q, &mut poses)
                .unwrap();
            lowest = lowest.min(vms_robot::lowest_point_z(&robot.model, &poses));
        }
        // It falls over and comes to rest on the ground, never deep inside it.
        let (v, _) = w.root_twist();
        assert!(lowest > -0.02, "{engine}: lowest point {lowest}");
        assert!(
            w.root_pose().translation.z < 0.4,
            "{engine}: still standing?"
        );
        assert!(v.norm() < 0.2, "{engine}: still moving at {v}");
    }
}

/// (rapier's multibody limits, one solver iteration, let the same push through by 0.59 rad.)
#[test]
fn joint_limits_hold_under_full_torque() {
    let robot = Robot::g1();
    let (lo, hi) = robot.joint_limits();
    {
        let engine = Engine::Articulated;
        let mut w = G1World::new(robot, &articulated());
        // In the air (no contacts), every joint pushed at its effort limit towards the upper
        // bound for 0.3 s.
        let root = Isometry3::translation(0.0, 0.0, 10.0);
        w.set_state(&root, &robot.default_pose(), &[0.0; 6], &[0.0; G1_DOF]);
        let tau: [f64; G1_DOF] = std::array::from_fn(|i| robot.model.dof_joint(i).limit.effort);
        let mut worst: f64 = 0.0;
        for _ in 0..60 {
            w.apply_joint_torques(&tau);
            w.step();
            let (q, _) = w.joint_state();
            for i in 0..G1_DOF {
                worst = worst.max(q[i] - hi[i]).max(lo[i] - q[i]);
            }
        }
        assert!(
            worst < 0.03,
            "{engine}: a joint passed its limit by {worst} rad"
        );
        // Without the limit rows the same torques take the joints far past them.
        {
            let mut free = G1World::new(
                robot,
                &WorldConfig {
                    joint_limits: false,
                    ..articulated()
                },
            );
            free.set_state(&root, &robot.default_pose(), &[0.0; 6], &[0.0; G1_DOF]);
            for _ in 0..20 {
                free.apply_joint_torques(&tau);
                free.step();
            }
            let (q, _) = free.joint_state();
            let over = (0..G1_DOF).filter(|&i| q[i] > hi[i] + 0.1).count();
            assert!(over > 5, "{over} joints past their limits: {q:?}");
        }
    }
}

#[test]
fn a_diverged_state_stays_non_finite_without_panicking() {
    let robot = Robot::g1();
    let mut w = G1World::new(robot, &articulated());
    let mut q = robot.default_pose();
    q[3] = f64::NAN;
    w.set_state(
        &Isometry3::translation(0.0, 0.0, 1.0),
        &q,
        &[0.0; 6],
        &[0.0; G1_DOF],
    );
    w.step();
    w.step();
    assert!(!w
        .root_pose()
        .translation
        .vector
        .iter()
        .all(|x| x.is_finite()));
}

/// An external root wrench changes the momenta by its impulse: in free flight, the joints held
/// near their pose by stiff PD (internal torques: no change of momentum), Δp = (F − m g e_z) t
/// and, for a couple (F = 0), ΔL_c = τ t, while the wrench lasts; then only gravity acts.
#[test]
fn a_root_wrench_changes_the_momenta_by_its_impulse() {
    use nalgebra::Vector3;
    use vms_sim::PdController;
    let robot = Robot::g1();
    let (mut world, root) = in_the_air(robot);
    let q0 = robot.default_pose();
    let pd = PdController::new(robot, stand_gains(robot));
    let mass = world.mass();
    let n = 40;
    let run = |world: &mut G1World, force: Vector3<f64>, torque: Vector3<f64>, steps| {
        for _ in 0..steps {
            let (q, qd) = world.joint_state();
            world.apply_joint_torques(&pd.torques(&q0, &q, &qd));
            world.apply_root_wrench(force, torque);
            world.step();
        }
        let (p, l, _) = world.articulated().unwrap().momentum();
        (p, l)
    };
    world.set_state(&root, &q0, &[0.0; 6], &[0.0; G1_DOF]);
    let force = Vector3::new(40.0, -25.0, 100.0);
    let (p, _) = run(&mut world, force, Vector3::zeros(), n);
    let want = (force - Vector3::new(0.0, 0.0, mass * 9.81)) * (n as f64 * 0.005);
    assert!((p - want).norm() < 5e-3 * want.norm(), "p {p} vs {want}");
    world.set_state(&root, &q0, &[0.0; 6], &[0.0; G1_DOF]);
    let couple = Vector3::new(3.0, -2.0, 5.0);
    let (p, l) = run(&mut world, Vector3::zeros(), couple, n);
    let want = couple * (n as f64 * 0.005);
    assert!((l - want).norm() < 0.02 * want.norm(), "L {l} vs {want}");
    assert!(
        p.xy().norm() < 1e-3 * p.norm(),
        "a couple pushes no centre of mass: {p}"
    );
    // The wrench lasts one step: stepping on without it, only gravity acts.
    let (_, l2) = run(&mut world, Vector3::zeros(), Vector3::zeros(), 20);
    assert!(
        (l2 - l).norm() < 0.02 * l.norm(),
        "L {l} -> {l2} without a wrench"
    );
}
