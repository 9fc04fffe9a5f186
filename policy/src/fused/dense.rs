//! A dense layer y = ELU?(x Wᵀ + b) of the fused update, reading and writing column blocks of
//! the activation buffers (so that the M experts' first layers run as one product and their
//! outputs lie side by side as (B, M, d) for Gram–Schmidt), with its hand-written backward:
//! dW = δᵀ x, db = Σ_rows δ, dx = δ W, where δ = dy ⊙ ELU'(pre).

use multiversion::multiversion;
use rayon::prelude::*;

use super::gemm::{product, View, ViewMut};
use super::Precision;

/// Rows per partial sum of the bias gradient.
const BIAS_BLOCK_ROWS: usize = 64;

/// A column block of an activation buffer: columns `col..col + width` of buffer `buf`, whose rows
/// are `ld` wide.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot {
    pub buf: usize,
    pub col: usize,
    pub ld: usize,
}

/// The activation buffer that holds the network's input (it gets no gradient).
pub const INPUT: usize = 0;

/// One dense layer. W (fan_out × fan_in, row-major, as candle's `Linear` stores it) at offset
/// `w` of the flat parameter vector θ, b at `b`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub w: usize,
    pub b: usize,
    pub fan_in: usize,
    pub fan_out: usize,
    pub input: Slot,
    pub output: Slot,
    /// Output columns (relative to the block) that go through ELU(x) = x if x > 0 else eˣ − 1.
    pub elu: Vec<(usize, usize)>,
}

