//! What this machine's CPU is, detected at run time: its model and clock, the widest f32 vector
//! unit, and whether it has AVX-512 BF16 — for the benchmarks' tables and the training log.

/// The CPU's vector extensions, as detected now.
pub(crate) fn vector_width() -> (&'static str, usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return ("avx512f", 16);
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return ("avx2+fma", 8);
        }
        ("sse", 4)
    }
    #[cfg(not(target_arch = "x86_64"))]
    ("unknown", 4)
}

/// The CPU's model name and its current clock [MHz] from /proc/cpuinfo (None where absent).
pub(crate) fn cpu_model_mhz() -> (String, Option<f64>) {
    let text = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |k: &str| {
        text.lines()
            .find(|l| l.starts_with(k))
            .and_then(|l| l.split(':').nth(1))
            .map(|v| v.trim().to_string())
    };
    (
        field("model name").unwrap_or_else(|| "unknown CPU".into()),
        field("cpu MHz").and_then(|v| v.parse().ok()),
    )
}

/// One line naming this machine's CPU for a benchmark's table: model, family, the widest f32
/// vector unit and whether it has AVX-512 BF16 (all detected at run time).
pub(crate) fn cpu_summary() -> String {
    let text = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let family = text
        .lines()
        .find(|l| l.starts_with("cpu family"))
        .and_then(|l| l.split(':').nth(1))
        .map_or("?".to_string(), |v| v.trim().to_string());
    let (model, _) = cpu_model_mhz();
    let (ext, _) = vector_width();
    let bf16 = if vms_policy::fused::bf16::available() {
        "avx512_bf16"
    } else {
        "no avx512_bf16"
    };
    format!("{model} family {family}, {ext}, {bf16}")
}
