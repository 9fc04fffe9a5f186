//! Motion clips for VMS: readers for the formats people have (LAFAN1-style CSV with 29 or 23
//! joints, PBHC/ASAP joblib pickles, GMT/GMR pickles, BeyondMimic npz), conversion at the edge to
//! the internal convention (23-DoF order, xyzw quaternions, 50 Hz), FK-derived keybody tracks,
//! validation, content-hashed datasets and the built-in procedural motion set.

pub mod builtin;
pub mod clip;
pub mod curate;
pub mod dataset;
pub mod error;
pub mod floor;
pub mod ground;
pub mod import;
pub mod loaded;
pub mod open;
pub mod readers;
pub mod resample;
pub mod similarity;
pub mod track;
pub mod validate;

pub use clip::{MotionClip, MotionFormat, QuatOrder, SourceMotion, POLICY_FPS};
pub use dataset::{Dataset, DatasetError, Manifest};
pub use error::{MotionError, Warning, WarningKind};
pub use floor::{Floor, FloorReport};
pub use import::load_file;
pub use loaded::LoadedMotion;
pub use open::{open, open_clip, OpenError};
pub use readers::ReadOptions;
pub use track::MotionTrack;
