//! The G1 in rapier: a multibody world built from the project's robot description, stepped at
//! 200 Hz with explicit PD joint torques clipped to the effort limits.

#[cfg(not(feature = "f64"))]
pub(crate) use rapier3d as rapier;
#[cfg(feature = "f64")]
pub(crate) use rapier3d_f64 as rapier;

pub mod actuation;
pub mod env;
pub mod hold;
pub mod obs;
pub mod replay;
pub mod reward;
pub mod state;
pub mod vec_env;
pub mod world;

pub use actuation::{Gains, PdController};
pub use hold::{hold, stand_gains, HoldReport, HoldSim};
pub use world::{G1World, WorldConfig, PHYSICS_DT};
