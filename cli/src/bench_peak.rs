//! `vms bench peak`: the f32 multiply-add throughput this CPU reaches, measured (independent
//! FMA chains in registers, the widest vector unit detected at run time, on T threads at once).
//! The ceiling that the network passes' FLOP/s (`vms bench train`, `vms bench learner`) are
//! read against: the nominal peak from /proc/cpuinfo's clock misses boost and shared cores.

use std::time::Instant;

use serde_json::json;

/// `vms bench peak` arguments.
#[derive(clap::Args)]
pub struct PeakBench {
    /// Threads running FMA chains at once (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Rounds per thread; the best is kept.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    #[arg(long)]
    json: bool,
}

/// Independent accumulators per thread: more than the FMA latency × issue width, fewer than the
/// vector registers.
const CHAINS: usize = 10;
/// Multiply-adds per chain and round.
const ITERATIONS: u64 = 50_000_000;

/// FLOPs of one round of one thread at `lanes` f32 per vector.
fn flops_per_round(lanes: usize) -> f64 {
    (ITERATIONS * CHAINS as u64) as f64 * lanes as f64 * 2.0
}

/// A function running `$chains` independent zmm accumulators through `$step` (one instruction
/// per accumulator and iteration, over the constant operands bound in `[…]`), ITERATIONS times;
/// returns their sum, so that the loop is not removed.
macro_rules! zmm_chains {
    ($(#[$doc:meta])* $name:ident, $features:literal, $chains:expr, [$($c:ident: $t:ty = $e:expr),*], |$v:ident| $step:expr) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $name() -> f32 {
            #[allow(unused_imports)]
            use std::arch::x86_64::*;
            $(let $c: $t = $e;)*
            let mut a = [_mm512_setzero_ps(); $chains];
            for (i, v) in a.iter_mut().enumerate() {
                *v = _mm512_set1_ps(i as f32);
            }
            for _ in 0..ITERATIONS {
                for $v in a.iter_mut() {
                    *$v = $step;
                }
            }
            let mut s = _mm512_setzero_ps();
            for v in a {
                s = _mm512_add_ps(s, v);
            }
            _mm512_reduce_add_ps(s)
        }
    };
}

zmm_chains!(
    /// f32 FMA chains on AVX-512.
    chains_avx512,
    "avx512f",
    CHAINS,
    [x: __m512 = _mm512_set1_ps(0.999_999_9), y: __m512 = _mm512_set1_ps(1e-7)],
    |v| _mm512_fmadd_ps(*v, x, y)
);

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn chains_avx2() -> f32 {
    use std::arch::x86_64::*;
    let x = _mm256_set1_ps(0.999_999_9);
    let y = _mm256_set1_ps(1e-7);
    let mut a = [_mm256_setzero_ps(); CHAINS];
    for (i, v) in a.iter_mut().enumerate() {
        *v = _mm256_set1_ps(i as f32);
    }
    for _ in 0..ITERATIONS {
        for v in a.iter_mut() {
            *v = _mm256_fmadd_ps(*v, x, y);
        }
    }
    let mut s = _mm256_setzero_ps();
    for v in a {
        s = _mm256_add_ps(s, v);
    }
    let mut out = [0.0f32; 8];
    _mm256_storeu_ps(out.as_mut_ptr(), s);
    out.iter().sum()
}

/// Independent `vdpbf16ps` accumulators per thread: its latency (5–6 cycles) × 2 issues per
/// cycle, with room to spare in the 32 zmm registers.
const BF16_CHAINS: usize = 16;

zmm_chains!(
    /// bf16 dot-product chains (`vdpbf16ps`: per f32 lane, a pair of bf16 products added to the
    /// accumulator, 32 multiply-adds per instruction), the ceiling of `ppo.precision = "bf16"`.
    chains_bf16,
    "avx512f,avx512bf16",
    BF16_CHAINS,
    // Tiny products, so that the accumulators stay finite over the whole round.
    [x: __m512bh = _mm512_cvtne2ps_pbh(_mm512_set1_ps(1e-4), _mm512_set1_ps(1e-4))],
    |v| _mm512_dpbf16_ps(*v, x, x)
);

/// FLOPs of one bf16 round of one thread (32 multiply-adds per instruction).
fn bf16_flops_per_round() -> f64 {
    (ITERATIONS * BF16_CHAINS as u64) as f64 * 32.0 * 2.0
}

