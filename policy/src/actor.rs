//! Actors. `Omoe` (the paper): M experts h_i(s, g) → u_i ∈ R^d, Gram–Schmidt across the experts of
//! each sample, a softmax router α = Router(s, g), and a shared head: a = f(Σ α_i v_i). `Moe`: the
//! same soft mixture without Gram–Schmidt. `Mlp`: a plain MLP sized to the same parameter count
//! (within 5 %). The Gaussian head has a state-independent learnable log σ, clamped.

use candle_core::{Module, Result, Tensor, D};
use candle_nn::VarBuilder;

use crate::gram_schmidt::gram_schmidt_list;
use crate::mlp::Mlp;

pub use vms_config::{ActorConfig, ActorKind, LOG_STD_MAX, LOG_STD_MIN};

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
