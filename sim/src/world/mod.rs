//! The physics world of one G1 over a flat ground, behind one interface with two engines:
//!
//! - [`Engine::Articulated`] (default): the robot as one kinematic tree in generalized
//!   coordinates, stepped by recursive algorithms (RNEA, CRBA, tree-sparse LᵀL) with ground
//!   contacts and joint limits solved as impulses (`crate::articulated`);
//! - [`Engine::Rapier`]: the robot as a rapier multibody with rapier's contact pipeline
//!   ([`rapier::RapierWorld`]), the reference the articulated engine is checked against.
//!
//! Both build from the same merged bodies ([`crate::bodies::BodyTree`]) and take the same
//! explicit joint torques. ARCHITECTURE.md records the measurements behind the default.

pub mod rapier;

use nalgebra::{Isometry3, Vector3};

use vms_robot::{Robot, G1_DOF};

use crate::articulated::ArticulatedWorld;
use crate::bodies::BodyTree;
pub use rapier::RapierWorld;

pub use crate::world_config::{Engine, WorldConfig, PHYSICS_DT};

/// One simulated G1 (each engine's world is boxed: both are large and built once per env).
pub enum G1World {
    Articulated(Box<ArticulatedWorld>),
    Rapier(Box<RapierWorld>),
}

macro_rules! each {
    ($self:expr, $w:ident => $e:expr) => {
        match $self {
            G1World::Articulated($w) => $e,
            G1World::Rapier($w) => $e,
        }
    };
}

impl G1World {
    /// Builds the world with the robot at its spawn height in its default pose.
    pub fn new(robot: &Robot, config: &WorldConfig) -> G1World {
        match config.engine {
            Engine::Articulated => {
                G1World::Articulated(Box::new(ArticulatedWorld::new(robot, config)))
            }
            Engine::Rapier => G1World::Rapier(Box::new(RapierWorld::new(robot, config))),
        }
    }

    pub fn engine(&self) -> Engine {
        match self {
            G1World::Articulated(_) => Engine::Articulated,
            G1World::Rapier(_) => Engine::Rapier,
        }
    }

    /// The simulated bodies the world was built from.
    pub fn tree(&self) -> &BodyTree {
        each!(self, w => w.tree())
    }

    /// Total mass [kg] (without randomization).
    pub fn mass(&self) -> f64 {
        self.tree().mass()
    }

    /// For each URDF link: the simulated body it was merged into and its pose there.
    pub fn link_in_body(&self) -> &[(usize, Isometry3<f64>)] {
        &self.tree().link_in_body
    }

    /// Sets the per-joint armature (reflected rotor inertia) [kg m²].
    pub fn set_armature(&mut self, armature: &[f64]) {
        each!(self, w => w.set_armature(armature))
    }

    /// Joint positions q [rad] and velocities q̇ [rad/s].
    pub fn joint_state(&self) -> ([f64; G1_DOF], [f64; G1_DOF]) {
        each!(self, w => w.joint_state())
    }

    /// Sets the friction coefficient μ of the robot and the ground.
    pub fn set_friction(&mut self, mu: f64) {
        each!(self, w => w.set_friction(mu))
    }

    /// Adds `delta` [kg] to the pelvis (base) mass, scaling its inertia with it.
    pub fn set_base_mass_offset(&mut self, delta: f64) {
        each!(self, w => w.set_base_mass_offset(delta))
    }

    /// Root (pelvis-origin) linear velocity v and angular velocity ω in the world.
    pub fn root_twist(&self) -> (Vector3<f64>, Vector3<f64>) {
        each!(self, w => w.root_twist())
    }

    /// Adds Δv to the root (pelvis-origin) linear velocity and Δω to its angular velocity,
    /// both in the world frame (a push).
    pub fn push_root(&mut self, dv: Vector3<f64>, dw: Vector3<f64>) {
        each!(self, w => w.push_root(dv, dw))
    }

    /// Sets the full state: root pose, joint positions q, root twist [v; ω] (world, pelvis
    /// origin) and q̇.
    pub fn set_state(
        &mut self,
        root: &Isometry3<f64>,
        q: &[f64; G1_DOF],
        root_vel: &[f64; 6],
        qd: &[f64; G1_DOF],
    ) {
        each!(self, w => w.set_state(root, q, root_vel, qd))
    }

    /// Pelvis pose in the world.
    pub fn root_pose(&self) -> Isometry3<f64> {
        each!(self, w => w.root_pose())
    }

    /// World pose of simulated body `b`.
    pub fn body_pose(&self, b: usize) -> Isometry3<f64> {
        each!(self, w => w.body_pose(b))
    }

    /// Joint torques τ [N m] (23-DoF order) for the next step.
    pub fn apply_joint_torques(&mut self, tau: &[f64; G1_DOF]) {
        each!(self, w => w.apply_joint_torques(tau))
    }

    /// An external force F [N] and torque τ [N m] on the pelvis, τ about the pelvis origin,
    /// world axes, for the next step only (the assistive root wrench).
    pub fn apply_root_wrench(&mut self, force: Vector3<f64>, torque: Vector3<f64>) {
        each!(self, w => w.apply_root_wrench(force, torque))
    }

    /// Advances the physics by one step (dt = 5 ms).
    pub fn step(&mut self) {
        each!(self, w => w.step())
    }

    /// The articulated engine's world (for diagnostics), if this is one.
    pub fn articulated(&self) -> Option<&ArticulatedWorld> {
        match self {
            G1World::Articulated(w) => Some(w),
            G1World::Rapier(_) => None,
        }
    }
}
