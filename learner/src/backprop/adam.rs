//! Adam on a flat parameter vector, in place, with candle_nn's `AdamW` formula at zero weight
//! decay (β₁ 0.9, β₂ 0.999, ε 1e-8): m ← β₁m + (1−β₁)g, v ← β₂v + (1−β₂)g²,
//! θ ← θ − lr · (m / (1−β₁ᵗ)) / (√(v / (1−β₂ᵗ)) + ε); and global-norm gradient clipping, whose
//! factor the step applies as it reads the gradient.

use multiversion::multiversion;
use rayon::prelude::*;

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPS: f64 = 1e-8;

/// Moment estimates of one network.
#[derive(Debug, Clone)]
pub struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    pub fn new(n: usize) -> Adam {
        Adam {
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// The moments m, v and the step count t (for exact resume).
    pub fn state(&self) -> (&[f32], &[f32], i32) {
        (&self.m, &self.v, self.t)
    }

    /// Restores moments saved by [`Adam::state`]; false (and nothing changed) when the sizes
    /// differ from this network's.
    pub fn set_state(&mut self, m: &[f32], v: &[f32], t: i32) -> bool {
        if m.len() != self.m.len() || v.len() != self.v.len() {
            return false;
        }
        self.m.copy_from_slice(m);
        self.v.copy_from_slice(v);
        self.t = t;
        true
    }

    /// One step with the gradient `scale · grad` (the clipping factor, applied on the fly).
    pub fn step(&mut self, theta: &mut [f32], grad: &[f32], scale: f32, lr: f64) {
        self.t += 1;
        let scale_m = (1.0 / (1.0 - BETA1.powi(self.t))) as f32;
        let scale_v = (1.0 / (1.0 - BETA2.powi(self.t))) as f32;
        let (b1, b2, lr, eps) = (BETA1 as f32, BETA2 as f32, lr as f32, EPS as f32);
        const CHUNK: usize = 1 << 14;
        theta
            .par_chunks_mut(CHUNK)
            .zip(grad.par_chunks(CHUNK))
            .zip(self.m.par_chunks_mut(CHUNK))
            .zip(self.v.par_chunks_mut(CHUNK))
            .for_each(|(((th, g), m), v)| {
                adam_chunk(th, g, m, v, [scale, b1, b2, scale_m, scale_v, eps, lr])
            });
    }
}

/// The update of one chunk; `k` = [clip scale, β₁, β₂, 1/(1−β₁ᵗ), 1/(1−β₂ᵗ), ε, lr].
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn adam_chunk(th: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: [f32; 7]) {
    let [scale, b1, b2, scale_m, scale_v, eps, lr] = k;
    for (((th, &g), m), v) in th.iter_mut().zip(g).zip(m).zip(v) {
        let g = g * scale;
        *m = *m * b1 + g * (1.0 - b1);
        *v = *v * b2 + g * g * (1.0 - b2);
        *th -= (*m * scale_m) / ((*v * scale_v).sqrt() + eps) * lr;
    }
}

/// ‖g‖₂ (accumulated in f64; the blocks' sums added in order, whatever rayon's split).
pub fn grad_norm(grad: &[f32]) -> f64 {
    let blocks: Vec<f64> = grad
        .par_chunks(1 << 14)
        .map(|c| c.iter().map(|&g| g as f64 * g as f64).sum::<f64>())
        .collect();
    blocks.iter().sum::<f64>().sqrt()
}

/// The factor that clips a gradient of norm `norm` to `max_norm` (as `ppo::clip_grad_norm`).
pub fn clip_scale(norm: f64, max_norm: f64) -> f32 {
    if norm > max_norm {
        (max_norm / (norm + 1e-6)) as f32
    } else {
        1.0
    }
}
