//! Sizes of the actor networks (`[actor]`): the OMoE of the paper and its ablations.

use serde::{Deserialize, Serialize};

/// Parameters of an MLP with these layer sizes (weights and biases).
pub fn param_count(dims: &[usize]) -> usize {
    dims.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActorKind {
    Omoe,
    Moe,
    Mlp,
}

impl std::str::FromStr for ActorKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "omoe" => Ok(ActorKind::Omoe),
            "moe" => Ok(ActorKind::Moe),
            "mlp" => Ok(ActorKind::Mlp),
            o => Err(format!("unknown actor `{o}` (omoe, moe, mlp)")),
        }
    }
}

/// Sizes of the actor networks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActorConfig {
    pub kind: ActorKind,
    /// Number of experts M.
    pub experts: usize,
    /// Hidden layers of each expert.
    pub expert_hidden: Vec<usize>,
    /// Expert feature dimension d.
    pub feature_dim: usize,
    /// Hidden layers of the router.
    pub router_hidden: Vec<usize>,
    /// Hidden layers of the shared head f.
    pub head_hidden: Vec<usize>,
    /// Initial σ of the Gaussian.
    pub init_std: f64,
    /// Factor on the initial weights of the layer that outputs the action mean (1: PyTorch's
    /// default, as rsl_rl; 0.01: a policy that starts near the default pose, as cleanrl/SB3).
    pub output_init_scale: f64,
}

impl Default for ActorConfig {
    fn default() -> Self {
        ActorConfig {
            kind: ActorKind::Omoe,
            experts: 4,
            expert_hidden: vec![512],
            feature_dim: 256,
            router_hidden: vec![128],
            head_hidden: vec![128],
            init_std: 1.0,
            output_init_scale: 1.0,
        }
    }
}

/// Bounds of log σ.
pub const LOG_STD_MIN: f64 = -5.0;
pub const LOG_STD_MAX: f64 = 2.0;

impl ActorConfig {
    pub fn expert_dims(&self, input: usize) -> Vec<usize> {
        [
            vec![input],
            self.expert_hidden.clone(),
            vec![self.feature_dim],
        ]
        .concat()
    }
    pub fn router_dims(&self, input: usize) -> Vec<usize> {
        [vec![input], self.router_hidden.clone(), vec![self.experts]].concat()
    }
    pub fn head_dims(&self, output: usize) -> Vec<usize> {
        [
            vec![self.feature_dim],
            self.head_hidden.clone(),
            vec![output],
        ]
        .concat()
    }

    /// Parameter count of the mixture actors (without log σ).
    pub fn mixture_params(&self, input: usize, output: usize) -> usize {
        self.experts * param_count(&self.expert_dims(input))
            + param_count(&self.router_dims(input))
            + param_count(&self.head_dims(output))
    }

    /// Layer sizes of the MLP ablation: hidden widths [w, w/2, w/4] with w chosen so that the
    /// parameter count is closest to the mixture actors'.
    pub fn mlp_dims(&self, input: usize, output: usize) -> Vec<usize> {
        let target = self.mixture_params(input, output);
        let dims = |w: usize| vec![input, w, (w / 2).max(1), (w / 4).max(1), output];
        let mut best = (usize::MAX, 4);
        for w in (4..8192).step_by(4) {
            let diff = param_count(&dims(w)).abs_diff(target);
            if diff < best.0 {
                best = (diff, w);
            }
        }
        dims(best.1)
    }

    /// Parameter count of the configured actor (without log σ).
    pub fn params(&self, input: usize, output: usize) -> usize {
        match self.kind {
            ActorKind::Mlp => param_count(&self.mlp_dims(input, output)),
            _ => self.mixture_params(input, output),
        }
    }
}
