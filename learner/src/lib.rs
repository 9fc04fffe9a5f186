//! The learning algorithms of VMS, split as rsl_rl splits them: the rollout storage
//! (`storage`: GAE), the PPO algorithm (`ppo`, its CPU minibatch step with hand-written
//! gradients in `backprop/`), the PPO teacher stage (`ppo_stage`: trajectory chunks → PPO
//! update → the next policy version), the DAgger student stage (`distill`), the history encoder
//! (`encoder`), batch assembly from chunks (`batch`), the one on-policy loop over any stage and
//! transport (`train_loop`; `in_process` for `vms train`/`vms distill`), a run's outputs
//! (`outputs`: metrics.csv, TensorBoard, checkpoints), the iteration figures (`stats`), and the
//! learner worker (`worker`: the loop over zenoh under a lease). Chunks come from
//! `vms_actor::acting`, in the same process or over zenoh: the algorithm only sees the chunks.

pub mod backprop;
pub mod batch;
pub mod distill;
pub mod encoder;
pub mod episodes;
pub mod error;
pub mod history;
pub mod in_process;
pub mod metrics;
pub mod outputs;
pub mod ppo;
pub mod ppo_stage;
pub mod stats;
pub mod storage;
pub mod tensorboard;
pub mod train_loop;
pub mod worker;

pub use batch::{BatchAssembler, ChunkCounters, ChunkSpec, DistillSpec, Refusal};
pub use distill::Distill;
pub use encoder::{EncoderStats, FieldError};
pub use error::LearnerError;
pub use history::HistorySpec;
pub use ppo::{adaptive_learning_rate, Backend, Ppo, PpoConfig, Sampled, Schedule, UpdateStats};
pub use ppo_stage::{chunk_spec, PpoStage};
pub use stats::{DistillStats, IterationStats};
pub use storage::{gae, RolloutStorage};
pub use train_loop::Stage;
pub use vms_config::PenaltyCurriculum;
