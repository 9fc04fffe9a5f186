//! The built-in G1 against the public PBHC description, FK by hand, Jacobians and IK.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use vms_robot::urdf::load_urdf_file;
use vms_robot::{
    forward_kinematics, ik, point_jacobian, IkOptions, IkTarget, Robot, RobotModel, G1_DOF,
    G1_JOINT_NAMES,
};
use vms_testutil::require_reference;

fn pbhc() -> Option<RobotModel> {
    let p = vms_testutil::reference("robots/TeleHuman_PBHC/g1_23dof_lock_wrist.urdf")?;
    Some(
        load_urdf_file(&p)
            .unwrap()
            .with_dof_order(&G1_JOINT_NAMES)
            .unwrap(),
    )
}

/// Deterministic pseudo-random numbers for test poses.
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64) / ((1u64 << 53) as f64)
}

fn random_pose(seed: &mut u64, robot: &Robot) -> (Isometry3<f64>, Vec<f64>) {
    let (lo, hi) = robot.joint_limits();
    let q: Vec<f64> = (0..G1_DOF)
        .map(|i| lo[i] + (hi[i] - lo[i]) * lcg(seed))
        .collect();
    let root = Isometry3::from_parts(
        Translation3::new(lcg(seed) - 0.5, lcg(seed) - 0.5, 0.5 + lcg(seed)),
        UnitQuaternion::from_euler_angles(lcg(seed) - 0.5, lcg(seed) - 0.5, 6.0 * lcg(seed)),
    );
    (root, q)
}

#[test]
fn builtin_matches_pbhc_urdf() {
    let Some(pbhc) = pbhc() else { return };
    let g1 = &Robot::g1().model;
    for pj in &pbhc.joints {
        let j = &g1.joints[g1
            .joint_index(&pj.name)
            .unwrap_or_else(|| panic!("joint {} missing", pj.name))];
        assert_eq!(j.kind, pj.kind, "{}", pj.name);
        assert_eq!(
            g1.links[j.parent].name, pbhc.links[pj.parent].name,
            "{} parent",
            pj.name
        );
        assert_eq!(
            g1.links[j.child].name, pbhc.links[pj.child].name,
            "{} child",
            pj.name
        );
        assert!(
            (j.origin.translation.vector - pj.origin.translation.vector).norm() < 1e-6,
            "{} origin xyz",
            pj.name
        );
        assert!(
            j.origin.rotation.angle_to(&pj.origin.rotation) < 1e-6,
            "{} origin rpy",
            pj.name
        );
        if j.kind.is_movable() {
            assert!((j.axis - pj.axis).norm() < 1e-6, "{} axis", pj.name);
            assert!(
                (j.limit.lower - pj.limit.lower).abs() < 1e-6,
                "{} lower",
                pj.name
            );
            assert!(
                (j.limit.upper - pj.limit.upper).abs() < 1e-6,
                "{} upper",
                pj.name
            );
            assert!(
                (j.limit.effort - pj.limit.effort).abs() < 1e-6,
                "{} effort",
                pj.name
            );
            assert!(
                (j.limit.velocity - pj.limit.velocity).abs() < 1e-6,
                "{} velocity",
                pj.name
            );
            assert_eq!(j.dof, pj.dof, "{} dof index", pj.name);
        }
    }
    for pl in &pbhc.links {
        let l = &g1.links[g1
            .link_index(&pl.name)
            .unwrap_or_else(|| panic!("link {} missing", pl.name))];
        assert!(
            (l.inertial.mass - pl.inertial.mass).abs() < 1e-6,
            "{} mass",
            pl.name
        );
        assert!(
            (l.inertial.com - pl.inertial.com).norm() < 1e-6,
            "{} com",
            pl.name
        );
        assert!(
            (l.inertial.inertia - pl.inertial.inertia).abs().max() < 1e-6,
            "{} inertia",
            pl.name
        );
    }
    assert!(
        (g1.total_mass() - 33.34).abs() < 0.005,
        "total mass {}",
        g1.total_mass()
    );
    assert!((g1.total_mass() - pbhc.total_mass()).abs() < 1e-9);
}

