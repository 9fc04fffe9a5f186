//! Dev check: a free-flight trajectory under fixed torques, printed as JSON for bench/mujoco_check.py.
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use vms_robot::{Robot, G1_DOF};
use vms_sim::{Engine, G1World, WorldConfig};

fn main() {
    let engine: Engine = std::env::args()
        .nth(1)
        .unwrap_or("articulated".into())
        .parse()
        .unwrap();
    let amp: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(5.0);
    let robot = Robot::g1();
    let (lo, hi) = robot.joint_limits();
    let q: [f64; G1_DOF] = std::array::from_fn(|i| {
        lo[i] + (hi[i] - lo[i]) * (0.3 + 0.4 * ((i * 7) % 11) as f64 / 10.0)
    });
    let qd: [f64; G1_DOF] = std::array::from_fn(|i| ((i * 5) % 7) as f64 * 0.3 - 0.9);
    let root = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 5.0),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
    );
    let rv = [0.5, -0.3, 1.0, 0.4, -0.8, 0.3];
    let mut w = G1World::new(
        robot,
        &WorldConfig {
            engine,
            joint_limits: false,
            ..Default::default()
        },
    );
    w.set_state(&root, &q, &rv, &qd);
    let mut out = Vec::new();
    for step in 0..=100 {
        if [0, 1, 5, 20, 50, 100].contains(&step) {
            let p = w.root_pose();
            let (v, om) = w.root_twist();
            let (q, qd) = w.joint_state();
            let r = p.rotation;
            out.push(format!("{{\"step\":{step},\"pos\":{:?},\"quat\":{:?},\"v\":{:?},\"w\":{:?},\"q\":{:?},\"qd\":{:?}}}",
                p.translation.vector.as_slice(), [r.w, r.i, r.j, r.k], v.as_slice(), om.as_slice(), q, qd));
        }
        let tau: [f64; G1_DOF] =
            std::array::from_fn(|i| amp * ((i as f64) * 0.7 + step as f64 * 0.05).sin());
        w.apply_joint_torques(&tau);
        w.step();
    }
    println!("{{\"amp\":{amp},\"states\":[{}]}}", out.join(","));
}
