//! The PPO minibatch step on the CPU without an autodiff graph: forward passes that keep their
//! activations, the loss gradient, hand-written backward passes, per-network gradient clipping
//! and Adam, all on flat parameter vectors and reused buffers, with the matrix products on the
//! gemm crate (the networks' [`Program`]s, shared with acting, are in `vms_policy::fused`;
//! the loss and Adam are here). It computes what `Ppo`'s candle path computes (checked against candle's autodiff
//! in the tests) in a fraction of the time: candle's graph computes input gradients that nobody
//! needs (2 of the 6 flops per parameter in the first layers, which hold three quarters of the
//! parameters) and allocates a buffer for every element-wise op. The weights live in the candle
//! `VarMap` between updates; `load` and `store` copy them in and out around an update.

mod adam;
mod loss;

use candle_core::Result;
use candle_nn::VarMap;
use rayon::prelude::*;
use vms_policy::fused::{Exec, Precision, Program};
use vms_policy::ActorConfig;

pub use loss::{LossConfig, LossStats};

use crate::storage::RolloutStorage;

/// A policy-crate error as the candle error this module returns.
fn candle_error(e: vms_policy::PolicyError) -> candle_core::Error {
    match e {
        vms_policy::PolicyError::Candle(e) => e,
        e => candle_core::Error::Msg(e.to_string()),
    }
}

/// One network's parameters, gradients, optimizer state and buffers.
struct Net {
    prog: Program,
    theta: Vec<f32>,
    grad: Vec<f32>,
    adam: adam::Adam,
    ex: Exec,
}

impl Net {
    fn new(prog: Program) -> Net {
        let n = prog.n_params;
        Net {
            prog,
            theta: vec![0.0; n],
            grad: vec![0.0; n],
            adam: adam::Adam::new(n),
            ex: Exec::default(),
        }
    }

    fn load(&mut self, vars: &VarMap) -> Result<()> {
        self.prog.read(vars, &mut self.theta).map_err(candle_error)
    }

    fn store(&self, vars: &VarMap) -> Result<()> {
        self.prog.write(&self.theta, vars).map_err(candle_error)
    }

    /// Copies the rows `idx` of `src` (rows `w` wide) into the input buffer.
    fn gather_input(&mut self, src: &[f32], w: usize, idx: &[usize]) {
        self.prog.prepare(&mut self.ex, idx.len());
        gather(&mut self.ex.bufs[0], src, w, idx);
    }

    fn named_gradients(&self) -> Vec<(String, Vec<f32>)> {
        self.prog
            .params
            .iter()
            .map(|p| {
                (
                    p.name.clone(),
                    self.grad[p.offset..p.offset + p.len()].to_vec(),
                )
            })
            .collect()
    }
}

fn gather(dst: &mut Vec<f32>, src: &[f32], w: usize, idx: &[usize]) {
    dst.resize(idx.len() * w, 0.0);
    let copy = |(row, &i): (&mut [f32], &usize)| row.copy_from_slice(&src[i * w..(i + 1) * w]);
    // Rayon's per-row overhead exceeds a narrow row's copy.
    if w >= 64 {
        dst.par_chunks_mut(w).zip(idx.par_iter()).for_each(copy);
    } else {
        dst.chunks_mut(w.max(1)).zip(idx.iter()).for_each(copy);
    }
}

/// The fused PPO step for one actor–critic pair.
/// Adam's moments (m, v) and step count t of both networks, for an exact resume.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OptimizerState {
    pub actor_m: Vec<f32>,
    pub actor_v: Vec<f32>,
    pub actor_t: i32,
    pub critic_m: Vec<f32>,
    pub critic_v: Vec<f32>,
    pub critic_t: i32,
}

pub struct BackpropUpdate {
    actor: Net,
    critic: Net,
    log_std: usize,
    action_dim: usize,
    targets: loss::Targets,
}

impl BackpropUpdate {
    pub fn new(
        actor_cfg: &ActorConfig,
        actor_dim: usize,
        critic_dim: usize,
        critic_hidden: &[usize],
        action_dim: usize,
        precision: Precision,
    ) -> BackpropUpdate {
        let actor = Program::actor(actor_cfg, actor_dim, action_dim).with_precision(precision);
        let log_std = actor.n_params - action_dim;
        let critic_dims = vms_policy::critic_dims(critic_dim, critic_hidden);
        BackpropUpdate {
            actor: Net::new(actor),
            critic: Net::new(Program::mlp("critic", &critic_dims).with_precision(precision)),
            log_std,
            action_dim,
            targets: loss::Targets::default(),
        }
    }

    /// The Adam moments of the actor and the critic, in the flat parameter layout.
    pub fn optimizer_state(&self) -> OptimizerState {
        let (am, av, at) = self.actor.adam.state();
        let (cm, cv, ct) = self.critic.adam.state();
        OptimizerState {
            actor_m: am.to_vec(),
            actor_v: av.to_vec(),
            actor_t: at,
            critic_m: cm.to_vec(),
            critic_v: cv.to_vec(),
            critic_t: ct,
        }
    }