#[test]
fn builtin_has_primitive_collisions_and_box_feet() {
    let robot = Robot::g1();
    for l in &robot.model.links {
        for c in &l.collisions {
            assert!(
                !matches!(c.shape, vms_robot::Shape::Mesh { .. }),
                "{} has a mesh collision",
                l.name
            );
        }
    }
    for &f in &robot.feet {
        assert!(matches!(
            robot.model.links[f].collisions[..],
            [vms_robot::Collision {
                shape: vms_robot::Shape::Box { .. },
                ..
            }]
        ));
    }
    assert_eq!(
        robot.keybody_names(),
        [
            "head",
            "left_hand",
            "right_hand",
            "left_elbow",
            "right_elbow",
            "left_knee",
            "right_knee",
            "left_ankle",
            "right_ankle"
        ]
    );
}

#[test]
fn loads_the_public_29dof_urdfs() {
    let p = require_reference!("robots/TeleHuman_PBHC/29dof_official.urdf");
    let m = load_urdf_file(&p).unwrap();
    assert_eq!(m.dof(), 29);
    assert!(
        (m.total_mass() - 33.34).abs() < 0.5,
        "mass {}",
        m.total_mass()
    );
    let p = require_reference!("robots/unitreerobotics_unitree_ros/g1_29dof_rev_1_0.urdf");
    assert_eq!(load_urdf_file(&p).unwrap().dof(), 29);
}

#[test]
fn fk_equals_pbhc_fk() {
    let Some(pbhc) = pbhc() else { return };
    let robot = Robot::g1();
    let mut seed = 7;
    for _ in 0..50 {
        let (root, q) = random_pose(&mut seed, robot);
        let a = forward_kinematics(&robot.model, &root, &q).unwrap();
        let b = forward_kinematics(&pbhc, &root, &q).unwrap();
        for (i, l) in pbhc.links.iter().enumerate() {
            let k = robot.model.link_index(&l.name).unwrap();
            assert!(
                (a[k].translation.vector - b[i].translation.vector).norm() < 1e-9,
                "{}",
                l.name
            );
            assert!(a[k].rotation.angle_to(&b[i].rotation) < 1e-9, "{}", l.name);
        }
    }
}

#[test]
fn fk_zero_pose_heights_by_hand() {
    let robot = Robot::g1();
    let root = Isometry3::translation(0.0, 0.0, 1.0);
    let poses = forward_kinematics(&robot.model, &root, &[0.0; G1_DOF]).unwrap();
    let z = |n: &str| {
        poses[robot.model.link_index(n).unwrap()]
            .translation
            .vector
            .z
    };
    // z of R_y(θ)·(x, y, z) is −x sinθ + z cosθ; the hip roll joint is pitched by −0.1749 rad, the
    // knee joint pitches back by +0.1749 rad.
    let th: f64 = -0.1749;
    let rz = |x: f64, zz: f64| -x * th.sin() + zz * th.cos();
    let hip_roll = 1.0 - 0.1027 - 0.030465;
    let knee = hip_roll + rz(0.025001, -0.12412) + rz(-0.078273, -0.17734);
    let ankle_pitch = knee - 0.30001;
    let ankle_roll = ankle_pitch - 0.017558;
    assert!((z("pelvis") - 1.0).abs() < 1e-12);
    assert!((z("left_hip_roll_link") - hip_roll).abs() < 1e-9);
    assert!(
        (z("left_knee_link") - knee).abs() < 1e-9,
        "{} vs {knee}",
        z("left_knee_link")
    );
    assert!((z("right_knee_link") - knee).abs() < 1e-9);
    assert!((z("left_ankle_pitch_link") - ankle_pitch).abs() < 1e-9);
    assert!((z("left_ankle_roll_link") - ankle_roll).abs() < 1e-9);
    // Feet are level at the zero pose: the sole box bottom is 0.035 m below the ankle roll frame.
    let foot = &robot.model.links[robot.feet[0]];
    let sole = foot.collisions[0].lowest_z(&poses[robot.feet[0]]);
    assert!((sole - (ankle_roll - 0.035)).abs() < 1e-9);
    // Keybody frames: head 0.42 m above the torso frame.
    assert!((z("head_keybody") - z("torso_link") - 0.42).abs() < 1e-12);
}

