//! The networks without candle: each network a [`Program`] over a flat parameter vector θ (under
//! the `VarMap`'s names), its activations in reused buffers, the matrix products on the gemm
//! crate, hand-written backward passes. The learner's fused PPO update runs the forward and
//! backward passes; acting ([`FusedActor`]) runs the forward pass of the same code over a whole
//! batch of envs, and samples and scores the actions in one loop.

mod dense;
mod gaussian;
mod gemm;
mod gram_schmidt;
mod mixture;
mod net;
mod program;
mod vector;

pub use gaussian::FusedActor;
pub use net::{row_blocks, FusedNet};
pub use program::{Exec, Param, Program};