/// Scalar chains (no vector FMA detected): `mul_add` on f32.
fn chains_scalar() -> f32 {
    let (x, y) = (0.999_999_9f32, 1e-7f32);
    let mut a: [f32; CHAINS] = std::array::from_fn(|i| i as f32);
    for _ in 0..ITERATIONS {
        for v in a.iter_mut() {
            *v = v.mul_add(x, y);
        }
    }
    std::hint::black_box(a).iter().sum()
}

/// One round on this thread with the widest unit of `ext`; returns the chains' sum (kept so that
/// the loop is not removed).
fn round(ext: &str) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: each kernel runs only where its features were detected at run time.
        if ext == "avx512f" {
            return unsafe { chains_avx512() };
        }
        if ext == "avx2+fma" {
            return unsafe { chains_avx2() };
        }
    }
    let _ = ext;
    chains_scalar()
}

/// One bf16 round on this thread (only where [`vms_policy::fused::bf16::available`]).
fn round_bf16() -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: called only where AVX-512 BF16 was detected at run time.
        unsafe { chains_bf16() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("bf16 chains need AVX-512 BF16")
}

pub fn run(b: PeakBench) -> anyhow::Result<()> {
    let threads = b
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    anyhow::ensure!(
        threads > 0 && b.rounds > 0,
        "--threads and --rounds must be at least 1"
    );
    let (ext, lanes) = crate::cpu::vector_width();
    let lanes = if ext == "sse" { 1 } else { lanes };
    let (model, mhz) = crate::cpu::cpu_model_mhz();
    // One thread alone, then all of them at once.
    let measure = |n: usize, work: fn(&str) -> f32, flops: f64| -> f64 {
        let mut best: f64 = 0.0;
        for _ in 0..b.rounds {
            let t0 = Instant::now();
            let sums: Vec<f32> = std::thread::scope(|s| {
                let hs: Vec<_> = (0..n).map(|_| s.spawn(|| work(ext))).collect();
                hs.into_iter().map(|h| h.join().unwrap_or(0.0)).collect()
            });
            let dt = t0.elapsed().as_secs_f64();
            std::hint::black_box(sums);
            best = best.max(n as f64 * flops / dt);
        }
        best
    };
    let one = measure(1, round, flops_per_round(lanes));
    let all = measure(threads, round, flops_per_round(lanes));
    // The bf16 dot products, where the CPU has them.
    let bf16 = vms_policy::fused::bf16::available().then(|| {
        let work: fn(&str) -> f32 = |_| round_bf16();
        (
            measure(1, work, bf16_flops_per_round()),
            measure(threads, work, bf16_flops_per_round()),
        )
    });
    let nominal = crate::bench_train::nominal_peak(threads, mhz, lanes);
    // The clock at which one thread's rate is 2 FMA per cycle.
    let ghz = one / (2.0 * lanes as f64 * 2.0) / 1e9;
    let v = json!({
        "cpu": model,
        "cpu_mhz": mhz,
        "vector": ext,
        "f32_lanes": lanes,
        "threads": threads,
        "gflops_one_thread": one / 1e9,
        "gflops_all_threads": all / 1e9,
        "effective_ghz_one_thread": ghz,
        "nominal_peak_gflops": nominal.map(|p| p / 1e9),
        "bf16_gflops_one_thread": bf16.map(|(o, _)| o / 1e9),
        "bf16_gflops_all_threads": bf16.map(|(_, a)| a / 1e9),
    });
    if b.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{model}, {ext} ({lanes} f32 lanes): {:.1} GFLOP/s on 1 thread ({ghz:.2} GHz at 2 FMA/cycle), \
             {:.1} GFLOP/s on {threads} threads; nominal peak from the listed clock {}",
            one / 1e9,
            all / 1e9,
            nominal.map_or("unknown".into(), |p| format!("{:.1} GFLOP/s", p / 1e9)),
        );
        match bf16 {
            Some((o, a)) => println!(
                "bf16 dot products (vdpbf16ps, f32 accumulation): {:.1} GFLOP/s on 1 thread \
                 ({:.2} instructions per cycle at that clock), {:.1} GFLOP/s on {threads} threads",
                o / 1e9,
                o / 64.0 / (ghz * 1e9),
                a / 1e9
            ),
            None => println!("bf16 dot products: none (this CPU has no AVX-512 BF16)"),
        }
    }
    Ok(())
}
