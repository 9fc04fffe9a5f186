//! `Policy`: what acting needs, apart from any learning — the Gaussian actor, the critic, the
//! observation normalizers and, where configured, the history encoder E, with `act`
//! (a ~ N(μ(x), σ), x = [ŝ, ẑ]: ŝ the normalized observation, ẑ = E(ĥ) the latent of the
//! normalized K-step history) and `value` (V(ŝ_critic)). An actor process links this without
//! the learner; the learner's PPO owns one and trains its parameters. Parameters travel by name
//! (`actor.*`, `critic.*`, `encoder.*`), with the normalizer statistics, as one versioned
//! policy.

use std::sync::{Arc, Mutex};

use candle_core::{DType, Device, Module, Tensor};
use candle_nn::VarMap;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::actor::{ActorConfig, GaussianActor};
use crate::encoder::{EncoderShape, HistoryEncoder};
use crate::error::PolicyError;
use crate::fused::{FusedActor, FusedNet, Program};
use crate::mlp::Mlp;
use crate::normalizer::Normalizer;
use crate::sampled::Sampled;
use crate::seeded_init::SeededVarMap;

/// What a mixture actor did on n observation rows (row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct ExpertActivity {
    /// Router weights α, n × M.
    pub alpha: Vec<f32>,
    /// Mixed expert features z = Σ α_i v_i, n × d.
    pub features: Vec<f32>,
    /// Action means μ = head(z), n × A.
    pub means: Vec<f32>,
}

/// The critic V(s) MLP's layer widths: the privileged observation's, the hidden ones, one value.
pub fn critic_dims(critic_dim: usize, hidden: &[usize]) -> Vec<usize> {
    [&[critic_dim][..], hidden, &[1]].concat()
}

/// The sizes that make a policy (all a receiver needs to build one before loading weights).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyShape {
    pub actor: ActorConfig,
    pub critic_hidden: Vec<usize>,
    pub actor_dim: usize,
    pub critic_dim: usize,
    pub action_dim: usize,
    /// The history encoder, where the policy has one.
    pub encoder: Option<EncoderShape>,
}

impl PolicyShape {
    /// Width of the raw rows the policy acts on: the actor observation (`actor_dim`), with the
    /// encoder's K-step history behind it where it lies outside (the teacher's).
    pub fn row_dim(&self) -> usize {
        match &self.encoder {
            Some(e) => self.actor_dim.max(e.offset + e.history_dim()),
            None => self.actor_dim,
        }
    }
    /// The critic MLP's layer widths [critic_dim, critic_hidden…, 1].
    pub fn critic_dims(&self) -> Vec<usize> {
        critic_dims(self.critic_dim, &self.critic_hidden)
    }
    /// Width of the actor network's input x = [ŝ, ẑ].
    pub fn input_dim(&self) -> usize {
        self.actor_dim + self.encoder.as_ref().map_or(0, |e| e.latent)
    }
}

/// One named parameter: (name, shape, row-major values).
pub type NamedParam = (String, Vec<usize>, Vec<f32>);

pub struct Policy {
    pub shape: PolicyShape,
    /// Every parameter, by name (`actor.*`, `critic.*`).
    pub vars: VarMap,
    pub actor: GaussianActor,
    pub critic: Mlp,
    pub actor_norm: Normalizer,
    pub critic_norm: Normalizer,
    /// The history encoder E, where the shape has one.
    pub encoder: Option<HistoryEncoder>,
    /// Statistics of the raw K-step histories E reads (dimension 0 without an encoder).
    pub history_norm: Normalizer,
    /// The policy version these parameters are (0 before the first update).
    pub version: u64,
    device: Device,
    /// The actor and critic on the fused kernels, built from `vars` at `version` on first use
    /// (CPU only); dropped by [`Policy::weights_changed`].
    fused: Mutex<Option<Arc<Fused>>>,
    /// The number format of the fused kernels' products in acting (f32 unless set).
    precision: crate::fused::Precision,
}

