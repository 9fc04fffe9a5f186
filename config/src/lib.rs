//! The job spec of VMS as plain serde data: every configuration struct of a training run
//! (`[env]`, `[actor]`, `[ppo]`, `[runner]`), the presets, the built-in motion names and the
//! validation of a spec. The simulator, the networks and the learner re-export these types; the
//! coordinator validates a submitted job with this crate alone, without linking any of them.

pub mod actor;
pub mod annealed_scale;
pub mod assist;
pub mod curate;
pub mod distill;
pub mod encoder;
pub mod env;
pub mod error;
pub mod eval;
pub mod obs;
pub mod observation_kind;
pub mod oracle;
pub mod ppo;
pub mod runner;
pub mod symmetry;
pub mod teachers;
mod timeout_band;
pub mod toml_text;
pub mod train;

pub use actor::{ActorConfig, ActorKind, LOG_STD_MAX, LOG_STD_MIN};
pub use annealed_scale::AnnealedScale;
pub use assist::{AssistCurriculum, AssistGains};
pub use distill::{BetaSchedule, DistillConfig, DistillJob};
pub use encoder::EncoderConfig;
pub use env::{
    ActionMode, ActionScale, Engine, EnvConfig, GainSet, KeybodyTermination, MotionSampling,
    Randomization, RewardConfig, RsiNoise, Termination, TrackingMode,
};
pub use error::ConfigError;
pub use obs::{LayoutParams, ObsLayouts};
pub use observation_kind::ObservationKind;
pub use ppo::{Backend, PpoConfig, Precision as PrecisionChoice, Schedule};
pub use runner::{PenaltyCurriculum, RunnerConfig, TerminationCurriculum};
pub use teachers::{TeacherCluster, TeachersFile};
pub use train::{MotionSource, TrainConfig, BUILTIN_MOTIONS, PRESETS};

/// Controlled joints of the G1 (the action dimension); equal to `vms_robot::G1_DOF` (tested in
/// vms-sim).
pub const G1_DOF: usize = 23;
/// Keybodies K of the G1 (head, hands, elbows, knees, ankles); equal to the robot config's
/// keybody count (tested in vms-sim).
pub const G1_KEYBODIES: usize = 9;

/// The observation layouts of an env config for the G1.
pub fn g1_layouts(env: &EnvConfig) -> ObsLayouts {
    ObsLayouts::new(LayoutParams {
        horizon: env.horizon,
        history: env.history,
        keybodies: G1_KEYBODIES,
    })
}
