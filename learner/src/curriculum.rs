//! The penalty curriculum of the public G1 trackers (humanoidverse / PBHC): the regularization
//! penalties start scaled down by s₀ so that an untrained policy is rewarded for staying alive,
//! and the scale s follows the fraction f of recent episodes that ended by time-out (the clip's
//! end, not a fall): s ← s · (1 + δ) if f > f_up, s ← s · (1 − δ) if f < f_down, clamped to
//! [s_min, s_max] (`vms_config::PenaltyCurriculum`: `timeout_up`, `timeout_down`, `degree`).
//! Updated once per iteration; s is saved in checkpoints with the rest of the runner state.

pub use vms_config::PenaltyCurriculum;
