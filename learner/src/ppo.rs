//! Proximal Policy Optimization (rsl_rl's algorithm, every quantity named where computed):
//!
//! ρ = exp(log π(a|s) − log π_old(a|s)),
//! L_clip = −E[min(ρ Â, clip(ρ, 1 − ε, 1 + ε) Â)],
//! L_V = E[max((V − R)², (V_old + clip(V − V_old, −ε, ε) − R)²)],
//! L = L_clip + c_V L_V − c_H H[π],
//! epochs × minibatches of Adam steps with global-norm gradient clipping, and the adaptive-KL
//! learning-rate rule: lr ← lr / 1.5 if KL > 2 KL*, lr ← lr · 1.5 if KL < KL* / 2.

use candle_core::{DType, Device, Module, Result, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use vms_policy::fused::Precision;
pub use vms_policy::Sampled;
use vms_policy::{ActorConfig, Policy, PolicyShape};

use crate::backprop::{BackpropUpdate, LossConfig, OptimizerState};
use crate::storage::RolloutStorage;

pub use vms_config::{Backend, PpoConfig, Schedule};

/// The rsl_rl adaptive learning-rate rule.
pub fn adaptive_learning_rate(lr: f64, kl: f64, desired: f64) -> f64 {
    if kl > 2.0 * desired {
        (lr / 1.5).max(1e-5)
    } else if kl < desired / 2.0 && kl > 0.0 {
        (lr * 1.5).min(1e-2)
    } else {
        lr
    }
}

/// L_clip = −mean(min(ρ Â, clip(ρ, 1 − ε, 1 + ε) Â)).
pub fn surrogate_loss(ratio: &Tensor, advantages: &Tensor, clip: f64) -> Result<Tensor> {
    let unclipped = (ratio * advantages)?;
    let clipped = (ratio.clamp(1.0 - clip, 1.0 + clip)? * advantages)?;
    unclipped.minimum(&clipped)?.mean_all()?.neg()
}

/// L_V = mean(max((V − R)², (V_old + clip(V − V_old, −ε, ε) − R)²)) (or the plain squared error).
pub fn value_loss(
    values: &Tensor,
    old_values: &Tensor,
    returns: &Tensor,
    clip: Option<f64>,
) -> Result<Tensor> {
    let plain = (values - returns)?.sqr()?;
    match clip {
        Some(c) => {
            let v_clipped = (old_values + (values - old_values)?.clamp(-c, c)?)?;
            plain.maximum(&(v_clipped - returns)?.sqr()?)?.mean_all()
        }
        None => plain.mean_all(),
    }
}

/// KL(N(μ_old, σ_old) ‖ N(μ, σ)) summed over action dims, averaged over the batch.
pub fn gaussian_kl(
    mu_old: &Tensor,
    sigma_old: &Tensor,
    mu: &Tensor,
    sigma: &Tensor,
) -> Result<Tensor> {
    gaussian_kl_rows(mu_old, sigma_old, mu, sigma)?.mean_all()
}

/// KL(N(μ_old, σ_old) ‖ N(μ, σ)) summed over action dims, per row (b).
pub fn gaussian_kl_rows(
    mu_old: &Tensor,
    sigma_old: &Tensor,
    mu: &Tensor,
    sigma: &Tensor,
) -> Result<Tensor> {
    // log(σ/σ_old) + (σ_old² + (μ_old − μ)²) / (2σ²) − ½
    let log_ratio = sigma.broadcast_div(sigma_old)?.log()?;
    let num = (sigma_old.sqr()? + (mu_old - mu)?.sqr()?)?;
    let den = (sigma.sqr()? * 2.0)?;
    let term = ((log_ratio + num.broadcast_div(&den)?)? - 0.5)?;
    term.sum(1)
}

/// Statistics of one update.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct UpdateStats {
    pub surrogate_loss: f64,
    pub value_loss: f64,
    /// Mean value loss over the minibatches of the first and of the last epoch: the fit of V
    /// improves within an update when the second is lower.
    pub value_loss_first_epoch: f64,
    pub value_loss_last_epoch: f64,
    pub entropy: f64,
    pub kl: f64,
    pub learning_rate: f64,
    /// Fraction of the behaviour policy's own rows with a clipped ratio.
    pub clip_fraction: f64,
    /// The same over the mirrored rows (`ppo.symmetry`; 0 without).
    pub clip_fraction_mirror: f64,
    /// Norm of the actor's gradient before clipping.
    pub grad_norm: f64,
    /// c_im of this update and mean(‖μ − a_ref‖² / A) over its minibatches (both 0 without
    /// the imitation term).
    pub imitation_coef: f64,
    pub imitation_loss: f64,
}

