//! The learning algorithms of VMS, split as rsl_rl splits them: the rollout storage
//! (`storage`), the PPO algorithm (`ppo`), the penalty curriculum (`curriculum`) and the
//! on-policy loop (`runner`). Rollouts may come from the in-process vectorized
//! environment or from remote actors: the algorithm only sees the storage.

pub mod curriculum;
pub mod fused;
pub mod ppo;
pub mod runner;
pub mod storage;
pub mod tensorboard;

pub use curriculum::PenaltyCurriculum;
pub use ppo::{adaptive_learning_rate, Backend, Ppo, PpoConfig, Sampled, Schedule, UpdateStats};
pub use storage::{gae, RolloutStorage};