    /// Restores [`BackpropUpdate::optimizer_state`]; an error when the sizes do not fit.
    pub fn set_optimizer_state(&mut self, s: &OptimizerState) -> candle_core::Result<()> {
        if !(self.actor.adam.set_state(&s.actor_m, &s.actor_v, s.actor_t)
            && self
                .critic
                .adam
                .set_state(&s.critic_m, &s.critic_v, s.critic_t))
        {
            candle_core::bail!(
                "optimizer state has {} + {} moments, the networks {} + {}",
                s.actor_m.len(),
                s.critic_m.len(),
                self.actor.prog.n_params,
                self.critic.prog.n_params
            );
        }
        Ok(())
    }

    /// Number of parameters (must equal the `VarMap`'s).
    pub fn n_params(&self) -> usize {
        self.actor.prog.n_params + self.critic.prog.n_params
    }

    /// Copies the current weights from the candle variables.
    pub fn load(&mut self, vars: &VarMap) -> Result<()> {
        self.actor.load(vars)?;
        self.critic.load(vars)
    }

    /// Writes the weights back into the candle variables.
    pub fn store(&self, vars: &VarMap) -> Result<()> {
        self.actor.store(vars)?;
        self.critic.store(vars)
    }

    /// Forward, loss and backward on the rollout rows `idx`: fills the gradients and returns
    /// the loss terms (before the step).
    pub fn gradients(&mut self, s: &RolloutStorage, idx: &[usize], cfg: LossConfig) -> LossStats {
        let a = self.action_dim;
        self.actor.gather_input(&s.actor_obs, s.actor_dim, idx);
        self.critic.gather_input(&s.critic_obs, s.critic_dim, idx);
        let t = &mut self.targets;
        gather(&mut t.actions, &s.actions, a, idx);
        gather(&mut t.mu_old, &s.means, a, idx);
        gather(&mut t.sigma_old, &s.stds, a, idx);
        gather(&mut t.log_prob_old, &s.log_probs, 1, idx);
        gather(&mut t.advantages, &s.advantages, 1, idx);
        gather(&mut t.returns, &s.returns, 1, idx);
        gather(&mut t.values_old, &s.values, 1, idx);
        if cfg.imitation_coef > 0.0 {
            gather(&mut t.reference_actions, &s.reference_actions, a, idx);
        }
        t.kl_mask.clear();
        if let Some(k) = s.kl_rows {
            t.kl_mask.extend(idx.iter().map(|&i| i < k));
        }
        self.actor
            .prog
            .forward(&self.actor.theta, &mut self.actor.ex);
        self.critic
            .prog
            .forward(&self.critic.theta, &mut self.critic.ex);
        let (ao, co) = (self.actor.prog.output, self.critic.prog.output);
        let mut d_mu = std::mem::take(&mut self.actor.ex.grads[ao]);
        let mut d_v = std::mem::take(&mut self.critic.ex.grads[co]);
        let log_std = &self.actor.theta[self.log_std..];
        let stats = loss::ppo_loss(
            &self.actor.ex.bufs[ao],
            log_std,
            &self.critic.ex.bufs[co],
            &self.targets,
            cfg,
            &mut d_mu,
            &mut self.actor.grad[self.log_std..],
            &mut d_v,
        );
        self.actor.ex.grads[ao] = d_mu;
        self.critic.ex.grads[co] = d_v;
        self.actor
            .prog
            .backward(&self.actor.theta, &mut self.actor.grad, &mut self.actor.ex);
        self.critic.prog.backward(
            &self.critic.theta,
            &mut self.critic.grad,
            &mut self.critic.ex,
        );
        stats
    }

    /// Clips each network's gradient to `max_norm` and takes one Adam step (actor at `lr`,
    /// critic at `critic_lr`); returns the actor's gradient norm before clipping.
    pub fn step(&mut self, lr: f64, critic_lr: f64, max_norm: f64) -> f64 {
        let norm = adam::grad_norm(&self.actor.grad);
        let critic_norm = adam::grad_norm(&self.critic.grad);
        let (a, c) = (&mut self.actor, &mut self.critic);
        a.adam
            .step(&mut a.theta, &a.grad, adam::clip_scale(norm, max_norm), lr);
        c.adam.step(
            &mut c.theta,
            &c.grad,
            adam::clip_scale(critic_norm, max_norm),
            critic_lr,
        );
        norm
    }

    /// Raises every log σ below `min_log_std` to it (the σ floor, `ppo.min_std`).
    pub fn floor_log_std(&mut self, min_log_std: f32) {
        for l in &mut self.actor.theta[self.log_std..] {
            *l = l.max(min_log_std);
        }
    }

    /// The gradients of the last `gradients` call, by parameter name.
    pub fn named_gradients(&self) -> Vec<(String, Vec<f32>)> {
        let mut g = self.actor.named_gradients();
        g.extend(self.critic.named_gradients());
        g
    }
}
