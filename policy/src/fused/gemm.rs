//! Row-major f32 matrix products on the gemm crate (the kernel candle's CPU backend uses), called
//! directly so that a bias, an accumulation or a transpose costs no extra pass and no buffer.

/// A row-major matrix view: element (r, c) at `data[r * ld + c]`.
#[derive(Clone, Copy)]
pub struct View<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub ld: usize,
}

/// The same, writable.
pub struct ViewMut<'a> {
    pub data: &'a mut [f32],
    pub rows: usize,
    pub cols: usize,
    pub ld: usize,
}

/// Number of elements a (rows × cols, leading dimension ld) view spans.
fn span(rows: usize, cols: usize, ld: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * ld + cols
    }
}

/// Panics unless a (rows × cols, leading dimension ld) view fits in `len` elements.
fn check(rows: usize, cols: usize, ld: usize, len: usize) {
    assert!(ld >= cols, "leading dimension below the column count");
    assert!(span(rows, cols, ld) <= len, "view out of bounds");
}

impl<'a> View<'a> {
    /// A dense row-major (rows × cols) matrix: leading dimension = cols.
    pub fn dense(data: &'a [f32], rows: usize, cols: usize) -> View<'a> {
        View {
            data,
            rows,
            cols,
            ld: cols,
        }
    }
}

impl View<'_> {
    /// (rows, cols, row stride, column stride) of op(self).
    fn op(&self, transpose: bool) -> (usize, usize, isize, isize) {
        if transpose {
            (self.cols, self.rows, 1, self.ld as isize)
        } else {
            (self.rows, self.cols, self.ld as isize, 1)
        }
    }
}

/// One single-threaded gemm call on raw views (strides as gemm takes them).
struct Raw {
    n: usize,
    a: *const f32,
    a_rs: isize,
    a_cs: isize,
    b: *const f32,
    b_rs: isize,
    b_cs: isize,
}

impl Raw {
    /// dst (row stride `ld`) = [dst +] A·B over rows `r0..r1` of A and dst and the inner indices
    /// `p0..p1`.
    ///
    /// # Safety
    /// The views must be in bounds for the ranges, and `dst` must not alias A or B nor be
    /// written by another thread for these rows.
    #[allow(clippy::too_many_arguments)]
    unsafe fn run(
        &self,
        dst: *mut f32,
        ld: usize,
        accumulate: bool,
        r0: usize,
        r1: usize,
        p0: usize,
        p1: usize,
        parallelism: gemm::Parallelism,
    ) {
        gemm::gemm(
            r1 - r0,
            self.n,
            p1 - p0,
            dst.add(r0 * ld),
            1,
            ld as isize,
            accumulate,
            self.a
                .offset(r0 as isize * self.a_rs + p0 as isize * self.a_cs),
            self.a_cs,
            self.a_rs,
            self.b.offset(p0 as isize * self.b_rs),
            self.b_cs,
            self.b_rs,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        )
    }
}

/// Raw pointers that cross into the worker threads of one call.
#[derive(Clone, Copy)]
struct Ptr(*mut f32);
unsafe impl Send for Ptr {}
unsafe impl Sync for Ptr {}
unsafe impl Send for Raw {}
unsafe impl Sync for Raw {}

