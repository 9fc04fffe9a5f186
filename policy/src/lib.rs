//! Policy networks for VMS (candle, CPU): the Orthogonal Mixture-of-Experts actor of the paper
//! (§III-C), its soft-MoE and MLP ablations at equal size, the critic, the Gaussian action head,
//! the history encoder, the empirical observation normalizer and checkpoints.

pub mod actor;
pub mod checkpoint;
pub mod device;
pub mod encoder;
pub mod error;
pub mod fused;
pub mod gram_schmidt;
pub mod loaded;
pub mod mlp;
pub mod normalizer;
pub mod onnx;
pub mod onnx_pb;
pub mod policy;
pub mod sampled;
pub mod seeded_init;
pub mod stage_checkpoint;

pub use actor::{Actor, ActorConfig, ActorKind, GaussianActor};
pub use checkpoint::PolicyKind;
pub use device::parse_device;
pub use encoder::{EncoderShape, HistoryEncoder};
pub use error::PolicyError;
pub use gram_schmidt::{gram_schmidt, gram_schmidt_list};
pub use loaded::{load, shape_of, LoadedPolicy};
pub use mlp::Mlp;
pub use normalizer::Normalizer;
pub use policy::{critic_dims, ExpertActivity, NamedParam, Policy, PolicyShape};
pub use sampled::Sampled;
