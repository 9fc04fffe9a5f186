//! Actors. `Omoe` (the paper): M experts h_i(s, g) → u_i ∈ R^d, Gram–Schmidt across the experts of
//! each sample, a softmax router α = Router(s, g), and a shared head: a = f(Σ α_i v_i). `Moe`: the
//! same soft mixture without Gram–Schmidt. `Mlp`: a plain MLP sized to the same parameter count
//! (within 5 %). The Gaussian head has a state-independent learnable log σ, clamped.

use candle_core::{Module, Result, Tensor, D};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

use crate::gram_schmidt::gram_schmidt_list;
use crate::mlp::Mlp;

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
    fn expert_dims(&self, input: usize) -> Vec<usize> {
        [
            vec![input],
            self.expert_hidden.clone(),
            vec![self.feature_dim],
        ]
        .concat()
    }
    fn router_dims(&self, input: usize) -> Vec<usize> {
        [vec![input], self.router_hidden.clone(), vec![self.experts]].concat()
    }
    fn head_dims(&self, output: usize) -> Vec<usize> {
        [
            vec![self.feature_dim],
            self.head_hidden.clone(),
            vec![output],
        ]
        .concat()
    }

    /// Parameter count of the mixture actors (without log σ).
    pub fn mixture_params(&self, input: usize, output: usize) -> usize {
        self.experts * Mlp::param_count(&self.expert_dims(input))
            + Mlp::param_count(&self.router_dims(input))
            + Mlp::param_count(&self.head_dims(output))
    }

    /// Layer sizes of the MLP ablation: hidden widths [w, w/2, w/4] with w chosen so that the
    /// parameter count is closest to the mixture actors'.
    pub fn mlp_dims(&self, input: usize, output: usize) -> Vec<usize> {
        let target = self.mixture_params(input, output);
        let dims = |w: usize| vec![input, w, (w / 2).max(1), (w / 4).max(1), output];
        let mut best = (usize::MAX, 4);
        for w in (4..8192).step_by(4) {
            let diff = Mlp::param_count(&dims(w)).abs_diff(target);
            if diff < best.0 {
                best = (diff, w);
            }
        }
        dims(best.1)
    }

    /// Parameter count of the configured actor (without log σ).
    pub fn params(&self, input: usize, output: usize) -> usize {
        match self.kind {
            ActorKind::Mlp => Mlp::param_count(&self.mlp_dims(input, output)),
            _ => self.mixture_params(input, output),
        }
    }
}

/// The deterministic part of an actor: observation → action mean.
#[derive(Debug, Clone)]
pub enum Actor {
    Mlp(Mlp),
    Mixture {
        experts: Vec<Mlp>,
        router: Mlp,
        head: Mlp,
        orthogonal: bool,
    },
}

impl Actor {
    /// Builds the actor; parameters under `vb` (`experts.{i}.*`, `router.*`, `head.*` or `mlp.*`).
    pub fn new(cfg: &ActorConfig, input: usize, output: usize, vb: VarBuilder) -> Result<Actor> {
        Ok(match cfg.kind {
            ActorKind::Mlp => Actor::Mlp(Mlp::with_output_scale(
                &cfg.mlp_dims(input, output),
                false,
                cfg.output_init_scale,
                vb.pp("mlp"),
            )?),
            kind => Actor::Mixture {
                experts: (0..cfg.experts)
                    .map(|i| Mlp::new(&cfg.expert_dims(input), true, vb.pp("experts").pp(i)))
                    .collect::<Result<_>>()?,
                router: Mlp::new(&cfg.router_dims(input), false, vb.pp("router"))?,
                head: Mlp::with_output_scale(
                    &cfg.head_dims(output),
                    false,
                    cfg.output_init_scale,
                    vb.pp("head"),
                )?,
                orthogonal: kind == ActorKind::Omoe,
            },
        })
    }

    /// Router weights α (B, M) of the mixture actors.
    pub fn expert_weights(&self, x: &Tensor) -> Result<Option<Tensor>> {
        match self {
            Actor::Mlp(_) => Ok(None),
            Actor::Mixture { router, .. } => Ok(Some(candle_nn::ops::softmax(
                &router.forward(x)?,
                D::Minus1,
            )?)),
        }
    }

    /// Expert features after (O) or without (soft MoE) Gram–Schmidt: (B, M, d).
    pub fn expert_features(&self, x: &Tensor) -> Result<Option<Tensor>> {
        match self.feature_list(x)? {
            None => Ok(None),
            Some(v) => Ok(Some(Tensor::stack(&v, 1)?)),
        }
    }

    /// The M features v_i, each (B, d).
    fn feature_list(&self, x: &Tensor) -> Result<Option<Vec<Tensor>>> {
        match self {
            Actor::Mlp(_) => Ok(None),
            Actor::Mixture {
                experts,
                orthogonal,
                ..
            } => {
                let u = fused_experts(experts, x)?;
                Ok(Some(if *orthogonal {
                    gram_schmidt_list(&u)?
                } else {
                    u
                }))
            }
        }
    }
}

