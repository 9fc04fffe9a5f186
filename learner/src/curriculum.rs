//! The penalty curriculum of the public G1 trackers (humanoidverse / PBHC): the regularization
//! penalties start scaled down by s₀ so that an untrained policy is rewarded for staying alive,
//! and the scale s follows the mean episode length L̄:
//! s ← s · (1 + δ) if L̄ > L_up, s ← s · (1 − δ) if L̄ < L_down, clamped to [s_min, s_max].
//! Updated once per iteration; s is saved in checkpoints with the rest of the runner state.

pub use vms_config::PenaltyCurriculum;