/// The networks of one parameter version on the fused kernels.
struct Fused {
    version: u64,
    actor: FusedActor,
    critic: FusedNet,
}

fn tensor(data: &[f32], rows: usize, cols: usize, dev: &Device) -> candle_core::Result<Tensor> {
    Tensor::from_slice(data, (rows, cols), dev)
}

/// The K·F history values of every raw row (rows `w` wide).
fn history_rows(raw: &[f32], w: usize, e: &EncoderShape) -> Vec<f32> {
    let hd = e.history_dim();
    raw.chunks_exact(w.max(1))
        .flat_map(|r| r[e.offset..e.offset + hd].iter().copied())
        .collect()
}

impl Policy {
    /// Fresh networks (PyTorch-style initialization) drawn from seed 0: [`Policy::seeded`].
    pub fn new(shape: PolicyShape, device: Device) -> Result<Policy, PolicyError> {
        Self::seeded(shape, device, 0)
    }

    /// Fresh networks (PyTorch-style initialization), every parameter drawn from `seed` in the
    /// order the networks are built ([`SeededVarMap`]): the same shape and seed give the same
    /// networks on any machine.
    pub fn seeded(shape: PolicyShape, device: Device, seed: u64) -> Result<Policy, PolicyError> {
        let vars = VarMap::new();
        let vb = SeededVarMap::new(&vars, seed).builder(DType::F32, &device);
        let actor = GaussianActor::new(
            &shape.actor,
            shape.input_dim(),
            shape.action_dim,
            vb.pp("actor"),
        )?;
        let encoder = match &shape.encoder {
            Some(e) => Some(HistoryEncoder::new(e, vb.pp("encoder"))?),
            None => None,
        };
        let critic = Mlp::new(&shape.critic_dims(), false, vb.pp("critic"))?;
        Ok(Policy {
            actor_norm: Normalizer::new(shape.actor_dim),
            critic_norm: Normalizer::new(shape.critic_dim),
            history_norm: Normalizer::new(shape.encoder.as_ref().map_or(0, |e| e.history_dim())),
            encoder,
            shape,
            vars,
            actor,
            critic,
            version: 0,
            device,
            fused: Mutex::new(None),
            precision: crate::fused::Precision::Fp32,
        })
    }

