//! Where the networks run: `cpu` (default) or `cuda:N` (needs the `cuda` cargo feature, which
//! builds candle with CUDA kernels and so needs the CUDA toolkit at build time).

use candle_core::Device;

use crate::PolicyError;

/// Parses `cpu`, `cuda` or `cuda:N` into a candle device.
pub fn parse_device(name: &str) -> Result<Device, PolicyError> {
    let name = name.trim();
    if name == "cpu" {
        return Ok(Device::Cpu);
    }
    let ordinal = match name.strip_prefix("cuda") {
        Some("") => 0,
        Some(rest) => rest
            .strip_prefix(':')
            .and_then(|n| n.parse::<usize>().ok())
            .ok_or_else(|| {
                PolicyError::Config(format!("device `{name}`: expected cpu, cuda or cuda:N"))
            })?,
        None => {
            return Err(PolicyError::Config(format!(
                "device `{name}`: expected cpu, cuda or cuda:N"
            )))
        }
    };
    if !cfg!(feature = "cuda") {
        return Err(PolicyError::Config(format!(
            "device `{name}`: this build has no CUDA support (rebuild with `--features cuda`)"
        )));
    }
    Ok(Device::new_cuda(ordinal)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_parses_and_bad_names_are_refused() {
        assert!(parse_device("cpu").unwrap().is_cpu());
        let e = parse_device("tpu").unwrap_err().to_string();
        assert!(e.contains("tpu") && e.contains("cuda:N"), "{e}");
        assert!(parse_device("cuda:x").is_err());
        if !cfg!(feature = "cuda") {
            let e = parse_device("cuda:0").unwrap_err().to_string();
            assert!(e.contains("--features cuda"), "{e}");
        }
    }
}
