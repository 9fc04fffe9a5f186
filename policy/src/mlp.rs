//! A multilayer perceptron with ELU hidden activations (rsl_rl style).

use candle_core::{Module, Result, Tensor};
use candle_nn::{linear, Linear, VarBuilder};

#[derive(Debug, Clone)]
pub struct Mlp {
    layers: Vec<Linear>,
    /// Apply ELU after the last layer too (for feature extractors).
    activate_last: bool,
}

impl Mlp {
    /// Layers `dims[0] → dims[1] → … → dims[n]`, parameters `{prefix}.{i}.weight|bias`.
    pub fn new(dims: &[usize], activate_last: bool, vb: VarBuilder) -> Result<Mlp> {
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| linear(w[0], w[1], vb.pp(i)))
            .collect::<Result<Vec<_>>>()?;
        Ok(Mlp {
            layers,
            activate_last,
        })
    }

    /// Parameter count of an MLP with these layer sizes.
    pub fn param_count(dims: &[usize]) -> usize {
        dims.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }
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
