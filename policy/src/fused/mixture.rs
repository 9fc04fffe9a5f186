//! The soft mixture of the MoE actors, α = softmax(router logits), z = Σ_i α_i v_i, with its
//! backward: dα_i = ⟨dz, v_i⟩, dv_i = α_i dz, dlogits = α ⊙ (dα − Σ_j α_j dα_j).

use rayon::prelude::*;

use super::dense::Slot;
use super::vector::dot;

/// Shapes of the mixture: M experts of d features; `feats` holds v (M·d per row), `logits` the
/// router's M outputs; α and z are contiguous buffers (M and d wide).
#[derive(Debug, Clone, PartialEq)]
pub struct Mixture {
    pub m: usize,
    pub d: usize,
    pub logits: Slot,
    pub feats: Slot,
    pub alpha: usize,
    pub z: usize,
}

impl Mixture {
    pub fn forward(&self, bufs: &mut [Vec<f32>]) {
        let (m, d) = (self.m, self.d);
        let mut alpha = std::mem::take(&mut bufs[self.alpha]);
        let mut z = std::mem::take(&mut bufs[self.z]);
        let (lg, fs) = (self.logits, self.feats);
        let (logits, feats) = (&bufs[lg.buf], &bufs[fs.buf]);
        alpha
            .par_chunks_mut(m)
            .zip(z.par_chunks_mut(d))
            .enumerate()
            .for_each(|(r, (a, z))| {
                let l = &logits[r * lg.ld + lg.col..r * lg.ld + lg.col + m];
                let max = l.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                let mut sum = 0.0;
                for (a, &x) in a.iter_mut().zip(l) {
                    *a = (x - max).exp();
                    sum += *a;
                }
                z.fill(0.0);
                for (i, a) in a.iter_mut().enumerate() {
                    *a /= sum;
                    let v = &feats[r * fs.ld + fs.col + i * d..r * fs.ld + fs.col + (i + 1) * d];
                    for (z, &v) in z.iter_mut().zip(v) {
                        *z += *a * v;
                    }
                }
            });
        bufs[self.alpha] = alpha;
        bufs[self.z] = z;
    }

    /// dz in `grads[z]` → dv into `grads[feats.buf]`, dlogits into `grads[logits.buf]`.
    pub fn backward(&self, bufs: &[Vec<f32>], grads: &mut [Vec<f32>]) {
        let (m, d) = (self.m, self.d);
        let (lg, fs) = (self.logits, self.feats);
        let dz = std::mem::take(&mut grads[self.z]);
        let alpha = &bufs[self.alpha];
        let feats = &bufs[fs.buf];
        // dα (rows × M) first: it needs v, and dv may share a buffer with dlogits.
        let mut dalpha = vec![0.0f32; alpha.len()];
        dalpha
            .par_chunks_mut(m)
            .zip(dz.par_chunks(d))
            .enumerate()
            .for_each(|(r, (da, dz))| {
                for (i, da) in da.iter_mut().enumerate() {
                    let v = &feats[r * fs.ld + fs.col + i * d..r * fs.ld + fs.col + (i + 1) * d];
                    *da = dot(v, dz);
                }
            });
        let mut dv = std::mem::take(&mut grads[fs.buf]);
        dv.par_chunks_mut(fs.ld)
            .zip(dz.par_chunks(d))
            .zip(alpha.par_chunks(m))
            .for_each(|((dv, dz), a)| {
                for (i, &a) in a.iter().enumerate() {
                    for (x, &g) in dv[fs.col + i * d..fs.col + (i + 1) * d].iter_mut().zip(dz) {
                        *x = a * g;
                    }
                }
            });
        grads[fs.buf] = dv;
        let mut dl = std::mem::take(&mut grads[lg.buf]);
        dl.par_chunks_mut(lg.ld)
            .zip(dalpha.par_chunks(m))
            .zip(alpha.par_chunks(m))
            .for_each(|((dl, da), a)| {
                let s: f32 = a.iter().zip(da).map(|(a, g)| a * g).sum();
                for ((x, &a), &g) in dl[lg.col..lg.col + m].iter_mut().zip(a).zip(da) {
                    *x = a * (g - s);
                }
            });
        grads[lg.buf] = dl;
        grads[self.z] = dz;
    }
}
