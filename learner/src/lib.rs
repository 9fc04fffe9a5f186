//! The learning algorithms of VMS, split as rsl_rl splits them: the rollout storage
//! (`storage`), the PPO algorithm (`ppo`), the penalty curriculum (`curriculum`), the learning
//! half of an iteration (`learn`: trajectory chunks → PPO update → the next policy version),
//! batch assembly from chunks (`batch`), the iteration figures and metrics file (`runner`), and
//! the learner service (`service`). Chunks come from `vms_actor::collect`, in the same process
//! (`vms train`) or over zenoh: the algorithm only sees the chunks.

pub mod batch;
pub mod curriculum;
pub mod distill;
pub mod encoder;
pub mod error;
pub mod fused;
pub mod history;
pub mod in_process;
pub mod learn;
pub mod metrics;
pub mod outputs;
pub mod ppo;
pub mod service;
pub mod stats;
pub mod storage;
pub mod tensorboard;
pub mod train_loop;

pub use batch::{BatchAssembler, ChunkCounters, ChunkSpec, DistillSpec, Refusal};
pub use curriculum::PenaltyCurriculum;
pub use distill::Distill;
pub use encoder::{EncoderStats, FieldError};
pub use error::LearnerError;
pub use history::HistorySpec;
pub use learn::{chunk_spec, Learn};
pub use ppo::{adaptive_learning_rate, Backend, Ppo, PpoConfig, Sampled, Schedule, UpdateStats};
pub use stats::{DistillStats, IterationStats};
pub use storage::{gae, RolloutStorage};
pub use train_loop::Stage;
