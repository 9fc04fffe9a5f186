//! The fused kernels' products in f32 (the gemm crate) and bf16 (`vms_policy::fused::bf16`) on
//! the shapes of the paper-sized update and of `docs/real/targets.toml`'s, best of 5 each, GFLOP/s:
//! `cargo run --release -p vms-policy --example bf16_gemm` (`RAYON_NUM_THREADS=1` for one thread).

use std::time::Instant;

use vms_policy::fused::gemm::{matmul, View, ViewMut};

fn main() {
    if !vms_policy::fused::bf16::available() {
        println!("skipped: this CPU has no AVX-512 BF16 (avx512_bf16)");
        return;
    }
    let shapes = [
        (4096usize, 800usize, 512usize, false, true),
        (4096, 512, 256, false, true),
        (512, 4096, 800, true, false),
        (4096, 512, 800, false, false),
        // docs/real/targets.toml's minibatch of 768 rows: the actor's first layers (4 experts
        // and the router side by side) and the critic's, forward and dW = δᵀx.
        (768, 800, 576, false, true),
        (576, 768, 800, true, false),
        (768, 848, 128, false, true),
        (128, 768, 848, true, false),
        (768, 128, 64, false, true),
    ];
    for (m, k, n, ta, tb) in shapes {
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let av = if ta {
            View::dense(&a, k, m)
        } else {
            View::dense(&a, m, k)
        };
        let bv = if tb {
            View::dense(&b, n, k)
        } else {
            View::dense(&b, k, n)
        };
        let mut c = vec![0.0f32; m * n];
        for (name, bf) in [("fp32", false), ("bf16", true)] {
            let mut best = f64::MAX;
            for _ in 0..5 {
                let t = Instant::now();
                let dst = ViewMut {
                    data: &mut c,
                    rows: m,
                    cols: n,
                    ld: n,
                };
                if bf {
                    vms_policy::fused::bf16::matmul(dst, false, av, ta, bv, tb)
                } else {
                    matmul(dst, false, av, ta, bv, tb)
                }
                best = best.min(t.elapsed().as_secs_f64());
            }
            println!(
                "{m}x{k}x{n} ta={ta} tb={tb} {name}: {:.2} ms, {:.0} GFLOP/s",
                best * 1e3,
                2.0 * (m * n * k) as f64 / best / 1e9
            );
        }
    }
}