pub struct Ppo {
    /// The networks and normalizers being trained.
    pub policy: Policy,
    pub config: PpoConfig,
    /// Current learning rate of the actor.
    pub learning_rate: f64,
    /// c_im of the next update (`PpoConfig::imitation_weight` of the iteration; the caller
    /// sets it).
    pub imitation_coef: f64,
    actor_vars: Vec<Var>,
    critic_vars: Vec<Var>,
    actor_opt: AdamW,
    critic_opt: AdamW,
    actor_config: ActorConfig,
    /// The CPU path of the update (None on a GPU or with `backend = "autodiff"`).
    fused: Option<BackpropUpdate>,
    /// The number format of the fused update's products (`ppo.precision` on this CPU; f32 on
    /// the autodiff path).
    pub precision: Precision,
    rng: ChaCha8Rng,
    device: Device,
}

/// Loss terms and gradient norm of one minibatch step.
#[derive(Debug, Clone, Copy, Default)]
struct StepStats {
    surrogate: f64,
    value: f64,
    entropy: f64,
    kl: f64,
    clip_fraction: f64,
    clip_fraction_mirror: f64,
    grad_norm: f64,
    imitation: f64,
}

/// The candle graph of one minibatch's loss.
struct AutodiffLoss {
    loss: Tensor,
    ratio: Tensor,
    l_clip: Tensor,
    l_v: Tensor,
    entropy: Tensor,
    kl: f64,
    /// mean(‖μ − a_ref‖² / A) (None without the imitation term).
    imitation: Option<Tensor>,
}

fn tensor(data: &[f32], rows: usize, cols: usize, dev: &Device) -> Result<Tensor> {
    Tensor::from_slice(data, (rows, cols), dev)
}

impl Ppo {
    pub fn new(
        actor_cfg: &ActorConfig,
        actor_dim: usize,
        critic_dim: usize,
        action_dim: usize,
        config: PpoConfig,
        seed: u64,
    ) -> Result<Ppo> {
        Self::new_on(
            actor_cfg,
            actor_dim,
            critic_dim,
            action_dim,
            config,
            seed,
            Device::Cpu,
        )
    }

    /// The same on a given device (see `vms_policy::parse_device`).
    pub fn new_on(
        actor_cfg: &ActorConfig,
        actor_dim: usize,
        critic_dim: usize,
        action_dim: usize,
        config: PpoConfig,
        seed: u64,
        device: Device,
    ) -> Result<Ppo> {
        let shape = PolicyShape {
            actor: actor_cfg.clone(),
            critic_hidden: config.critic_hidden.clone(),
            actor_dim,
            critic_dim,
            action_dim,
            encoder: None,
        };
        Self::with_shape(shape, config, seed, device)
    }