    /// Sets the number format of acting's products (`ppo.precision`, resolved).
    pub fn set_precision(&mut self, p: crate::fused::Precision) {
        self.precision = p;
        self.weights_changed();
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The actor network's inputs x = [ŝ, ẑ] (n × `input_dim`) of n raw rows (n × `row_dim`):
    /// ŝ the observation under the actor normalizer, ẑ = E(ĥ) of the row's history under the
    /// history normalizer (frozen statistics of this version; the learner alone updates them).
    pub fn actor_inputs(&self, raw: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        let w = self.shape.row_dim();
        if raw.len() != n * w {
            return Err(PolicyError::Config(format!(
                "{} observation values for {n} rows of {w}",
                raw.len()
            )));
        }
        let ad = self.shape.actor_dim;
        let Some(enc) = &self.encoder else {
            let mut obs = raw.to_vec();
            self.actor_norm.normalize(&mut obs);
            return Ok(obs);
        };
        let z = self.latents(&history_rows(raw, w, &enc.shape), n)?;
        let l = enc.shape.latent;
        let mut x = Vec::with_capacity(n * (ad + l));
        for (row, zr) in raw.chunks_exact(w.max(1)).zip(z.chunks_exact(l.max(1))) {
            let at = x.len();
            x.extend_from_slice(&row[..ad]);
            self.actor_norm.normalize(&mut x[at..]);
            x.extend_from_slice(zr);
        }
        Ok(x)
    }

    /// ẑ = E(ĥ) (n × |ẑ|) of n raw K-step histories (n × K·F), normalized with this version's
    /// history statistics.
    pub fn latents(&self, raw_history: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        let enc = self
            .encoder
            .as_ref()
            .ok_or_else(|| PolicyError::Config("the policy has no history encoder".into()))?;
        let mut h = raw_history.to_vec();
        self.history_norm.normalize(&mut h);
        let x = tensor(&h, n, enc.shape.history_dim(), &self.device)?;
        Ok(enc.forward(&x)?.flatten_all()?.to_vec1()?)
    }

    /// Tells the policy that its parameters changed outside its own methods (an optimizer step,
    /// weights written into `vars`): acting then reads them again. [`Policy::set_params`],
    /// [`Policy::copy_params_from`], loading a checkpoint and a new `version` need no call.
    pub fn weights_changed(&self) {
        *self.fused.lock().expect("not poisoned") = None;
    }

    /// The actor and critic on the fused kernels for the current parameters.
    fn fused(&self) -> Result<Arc<Fused>, PolicyError> {
        let mut slot = self.fused.lock().expect("not poisoned");
        if let Some(f) = slot.as_ref().filter(|f| f.version == self.version) {
            return Ok(f.clone());
        }
        let s = &self.shape;
        let f = Arc::new(Fused {
            version: self.version,
            actor: FusedActor::new_in(
                &s.actor,
                s.input_dim(),
                s.action_dim,
                &self.vars,
                self.precision,
            )?,
            critic: FusedNet::new(
                Program::mlp("critic", &s.critic_dims()).with_precision(self.precision),
                &self.vars,
            )?,
        });
        *slot = Some(f.clone());
        Ok(f)
    }

    /// Samples a ~ N(μ(x), σ) for n envs from actor-network inputs x (n × `input_dim`; see
    /// [`Policy::actor_inputs`]). The noise ε is drawn first, in env order, so the draws are the
    /// same however the rows are then split. On the CPU the actor runs on the fused kernels
    /// (`vms_policy::fused`: one forward over the batch, a block of rows per pool thread,
    /// sampling and log π in one loop); elsewhere on candle ([`Policy::sample_candle`]). The
    /// generator is the project's ChaCha8 (seeded runs replay exactly), a concrete type so that
    /// the draws compile here, at this crate's optimization, whoever calls.
    pub fn act_normalized(
        &self,
        obs: &[f32],
        n: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sampled, PolicyError> {
        let noise = self.draw_noise(n, rng);
        if self.device.is_cpu() {
            self.fused()?.actor.sample(obs, n, &noise)
        } else {
            self.sample_candle(obs, n, &noise)
        }
    }

    /// The draws ε ~ N(0, I) of n envs' actions (n × A, env by env), as `act_normalized` draws
    /// them.
    pub fn draw_noise(&self, n: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
        (0..n * self.shape.action_dim)
            .map(|_| StandardNormal.sample(rng))
            .collect()
    }

    /// a = μ(x) + σ ε with log π and μ, on candle tensors (the reference the fused path is
    /// tested against, and the path on a GPU), for the draws `noise` (n × A).
    pub fn sample_candle(
        &self,
        obs: &[f32],
        n: usize,
        noise: &[f32],
    ) -> Result<Sampled, PolicyError> {
        let std = self.actor.std()?;
        let a_dim = std.dim(0)?;
        let d = obs.len() / n.max(1);
        let one = |r: std::ops::Range<usize>| -> Result<Sampled, PolicyError> {
            let m = r.len();
            let x = tensor(&obs[r.start * d..r.end * d], m, d, &self.device)?;
            let mean = self.actor.mean(&x)?;
            let eps = tensor(
                &noise[r.start * a_dim..r.end * a_dim],
                m,
                a_dim,
                &self.device,
            )?;
            let actions = (mean.clone() + eps.broadcast_mul(&std)?)?;
            Ok(Sampled {
                log_probs: self.actor.log_prob(&mean, &actions)?.to_vec1()?,
                actions: actions.flatten_all()?.to_vec1()?,
                means: mean.flatten_all()?.to_vec1()?,
                stds: Vec::new(),
            })
        };
        let ranges = match self.device.is_cpu() {
            true => crate::fused::row_blocks(n),
            false => std::iter::once(0..n).collect(),
        };
        let parts: Vec<Sampled> = if ranges.len() > 1 {
            use rayon::prelude::*;
            ranges.into_par_iter().map(one).collect::<Result<_, _>>()?
        } else {
            vec![one(0..n)?]
        };
        let stds: Vec<f32> = std.to_vec1()?;
        let mut out = Sampled {
            actions: Vec::with_capacity(n * a_dim),
            log_probs: Vec::with_capacity(n),
            means: Vec::with_capacity(n * a_dim),
            stds: (0..n).flat_map(|_| stds.iter().copied()).collect(),
        };
        for p in parts {
            out.actions.extend(p.actions);
            out.log_probs.extend(p.log_probs);
            out.means.extend(p.means);
        }
        Ok(out)
    }

    /// Samples actions for n envs from raw observations (normalized with the frozen statistics
    /// of this version; the learner alone updates them).
    pub fn act(&self, raw: &[f32], n: usize, rng: &mut ChaCha8Rng) -> Result<Sampled, PolicyError> {
        let x = self.actor_inputs(raw, n)?;
        self.act_normalized(&x, n, rng)
    }

    /// The deterministic action μ(ŝ) for raw observations (evaluation, export).
    /// On the CPU on the fused kernels, elsewhere on candle.
    pub fn mean_action(&self, raw: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        let obs = self.actor_inputs(raw, n)?;
        if self.device.is_cpu() {
            self.fused()?.actor.mean(&obs, n)
        } else {
            self.mean_candle(&obs, n)
        }
    }

    /// μ(x) for n actor-network inputs x (already normalized, as `act_normalized` takes them):
    /// on the CPU on the fused kernels, elsewhere on candle.
    pub fn mean_normalized(&self, obs: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        if self.device.is_cpu() {
            self.fused()?.actor.mean(obs, n)
        } else {
            self.mean_candle(obs, n)
        }
    }

    /// μ(x) on candle tensors for n actor-network inputs x (see [`Policy::sample_candle`]).
    pub fn mean_candle(&self, obs: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        let x = tensor(obs, n, obs.len() / n.max(1), &self.device)?;
        Ok(self.actor.mean(&x)?.flatten_all()?.to_vec1()?)
    }

    /// For the mixture actors, from one forward pass: per observation row the router weights α
    /// (n × M), the mixed expert feature z = Σ α_i v_i that the head reads (n × d) and the
    /// action mean μ = head(z) (n × A, equal to `mean_action`); `None` for the MLP actor.
    pub fn expert_activity(
        &self,
        raw: &[f32],
        n: usize,
    ) -> Result<Option<ExpertActivity>, PolicyError> {
        let crate::actor::Actor::Mixture { head, .. } = &self.actor.actor else {
            return Ok(None);
        };
        let obs = self.actor_inputs(raw, n)?;
        let x = tensor(&obs, n, obs.len() / n.max(1), &self.device)?;
        let actor = &self.actor.actor;
        let (Some(alpha), Some(v)) = (actor.expert_weights(&x)?, actor.expert_features(&x)?) else {
            return Ok(None);
        };
        // (n, M, d) · (n, M, 1) summed over M.
        let z = v.broadcast_mul(&alpha.unsqueeze(2)?)?.sum(1)?;
        let mean = head.forward(&z)?;
        Ok(Some(ExpertActivity {
            alpha: alpha.flatten_all()?.to_vec1()?,
            features: z.flatten_all()?.to_vec1()?,
            means: mean.flatten_all()?.to_vec1()?,
        }))
    }

    /// V(ŝ) for n normalized critic observations (on the CPU on the fused kernels, elsewhere
    /// on candle: [`Policy::values_candle`]).
    pub fn values_normalized(&self, obs: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        if self.device.is_cpu() {
            self.fused()?.critic.forward(obs, n)
        } else {
            self.values_candle(obs, n)
        }
    }

    /// V(ŝ) on candle tensors for n normalized critic observations.
    pub fn values_candle(&self, obs: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        let x = tensor(obs, n, obs.len() / n.max(1), &self.device)?;
        Ok(self.critic.forward(&x)?.flatten_all()?.to_vec1()?)
    }

    /// V(ŝ) for n raw critic observations.
    pub fn value(&self, raw: &[f32], n: usize) -> Result<Vec<f32>, PolicyError> {
        let mut obs = raw.to_vec();
        self.critic_norm.normalize(&mut obs);
        self.values_normalized(&obs, n)
    }

    /// σ (action dim).
    pub fn std(&self) -> Result<Vec<f32>, PolicyError> {
        Ok(self.actor.std()?.to_vec1()?)
    }

    /// Every parameter by name, sorted by name.
    pub fn named_params(&self) -> Result<Vec<NamedParam>, PolicyError> {
        let data = self.vars.data().lock().expect("var map lock");
        let mut out = Vec::with_capacity(data.len());
        for (name, var) in data.iter() {
            out.push((
                name.clone(),
                var.dims().to_vec(),
                var.flatten_all()?.to_vec1::<f32>()?,
            ));
        }
        out.sort_by(|a, b| a.0.cmp(&b.0));
        Ok(out)
    }

    /// Copies every parameter whose name starts with `prefix` from `other` (same names and
    /// shapes, e.g. a teacher's `critic.` into its student); returns how many.
    pub fn copy_params_from(&self, other: &Policy, prefix: &str) -> Result<usize, PolicyError> {
        let src = other.vars.data().lock().expect("var map lock");
        let dst = self.vars.data().lock().expect("var map lock");
        let mut n = 0;
        for (name, var) in dst.iter().filter(|(n, _)| n.starts_with(prefix)) {
            let from = src.get(name).ok_or_else(|| {
                PolicyError::Config(format!("parameter `{name}` missing in the source policy"))
            })?;
            if from.dims() != var.dims() {
                return Err(PolicyError::Config(format!(
                    "parameter `{name}`: shape {:?} in the source, {:?} here",
                    from.dims(),
                    var.dims()
                )));
            }
            var.set(from.as_tensor())?;
            n += 1;
        }
        drop(dst);
        self.weights_changed();
        Ok(n)
    }

    /// Sets every parameter from `params`: each of this policy's parameters must be present
    /// with its shape (a missing, extra or misshapen one is an error naming it; nothing is
    /// changed then).
    pub fn set_params(&self, params: &[NamedParam]) -> Result<(), PolicyError> {
        let data = self.vars.data().lock().expect("var map lock");
        if params.len() != data.len() {
            return Err(PolicyError::Config(format!(
                "{} parameters received, the policy has {}",
                params.len(),
                data.len()
            )));
        }
        let mut staged = Vec::with_capacity(params.len());
        for (name, shape, values) in params {
            let var = data
                .get(name)
                .ok_or_else(|| PolicyError::Config(format!("unknown parameter `{name}`")))?;
            if var.dims() != shape.as_slice() || values.len() != var.elem_count() {
                return Err(PolicyError::Config(format!(
                    "parameter `{name}`: shape {shape:?} ({} values), expected {:?}",
                    values.len(),
                    var.dims()
                )));
            }
            if values.iter().any(|x| !x.is_finite()) {
                return Err(PolicyError::Config(format!(
                    "parameter `{name}` has non-finite values"
                )));
            }
            staged.push((var, Tensor::from_slice(values, var.dims(), &self.device)?));
        }
        for (var, t) in staged {
            var.set(&t)?;
        }
        drop(data);
        self.weights_changed();
        Ok(())
    }
}
