//! PPO hyper-parameters (`[ppo]`), rsl_rl's defaults.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Discount γ.
    pub gamma: f32,
    /// GAE λ.
    pub lambda: f32,
    /// Clip range ε (surrogate and value).
    pub clip: f64,
    pub epochs: usize,
    pub minibatches: usize,
    /// Initial learning rate of the actor's optimizer.
    pub learning_rate: f64,
    /// `adaptive` (rsl_rl's KL rule on the actor's learning rate) or `fixed`.
    pub schedule: Schedule,
    /// Target KL* of the adaptive schedule.
    pub desired_kl: f64,
    /// Learning rate of the critic's optimizer (fixed). The critic has its own Adam, as in
    /// humanoidverse (PBHC, ASAP): the actor's KL-driven rate, often near its 1e-5 floor on
    /// high-dimensional tracking observations, would otherwise freeze the value function.
    pub critic_learning_rate: f64,
    /// c_H.
    pub entropy_coef: f64,
    /// c_V.
    pub value_coef: f64,
    pub clip_value_loss: bool,
    /// Gradient-norm clip, applied to the actor's and the critic's gradients separately.
    pub max_grad_norm: f64,
    pub critic_hidden: Vec<usize>,
    /// How the minibatch gradients are computed: `fused` (hand-written backward on the CPU,
    /// `crate::backprop`) or `autodiff` (candle's graph; always used on a GPU).
    pub backend: Backend,
    /// c_im: weight of the reference-action imitation term (kickstarting; not in the paper),
    /// L_im = c_im(k) · mean_b ‖μ(s_b) − a_ref,b‖² / A, where a_ref = (q_ref(t+1) − q_default − δ)
    /// / scale is the action whose PD targets are the next reference frame's joints (the PD
    /// baseline of `vms eval --pd-baseline`). 0 (default) turns it off. While c_im(k) > 0 the
    /// adaptive rule is suspended and the actor learns at `learning_rate`.
    pub imitation_coef: f64,
    /// K_im: c_im(k) = c_im · max(0, 1 − k / K_im) at iteration k (linear anneal to 0; 0 keeps
    /// the term at c_im for the whole run).
    pub imitation_iterations: usize,
    /// Left–right symmetry augmentation (rsl_rl's symmetry module, data augmentation; not in the
    /// paper): every batch also holds each transition's mirror (`vms_config::symmetry`: the
    /// mirrored observation and action, with the transition's value, return and advantage, and
    /// μ_old, σ_old and log π_old of the pre-update policy *at the mirrored state*, so that the
    /// mirrored rows' ratios start at 1 whatever σ's asymmetry), so that each update learns
    /// from twice the transitions per sample collected.
    pub symmetry: bool,
    /// The number format of the fused kernels' matrix products, in the update and in acting:
    /// `fp32`, `bf16` (bf16 operands with f32 accumulation; CPUs with AVX-512 BF16 only, an
    /// error elsewhere), or `auto` (bf16 where the CPU has it, else fp32). Default `fp32`, as
    /// PyTorch's autocast is opt-in.
    pub precision: Precision,
    /// σ floor: after every optimizer step each per-joint σ below this is raised to it (0: no
    /// floor beyond `LOG_STD_MIN`). Keeps exploration from collapsing joint by joint.
    pub min_std: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            gamma: 0.99,
            lambda: 0.95,
            clip: 0.2,
            epochs: 5,
            minibatches: 4,
            learning_rate: 1e-3,
            schedule: Schedule::Adaptive,
            desired_kl: 0.01,
            critic_learning_rate: 1e-3,
            entropy_coef: 0.005,
            value_coef: 1.0,
            clip_value_loss: true,
            max_grad_norm: 1.0,
            critic_hidden: vec![512, 256, 128],
            backend: Backend::Fused,
            imitation_coef: 0.0,
            imitation_iterations: 0,
            symmetry: false,
            precision: Precision::Fp32,
            min_std: 0.0,
        }
    }
}

impl PpoConfig {
    /// c_im(k): the imitation weight at iteration `k` (0-based).
    pub fn imitation_weight(&self, k: usize) -> f64 {
        if self.imitation_iterations == 0 {
            self.imitation_coef
        } else {
            self.imitation_coef * (1.0 - k as f64 / self.imitation_iterations as f64).max(0.0)
        }
    }

    /// Whether the job's chunks carry the reference actions a_ref: the imitation term is on
    /// (c_im > 0). The learner requires them then and the actors send them only then.
    pub fn reference_actions(&self) -> bool {
        self.imitation_coef > 0.0
    }
}

/// How the actor's learning rate evolves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Schedule {
    Adaptive,
    Fixed,
}

/// `ppo.precision`: the products' number format as configured (resolved per machine by
/// `vms_policy::fused::Precision::resolve`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    #[default]
    Fp32,
    Bf16,
    Auto,
}

impl Precision {
    /// The name in a config (`fp32`, `bf16`, `auto`).
    pub fn name(self) -> &'static str {
        match self {
            Precision::Fp32 => "fp32",
            Precision::Bf16 => "bf16",
            Precision::Auto => "auto",
        }
    }
}

impl std::str::FromStr for Precision {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "fp32" => Ok(Precision::Fp32),
            "bf16" => Ok(Precision::Bf16),
            "auto" => Ok(Precision::Auto),
            o => Err(format!("unknown precision `{o}` (fp32, bf16, auto)")),
        }
    }
}

/// How `Ppo::update` computes gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// `crate::backprop`: the same loss and gradients without an autodiff graph (CPU only).
    Fused,
    /// candle's autodiff on the model's device.
    Autodiff,
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "fused" => Ok(Backend::Fused),
            "autodiff" => Ok(Backend::Autodiff),
            o => Err(format!("unknown PPO backend `{o}` (fused, autodiff)")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Precision;

    /// What `vms train` prints of `ppo.precision` is what a config says.
    #[test]
    fn precision_names_are_the_config_values() {
        for p in [Precision::Fp32, Precision::Bf16, Precision::Auto] {
            assert_eq!(p.name().parse::<Precision>(), Ok(p));
            let toml = toml::to_string(&std::collections::BTreeMap::from([("p", p)])).unwrap();
            assert_eq!(toml.trim(), format!("p = \"{}\"", p.name()));
        }
    }
}