    /// PPO on the networks of `shape` (its `critic_hidden` replaced by the config's). A history
    /// encoder in the shape is left to its own optimizer (`crate::encoder`): PPO trains
    /// `actor.*` and `critic.*`, with the actor reading x = [ŝ, ẑ] from the rollout storage.
    pub fn with_shape(
        mut shape: PolicyShape,
        config: PpoConfig,
        seed: u64,
        device: Device,
    ) -> Result<Ppo> {
        shape.critic_hidden = config.critic_hidden.clone();
        let actor_cfg = shape.actor.clone();
        let (input_dim, critic_dim, action_dim) =
            (shape.input_dim(), shape.critic_dim, shape.action_dim);
        let mut policy = Policy::seeded(shape, device.clone(), seed)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        // The products' number format: bf16 only on the fused CPU path.
        let precision = if device.is_cpu() && config.backend == Backend::Fused {
            Precision::resolve(config.precision)
                .map_err(|e| candle_core::Error::Msg(e.to_string()))?
        } else {
            Precision::Fp32
        };
        policy.set_precision(precision);
        let vars = &policy.vars;
        let (actor_vars, critic_vars) = split_vars(vars);
        // Every parameter belongs to one of the two optimizers, or to the encoder's.
        let encoder = vars_under(vars, "encoder.");
        let total = vars.all_vars().len();
        if actor_vars.len() + critic_vars.len() + encoder.len() != total {
            candle_core::bail!(
                "{} of {total} parameters are neither `actor.*`, `critic.*` nor `encoder.*`",
                total - actor_vars.len() - critic_vars.len() - encoder.len()
            );
        }
        let adam = |vars: Vec<Var>, lr: f64| {
            AdamW::new(
                vars,
                ParamsAdamW {
                    lr,
                    weight_decay: 0.0,
                    ..Default::default()
                },
            )
        };
        let actor_opt = adam(actor_vars.clone(), config.learning_rate)?;
        let critic_opt = adam(critic_vars.clone(), config.critic_learning_rate)?;
        let fused = (device.is_cpu() && config.backend == Backend::Fused).then(|| {
            BackpropUpdate::new(
                &actor_cfg,
                input_dim,
                critic_dim,
                &config.critic_hidden,
                action_dim,
                precision,
            )
        });
        if let Some(f) = &fused {
            let n: usize = actor_vars
                .iter()
                .chain(&critic_vars)
                .map(|v| v.elem_count())
                .sum();
            if f.n_params() != n {
                candle_core::bail!(
                    "the fused update lays out {} parameters, the networks have {n}",
                    f.n_params()
                );
            }
        }
        Ok(Ppo {
            actor_config: actor_cfg,
            precision,
            fused,
            learning_rate: config.learning_rate,
            imitation_coef: config.imitation_weight(0),
            policy,
            config,
            actor_vars,
            critic_vars,
            actor_opt,
            critic_opt,
            rng: ChaCha8Rng::seed_from_u64(seed),
            device,
        })
    }

    /// The optimizer moments (fused backend; None with candle's AdamW, whose moments are
    /// private) — saved in checkpoints for an exact resume.
    pub fn optimizer_state(&self) -> Option<OptimizerState> {
        self.fused.as_ref().map(|f| f.optimizer_state())
    }

    /// Restores saved optimizer moments (fused backend; ignored, with false, otherwise).
    pub fn set_optimizer_state(&mut self, s: &OptimizerState) -> Result<bool> {
        match self.fused.as_mut() {
            Some(f) => f.set_optimizer_state(s).map(|_| true),
            None => Ok(false),
        }
    }

    /// The state of the minibatch-shuffling random stream: (seed, stream, word position).
    pub fn rng_state(&self) -> ([u8; 32], u64, u128) {
        (
            self.rng.get_seed(),
            self.rng.get_stream(),
            self.rng.get_word_pos(),
        )
    }

    /// Restores [`Ppo::rng_state`].
    pub fn set_rng_state(&mut self, seed: [u8; 32], stream: u64, word_pos: u128) {
        let mut r = ChaCha8Rng::from_seed(seed);
        r.set_stream(stream);
        r.set_word_pos(word_pos);
        self.rng = r;
    }

