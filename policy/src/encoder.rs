//! The history encoder E (paper §III-D): ẑ = E(ĥ) from the normalized last K proprioceptive
//! steps ĥ = [s_{t−K+1} … s_t] (each s = [q, q̇, ω, Δr(6D), a], F values). Each step is
//! embedded (linear F → C, ELU), a 1-D convolution runs over time (C → C, kernel k, stride s,
//! ELU; L = ⌊(K − k)/s⌋ + 1 outputs), and a linear layer maps the C·L features to ẑ, an estimate
//! of the randomized physics under the critic's normalizer. Parameters `encoder.embed.*`,
//! `encoder.conv.*` (weight C × C × k, PyTorch's `Conv1d` layout), `encoder.out.*`.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Conv1d, Conv1dConfig, Init, Linear, VarBuilder};

use crate::mlp::torch_linear;
pub use vms_config::EncoderConfig;

/// The sizes of an encoder and where its history is in the rows a policy acts on.
#[derive(Debug, Clone, PartialEq)]
pub struct EncoderShape {
    pub config: EncoderConfig,
    /// History steps K.
    pub steps: usize,
    /// Features F per step.
    pub features: usize,
    /// Latent dimension |ẑ| (the randomized-physics dimension).
    pub latent: usize,
    /// Where the K·F history values start in an acting row: after [s_tea, g_tea] for the
    /// teacher (whose row carries the history behind its observation), 0 for the student
    /// (whose state is the history).
    pub offset: usize,
}

impl EncoderShape {
    /// K·F.
    pub fn history_dim(&self) -> usize {
        self.steps * self.features
    }
    /// Convolution outputs L.
    pub fn conv_len(&self) -> usize {
        self.config.conv_len(self.steps)
    }
}

#[derive(Debug, Clone)]
pub struct HistoryEncoder {
    pub embed: Linear,
    pub conv: Conv1d,
    pub out: Linear,
    pub shape: EncoderShape,
}

impl HistoryEncoder {
    /// Fresh layers (PyTorch's default initialization: uniform in ±1/√fan_in) under `vb`.
    pub fn new(shape: &EncoderShape, vb: VarBuilder) -> Result<HistoryEncoder> {
        let c = shape.config.channels;
        let k = shape.config.kernel;
        let embed = torch_linear(shape.features, c, vb.pp("embed"))?;
        let bound = 1.0 / ((c * k) as f64).sqrt();
        let init = Init::Uniform {
            lo: -bound,
            up: bound,
        };
        let vc = vb.pp("conv");
        let w = vc.get_with_hints((c, c, k), "weight", init)?;
        let b = vc.get_with_hints(c, "bias", init)?;
        let conv = Conv1d::new(
            w,
            Some(b),
            Conv1dConfig {
                stride: shape.config.stride,
                ..Default::default()
            },
        );
        let out = torch_linear(c * shape.conv_len(), shape.latent, vb.pp("out"))?;
        Ok(HistoryEncoder {
            embed,
            conv,
            out,
            shape: shape.clone(),
        })
    }
}

impl Module for HistoryEncoder {
    /// ẑ (B × |ẑ|) of normalized histories ĥ (B × K·F, oldest step first).
    fn forward(&self, h: &Tensor) -> Result<Tensor> {
        let b = h.dim(0)?;
        let s = &self.shape;
        let x = h.reshape((b, s.steps, s.features))?;
        let x = self.embed.forward(&x)?.elu(1.0)?; // B × K × C
        let x = x.transpose(1, 2)?.contiguous()?; // B × C × K
        let x = self.conv.forward(&x)?.elu(1.0)?; // B × C × L
        self.out.forward(&x.flatten_from(1)?)
    }
}
