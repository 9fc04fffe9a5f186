//! Acting on the fused forward pass: the Gaussian actor π(a | x) = N(μ(x), σ²) as a
//! [`FusedNet`] for μ and the clamped σ, sampling a = μ + σ ε and scoring log π(a | x) in one
//! loop over each block's rows. Equal to the candle actor (`GaussianActor::mean`, `log_prob`)
//! within float rounding.

use std::sync::Mutex;

use candle_nn::VarMap;

use super::net::FusedNet;
use super::program::Program;
use crate::actor::{ActorConfig, LOG_STD_MAX, LOG_STD_MIN};
use crate::error::PolicyError;
use crate::sampled::Sampled;

/// The actor network μ(x) and σ of one parameter version, ready to act.
pub struct FusedActor {
    mu: FusedNet,
    /// σ = exp(clamp(log σ, LOG_STD_MIN, LOG_STD_MAX)), per action dimension.
    std: Vec<f32>,
    /// Σ_a log σ_a + ½ A log 2π: what log π(a | x) subtracts from −½ Σ_a ((a − μ)/σ)².
    log_norm: f32,
}

impl FusedActor {
    /// The actor of `cfg` (inputs x of width `inputs`, `actions` outputs) with its parameters
    /// `actor.*` read from `vars`.
    pub fn new(
        cfg: &ActorConfig,
        inputs: usize,
        actions: usize,
        vars: &VarMap,
    ) -> Result<FusedActor, PolicyError> {
        Self::new_in(cfg, inputs, actions, vars, super::Precision::Fp32)
    }

    /// [`FusedActor::new`] with μ's products in `precision`.
    pub fn new_in(
        cfg: &ActorConfig,
        inputs: usize,
        actions: usize,
        vars: &VarMap,
        precision: super::Precision,
    ) -> Result<FusedActor, PolicyError> {
        let prog = Program::actor(cfg, inputs, actions).with_precision(precision);
        let mu = FusedNet::new(prog, vars)?;
        // `actor.log_std` is the last parameter of the actor's θ.
        let theta = mu.theta();
        let log_std: Vec<f32> = theta[theta.len() - actions..]
            .iter()
            .map(|l| l.clamp(LOG_STD_MIN as f32, LOG_STD_MAX as f32))
            .collect();
        let log_norm = log_std.iter().sum::<f32>()
            + (0.5 * actions as f64 * (2.0 * std::f64::consts::PI).ln()) as f32;
        Ok(FusedActor {
            mu,
            std: log_std.iter().map(|l| l.exp()).collect(),
            log_norm,
        })
    }

    /// σ per action dimension.
    pub fn std(&self) -> &[f32] {
        &self.std
    }

    /// μ(x) for n rows of x (n × inputs) → n × A.
    pub fn mean(&self, x: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        self.mu.forward(x, n)
    }

    /// a = μ(x) + σ ε for n rows of x with the standard-normal draws `noise` (n × A, env
    /// order), with log π(a | x) = −½ Σ_a ((a − μ)/σ)² − Σ_a log σ − ½ A log 2π and μ.
    pub fn sample(&self, x: &[f32], n: usize, noise: &[f32]) -> Result<Sampled, PolicyError> {
        let a = self.std.len();
        if noise.len() != n * a {
            return Err(PolicyError::Config(format!(
                "{} noise values for {n} rows of {a} actions",
                noise.len()
            )));
        }
        let out = Mutex::new(Sampled {
            actions: vec![0.0; n * a],
            log_probs: vec![0.0; n],
            means: vec![0.0; n * a],
            stds: Vec::new(),
        });
        self.mu.forward_blocks(x, n, |r, mu| {
            let mut actions = vec![0.0f32; r.len() * a];
            let mut log_probs = vec![0.0f32; r.len()];
            for (i, (act, lp)) in actions.chunks_mut(a).zip(&mut log_probs).enumerate() {
                let row = r.start + i;
                let (m, e) = (&mu[i * a..(i + 1) * a], &noise[row * a..(row + 1) * a]);
                let mut quad = 0.0f32;
                for j in 0..a {
                    act[j] = m[j] + e[j] * self.std[j];
                    let z = (act[j] - m[j]) / self.std[j];
                    quad += z * z;
                }
                *lp = -0.5 * quad - self.log_norm;
            }
            let mut o = out.lock().expect("not poisoned");
            o.actions[r.start * a..r.end * a].copy_from_slice(&actions);
            o.log_probs[r.clone()].copy_from_slice(&log_probs);
            o.means[r.start * a..r.end * a].copy_from_slice(mu);
        })?;
        let mut out = out.into_inner().expect("not poisoned");
        out.stds = (0..n).flat_map(|_| self.std.iter().copied()).collect();
        Ok(out)
    }
}
