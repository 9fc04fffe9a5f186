//! What sampling the Gaussian actor gives for a batch of envs.

/// Actions sampled for n envs, row-major, with log π(a|s), μ and σ per row.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    pub actions: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub means: Vec<f32>,
    pub stds: Vec<f32>,
}
