//! Row-major matrix products with bf16 operands and f32 accumulation on CPUs with AVX-512 BF16
//! (`vdpbf16ps`: 32 multiply-adds per instruction where the f32 FMA does 16), the products of the
//! fused update and of acting under `ppo.precision = "bf16"` (oneDNN's and PyTorch's CPU bf16
//! GEMM scheme). The operands are rounded to bf16 (round to nearest even) while they are packed;
//! the accumulators, the output, the master weights and everything outside the products stay
//! f32.
//!
//! Layout: C (m × n) = [C +] op(A) (m × k) · op(B) (k × n). The inner dimension is cut into
//! blocks of [`KC`]; `vdpbf16ps` multiplies per f32 lane a pair of inner indices (2p, 2p + 1),
//! so both operands are packed as u32 words holding such a pair's two bf16 values. The
//! micro-kernel keeps an MR × 32 tile of C in 24 zmm registers and, per inner pair, loads two B
//! vectors of 16 words and broadcasts each of the MR rows' words: 24 `vdpbf16ps` per 2 loads and
//! 12 broadcasts. Each operand is packed in the order its stored layout gives cheaply, and the
//! kernel reads the words through strides (a pair (row r, inner pair kk) of A at
//! `a[r · a_rs + kk · a_ks]`, B's 32 columns of pair kk at `b[kk · b_ks]`):
//! - A row-major (the forward products and dx = δW: A is the activations or δ, the big
//!   operand): each row converted in place of itself (`vcvtne2ps2bf16`, one store per 32
//!   values), no transpose;
//! - A transposed (dW = δᵀx: the inner index runs along δ's rows): two stored rows interleaved
//!   into one row of pairs, all the block's rows side by side;
//! - B row-major (dW's x, the big operand there): likewise two rows interleaved, kept whole;
//! - B transposed (Wᵀ of the forward product, a small weight matrix): panels of [`NR`] columns,
//!   each column's pairs converted and scattered into its panel.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use rayon::prelude::*;

use super::gemm::{View, ViewMut};

/// Rows of the micro-kernel's C tile.
pub const MR: usize = 12;
/// Columns of the micro-kernel's C tile (two zmm of 16 f32).
pub const NR: usize = 32;
/// Inner indices per block (even).
pub const KC: usize = 512;
/// Rows of A per packed block (a multiple of MR).
pub const MC: usize = 8 * MR;
/// Packed words of B from which its packing is spread over the threads.
const PARALLEL_PACK_WORDS: usize = 1 << 15;

/// Whether this CPU runs the bf16 products (AVX-512 F, BW and BF16), detected at run time.
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512bw")
            && is_x86_feature_detected!("avx512bf16")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// x rounded to bf16 (nearest even; NaN stays NaN), as its 16 bits.
#[inline(always)]
pub fn to_bf16(x: f32) -> u16 {
    let b = x.to_bits();
    if x.is_nan() {
        return ((b >> 16) | 0x40) as u16;
    }
    let round = 0x7FFF + ((b >> 16) & 1);
    (b.wrapping_add(round) >> 16) as u16
}

/// The f32 value of bf16 bits.
#[inline(always)]
pub fn from_bf16(h: u16) -> f32 {
    f32::from_bits((h as u32) << 16)
}

/// A strided read-only operand: element (i, p) at `ptr[i * rs + p * cs]`.
#[derive(Clone, Copy)]
struct Strided<'a> {
    data: &'a [f32],
    rs: usize,
    cs: usize,
}

/// op(x) of a view: (rows, cols, row stride, column stride).
fn op<'a>(v: &View<'a>, transpose: bool) -> (usize, usize, Strided<'a>) {
    if transpose {
        (
            v.cols,
            v.rows,
            Strided {
                data: v.data,
                rs: 1,
                cs: v.ld,
            },
        )
    } else {
        (
            v.rows,
            v.cols,
            Strided {
                data: v.data,
                rs: v.ld,
                cs: 1,
            },
        )
    }
}