/// All M experts at once, equal to stacking `experts[i].forward(x)` along dim 1: the first
/// layers as one matmul against their concatenated weights (B × in · in × M·h), the later ones as
/// one batched matmul over the experts (M × B × h · M × h × d). Same parameters, same result, a
/// few large matmuls instead of 2M small ones. Returns the M features u_i, each (B, d).
fn fused_experts(experts: &[Mlp], x: &Tensor) -> Result<Vec<Tensor>> {
    let m = experts.len();
    let depth = experts[0].layers().len();
    let b = x.dim(0)?;
    let act = |h: Tensor, layer: usize| {
        if layer + 1 < depth || experts[0].activates_last() {
            h.elu(1.0)
        } else {
            Ok(h)
        }
    };
    // Layer 0: (B, in) × (in, M·h0) → (B, M, h0) → (M, B, h0).
    let w0 = Tensor::cat(
        &experts
            .iter()
            .map(|e| e.layers()[0].weight().clone())
            .collect::<Vec<_>>(),
        0,
    )?;
    let b0 = Tensor::cat(
        &experts
            .iter()
            .map(|e| e.layers()[0].bias().expect("bias").clone())
            .collect::<Vec<_>>(),
        0,
    )?;
    let h0 = w0.dim(0)? / m;
    let mut h = act(x.matmul(&w0.t()?)?.broadcast_add(&b0)?, 0)?
        .reshape((b, m, h0))?
        .transpose(0, 1)?
        .contiguous()?;
    for layer in 1..depth {
        // (M, B, h) × (M, h, h') + (M, 1, h').
        let w = Tensor::stack(
            &experts
                .iter()
                .map(|e| e.layers()[layer].weight().t())
                .collect::<Result<Vec<_>>>()?,
            0,
        )?;
        let bias = Tensor::stack(
            &experts
                .iter()
                .map(|e| e.layers()[layer].bias().expect("bias").unsqueeze(0))
                .collect::<Result<Vec<_>>>()?,
            0,
        )?;
        h = act(h.matmul(&w)?.broadcast_add(&bias)?, layer)?;
    }
    (0..m).map(|i| h.get(i)).collect()
}

impl Module for Actor {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        match self {
            Actor::Mlp(m) => m.forward(x),
            Actor::Mixture { head, .. } => {
                let v = self.feature_list(x)?.expect("mixture");
                let alpha = self.expert_weights(x)?.expect("mixture"); // (B, M)
                                                                       // Σ α_i v_i: (B, d)
                let mut z = v[0].broadcast_mul(&alpha.narrow(1, 0, 1)?)?;
                for (i, vi) in v.iter().enumerate().skip(1) {
                    z = (z + vi.broadcast_mul(&alpha.narrow(1, i, 1)?)?)?;
                }
                head.forward(&z)
            }
        }
    }
}

/// A Gaussian policy π(a | s, g) = N(μ(s, g), σ²) with state-independent learnable log σ.
#[derive(Debug, Clone)]
pub struct GaussianActor {
    pub actor: Actor,
    /// log σ (action dim), clamped to [LOG_STD_MIN, LOG_STD_MAX] when used.
    pub log_std: Tensor,
}

impl GaussianActor {
    pub fn new(
        cfg: &ActorConfig,
        input: usize,
        output: usize,
        vb: VarBuilder,
    ) -> Result<GaussianActor> {
        let actor = Actor::new(cfg, input, output, vb.clone())?;
        let init = cfg.init_std.max(1e-6).ln();
        let log_std = vb.get_with_hints(output, "log_std", candle_nn::Init::Const(init))?;
        Ok(GaussianActor { actor, log_std })
    }

    /// Action mean μ: (B, A).
    pub fn mean(&self, x: &Tensor) -> Result<Tensor> {
        self.actor.forward(x)
    }

    /// σ: (A), always positive and finite.
    pub fn std(&self) -> Result<Tensor> {
        self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)?.exp()
    }

    /// log π(a | μ, σ) summed over the action dims: (B).
    pub fn log_prob(&self, mean: &Tensor, actions: &Tensor) -> Result<Tensor> {
        let log_std = self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)?;
        let z = actions.sub(mean)?.broadcast_div(&log_std.exp()?)?;
        let a = mean.dim(1)? as f64;
        let quad = (z.sqr()?.sum(1)? * -0.5)?;
        quad.broadcast_sub(&(log_std.sum_all()? + 0.5 * a * (2.0 * std::f64::consts::PI).ln())?)
    }

    /// Entropy of the Gaussian, Σ (log σ + ½ log 2πe): scalar.
    pub fn entropy(&self) -> Result<Tensor> {
        let log_std = self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)?;
        let a = log_std.dim(0)? as f64;
        log_std.sum_all()? + 0.5 * a * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln()
    }
}
