//! The learning algorithms of VMS, split as rsl_rl splits them: the rollout storage
//! (`storage`), the PPO algorithm (`ppo`). Rollouts may come from the in-process vectorized
//! environment or from remote actors: the algorithm only sees the storage.

pub mod ppo;
pub mod runner;
pub mod storage;

pub use ppo::{adaptive_learning_rate, Ppo, PpoConfig, Sampled, UpdateStats};
pub use storage::{gae, RolloutStorage};
