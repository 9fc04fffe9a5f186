//! The training loop's settings (`[runner]`) and the penalty curriculum (humanoidverse / PBHC):
//! the regularization penalties start scaled down by s₀ so that an untrained policy is rewarded
//! for staying alive, and the scale s follows the mean episode length L̄:
//! s ← s · (1 + δ) if L̄ > L_up, s ← s · (1 − δ) if L̄ < L_down, clamped to [s_min, s_max].
//! Updated once per iteration; s is saved in checkpoints with the rest of the runner state.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunnerConfig {
    /// Steps per env per iteration (T).
    pub steps_per_env: usize,
    pub iterations: usize,
    /// Save a checkpoint every this many iterations (and at the end).
    pub save_every: usize,
    pub seed: u64,
    pub penalty_curriculum: PenaltyCurriculum,
    /// Where the networks run: `cpu`, or `cuda:N` in a build with the `cuda` feature.
    pub device: String,
}

impl Default for RunnerConfig {
    fn default() -> Self {
        RunnerConfig {
            steps_per_env: 24,
            iterations: 1000,
            save_every: 100,
            seed: 1,
            penalty_curriculum: PenaltyCurriculum::default(),
            device: "cpu".into(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PenaltyCurriculum {
    /// Off: the scale stays at `initial`.
    pub enabled: bool,
    /// s₀.
    pub initial: f64,
    pub min: f64,
    pub max: f64,
    /// L_down [policy steps].
    pub level_down: f64,
    /// L_up [policy steps].
    pub level_up: f64,
    /// δ, the relative change per iteration.
    pub degree: f64,
}

impl Default for PenaltyCurriculum {
    fn default() -> Self {
        PenaltyCurriculum {
            enabled: true,
            initial: 0.1,
            min: 0.0,
            max: 1.0,
            level_down: 50.0,
            level_up: 150.0,
            degree: 0.02,
        }
    }
}

impl PenaltyCurriculum {
    /// The next scale given the current one and the mean episode length (NaN: no episode ended
    /// yet, the scale is kept).
    pub fn next(&self, scale: f64, mean_episode_length: f64) -> f64 {
        if !self.enabled || mean_episode_length.is_nan() {
            return scale;
        }
        let s = if mean_episode_length > self.level_up {
            scale * (1.0 + self.degree)
        } else if mean_episode_length < self.level_down {
            scale * (1.0 - self.degree)
        } else {
            scale
        };
        s.clamp(self.min, self.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_follows_episode_length_within_bounds() {
        let c = PenaltyCurriculum::default();
        assert_eq!(c.next(0.1, 200.0), 0.1 * 1.02);
        assert_eq!(c.next(0.1, 10.0), 0.1 * 0.98);
        assert_eq!(c.next(0.1, 100.0), 0.1);
        assert_eq!(c.next(0.1, f64::NAN), 0.1);
        assert_eq!(c.next(1.0, 1e4), 1.0);
        let off = PenaltyCurriculum {
            enabled: false,
            ..c
        };
        assert_eq!(off.next(0.3, 1e4), 0.3);
    }
}
