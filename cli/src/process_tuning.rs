//! Settings of the whole process, made at the start of `main` before any thread starts (every
//! later thread — tokio's, rayon's, the GEMM pools' — inherits them).

/// glibc serves allocations above its mmap threshold (at most 32 MiB by default) with fresh
/// mmaps that are unmapped on free; candle allocates a new buffer per tensor op, and a PPO update
/// on 4096-sample minibatches makes many such buffers: keep them in the heap for reuse.
pub fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

/// Subnormal floats (|x| < 1.2e-38) take a slow microcode path on x86: once a network's
/// activations or gradients hold them, every operation on them costs ~100 cycles (measured: a
/// PPO update of the stance teacher's checkpoint took 1.8 s instead of 0.52 s). Flush-to-zero
/// and denormals-are-zero (MXCSR bits 15 and 6) treat them as 0, as PyTorch's
/// `set_flush_denormal(True)` does; threads started later inherit the setting.
pub fn flush_subnormals() {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: stmxcsr/ldmxcsr read and write this thread's SSE control register; setting FTZ and
    // DAZ changes only how subnormal values round, no memory is touched but the local.
    unsafe {
        let mut csr: u32 = 0;
        std::arch::asm!("stmxcsr [{}]", in(reg) &mut csr, options(nostack));
        csr |= 0x8040;
        std::arch::asm!("ldmxcsr [{}]", in(reg) &csr, options(nostack, readonly));
    }
}

#[cfg(test)]
mod tests {
    use std::hint::black_box;

    /// After the call, a subnormal result is 0 on this thread and on a thread it starts (the
    /// environment and GEMM pools start theirs after `main` made the call); before it, or without
    /// it, f32::MIN_POSITIVE / 4 is the subnormal 2.9e-39.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn subnormals_flush_to_zero_here_and_in_later_threads() {
        std::thread::spawn(|| {
            let tiny = || black_box(f32::MIN_POSITIVE) / black_box(4.0f32);
            assert!(tiny() > 0.0, "subnormals are kept by default");
            super::flush_subnormals();
            assert_eq!(tiny(), 0.0);
            // DAZ: a subnormal operand reads as 0.
            let sub = f32::from_bits(1);
            assert_eq!(black_box(sub) * black_box(1.0f32), 0.0);
            let child =
                std::thread::spawn(move || black_box(f32::MIN_POSITIVE) / black_box(4.0f32));
            assert_eq!(child.join().unwrap(), 0.0);
        })
        .join()
        .unwrap();
    }
}