    /// Sets the (adaptive) learning rate, e.g. when resuming.
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.learning_rate = lr;
        self.actor_opt.set_learning_rate(lr);
    }

    /// Values V(ŝ) for a batch of normalized critic observations (n rows).
    pub fn values(&self, critic_obs: &[f32], n: usize) -> Result<Vec<f32>> {
        self.policy
            .values_normalized(critic_obs, n)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))
    }

    /// Samples actions a ~ N(μ, σ) for n envs from normalized observations, with the update's
    /// random stream (tests and single-process tools; actors sample with their own).
    pub fn act(&mut self, actor_obs: &[f32], n: usize) -> Result<Sampled> {
        self.policy
            .act_normalized(actor_obs, n, &mut self.rng)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))
    }

    /// epochs × minibatches of PPO steps over the storage (returns must be computed).
    pub fn update(&mut self, s: &RolloutStorage) -> Result<UpdateStats> {
        // The fused state is taken out for the update and put back whatever happens, so that
        // an error does not silently switch later updates to the other backend.
        let mut fused = self.fused.take();
        let result = self.update_with(fused.as_mut(), s);
        self.fused = fused;
        result
    }

    fn update_with(
        &mut self,
        mut fused: Option<&mut BackpropUpdate>,
        s: &RolloutStorage,
    ) -> Result<UpdateStats> {
        let total = s.len();
        let mb = (total / self.config.minibatches.max(1)).max(1);
        let mut stats = UpdateStats::default();
        let mut count = 0.0;
        let epochs = self.config.epochs;
        let (mut first, mut last, mut per_epoch) = (0.0f64, 0.0f64, 0.0f64);
        if let Some(f) = fused.as_mut() {
            f.load(&self.policy.vars)?;
        }
        for epoch in 0..epochs {
            let mut idx: Vec<usize> = (0..total).collect();
            idx.shuffle(&mut self.rng);
            for chunk in idx.chunks(mb) {
                let st = match fused.as_mut() {
                    Some(f) => self.fused_step(f, s, chunk),
                    None => self.autodiff_step(s, chunk)?,
                };
                stats.surrogate_loss += st.surrogate;
                stats.value_loss += st.value;
                if epoch == 0 {
                    first += st.value;
                    per_epoch += 1.0;
                }
                if epoch + 1 == epochs {
                    last += st.value;
                }
                stats.entropy += st.entropy;
                stats.kl += st.kl;
                stats.clip_fraction += st.clip_fraction;
                stats.clip_fraction_mirror += st.clip_fraction_mirror;
                stats.grad_norm += st.grad_norm;
                stats.imitation_loss += st.imitation;
                count += 1.0;
            }
        }
        if let Some(f) = fused.as_ref() {
            f.store(&self.policy.vars)?;
        }
        self.policy.weights_changed();
        for v in [
            &mut stats.surrogate_loss,
            &mut stats.value_loss,
            &mut stats.entropy,
            &mut stats.kl,
            &mut stats.clip_fraction,
            &mut stats.clip_fraction_mirror,
            &mut stats.grad_norm,
            &mut stats.imitation_loss,
        ] {
            *v /= count;
        }
        stats.value_loss_first_epoch = first / per_epoch.max(1.0);
        stats.value_loss_last_epoch = last / per_epoch.max(1.0);
        stats.learning_rate = self.learning_rate;
        stats.imitation_coef = self.imitation_coef;
        Ok(stats)
    }

    fn loss_config(&self) -> LossConfig {
        LossConfig {
            clip: self.config.clip as f32,
            value_coef: self.config.value_coef as f32,
            entropy_coef: self.config.entropy_coef as f32,
            clip_value_loss: self.config.clip_value_loss,
            imitation_coef: self.imitation_coef as f32,
        }
    }

    /// The adaptive rule, applied with the KL of the behaviour policy to the current one before
    /// the step (rsl_rl). Suspended while the imitation term is on: the term moves the mean
    /// away from the behaviour policy by design, and the rule would answer with its 1e-5 floor;
    /// the rate is the configured `learning_rate` then, and adapts from there afterwards.
    fn adapt_learning_rate(&mut self, kl: f64) {
        if self.imitation_coef > 0.0 {
            self.set_learning_rate(self.config.learning_rate);
        } else if self.config.schedule == Schedule::Adaptive {
            let lr = adaptive_learning_rate(self.learning_rate, kl, self.config.desired_kl);
            self.set_learning_rate(lr);
        }
    }

    fn fused_step(
        &mut self,
        f: &mut BackpropUpdate,
        s: &RolloutStorage,
        chunk: &[usize],
    ) -> StepStats {
        let ls = f.gradients(s, chunk, self.loss_config());
        self.adapt_learning_rate(ls.kl);
        let grad_norm = f.step(
            self.learning_rate,
            self.config.critic_learning_rate,
            self.config.max_grad_norm,
        );
        if self.config.min_std > 0.0 {
            f.floor_log_std(self.config.min_std.ln() as f32);
        }
        StepStats {
            surrogate: ls.surrogate,
            value: ls.value,
            entropy: ls.entropy,
            kl: ls.kl,
            clip_fraction: ls.clip_fraction,
            clip_fraction_mirror: ls.clip_fraction_mirror,
            grad_norm,
            imitation: ls.imitation,
        }
    }

    /// The loss of the rollout rows `chunk` as a candle graph.
    fn autodiff_loss(&self, s: &RolloutStorage, chunk: &[usize]) -> Result<AutodiffLoss> {
        let b = chunk.len();
        // The minibatch rows of a (transitions × w) buffer, as a (b × w) tensor.
        let rows = |v: &[f32], w: usize| -> Result<Tensor> {
            let data: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| v[i * w..(i + 1) * w].iter().copied())
                .collect();
            tensor(&data, b, w, &self.device)
        };
        let obs = rows(&s.actor_obs, s.actor_dim)?;
        let cobs = rows(&s.critic_obs, s.critic_dim)?;
        let actions = rows(&s.actions, s.action_dim)?;
        let mu_old = rows(&s.means, s.action_dim)?;
        let sigma_old = rows(&s.stds, s.action_dim)?;
        let old_lp = rows(&s.log_probs, 1)?.flatten_all()?;
        let adv = rows(&s.advantages, 1)?.flatten_all()?;
        let ret = rows(&s.returns, 1)?.flatten_all()?;
        let old_v = rows(&s.values, 1)?.flatten_all()?;

        let mean = self.policy.actor.mean(&obs)?;
        let sigma = self.policy.actor.std()?;
        let kl_rows = gaussian_kl_rows(
            &mu_old,
            &sigma_old,
            &mean,
            &sigma.unsqueeze(0)?.broadcast_as(mean.shape())?,
        )?
        .to_vec1::<f32>()?;
        // Only the behaviour policy's own transitions where the batch holds mirrors too.
        let counted: Vec<f32> = chunk
            .iter()
            .zip(&kl_rows)
            .filter(|(&i, _)| s.kl_rows.is_none_or(|k| i < k))
            .map(|(_, &x)| x)
            .collect();
        let kl = counted.iter().map(|&x| x as f64).sum::<f64>() / counted.len().max(1) as f64;
        let lp = self.policy.actor.log_prob(&mean, &actions)?;
        let ratio = (lp - old_lp)?.exp()?;
        let l_clip = surrogate_loss(&ratio, &adv, self.config.clip)?;
        let values = self.policy.critic.forward(&cobs)?.flatten_all()?;
        let l_v = value_loss(
            &values,
            &old_v,
            &ret,
            self.config.clip_value_loss.then_some(self.config.clip),
        )?;
        let entropy = self.policy.actor.entropy()?;
        let mut loss = ((l_clip.clone() + (l_v.clone() * self.config.value_coef)?)?
            - (entropy.clone() * self.config.entropy_coef)?)?;
        let imitation = if self.imitation_coef > 0.0 {
            let reference = rows(&s.reference_actions, s.action_dim)?;
            let l_im = (&mean - reference)?.sqr()?.mean_all()?;
            loss = (loss + (l_im.clone() * self.imitation_coef)?)?;
            Some(l_im)
        } else {
            None
        };
        Ok(AutodiffLoss {
            loss,
            ratio,
            l_clip,
            l_v,
            entropy,
            kl,
            imitation,
        })
    }

    fn autodiff_step(&mut self, s: &RolloutStorage, chunk: &[usize]) -> Result<StepStats> {
        let l = self.autodiff_loss(s, chunk)?;
        self.adapt_learning_rate(l.kl);
        let mut grads = l.loss.backward()?;
        let grad_norm = clip_grad_norm(&mut grads, &self.actor_vars, self.config.max_grad_norm)?;
        clip_grad_norm(&mut grads, &self.critic_vars, self.config.max_grad_norm)?;
        self.actor_opt.step(&grads)?;
        self.critic_opt.step(&grads)?;
        if self.config.min_std > 0.0 {
            let data = self.policy.vars.data().lock().expect("var map lock");
            if let Some(v) = data.get("actor.log_std") {
                v.set(&v.as_tensor().maximum(self.config.min_std.ln())?)?;
            }
        }
        let clipped: Vec<f32> = l
            .ratio
            .affine(1.0, -1.0)?
            .abs()?
            .gt(self.config.clip)?
            .to_dtype(DType::F32)?
            .to_vec1()?;
        // Split as the fused loss splits it: the behaviour policy's own rows, then the mirrors.
        let (mut own, mut mirror) = ((0.0, 0usize), (0.0, 0usize));
        for (&i, &c) in chunk.iter().zip(&clipped) {
            let part = if s.kl_rows.is_none_or(|k| i < k) {
                &mut own
            } else {
                &mut mirror
            };
            part.0 += c as f64;
            part.1 += 1;
        }
        let clip_fraction = own.0 / own.1.max(1) as f64;
        let clip_fraction_mirror = mirror.0 / mirror.1.max(1) as f64;
        Ok(StepStats {
            surrogate: l.l_clip.to_scalar::<f32>()? as f64,
            value: l.l_v.to_scalar::<f32>()? as f64,
            entropy: l.entropy.to_scalar::<f32>()? as f64,
            kl: l.kl,
            clip_fraction,
            clip_fraction_mirror,
            grad_norm,
            imitation: match &l.imitation {
                Some(t) => t.to_scalar::<f32>()? as f64,
                None => 0.0,
            },
        })
    }

    /// ρ = π(a | s) / π_old(a | s) of every row of `s` under the current weights (candle's
    /// Gaussian head): 1 for every row before an update's first step, mirrored rows included,
    /// when log π_old is the pre-update policy's (`PpoStage`'s symmetry augmentation).
    pub fn ratios(&self, s: &RolloutStorage) -> Result<Vec<f32>> {
        let n = s.len();
        let obs = tensor(&s.actor_obs, n, s.actor_dim, &self.device)?;
        let actions = tensor(&s.actions, n, s.action_dim, &self.device)?;
        let old = Tensor::from_slice(&s.log_probs, n, &self.device)?;
        let mean = self.policy.actor.mean(&obs)?;
        let lp = self.policy.actor.log_prob(&mean, &actions)?;
        (lp - old)?.exp()?.to_vec1()
    }

    /// The loss gradient (before clipping) of the rollout rows `chunk`, by parameter name,
    /// computed by `backend` (`Fused` needs a CPU model). Takes no step: for checking the fused
    /// backward against candle's autodiff.
    pub fn minibatch_gradients(
        &mut self,
        s: &RolloutStorage,
        chunk: &[usize],
        backend: Backend,
    ) -> Result<Vec<(String, Vec<f32>)>> {
        match backend {
            Backend::Fused => {
                let mut f = BackpropUpdate::new(
                    &self.actor_config,
                    s.actor_dim,
                    s.critic_dim,
                    &self.config.critic_hidden,
                    s.action_dim,
                    self.precision,
                );
                f.load(&self.policy.vars)?;
                f.gradients(s, chunk, self.loss_config());
                Ok(f.named_gradients())
            }
            Backend::Autodiff => {
                let grads = self.autodiff_loss(s, chunk)?.loss.backward()?;
                let data = self.policy.vars.data().lock().expect("var map lock");
                let mut named: Vec<(String, Vec<f32>)> = Vec::new();
                for (name, var) in data.iter() {
                    let g = match grads.get(var.as_tensor()) {
                        Some(g) => g.flatten_all()?.to_vec1()?,
                        None => vec![0.0; var.elem_count()],
                    };
                    named.push((name.clone(), g));
                }
                named.sort_by(|a, b| a.0.cmp(&b.0));
                Ok(named)
            }
        }
    }
}

