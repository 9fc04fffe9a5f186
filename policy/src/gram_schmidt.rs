//! Batched, differentiable Gram–Schmidt across the M expert features of each sample (paper eq. 6):
//! v_i = u_i − Σ_{j<i} ⟨v̂_j, u_i⟩ v̂_j, then v̂_i = v_i / √(‖v_i‖² + ε) ("normalization after
//! projection"). ε keeps near-dependent features finite: their v̂ is small instead of NaN.

use candle_core::{Result, Tensor};

/// ε under the square root of the normalization.
pub const GS_EPS: f64 = 1e-8;

/// `u`: (B, M, d) expert features → (B, M, d) orthonormalized features V.
pub fn gram_schmidt(u: &Tensor) -> Result<Tensor> {
    let m = u.dim(1)?;
    let mut basis: Vec<Tensor> = Vec::with_capacity(m);
    for i in 0..m {
        let ui = u.narrow(1, i, 1)?; // (B, 1, d)
        let mut vi = ui.clone();
        for vj in &basis {
            let proj = (vj * &ui)?.sum_keepdim(2)?; // ⟨v̂_j, u_i⟩: (B, 1, 1)
            vi = (vi - vj.broadcast_mul(&proj)?)?;
        }
        let norm = (vi.sqr()?.sum_keepdim(2)? + GS_EPS)?.sqrt()?;
        basis.push(vi.broadcast_div(&norm)?);
    }
    Tensor::cat(&basis, 1)
}
