//! The G1 tracking environment: a physics world built from the project's robot description
//! (articulated-body engine by default, rapier multibody as the reference), stepped at 200 Hz
//! with explicit PD joint torques clipped to the effort limits.

#[cfg(not(feature = "f64"))]
pub(crate) use rapier3d as rapier;
#[cfg(feature = "f64")]
pub(crate) use rapier3d_f64 as rapier;

pub mod actuation;
pub mod articulated;
pub mod assist;
pub mod bodies;
pub mod env;
pub mod error;
pub mod hold;
pub mod motions;
pub mod obs;
pub mod obs_builder;
pub mod reference;
pub mod replay;
pub mod reward;
pub mod sampling;
pub mod sensitivity;
pub mod state;
pub mod vec_env;
pub mod world;
pub mod world_config;

pub use actuation::{Gains, PdController};
pub use error::SimError;
pub use hold::{gains_of, hold, stand_gains, HoldReport, HoldSim};
pub use world::{Engine, G1World, WorldConfig, PHYSICS_DT};
