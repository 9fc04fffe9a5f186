//! A multilayer perceptron with ELU hidden activations (rsl_rl style). Layers start as PyTorch's
//! `nn.Linear` does (weights and biases uniform in ±1/√fan_in), which is what rsl_rl-trained
//! policies start from; candle's own `linear` default (Kaiming normal, σ = √(2/fan_in)) is √6
//! times wider per layer and makes the initial policy's actions and KL much larger.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Init, Linear, VarBuilder};

#[derive(Debug, Clone)]
pub struct Mlp {
    layers: Vec<Linear>,
    /// Apply ELU after the last layer too (for feature extractors).
    activate_last: bool,
}

impl Mlp {
    /// Layers `dims[0] → dims[1] → … → dims[n]`, parameters `{prefix}.{i}.weight|bias`.
    pub fn new(dims: &[usize], activate_last: bool, vb: VarBuilder) -> Result<Mlp> {
        Self::with_output_scale(dims, activate_last, 1.0, vb)
    }

    /// The same with the last layer's initial weights and biases multiplied by `scale` (a
    /// policy head started near zero, as cleanrl / SB3 start theirs with gain 0.01).
    pub fn with_output_scale(
        dims: &[usize],
        activate_last: bool,
        scale: f64,
        vb: VarBuilder,
    ) -> Result<Mlp> {
        let n = dims.len().saturating_sub(1);
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let s = if i + 1 == n { scale } else { 1.0 };
                scaled_linear(w[0], w[1], s, vb.pp(i))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Mlp {
            layers,
            activate_last,
        })
    }

    /// The layers, input side first.
    pub fn layers(&self) -> &[Linear] {
        &self.layers
    }

    /// Whether ELU follows the last layer.
    pub fn activates_last(&self) -> bool {
        self.activate_last
    }

    /// Parameter count of an MLP with these layer sizes.
    pub fn param_count(dims: &[usize]) -> usize {
        dims.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }
}

/// A linear layer `{prefix}.weight` (out × in), `{prefix}.bias` (out) initialized as PyTorch's.
pub fn torch_linear(fan_in: usize, out: usize, vb: VarBuilder) -> Result<Linear> {
    scaled_linear(fan_in, out, 1.0, vb)
}

/// [`torch_linear`] with the bounds multiplied by `scale`.
fn scaled_linear(fan_in: usize, out: usize, scale: f64, vb: VarBuilder) -> Result<Linear> {
    let bound = scale / (fan_in.max(1) as f64).sqrt();
    let init = Init::Uniform {
        lo: -bound,
        up: bound,
    };
    let w = vb.get_with_hints((out, fan_in), "weight", init)?;
    let b = vb.get_with_hints(out, "bias", init)?;
    Ok(Linear::new(w, Some(b)))
}

impl Module for Mlp {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = x.clone();
        let n = self.layers.len();
        for (i, l) in self.layers.iter().enumerate() {
            h = l.forward(&h)?;
            if i + 1 < n || self.activate_last {
                h = h.elu(1.0)?;
            }
        }
        Ok(h)
    }
}