/// The actor's (`actor.*`) and the critic's (`critic.*`) variables, each sorted by name so that
/// optimizer order is deterministic.
fn split_vars(vars: &VarMap) -> (Vec<Var>, Vec<Var>) {
    (vars_under(vars, "actor."), vars_under(vars, "critic."))
}

/// The variables whose names start with `prefix`, sorted by name.
pub fn vars_under(vars: &VarMap, prefix: &str) -> Vec<Var> {
    let data = vars.data().lock().expect("var map lock");
    let mut named: Vec<(&String, &Var)> =
        data.iter().filter(|(n, _)| n.starts_with(prefix)).collect();
    named.sort_by(|a, b| a.0.cmp(b.0));
    named.into_iter().map(|(_, v)| v.clone()).collect()
}

/// Scales the gradients so that their global L2 norm is at most `max_norm`; returns the norm
/// before clipping.
pub fn clip_grad_norm(
    grads: &mut candle_core::backprop::GradStore,
    vars: &[Var],
    max_norm: f64,
) -> Result<f64> {
    let mut sq = 0.0f64;
    for v in vars {
        if let Some(g) = grads.get(v.as_tensor()) {
            sq += g
                .sqr()?
                .sum_all()?
                .to_dtype(DType::F64)?
                .to_scalar::<f64>()?;
        }
    }
    let norm = sq.sqrt();
    if norm > max_norm {
        let scale = max_norm / (norm + 1e-6);
        for v in vars {
            if let Some(g) = grads.remove(v.as_tensor()) {
                grads.insert(v.as_tensor(), (g * scale)?);
            }
        }
    }
    Ok(norm)
}