/// Packs rows `r0..r0 + rows` and inner indices `p0..p1` of A (rows padded with zeros to a
/// multiple of MR); returns the strides (a_rs, a_ks) of its words. A row-major A becomes its
/// rows of pairs, word `i · kp + kk` = (bf16(A[r0 + i][p0 + 2kk]), bf16(…[p0 + 2kk + 1])); a
/// transposed one (dW = δᵀx) has its inner index along the stored rows: word `kk · rows_pad + i`
/// interleaves two stored rows.
fn pack_a(
    a: Strided,
    m: usize,
    r0: usize,
    rows: usize,
    p0: usize,
    p1: usize,
    out: &mut Vec<u32>,
) -> (usize, usize) {
    let kp = (p1 - p0).div_ceil(2);
    let rows_pad = rows.div_ceil(MR) * MR;
    let valid = rows.min(m - r0);
    // Every word of the valid rows is written below; only the padding must be zeroed.
    out.resize(rows_pad * kp, 0);
    if a.cs == 1 {
        for i in 0..valid {
            let start = (r0 + i) * a.rs + p0;
            convert_pairs(
                &a.data[start..start + (p1 - p0)],
                &mut out[i * kp..(i + 1) * kp],
            );
        }
        out[valid * kp..rows_pad * kp].fill(0);
        (kp, 1)
    } else {
        // op(A) = δᵀ: the inner index runs along the stored rows (unit row stride of op(A)).
        debug_assert_eq!(a.rs, 1);
        for kk in 0..kp {
            let p = p0 + 2 * kk;
            let x = &a.data[p * a.cs + r0..p * a.cs + r0 + valid];
            let y = (p + 1 < p1).then(|| &a.data[(p + 1) * a.cs + r0..(p + 1) * a.cs + r0 + valid]);
            let row = &mut out[kk * rows_pad..(kk + 1) * rows_pad];
            interleave_pairs(x, y, &mut row[..valid]);
            row[valid..].fill(0);
        }
        (1, rows_pad)
    }
}

