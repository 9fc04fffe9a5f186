//! A motion as the import pipeline leaves it and a dataset stores it: the clip resampled to
//! 50 Hz, its derived keybody tracks, where it came from and what was found.

use std::path::PathBuf;

use crate::clip::{MotionClip, MotionFormat};
use crate::error::Warning;
use crate::track::MotionTrack;

/// A clip ready for a dataset: the resampled clip, its derived tracks and what was found.
#[derive(Debug, Clone)]
pub struct LoadedMotion {
    pub source_path: PathBuf,
    pub format: MotionFormat,
    pub source_fps: f64,
    pub source_frames: usize,
    pub source_dof: usize,
    pub clip: MotionClip,
    pub track: MotionTrack,
    pub warnings: Vec<Warning>,
}
