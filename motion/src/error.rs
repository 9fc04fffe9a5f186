//! Errors and warnings of motion import. An error names the file and where in it (row and
//! column, or field and frame); a warning is counted and carried into the dataset manifest.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: unknown motion file type (expected .csv, .pkl or .npz)", path.display())]
    UnknownFormat { path: PathBuf },
    /// Bad content: `location` is e.g. `row 4, column 9`, `field root_rot, frame 3`, or `file`.
    #[error("{}: {location}: {message}", path.display())]
    Invalid {
        path: PathBuf,
        location: String,
        message: String,
    },
}

impl MotionError {
    pub fn invalid(
        path: impl Into<PathBuf>,
        location: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        MotionError::Invalid {
            path: path.into(),
            location: location.into(),
            message: message.into(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WarningKind {
    /// The declared quaternion order looks wrong for this data.
    QuatOrder,
    /// Quaternions were not unit-norm and were renormalized.
    QuatRenormalized,
    /// Joint positions beyond the URDF limits.
    JointLimit,
    /// Joint or root velocities beyond what the robot can do: likely a discontinuity.
    VelocitySpike,
    /// The lowest body point goes below the ground.
    GroundPenetration,
    /// The import shifted the root height to ground the clip (`ReadOptions::ground`); `count` is
    /// the frames shifted.
    Grounded,
    /// A clip with the same content was already in the dataset.
    Duplicate,
}

/// A non-fatal finding about a clip; `count` is how many frames (or values) it concerns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    pub kind: WarningKind,
    pub count: usize,
    pub message: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}: {}", self.kind, self.message)
    }
}
