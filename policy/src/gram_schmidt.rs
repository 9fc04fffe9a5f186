//! Batched, differentiable Gram–Schmidt across the M expert features of each sample (paper eq. 6):
//! v_i = u_i − Σ_{j<i} ⟨v̂_j, u_i⟩ v̂_j, then v̂_i = v_i / √(‖v_i‖² + ε) ("normalization after
//! projection"). ε keeps near-dependent features finite: their v̂ is small instead of NaN.

use candle_core::{Result, Tensor};

/// ε under the square root of the normalization.
pub const GS_EPS: f64 = 1e-8;

/// `u`: (B, M, d) expert features → (B, M, d) orthonormalized features V.
pub fn gram_schmidt(u: &Tensor) -> Result<Tensor> {
    let m = u.dim(1)?;
    let features = (0..m)
        .map(|i| u.narrow(1, i, 1)?.squeeze(1)?.contiguous())
        .collect::<Result<Vec<_>>>()?;
    Tensor::stack(&gram_schmidt_list(&features)?, 1)
}

/// The same on M separate (B, d) features u_i (contiguous tensors keep every op on candle's
/// fast paths; the actor calls this form).
pub fn gram_schmidt_list(u: &[Tensor]) -> Result<Vec<Tensor>> {
    let mut basis: Vec<Tensor> = Vec::with_capacity(u.len());
    for ui in u {
        let mut vi = ui.clone();
        for vj in &basis {
            let proj = (vj * ui)?.sum_keepdim(1)?; // ⟨v̂_j, u_i⟩: (B, 1)
            vi = (vi - vj.broadcast_mul(&proj)?)?;
        }
        let norm = (vi.sqr()?.sum_keepdim(1)? + GS_EPS)?.sqrt()?;
        basis.push(vi.broadcast_div(&norm)?);
    }
    Ok(basis)
}
