//! The history encoder (`[encoder]`, paper §III-D): a 1-D convolution over the last K
//! proprioceptive steps of the student state → a latent ẑ that estimates the randomized
//! physics (friction μ, base-mass offset Δm, motor strength k_τ, default-joint offsets Δq₀: the
//! leading fields of the critic's privileged block), trained beside PPO with its own Adam on
//! L_enc = mean ‖ẑ − z‖² (z the privileged values under the critic's normalizer), read by the
//! teacher's actor as [ŝ_tea, ĝ_tea, ẑ], frozen for the student.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EncoderConfig {
    /// Whether the teacher has a history encoder (off: the actor reads [s_tea, g_tea] alone).
    pub enabled: bool,
    /// Channels C of the per-step embedding and of the convolution.
    pub channels: usize,
    /// Convolution kernel width (steps); at most the history length K.
    pub kernel: usize,
    /// Convolution stride (steps).
    pub stride: usize,
    /// Adam learning rate of L_enc.
    pub learning_rate: f64,
    /// Passes over each iteration's batch.
    pub epochs: usize,
    /// Minibatches per pass.
    pub minibatches: usize,
    /// Past iterations' (history, physics) pairs kept for E's regression besides the fresh
    /// batch (0: E learns from the fresh batch alone). Physics is drawn once per episode, so one
    /// batch holds only about as many distinct draws as envs; with a replay each step's
    /// minibatch is drawn from `replay + 1` batches' draws (the same number of steps and rows per
    /// step as without). Memory: `replay` × rows × K × F × 4 bytes (rows = envs × steps).
    pub replay: usize,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        EncoderConfig {
            enabled: false,
            channels: 32,
            kernel: 4,
            stride: 2,
            learning_rate: 1e-3,
            epochs: 2,
            minibatches: 4,
            replay: 0,
        }
    }
}

impl EncoderConfig {
    /// The largest `replay` accepted (1,000 batches of the smoke preset's 1,536 ten-step
    /// histories are ~4.8 GB).
    pub const MAX_REPLAY: usize = 1000;

    /// Output length L = ⌊(K − kernel) / stride⌋ + 1 of the convolution over K steps.
    pub fn conv_len(&self, history: usize) -> usize {
        (history.saturating_sub(self.kernel)) / self.stride.max(1) + 1
    }

    /// Checks the sizes against the history length K; the error names `encoder.FIELD`.
    pub fn validate(&self, history: usize) -> Result<(), ConfigError> {
        for (name, v) in [
            ("channels", self.channels),
            ("kernel", self.kernel),
            ("stride", self.stride),
            ("epochs", self.epochs),
            ("minibatches", self.minibatches),
        ] {
            if v == 0 {
                return Err(ConfigError::new(
                    format!("encoder.{name}"),
                    "must be at least 1",
                ));
            }
        }
        if self.enabled && self.kernel > history {
            return Err(ConfigError::new(
                "encoder.kernel",
                format!(
                    "{} steps is wider than the history (env.history = {history})",
                    self.kernel
                ),
            ));
        }
        if self.replay > Self::MAX_REPLAY {
            return Err(ConfigError::new(
                "encoder.replay",
                format!(
                    "{} past batches is more than {} (each holds a whole batch of histories)",
                    self.replay,
                    Self::MAX_REPLAY
                ),
            ));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(ConfigError::new(
                "encoder.learning_rate",
                format!("must be positive and finite, got {}", self.learning_rate),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_checked_against_the_history() {
        let c = EncoderConfig {
            enabled: true,
            ..EncoderConfig::default()
        };
        c.validate(10).unwrap();
        assert_eq!(c.conv_len(10), 4);
        let e = EncoderConfig {
            kernel: 11,
            ..c.clone()
        }
        .validate(10)
        .unwrap_err();
        assert_eq!(e.field, "encoder.kernel");
        let e = EncoderConfig {
            stride: 0,
            ..c.clone()
        }
        .validate(10)
        .unwrap_err();
        assert_eq!(e.field, "encoder.stride");
        let e = EncoderConfig {
            learning_rate: f64::NAN,
            ..c
        }
        .validate(10)
        .unwrap_err();
        assert_eq!(e.field, "encoder.learning_rate");
        let e = EncoderConfig {
            enabled: true,
            replay: EncoderConfig::MAX_REPLAY + 1,
            ..EncoderConfig::default()
        }
        .validate(10)
        .unwrap_err();
        assert_eq!(e.field, "encoder.replay");
    }
}
