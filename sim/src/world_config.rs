//! The parameters of a physics world that a config or randomization sets: the engine, friction,
//! restitution, solver effort, joint limits; and the physics time step.

/// Physics time step [s] (200 Hz).
pub const PHYSICS_DT: f64 = vms_config::env::PHYSICS_DT;

pub use vms_config::Engine;

/// World parameters that randomization may change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldConfig {
    pub engine: Engine,
    /// Ground and foot friction coefficient μ.
    pub friction: f64,
    pub restitution: f64,
    /// rapier: solver iterations per step.
    pub solver_iterations: usize,
    /// articulated: largest number of projected Gauss–Seidel sweeps per step.
    pub pgs_sweeps: usize,
    /// Joint-limit constraints (off only for measurements).
    pub joint_limits: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            engine: Engine::default(),
            friction: 1.0,
            restitution: 0.0,
            solver_iterations: 1,
            pgs_sweeps: 20,
            joint_limits: true,
        }
    }
}
