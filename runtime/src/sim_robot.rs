//! The in-process back end: the project's engine as the robot, in lockstep with the controller.
//! Each `read` after a `send` advances the physics by one control period (the policy's
//! decimation of physics steps) under the last command, with the motor drivers' PD law at every
//! physics step — τ = clamp(kp (q* − q) + kd (q̇* − q̇) + τ_ff, ±effort) — and reports the new
//! state: joints, the pelvis orientation and its body-frame angular velocity (the IMU), and the
//! root position and velocity (a simulator knows them).

use std::time::Duration;

use nalgebra::{Isometry3, Translation3};
use vms_config::EnvConfig;
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::Reference;
use vms_sim::world::{G1World, WorldConfig};

use crate::error::RuntimeError;
use crate::io::{JointCommand, RobotIo, RobotState};

/// The project's engine as a robot.
pub struct SimRobot {
    world: G1World,
    decimation: usize,
    effort: [f64; G1_DOF],
    command: Option<JointCommand>,
    clock: Duration,
    last: Option<RobotState>,
    /// From this time on the robot stops reporting new states (the last report stays the
    /// newest, and ages): a dead link, for the watchdog.
    pub mute_after: Option<Duration>,
}

impl SimRobot {
    /// The robot at frame `frame` of `reference` as `vms eval` starts an episode (the frame's
    /// pose, twist and joint velocities, placed on the floor), in the world of `env`.
    pub fn at_reference(
        robot: &'static Robot,
        env: &EnvConfig,
        reference: &Reference,
        frame: usize,
    ) -> SimRobot {
        let mut world = G1World::new(
            robot,
            &WorldConfig {
                engine: env.engine,
                solver_iterations: env.solver_iterations,
                pgs_sweeps: env.pgs_sweeps,
                ..Default::default()
            },
        );
        world.set_friction(1.0);
        world.set_base_mass_offset(0.0);
        let r = reference.frame(frame);
        let (lo, hi) = robot.joint_limits();
        let q: [f64; G1_DOF] = std::array::from_fn(|i| r.q[i].clamp(lo[i], hi[i]));
        let mut root = Isometry3::from_parts(Translation3::from(r.root_pos), r.root_rot);
        let mut buf = vec![Isometry3::identity(); robot.model.links.len()];
        reference.place(frame, robot, &mut root, &q, &mut buf);
        let (v, w) = (r.root_lin_vel, r.root_ang_vel);
        world.set_state(&root, &q, &[v.x, v.y, v.z, w.x, w.y, w.z], &r.q_vel);
        SimRobot {
            world,
            decimation: env.decimation,
            effort: std::array::from_fn(|j| robot.model.dof_joint(j).limit.effort),
            command: None,
            clock: Duration::ZERO,
            last: None,
            mute_after: None,
        }
    }

    /// Turns the whole robot by `yaw` [rad] about the vertical through its root and moves it by
    /// `shift` on the ground (its joints and velocities turned with it): the same start, facing
    /// elsewhere.
    pub fn turn(&mut self, yaw: f64, shift: nalgebra::Vector2<f64>) {
        let r = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), yaw);
        let pose = self.world.root_pose();
        let (v, w) = self.world.root_twist();
        let (q, qd) = self.world.joint_state();
        let p = pose.translation.vector + nalgebra::Vector3::new(shift.x, shift.y, 0.0);
        let root = Isometry3::from_parts(Translation3::from(p), r * pose.rotation);
        let (v, w) = (r * v, r * w);
        self.world
            .set_state(&root, &q, &[v.x, v.y, v.z, w.x, w.y, w.z], &qd);
    }

    /// The simulated world.
    pub fn world(&self) -> &G1World {
        &self.world
    }

    /// The last command received.
    pub fn last_command(&self) -> Option<&JointCommand> {
        self.command.as_ref()
    }

    fn advance(&mut self) {
        let Some(c) = &self.command else { return };
        for _ in 0..self.decimation {
            let (q, qd) = self.world.joint_state();
            let tau: [f64; G1_DOF] = std::array::from_fn(|i| {
                let raw = c.kp[i] * (c.q[i] - q[i]) + c.kd[i] * (c.q_vel[i] - qd[i]) + c.tau[i];
                raw.clamp(-self.effort[i], self.effort[i])
            });
            self.world.apply_joint_torques(&tau);
            self.world.step();
        }
        self.clock += Duration::from_secs_f64(self.decimation as f64 * vms_sim::PHYSICS_DT);
    }

    fn state(&self) -> RobotState {
        let root = self.world.root_pose();
        let (v, w) = self.world.root_twist();
        let (q, q_vel) = self.world.joint_state();
        RobotState {
            stamp: self.clock,
            q,
            q_vel,
            root_rot: root.rotation,
            gyro: root.rotation.inverse() * w,
            root_pos: Some(root.translation.vector),
            root_lin_vel: Some(v),
        }
    }
}

impl RobotIo for SimRobot {
    fn read(&mut self) -> Result<Option<RobotState>, RuntimeError> {
        self.advance();
        let muted = self.mute_after.is_some_and(|t| self.clock >= t);
        if !muted || self.last.is_none() {
            self.last = Some(self.state());
        }
        Ok(self.last.clone())
    }

    fn send(&mut self, command: &JointCommand) -> Result<(), RuntimeError> {
        self.command = Some(command.clone());
        Ok(())
    }

    fn now(&self) -> Duration {
        self.clock
    }
}
