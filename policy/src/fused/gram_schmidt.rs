//! Gram–Schmidt across the M expert features of each sample (paper eq. 6), as
//! `vms_policy::gram_schmidt_list` computes it, with its hand-written backward:
//!
//! c_ij = ⟨v̂_j, u_i⟩ (j < i),  w_i = u_i − Σ_j c_ij v̂_j,  n_i = √(‖w_i‖² + ε),  v̂_i = w_i / n_i.
//!
//! Backward, i = M−1 … 0, with g_i = dL/dv̂_i complete once every later feature is done:
//! dw_i = (g_i − v̂_i ⟨v̂_i, g_i⟩) / n_i;  du_i = dw_i + Σ_j dc_ij v̂_j;
//! g_j −= c_ij dw_i − dc_ij u_i  with dc_ij = −⟨dw_i, v̂_j⟩.

use crate::gram_schmidt::GS_EPS;
use multiversion::multiversion;
use rayon::prelude::*;

use super::vector::dot;

/// Per sample: u (M·d values, expert-major) → v̂ (M·d), n (M) and c (M·M, c[i·M + j]).
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn forward_row(u: &[f32], v: &mut [f32], n: &mut [f32], c: &mut [f32], m: usize, d: usize) {
    for i in 0..m {
        let ui = &u[i * d..(i + 1) * d];
        let (done, rest) = v.split_at_mut(i * d);
        let vi = &mut rest[..d];
        vi.copy_from_slice(ui);
        for j in 0..i {
            let vj = &done[j * d..(j + 1) * d];
            let cij = dot(vj, ui);
            c[i * m + j] = cij;
            for (x, &y) in vi.iter_mut().zip(vj) {
                *x -= cij * y;
            }
        }
        let ni = ((dot(vi, vi) as f64 + GS_EPS).sqrt()) as f32;
        n[i] = ni;
        for x in vi.iter_mut() {
            *x /= ni;
        }
    }
}

/// Per sample: g = dL/dv̂ (M·d, consumed) → du (M·d).
#[allow(clippy::too_many_arguments)]
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn backward_row(
    u: &[f32],
    v: &[f32],
    n: &[f32],
    c: &[f32],
    g: &mut [f32],
    du: &mut [f32],
    dw: &mut [f32],
    m: usize,
    d: usize,
) {
    for i in (0..m).rev() {
        let vi = &v[i * d..(i + 1) * d];
        let (g_before, g_rest) = g.split_at_mut(i * d);
        let gi = &g_rest[..d];
        let proj = dot(vi, gi);
        for ((w, &gv), &vv) in dw.iter_mut().zip(gi).zip(vi) {
            *w = (gv - vv * proj) / n[i];
        }
        let dui = &mut du[i * d..(i + 1) * d];
        dui.copy_from_slice(dw);
        let ui = &u[i * d..(i + 1) * d];
        for j in 0..i {
            let vj = &v[j * d..(j + 1) * d];
            let dc = -dot(dw, vj);
            let cij = c[i * m + j];
            for (x, &y) in dui.iter_mut().zip(vj) {
                *x += dc * y;
            }
            let gj = &mut g_before[j * d..(j + 1) * d];
            for ((x, &w), &uu) in gj.iter_mut().zip(dw.iter()).zip(ui) {
                *x += -cij * w + dc * uu;
            }
        }
    }
}

/// Saved forward state of Gram–Schmidt over a minibatch.
#[derive(Debug, Default)]
pub struct GsState {
    pub norms: Vec<f32>,
    pub coefs: Vec<f32>,
}

/// u: `rows` rows of M·d features at column `u_col` of rows `u_ld` wide → v̂ (rows × M·d).
#[allow(clippy::too_many_arguments)]
pub fn forward(
    u: &[f32],
    u_col: usize,
    u_ld: usize,
    v: &mut [f32],
    st: &mut GsState,
    rows: usize,
    m: usize,
    d: usize,
) {
    st.norms.resize(rows * m, 0.0);
    st.coefs.resize(rows * m * m, 0.0);
    v.par_chunks_mut(m * d)
        .zip(st.norms.par_chunks_mut(m))
        .zip(st.coefs.par_chunks_mut(m * m))
        .enumerate()
        .for_each(|(r, ((v, n), c))| {
            let start = r * u_ld + u_col;
            forward_row(&u[start..start + m * d], v, n, c, m, d);
        });
}

/// g = dL/dv̂ (rows × M·d, consumed) → dL/du into column `u_col` of `du` (rows `u_ld` wide).
#[allow(clippy::too_many_arguments)]
pub fn backward(
    u: &[f32],
    v: &[f32],
    st: &GsState,
    g: &mut [f32],
    du: &mut [f32],
    u_col: usize,
    u_ld: usize,
    m: usize,
    d: usize,
) {
    g.par_chunks_mut(m * d)
        .zip(du.par_chunks_mut(u_ld))
        .enumerate()
        .for_each_init(
            || vec![0.0f32; d],
            |dw, (r, (g, du))| {
                let start = r * u_ld + u_col;
                backward_row(
                    &u[start..start + m * d],
                    &v[r * m * d..(r + 1) * m * d],
                    &st.norms[r * m..(r + 1) * m],
                    &st.coefs[r * m * m..(r + 1) * m * m],
                    g,
                    &mut du[u_col..u_col + m * d],
                    dw,
                    m,
                    d,
                )
            },
        );
}