/// `out[j]` = (bf16(x[j]), bf16(y[j])) as one u32 (y absent: zeros), for the inner pair of two
/// consecutive rows.
fn interleave_pairs(x: &[f32], y: Option<&[f32]>, out: &mut [u32]) {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: `matmul` runs only where `available()` (AVX-512 F, BW, BF16).
        unsafe { interleave_pairs_avx512(x, y, out) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    for (j, o) in out.iter_mut().enumerate() {
        let hi = y.map_or(0, |y| to_bf16(y[j]));
        *o = to_bf16(x[j]) as u32 | (hi as u32) << 16;
    }
}

/// [`interleave_pairs`] 16 columns at a time.
///
/// # Safety
/// The CPU must have AVX-512 F, BW and BF16.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
unsafe fn interleave_pairs_avx512(x: &[f32], y: Option<&[f32]>, out: &mut [u32]) {
    let n = out.len().min(x.len());
    // [x0 … x15, y0 … y15] → [x0, y0, x1, y1, …].
    let idx = _mm512_set_epi16(
        31, 15, 30, 14, 29, 13, 28, 12, 27, 11, 26, 10, 25, 9, 24, 8, 23, 7, 22, 6, 21, 5, 20, 4,
        19, 3, 18, 2, 17, 1, 16, 0,
    );
    let full = n / 16;
    for c in 0..full {
        let xv = _mm512_loadu_ps(x.as_ptr().add(16 * c));
        let yv = match y {
            Some(y) => _mm512_loadu_ps(y.as_ptr().add(16 * c)),
            None => _mm512_setzero_ps(),
        };
        let both: __m512i = std::mem::transmute(_mm512_cvtne2ps_pbh(yv, xv));
        let v = _mm512_permutexvar_epi16(idx, both);
        _mm512_storeu_si512(out.as_mut_ptr().add(16 * c).cast(), v);
    }
    for j in 16 * full..n {
        let hi = y.map_or(0, |y| to_bf16(y[j]));
        out[j] = to_bf16(x[j]) as u32 | (hi as u32) << 16;
    }
}

/// `out[kk]` = (bf16(x[2kk]), bf16(x[2kk + 1])) as one u32 (zero past the end of `x`).
fn convert_pairs(x: &[f32], out: &mut [u32]) {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: `matmul` runs only where `available()` (AVX-512 F, BW, BF16).
        unsafe { convert_pairs_avx512(x, out) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    for (kk, o) in out.iter_mut().enumerate() {
        let lo = x.get(2 * kk).map_or(0, |&v| to_bf16(v));
        let hi = x.get(2 * kk + 1).map_or(0, |&v| to_bf16(v));
        *o = lo as u32 | (hi as u32) << 16;
    }
}

/// [`convert_pairs`] 32 values at a time (`vcvtne2ps2bf16` rounds to nearest even, as
/// [`to_bf16`]).
///
/// # Safety
/// The CPU must have AVX-512 F, BW and BF16.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
unsafe fn convert_pairs_avx512(x: &[f32], out: &mut [u32]) {
    let full = x.len() / 32;
    for c in 0..full {
        let lo = _mm512_loadu_ps(x.as_ptr().add(32 * c));
        let hi = _mm512_loadu_ps(x.as_ptr().add(32 * c + 16));
        // (hi, lo) → [bf16(lo) (16), bf16(hi) (16)]: x[32c .. 32c + 32] in order, two per u32.
        let v: __m512i = std::mem::transmute(_mm512_cvtne2ps_pbh(hi, lo));
        _mm512_storeu_si512(out.as_mut_ptr().add(16 * c).cast(), v);
    }
    for (kk, o) in out.iter_mut().enumerate().skip(16 * full) {
        let lo = x.get(2 * kk).map_or(0, |&v| to_bf16(v));
        let hi = x.get(2 * kk + 1).map_or(0, |&v| to_bf16(v));
        *o = lo as u32 | (hi as u32) << 16;
    }
}

/// How a packed B is laid out: column panel q's words of inner pair kk at
/// `q · panel + kk · ks` (32 of them, the panel's columns).
#[derive(Clone, Copy)]
struct BLayout {
    panel: usize,
    ks: usize,
}

/// Words of a packed B block of inner indices `p0..p1` (all n columns, padded to NR).
fn packed_b_len(n: usize, p0: usize, p1: usize) -> usize {
    (p1 - p0).div_ceil(2) * n.div_ceil(NR) * NR
}

/// How B's block of inner indices `p0..p1` is packed (see [`pack_b_unit`]) and the words of
/// one unit of packing work (a row of pairs, or a column panel).
fn b_layout(b: Strided, n: usize, p0: usize, p1: usize) -> (BLayout, usize) {
    let kp = (p1 - p0).div_ceil(2);
    let n_pad = n.div_ceil(NR) * NR;
    if b.cs == 1 {
        (
            BLayout {
                panel: NR,
                ks: n_pad,
            },
            n_pad,
        )
    } else {
        (
            BLayout {
                panel: kp * NR,
                ks: NR,
            },
            kp * NR,
        )
    }
}

/// Packs unit `u` of B's block of inner indices `p0..p1` into `out` (that unit's words; columns
/// padded with zeros to a multiple of NR). A row-major B interleaves two rows into one row of
/// pairs (unit u = inner pair kk = u, its word j = (bf16(B[p0 + 2kk][j]), bf16(B[p0 + 2kk +
/// 1][j]))); a transposed one (op(B) = Wᵀ, its pairs side by side in the stored rows) goes into
/// NR-column panels (unit u = panel q = u, word `kk · NR + c`). The units are independent, so
/// that the threads pack them side by side.
fn pack_b_unit(b: Strided, n: usize, p0: usize, p1: usize, u: usize, out: &mut [u32]) {
    if b.cs == 1 {
        // The inner pair lies in two consecutive rows: interleave them, the row kept whole.
        let p = p0 + 2 * u;
        let x = &b.data[p * b.rs..p * b.rs + n];
        let y = (p + 1 < p1).then(|| &b.data[(p + 1) * b.rs..(p + 1) * b.rs + n]);
        interleave_pairs(x, y, &mut out[..n]);
        out[n..].fill(0);
    } else {
        // The inner pair lies side by side in a row of the stored matrix (op(B) = Wᵀ).
        debug_assert_eq!(b.rs, 1);
        let kp = (p1 - p0).div_ceil(2);
        let mut row = [0u32; KC / 2];
        let row = &mut row[..kp];
        for c in 0..NR {
            let j = u * NR + c;
            if j < n {
                let start = j * b.cs + p0 * b.rs;
                convert_pairs(&b.data[start..start + (p1 - p0)], row);
            } else {
                row.fill(0);
            }
            for (kk, &w) in row.iter().enumerate() {
                out[kk * NR + c] = w;
            }
        }
    }
}

/// One MR × NR tile: C[0..mr][0..nr] (row stride `ldc`) = [C +] A · B over `kp` inner pairs,
/// A's pair (r, kk) at `a[r · a_rs + kk · a_ks]`, B's 32 columns of pair kk at `b[kk · b_ks]`.
///
/// # Safety
/// The CPU must have AVX-512 F, BW and BF16; `a` must be readable at every (r < MR, kk < kp)
/// and `b` for 32 words at every kk < kp; `c` must be valid for `mr` rows of `nr` values at
/// stride `ldc`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
#[allow(clippy::too_many_arguments)]
unsafe fn tile(
    kp: usize,
    (a, a_rs, a_ks): (*const u32, usize, usize),
    (b, b_ks): (*const u32, usize),
    c: *mut f32,
    ldc: usize,
    mr: usize,
    nr: usize,
    load_c: bool,
) {
    let mut acc = [[_mm512_setzero_ps(); 2]; MR];
    for kk in 0..kp {
        let bp = b.add(kk * b_ks);
        let b0: __m512bh = std::mem::transmute(_mm512_loadu_si512(bp.cast()));
        let b1: __m512bh = std::mem::transmute(_mm512_loadu_si512(bp.add(16).cast()));
        let ap = a.add(kk * a_ks);
        for (r, row) in acc.iter_mut().enumerate() {
            let x: __m512bh = std::mem::transmute(_mm512_set1_epi32(*ap.add(r * a_rs) as i32));
            row[0] = _mm512_dpbf16_ps(row[0], x, b0);
            row[1] = _mm512_dpbf16_ps(row[1], x, b1);
        }
    }
    let mask = |from: usize| -> __mmask16 {
        let k = nr.saturating_sub(from).min(16);
        if k == 16 {
            0xFFFF
        } else {
            ((1u32 << k) - 1) as __mmask16
        }
    };
    let (m0, m1) = (mask(0), mask(16));
    for (r, row) in acc.iter().enumerate().take(mr) {
        let p = c.add(r * ldc);
        let (mut v0, mut v1) = (row[0], row[1]);
        if load_c {
            v0 = _mm512_add_ps(v0, _mm512_maskz_loadu_ps(m0, p));
            v1 = _mm512_add_ps(v1, _mm512_maskz_loadu_ps(m1, p.add(16)));
        }
        _mm512_mask_storeu_ps(p, m0, v0);
        _mm512_mask_storeu_ps(p.add(16), m1, v1);
    }
}

/// Never called: [`available`] is false off x86-64, and [`matmul`] asserts it.
#[cfg(not(target_arch = "x86_64"))]
#[allow(clippy::too_many_arguments)]
unsafe fn tile(
    _: usize,
    _: (*const u32, usize, usize),
    _: (*const u32, usize),
    _: *mut f32,
    _: usize,
    _: usize,
    _: usize,
    _: bool,
) {
    unreachable!("bf16 products need AVX-512 BF16")
}

thread_local! {
    /// Each thread's packed A block, reused between calls.
    static PACK_A: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
    /// The calling thread's packed B (every inner block), reused between calls.
    static PACK_B: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Raw pointer to C that crosses into the worker threads (each writes disjoint rows).
#[derive(Clone, Copy)]
struct Out(*mut f32);
unsafe impl Send for Out {}
unsafe impl Sync for Out {}

impl Out {
    /// The pointer (a method, so that a closure captures the whole `Out`, which is `Sync`).
    fn ptr(self) -> *mut f32 {
        self.0
    }
}

/// dst = [dst +] op(a) · op(b) with bf16 operands and f32 accumulation (see the module
/// comment); the same contract as `gemm::matmul`. Panics unless [`available`].
pub fn matmul(dst: ViewMut, accumulate: bool, a: View, ta: bool, b: View, tb: bool) {
    assert!(available(), "bf16 products need AVX-512 BF16");
    super::gemm::check_views(&dst, &a, &b);
    let (m, k, sa) = op(&a, ta);
    let (kb, n, sb) = op(&b, tb);
    assert!(
        m == dst.rows && n == dst.cols && k == kb,
        "matmul shapes: ({m}×{k})·({kb}×{n}) into {}×{}",
        dst.rows,
        dst.cols
    );
    if m == 0 || n == 0 {
        return;
    }
    let ldc = dst.ld;
    if k == 0 {
        if !accumulate {
            for r in 0..m {
                dst.data[r * ldc..r * ldc + n].fill(0.0);
            }
        }
        return;
    }
    let out = Out(dst.data.as_mut_ptr());
    let threads = rayon::current_num_threads();
    let parallel = threads > 1 && m * n * k >= 64 * 64 * 64;
    // The inner blocks, and where each one's packed B starts.
    let kblocks: Vec<(usize, usize, usize)> = {
        let mut at = 0;
        (0..k)
            .step_by(KC)
            .map(|p0| {
                let p1 = (p0 + KC).min(k);
                let here = at;
                at += packed_b_len(n, p0, p1);
                (p0, p1, here)
            })
            .collect()
    };
    // Taken out of the thread's slot for the call (a rayon wait below may run another product
    // on this thread, which then packs into a buffer of its own) and put back after.
    let mut bpack = PACK_B.with(|cell| std::mem::take(&mut *cell.borrow_mut()));
    let total: usize = kblocks
        .iter()
        .map(|&(p0, p1, _)| packed_b_len(n, p0, p1))
        .sum();
    bpack.resize(total, 0);
    // All of B packed first, its units (rows of pairs or column panels) spread over the
    // threads; then every row block runs all the inner blocks: one fork-join for the packing,
    // one for the products.
    {
        let mut units: Vec<(usize, usize, usize, &mut [u32])> = Vec::new();
        let mut rest = &mut bpack[..];
        for &(p0, p1, _) in &kblocks {
            let (this, r) = rest.split_at_mut(packed_b_len(n, p0, p1));
            rest = r;
            let (_, unit) = b_layout(sb, n, p0, p1);
            for (u, words) in this.chunks_mut(unit).enumerate() {
                units.push((p0, p1, u, words));
            }
        }
        let pack = |(p0, p1, u, words): (usize, usize, usize, &mut [u32])| {
            pack_b_unit(sb, n, p0, p1, u, words)
        };
        // A small B (a narrow layer's weights) packs faster than a fork-join takes.
        if parallel && total >= PARALLEL_PACK_WORDS {
            units.into_par_iter().for_each(pack);
        } else {
            units.into_iter().for_each(pack);
        }
    }
    // Row blocks of at most MC rows, as many as a multiple of the threads where the rows allow
    // it, so that every thread gets the same share (m = 128 in MC = 96 would split 96 / 32).
    let strips = m.div_ceil(MR);
    let mut nblocks = strips.div_ceil(MC / MR);
    if parallel {
        nblocks = nblocks.div_ceil(threads) * threads;
        nblocks = nblocks.min(strips);
    }
    let block_rows = strips.div_ceil(nblocks) * MR;
    let blocks: Vec<usize> = (0..m.div_ceil(block_rows)).collect();
    let bp = &bpack;
    let block = |blk: usize| {
        let r0 = blk * block_rows;
        let rows = block_rows.min(m - r0);
        PACK_A.with(|cell| {
            let apack = &mut *cell.borrow_mut();
            for &(p0, p1, at) in &kblocks {
                let kp = (p1 - p0).div_ceil(2);
                let (bl, _) = b_layout(sb, n, p0, p1);
                let load_c = accumulate || p0 > 0;
                let (a_rs, a_ks) = pack_a(sa, m, r0, rows, p0, p1, apack);
                for q in 0..n.div_ceil(NR) {
                    let nr = NR.min(n - q * NR);
                    for s in 0..rows.div_ceil(MR) {
                        let mr = MR.min(rows - s * MR);
                        // SAFETY: `available()` was checked; the packed A holds the block's
                        // rows padded to a multiple of MR at every inner pair, the packed B
                        // every column panel at every inner pair (`pack_a`, `pack_b_unit`);
                        // rows r0 + s·MR … + mr and columns q·NR … + nr of C lie inside `dst`
                        // (checked above), and each block's rows belong to one thread.
                        unsafe {
                            tile(
                                kp,
                                (apack.as_ptr().add(s * MR * a_rs), a_rs, a_ks),
                                (bp.as_ptr().add(at + q * bl.panel), bl.ks),
                                out.ptr().add((r0 + s * MR) * ldc + q * NR),
                                ldc,
                                mr,
                                nr,
                                load_c,
                            )
                        }
                    }
                }
            }
        })
    };
    if parallel && blocks.len() > 1 {
        blocks.par_iter().for_each(|&b| block(b));
    } else {
        blocks.iter().for_each(|&b| block(b));
    }
    PACK_B.with(|cell| *cell.borrow_mut() = bpack);
}

#[cfg(test)]
mod tests {
    use super::super::gemm::tests::each_transpose;
    use super::*;

    #[test]
    fn bf16_rounding_is_nearest_even() {
        assert_eq!(from_bf16(to_bf16(1.0)), 1.0);
        // 1 + 2⁻⁸ is halfway between 1 and 1 + 2⁻⁷: ties to even (1).
        assert_eq!(from_bf16(to_bf16(1.0 + 1.0 / 256.0)), 1.0);
        assert_eq!(from_bf16(to_bf16(1.0 + 3.0 / 256.0)), 1.0 + 4.0 / 256.0);
        assert_eq!(from_bf16(to_bf16(-2.5)), -2.5);
        assert!(from_bf16(to_bf16(f32::NAN)).is_nan());
        assert_eq!(from_bf16(to_bf16(f32::INFINITY)), f32::INFINITY);
    }

    fn naive(a: &[f32], m: usize, k: usize, b: &[f32], n: usize, round: bool) -> Vec<f64> {
        let r = |x: f32| if round { from_bf16(to_bf16(x)) } else { x } as f64;
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| r(a[i * k + p]) * r(b[p * n + j])).sum();
            }
        }
        c
    }

    /// Every transpose and accumulation, with ragged edges (m, n not multiples of the tile, k
    /// odd and over one block): equal to the f64 product of the bf16-rounded operands up to f32
    /// accumulation, and within bf16 rounding of the exact product.
    #[test]
    fn products_match_the_rounded_operands_product() {
        if !available() {
            eprintln!("skipped: this CPU has no AVX-512 BF16 (avx512_bf16)");
            return;
        }
        for (m, k, n) in [(5, 7, 3), (13, 33, 40), (130, 1030, 70), (97, 64, 65)] {
            each_transpose(m, k, n, |a, b, ta, tb, av, bv| {
                let rounded = naive(a, m, k, b, n, true);
                let exact = naive(a, m, k, b, n, false);
                let ld = n + 4;
                let mut c = vec![1.0f32; m * ld];
                matmul(
                    ViewMut {
                        data: &mut c[2..],
                        rows: m,
                        cols: n,
                        ld,
                    },
                    true,
                    av,
                    ta,
                    bv,
                    tb,
                );
                for i in 0..m {
                    for j in 0..n {
                        let got = (c[i * ld + 2 + j] - 1.0) as f64;
                        let (w, e) = (rounded[i * n + j], exact[i * n + j]);
                        let scale = (k as f64).sqrt();
                        assert!(
                            (got - w).abs() < 1e-5 * scale * 4.0,
                            "{m}×{k}×{n} {ta} {tb}: {got} vs {w}"
                        );
                        assert!(
                            (got - e).abs() < 8e-3 * scale,
                            "{m}×{k}×{n}: {got} vs exact {e}"
                        );
                    }
                    assert_eq!(c[i * ld], 1.0);
                    assert_eq!(c[i * ld + n + 3], 1.0);
                }
            });
        }
    }
}
