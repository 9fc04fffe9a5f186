//! Empirical observation normalization: running mean and variance (Chan et al. parallel update),
//! x̂ = (x − μ) / (σ + ε) with rsl_rl's ε = 0.01 (so a nearly constant input, such as the
//! reference window of a static clip, is not blown up to unit variance), clipped; frozen at
//! evaluation; saved with the weights.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    /// Number of samples seen.
    pub count: f64,
    /// No more updates (evaluation).
    pub frozen: bool,
    pub clip: f64,
}

impl Normalizer {
    /// ε added to σ.
    pub const EPS: f64 = 1e-2;

    pub fn new(dim: usize) -> Normalizer {
        Normalizer {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 0.0,
            frozen: false,
            clip: 10.0,
        }
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Updates the statistics with a batch (rows of `dim` values).
    pub fn update(&mut self, batch: &[f32]) {
        let d = self.dim();
        if self.frozen || d == 0 || batch.is_empty() {
            return;
        }
        let n = (batch.len() / d) as f64;
        let mut bmean = vec![0.0; d];
        let mut bvar = vec![0.0; d];
        for row in batch.chunks_exact(d) {
            for (m, &x) in bmean.iter_mut().zip(row) {
                *m += x as f64 / n;
            }
        }
        for row in batch.chunks_exact(d) {
            for ((v, &x), m) in bvar.iter_mut().zip(row).zip(&bmean) {
                *v += (x as f64 - m).powi(2) / n;
            }
        }
        let total = self.count + n;
        for i in 0..d {
            let delta = bmean[i] - self.mean[i];
            let m2 =
                self.var[i] * self.count + bvar[i] * n + delta * delta * self.count * n / total;
            self.mean[i] += delta * n / total;
            self.var[i] = m2 / total;
        }
        self.count = total;
    }

    /// Normalizes a batch in place.
    pub fn normalize(&self, batch: &mut [f32]) {
        let d = self.dim();
        if d == 0 {
            return;
        }
        // 1 / (σ + ε) once per call, not once per row.
        let inv: Vec<f64> = self
            .var
            .iter()
            .map(|v| 1.0 / (v.sqrt() + Self::EPS))
            .collect();
        for row in batch.chunks_exact_mut(d) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&inv) {
                *x = (((*x as f64) - m) * s).clamp(-self.clip, self.clip) as f32;
            }
        }
    }
}
