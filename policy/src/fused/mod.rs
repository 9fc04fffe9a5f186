//! The networks without candle: each network a [`Program`] over a flat parameter vector θ (under
//! the `VarMap`'s names), its activations in reused buffers, the matrix products on the gemm
//! crate, hand-written backward passes. The learner's fused PPO update runs the forward and
//! backward passes; acting ([`FusedActor`]) runs the forward pass of the same code over a whole
//! batch of envs, and samples and scores the actions in one loop.

pub mod bf16;
mod dense;
mod gaussian;
pub mod gemm;
mod gram_schmidt;
mod mixture;
mod net;
mod program;
mod vector;

pub use gaussian::FusedActor;

/// The number format of the fused kernels' matrix products (`ppo.precision`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Precision {
    /// f32 operands and accumulation (the gemm crate's AVX-512 / AVX2 / portable kernels).
    #[default]
    Fp32,
    /// bf16 operands, f32 accumulation (`vdpbf16ps`; CPUs with AVX-512 BF16 only, see
    /// [`bf16::available`]). Activations, gradients, weights, Adam state and normalizers stay f32.
    Bf16,
}

impl Precision {
    /// The format `choice` (`ppo.precision`) means on this CPU: `auto` is bf16 where the CPU
    /// has AVX-512 BF16, else fp32; `bf16` without it is an error naming the field.
    pub fn resolve(choice: vms_config::PrecisionChoice) -> Result<Precision, crate::PolicyError> {
        use vms_config::PrecisionChoice as C;
        match choice {
            C::Fp32 => Ok(Precision::Fp32),
            C::Bf16 if bf16::available() => Ok(Precision::Bf16),
            C::Bf16 => Err(crate::PolicyError::Config(
                "ppo.precision = \"bf16\": this CPU has no AVX-512 BF16 (avx512_bf16); use \"auto\" or \"fp32\"".into(),
            )),
            C::Auto if bf16::available() => Ok(Precision::Bf16),
            C::Auto => Ok(Precision::Fp32),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Precision::Fp32 => "fp32",
            Precision::Bf16 => "bf16",
        }
    }
}
pub use net::{row_blocks, FusedNet};
pub use program::{Exec, Param, Program};