/// eˣ for x ≤ 0 (Cephes' expf: x = n ln 2 + r, |r| ≤ ½ ln 2, a degree-7 polynomial for eʳ,
/// 2ⁿ from the exponent bits; relative error ~1e-7, flushed to 0 below −87). Branch-free, so
/// that the compiler vectorizes the activation loops (glibc's scalar `expm1f` was a sixth of
/// the update).
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // Adding and subtracting 1.5·2²³ rounds to the nearest integer.
    const MAGIC: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let t = x * LOG2E + MAGIC;
    let n = t - MAGIC;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = ((((1.987_569_1e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 1.666_666_5e-1)
        * r
        + 0.5;
    let e = p * r * r + r + 1.0;
    // n is in [−126, 0]: the exponent field of 2ⁿ.
    let bits = (t.to_bits().wrapping_sub(MAGIC.to_bits()) as i32 + 127) << 23;
    e * f32::from_bits(bits as u32)
}

/// ELU(x) = x if x > 0 else eˣ − 1.
#[inline(always)]
pub fn elu(x: f32) -> f32 {
    let e = exp_nonpositive(x.min(0.0)) - 1.0;
    if x > 0.0 {
        x
    } else {
        e
    }
}

/// y += b (also the column sums of the backward: acc += δ row).
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn add_bias(y: &mut [f32], b: &[f32]) {
    for (y, &b) in y.iter_mut().zip(b) {
        *y += b;
    }
}

/// y ← ELU(y).
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn elu_in_place(y: &mut [f32]) {
    for y in y.iter_mut() {
        *y = elu(*y);
    }
}

/// δ ← δ ⊙ ELU'(pre), from y = ELU(pre).
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
fn elu_backward(d: &mut [f32], y: &[f32]) {
    for (d, &y) in d.iter_mut().zip(y) {
        *d *= elu_grad(y);
    }
}

/// ELU'(pre) from the activation y = ELU(pre): 1 where y > 0, else y + 1 (= e^pre).
#[inline(always)]
fn elu_grad(y: f32) -> f32 {
    if y > 0.0 {
        1.0
    } else {
        y + 1.0
    }
}

impl Dense {
    /// y = ELU?(x Wᵀ + b) for `rows` rows: the product, then one pass for bias and activation.
    pub fn forward(&self, p: Precision, theta: &[f32], bufs: &mut [Vec<f32>], rows: usize) {
        let o = self.output;
        let mut out = std::mem::take(&mut bufs[o.buf]);
        product(
            p,
            ViewMut {
                data: &mut out[o.col..],
                rows,
                cols: self.fan_out,
                ld: o.ld,
            },
            false,
            self.input_view(bufs, rows),
            false,
            self.weight(theta),
            true,
        );
        let bias = &theta[self.b..self.b + self.fan_out];
        let elu = &self.elu;
        out.par_chunks_mut(o.ld).for_each(|row| {
            let y = &mut row[o.col..o.col + self.fan_out];
            add_bias(y, bias);
            for &(s, e) in elu {
                elu_in_place(&mut y[s..e]);
            }
        });
        bufs[o.buf] = out;
    }

    fn input_view<'a>(&self, bufs: &'a [Vec<f32>], rows: usize) -> View<'a> {
        let i = self.input;
        View {
            data: &bufs[i.buf][i.col..],
            rows,
            cols: self.fan_in,
            ld: i.ld,
        }
    }

    fn weight<'a>(&self, theta: &'a [f32]) -> View<'a> {
        View {
            data: &theta[self.w..self.w + self.fan_out * self.fan_in],
            rows: self.fan_out,
            cols: self.fan_in,
            ld: self.fan_in,
        }
    }

    /// Given dL/dy in `grads[output.buf]` (overwritten with δ), writes dW and db into `dtheta`
    /// and, unless the input is the network's input, dL/dx into `grads[input.buf]`.
    pub fn backward(
        &self,
        p: Precision,
        theta: &[f32],
        dtheta: &mut [f32],
        bufs: &[Vec<f32>],
        grads: &mut [Vec<f32>],
        rows: usize,
    ) {
        let (o, i) = (self.output, self.input);
        let fo = self.fan_out;
        let mut delta = std::mem::take(&mut grads[o.buf]);
        // δ = dy ⊙ ELU'(pre) and db = Σ_rows δ in one pass: partial sums over fixed blocks of
        // rows, added in block order, so that db does not depend on how rayon splits the work
        // (a run is reproducible whatever else shares the pool).
        let elu = &self.elu;
        let partial: Vec<Vec<f32>> = delta
            .par_chunks_mut(o.ld * BIAS_BLOCK_ROWS)
            .zip(bufs[o.buf].par_chunks(o.ld * BIAS_BLOCK_ROWS))
            .map(|(d, y)| {
                let mut acc = vec![0.0f32; fo];
                for (d, y) in d.chunks_mut(o.ld).zip(y.chunks(o.ld)) {
                    let (d, y) = (&mut d[o.col..o.col + fo], &y[o.col..o.col + fo]);
                    for &(s, e) in elu {
                        elu_backward(&mut d[s..e], &y[s..e]);
                    }
                    add_bias(&mut acc, d);
                }
                acc
            })
            .collect();
        let mut db = vec![0.0f32; fo];
        for p in &partial {
            for (a, b) in db.iter_mut().zip(p) {
                *a += b;
            }
        }
        dtheta[self.b..self.b + fo].copy_from_slice(&db);
        let dview = View {
            data: &delta[o.col..],
            rows,
            cols: fo,
            ld: o.ld,
        };
        product(
            p,
            ViewMut {
                data: &mut dtheta[self.w..self.w + fo * self.fan_in],
                rows: fo,
                cols: self.fan_in,
                ld: self.fan_in,
            },
            false,
            dview,
            true,
            self.input_view(bufs, rows),
            false,
        );
        if i.buf != INPUT {
            let mut dx = std::mem::take(&mut grads[i.buf]);
            product(
                p,
                ViewMut {
                    data: &mut dx[i.col..],
                    rows,
                    cols: self.fan_in,
                    ld: i.ld,
                },
                false,
                dview,
                false,
                self.weight(theta),
                false,
            );
            grads[i.buf] = dx;
        }
        grads[o.buf] = delta;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elu_matches_the_standard_library() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let x = -100.0 + i as f32 * 0.000_6;
            let want = if x > 0.0 {
                x as f64
            } else {
                (x as f64).exp_m1()
            };
            worst = worst.max((elu(x) as f64 - want).abs());
        }
        assert!(worst < 2e-7, "max |ELU − exp_m1| = {worst:e}");
        assert_eq!(elu(3.5), 3.5);
        assert_eq!(elu(0.0), 0.0);
        assert_eq!(elu(-200.0), -1.0);
        let e = exp_nonpositive(-1.0) as f64;
        assert!((e - (-1.0f64).exp()).abs() / e < 3e-7);
    }
}