thread_local! {
    /// Partial products of the split-K path, reused between calls.
    static SCRATCH: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Panics unless the three views fit their slices (the first check of every product).
pub(super) fn check_views(dst: &ViewMut, a: &View, b: &View) {
    check(a.rows, a.cols, a.ld, a.data.len());
    check(b.rows, b.cols, b.ld, b.data.len());
    check(dst.rows, dst.cols, dst.ld, dst.data.len());
}

/// Products with a side shorter than this stay f32 under bf16 precision: the bf16 kernel
/// packs and converts whole operands and fills 12 × 32 tiles, which a narrow output (the
/// critic's value, the 23 actions, the router's 4 logits) or a short inner dimension does not
/// repay; the gemm crate handles those shapes well.
pub const BF16_MIN_SIDE: usize = 64;

/// dst = [dst +] op(a) · op(b) in `precision`: f32 on the gemm crate ([`matmul`]) or bf16
/// operands with f32 accumulation (`super::bf16::matmul`, AVX-512 BF16 only) where every side
/// of the product is at least [`BF16_MIN_SIDE`].
pub fn product(
    precision: super::Precision,
    dst: ViewMut,
    accumulate: bool,
    a: View,
    ta: bool,
    b: View,
    tb: bool,
) {
    let k = if ta { a.rows } else { a.cols };
    let small = dst.rows.min(dst.cols).min(k) < BF16_MIN_SIDE;
    match precision {
        super::Precision::Bf16 if !small => super::bf16::matmul(dst, accumulate, a, ta, b, tb),
        _ => matmul(dst, accumulate, a, ta, b, tb),
    }
}

/// dst = [dst +] op(a) · op(b), where op(x) is x or xᵀ.
///
/// With T > 1 threads the work is split by hand, each part a single-threaded gemm call: by
/// rows of dst when it has many (the forward products and dx = δW), or along the inner
/// dimension with a final sum when dst is small and the inner dimension long (dW = δᵀx over a
/// 4096-row minibatch). Measured on the learner's shapes this beats gemm's own threading by up
/// to 1.7× on the narrow layers and never loses more than noise.
pub fn matmul(dst: ViewMut, accumulate: bool, a: View, ta: bool, b: View, tb: bool) {
    check(a.rows, a.cols, a.ld, a.data.len());
    check(b.rows, b.cols, b.ld, b.data.len());
    check(dst.rows, dst.cols, dst.ld, dst.data.len());
    let (m, k, a_rs, a_cs) = a.op(ta);
    let (kb, n, b_rs, b_cs) = b.op(tb);
    assert!(
        m == dst.rows && n == dst.cols && k == kb,
        "matmul shapes: ({m}×{k})·({kb}×{n}) into {}×{}",
        dst.rows,
        dst.cols
    );
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            for r in 0..m {
                dst.data[r * dst.ld..r * dst.ld + n].fill(0.0);
            }
        }
        return;
    }
    let raw = Raw {
        n,
        a: a.data.as_ptr(),
        a_rs,
        a_cs,
        b: b.data.as_ptr(),
        b_rs,
        b_cs,
    };
    let threads = rayon::current_num_threads();
    let ld = dst.ld;
    let out = Ptr(dst.data.as_mut_ptr());
    // SAFETY (all branches): every view was checked above to lie inside its slice for these
    // strides; `dst` is borrowed mutably, so it aliases neither `a` nor `b`; the row split
    // gives each thread disjoint rows of dst, and the split-K path writes thread t > 0's part
    // into its own scratch buffer.
    if threads <= 1 || m * n * k < 64 * 64 * 64 {
        unsafe { raw.run(out.0, ld, accumulate, 0, m, 0, k, gemm::Parallelism::None) };
    } else if m >= 256 * threads {
        let rows = m.div_ceil(threads);
        rayon::scope(|s| {
            for t in 0..threads {
                let (r0, r1) = (t * rows, ((t + 1) * rows).min(m));
                let raw = &raw;
                s.spawn(move |_| {
                    let out = out;
                    unsafe { raw.run(out.0, ld, accumulate, r0, r1, 0, k, gemm::Parallelism::None) }
                });
            }
        });
    } else if k >= 1024 * threads {
        let part = k.div_ceil(threads);
        let scratch = SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
        let mut scratch = scratch;
        scratch.resize((threads - 1) * m * n, 0.0);
        let sp = Ptr(scratch.as_mut_ptr());
        rayon::scope(|s| {
            for t in 0..threads {
                let (p0, p1) = (t * part, ((t + 1) * part).min(k));
                let raw = &raw;
                s.spawn(move |_| {
                    let (out, sp) = (out, sp);
                    if t == 0 {
                        unsafe {
                            raw.run(out.0, ld, accumulate, 0, m, p0, p1, gemm::Parallelism::None)
                        }
                    } else {
                        let mine = unsafe { sp.0.add((t - 1) * m * n) };
                        unsafe { raw.run(mine, n, false, 0, m, p0, p1, gemm::Parallelism::None) }
                    }
                });
            }
        });
        use rayon::prelude::*;
        let parts = &scratch;
        dst.data
            .par_chunks_mut(ld)
            .take(m)
            .enumerate()
            .for_each(|(r, row)| {
                for t in 0..threads - 1 {
                    let p = &parts[(t * m + r) * n..(t * m + r + 1) * n];
                    for (x, &y) in row[..n].iter_mut().zip(p) {
                        *x += y;
                    }
                }
            });
        SCRATCH.with(|s| *s.borrow_mut() = scratch);
    } else {
        unsafe {
            raw.run(
                out.0,
                ld,
                accumulate,
                0,
                m,
                0,
                k,
                gemm::Parallelism::Rayon(threads),
            )
        };
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn naive(a: &[f32], m: usize, k: usize, b: &[f32], n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        c
    }

    fn transpose(x: &[f32], r: usize, c: usize) -> Vec<f32> {
        let mut t = vec![0.0; r * c];
        for i in 0..r {
            for j in 0..c {
                t[j * r + i] = x[i * c + j];
            }
        }
        t
    }

    #[test]
    fn every_transpose_and_accumulation_matches_the_naive_product() {
        // Small (one call), many rows (row split) and a long inner dimension (split K).
        for (m, k, n) in [(5, 7, 3), (1100, 70, 9), (40, 2300, 70)] {
            products_match(m, k, n);
        }
    }

    /// For an (m × k) · (k × n) product of fixed operands A and B, calls `f(A, B, ta, tb, op_a,
    /// op_b)` for each of the four transposes, op_a and op_b laid out so that op(op_a) = A and
    /// op(op_b) = B.
    pub(crate) fn each_transpose(
        m: usize,
        k: usize,
        n: usize,
        mut f: impl FnMut(&[f32], &[f32], bool, bool, View, View),
    ) {
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let at = transpose(&a, m, k);
        let bt = transpose(&b, k, n);
        for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
            let av = if ta {
                View::dense(&at, k, m)
            } else {
                View::dense(&a, m, k)
            };
            let bv = if tb {
                View::dense(&bt, n, k)
            } else {
                View::dense(&b, k, n)
            };
            f(&a, &b, ta, tb, av, bv);
        }
    }

    fn products_match(m: usize, k: usize, n: usize) {
        each_transpose(m, k, n, |a, b, ta, tb, av, bv| {
            let want = naive(a, m, k, b, n);
            // Into the middle columns of a wider buffer, accumulating onto 1.0.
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
            let mut fresh = vec![7.0f32; m * n];
            matmul(
                ViewMut {
                    data: &mut fresh,
                    rows: m,
                    cols: n,
                    ld: n,
                },
                false,
                av,
                ta,
                bv,
                tb,
            );
            for i in 0..m {
                for j in 0..n {
                    let w = want[i * n + j];
                    assert!(
                        (c[i * ld + 2 + j] - 1.0 - w).abs() < 1e-3,
                        "{m}×{k}×{n} {ta} {tb}"
                    );
                    assert!((fresh[i * n + j] - w).abs() < 1e-3, "{m}×{k}×{n} {ta} {tb}");
                }
                assert_eq!(c[i * ld], 1.0);
                assert_eq!(c[i * ld + n + 3], 1.0);
            }
        });
    }
}