#[test]
fn jacobian_matches_finite_differences() {
    let robot = Robot::g1();
    let m = &robot.model;
    let mut seed = 3;
    let (root, q) = random_pose(&mut seed, robot);
    let poses = forward_kinematics(m, &root, &q).unwrap();
    let k = robot
        .keybody_names()
        .iter()
        .position(|n| *n == "left_hand")
        .unwrap();
    let link = robot.keybodies[k].link;
    assert_eq!(link, m.link_index("left_hand_keybody").unwrap());
    let p0 = poses[link].translation.vector;
    let jac = robot.keybody_jacobian(&poses, k);
    assert_eq!(jac, point_jacobian(m, &poses, link, &p0));
    let h = 1e-6;
    for c in 0..6 + G1_DOF {
        let (mut r, mut qq) = (root, q.clone());
        if c < 3 {
            r.translation.vector[c] += h;
        } else if c < 6 {
            let mut w = Vector3::zeros();
            w[c - 3] = h;
            r.rotation = UnitQuaternion::from_scaled_axis(w) * r.rotation;
        } else {
            qq[c - 6] += h;
        }
        let p = forward_kinematics(m, &r, &qq).unwrap();
        let dp = (p[link].translation.vector - p0) / h;
        let dr = (p[link].rotation * poses[link].rotation.inverse()).scaled_axis() / h;
        for k in 0..3 {
            assert!((jac[(k, c)] - dp[k]).abs() < 1e-5, "linear col {c}");
            assert!((jac[(3 + k, c)] - dr[k]).abs() < 1e-5, "angular col {c}");
        }
    }
}

#[test]
fn ik_recovers_a_reachable_leg_pose() {
    let robot = Robot::g1();
    let m = &robot.model;
    let root = Isometry3::translation(0.0, 0.0, 0.8);
    let mut q_true = robot.default_pose();
    q_true[0] = -0.4;
    q_true[3] = 0.8;
    q_true[4] = -0.3;
    q_true[1] = 0.1;
    let poses = forward_kinematics(m, &root, &q_true).unwrap();
    let target = IkTarget::pose(robot.feet[0], &poses[robot.feet[0]]);
    let mut q = robot.default_pose();
    let mut r = root;
    let opts = IkOptions {
        active: Some((0..6).collect()),
        ..Default::default()
    };
    let rep = ik::solve(m, &mut r, &mut q, &[target], &opts).unwrap();
    assert!(
        rep.max_position_error < 1e-8 && rep.max_rotation_error < 1e-8,
        "{rep:?}"
    );
    for i in 0..6 {
        assert!(
            (q[i] - q_true[i]).abs() < 1e-6,
            "joint {i}: {} vs {}",
            q[i],
            q_true[i]
        );
    }
    assert_eq!(
        &q[6..],
        &robot.default_pose()[6..],
        "inactive joints must not move"
    );
}

#[test]
fn bad_urdf_names_its_origin() {
    let e = vms_robot::urdf::load_urdf_str("<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='zz'/></joint></robot>", "my.urdf").unwrap_err();
    let s = e.to_string();
    assert!(s.contains("my.urdf") && s.contains("zz"), "{s}");
    assert!(vms_robot::urdf::load_urdf_str("not xml", "x.urdf")
        .unwrap_err()
        .to_string()
        .contains("x.urdf"));
}
