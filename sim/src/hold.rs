//! Holding the default pose with zero actions: the PD controller alone keeps (or fails to keep)
//! the robot standing. The check of the world, the actuation and the contacts together.

use vms_config::GainSet;
use vms_robot::{Robot, G1_DOF};

use crate::actuation::{Gains, PdController};
use crate::world::{G1World, WorldConfig, PHYSICS_DT};

/// Pelvis below this height [m] or tilted beyond `FALL_TILT_DEG` counts as a fall.
pub const FALL_HEIGHT: f64 = 0.45;
pub const FALL_TILT_DEG: f64 = 45.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldReport {
    pub start_pelvis_height: f64,
    pub min_pelvis_height: f64,
    /// Largest angle between the pelvis z axis and the world z axis [deg].
    pub max_tilt_deg: f64,
    pub fell: bool,
    /// Time until the fall, or the whole duration [s].
    pub seconds_upright: f64,
    pub physics_steps: usize,
}

/// kp [N m/rad] of the legs and waist in [`stand_gains`].
///
/// Standing passively is an inverted pendulum on compliant joints: the series stiffness of
/// ankles, knees and hips must exceed m g l ≈ 33.34 · 9.81 · 0.65 ≈ 213 N m/rad. Measured here
/// (20 s hold, default pose, articulated engine): kp 200 sags to a 10.5° tilt (the marginal case:
/// rapier buckles after 2.8 s, MuJoCo falls), kp 250 stands (5.0°), kp 300 stands with margin
/// (3.2°; rapier 3.5°).
pub const STAND_KP: f64 = 300.0;

/// Gains stiff enough to stand with zero actions: legs and waist kp [`STAND_KP`] (kd 5), arms as
/// configured.
pub fn stand_gains(robot: &Robot) -> Gains {
    let mut g = Gains::from_robot(robot);
    for i in 0..15 {
        g.kp[i] = STAND_KP;
        g.kd[i] = 5.0;
    }
    g
}

/// The gains of a config's gain set (`env.gains`).
pub fn gains_of(set: GainSet, robot: &Robot) -> Gains {
    match set {
        GainSet::Robot => Gains::from_robot(robot),
        GainSet::Stand => stand_gains(robot),
    }
}

/// A robot spawned in its default pose with both soles on the ground, held at q* = q_default.
pub struct HoldSim {
    pub world: G1World,
    pub pd: PdController,
    target: [f64; G1_DOF],
    pub start_height: f64,
}

impl HoldSim {
    pub fn new(robot: &Robot, gains: Gains, config: &WorldConfig) -> HoldSim {
        let mut world = G1World::new(robot, config);
        let q0 = robot.default_pose();
        let probe = nalgebra::Isometry3::translation(0.0, 0.0, 1.0);
        let poses = vms_robot::forward_kinematics(&robot.model, &probe, &q0).expect("23 joints");
        let lowest = vms_robot::lowest_point_z(&robot.model, &poses);
        let root = nalgebra::Isometry3::translation(0.0, 0.0, 1.0 - lowest + 1e-3);
        world.set_state(&root, &q0, &[0.0; 6], &[0.0; G1_DOF]);
        HoldSim {
            world,
            pd: PdController::new(robot, gains),
            target: q0,
            start_height: root.translation.z,
        }
    }

    /// One physics step with PD torques toward the default pose.
    pub fn step(&mut self) {
        let (q, qd) = self.world.joint_state();
        let tau = self.pd.torques(&self.target, &q, &qd);
        self.world.apply_joint_torques(&tau);
        self.world.step();
    }
}

/// Holds the default pose for `seconds` and reports whether and when the robot fell.
pub fn hold(robot: &Robot, gains: Gains, seconds: f64, config: &WorldConfig) -> HoldReport {
    let mut sim = HoldSim::new(robot, gains, config);
    let steps = (seconds / PHYSICS_DT).round() as usize;
    let start = sim.start_height;
    let mut report = HoldReport {
        start_pelvis_height: start,
        min_pelvis_height: start,
        max_tilt_deg: 0.0,
        fell: false,
        seconds_upright: seconds,
        physics_steps: 0,
    };
    for k in 0..steps {
        sim.step();
        let p = sim.world.root_pose();
        let up = p.rotation * nalgebra::Vector3::z();
        let tilt = up.z.clamp(-1.0, 1.0).acos().to_degrees();
        report.min_pelvis_height = report.min_pelvis_height.min(p.translation.z);
        report.max_tilt_deg = report.max_tilt_deg.max(tilt);
        report.physics_steps = k + 1;
        if !report.fell
            && (p.translation.z < FALL_HEIGHT
                || tilt > FALL_TILT_DEG
                || !p.translation.z.is_finite())
        {
            report.fell = true;
            report.seconds_upright = (k + 1) as f64 * PHYSICS_DT;
        }
    }
    report
}
