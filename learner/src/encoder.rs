//! Training of the history encoder E beside PPO (paper §III-D): from one iteration's batch, the
//! normalized K-step histories ĥ and the randomized physics z under the critic's normalizer
//! (the leading fields of the privileged block), `epochs` × `minibatches` Adam steps on
//! L_enc = mean ‖E(ĥ) − z‖². Before the steps, the latents ẑ the batch was acted with are
//! scored against z per physics field, beside the best constant predictor (the batch mean of
//! z): a held-out figure, since the batch is fresh. With `replay` > 0 the steps draw their
//! minibatches from the fresh batch and the last `replay` batches (raw histories and raw
//! physics, normalized with today's statistics at each step).

use std::collections::VecDeque;

use candle_core::{Module, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use vms_config::obs::physics_fields;
use vms_config::EncoderConfig;
use vms_policy::Policy;

use crate::error::LearnerError;
use crate::ppo::vars_under;

/// One physics field's prediction error on a batch.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FieldError {
    /// `friction`, `base_mass_offset`, `motor_strength` or `default_pos_offset`.
    pub name: String,
    /// mean (ẑ − z)² over the field's values, under the critic's normalizer.
    pub mse: f64,
    /// mean (z̄ − z)² of the constant predictor z̄ (the batch mean), same units.
    pub constant_mse: f64,
    /// √mean (ẑ − z)² in the field's own units (coefficient, kg, strength factor, rad).
    pub rmse: f64,
    /// The same of the constant predictor.
    pub constant_rmse: f64,
}

impl FieldError {
    /// mse / constant_mse: below 1 where E beats the constant (NaN where z does not vary).
    pub fn relative(&self) -> f64 {
        if self.constant_mse > 0.0 {
            self.mse / self.constant_mse
        } else {
            f64::NAN
        }
    }
}

/// The encoder's figures of one iteration.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct EncoderStats {
    /// L_enc over the last pass's minibatches (after the steps).
    pub loss: f64,
    /// Per physics field, the error of the latents the batch was acted with.
    pub fields: Vec<FieldError>,
}

impl EncoderStats {
    /// TensorBoard scalars (`Encoder/*`).
    pub fn scalars(&self) -> Vec<(String, f64)> {
        let mut v = vec![("Encoder/loss".to_string(), self.loss)];
        for f in &self.fields {
            v.push((format!("Encoder/{}_relative_mse", f.name), f.relative()));
            v.push((format!("Encoder/{}_rmse", f.name), f.rmse));
        }
        v
    }
}

/// One batch for E: raw histories (rows × K·F), the latents they were acted with and the
/// targets z (rows × |z|, under the critic's normalizer).
#[derive(Debug, Clone, Default)]
pub struct EncoderBatch {
    pub histories: Vec<f32>,
    pub latents: Vec<f32>,
    pub targets: Vec<f32>,
}

/// One batch kept for the replay: raw histories (rows × K·F) and raw physics (rows × |z|).
struct Replayed {
    rows: usize,
    histories: Vec<f32>,
    physics: Vec<f32>,
}

pub struct EncoderTrainer {
    pub config: EncoderConfig,
    opt: AdamW,
    rng: ChaCha8Rng,
    /// The fresh batch and up to `config.replay` past ones, oldest first (empty without a
    /// replay; not saved in checkpoints: a resume starts it afresh, as E's Adam moments).
    replay: VecDeque<Replayed>,
}

impl EncoderTrainer {
    /// Adam over the policy's `encoder.*` parameters.
    pub fn new(
        policy: &Policy,
        config: EncoderConfig,
        seed: u64,
    ) -> Result<EncoderTrainer, LearnerError> {
        let vars = vars_under(&policy.vars, "encoder.");
        if vars.is_empty() {
            return Err(LearnerError::Batch(
                "the policy has no history encoder".into(),
            ));
        }
        let opt = AdamW::new(
            vars,
            ParamsAdamW {
                lr: config.learning_rate,
                weight_decay: 0.0,
                ..Default::default()
            },
        )?;
        Ok(EncoderTrainer {
            config,
            opt,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x0065_6e63_6f64_6572),
            replay: VecDeque::new(),
        })
    }

    /// Rows (fresh batch included) the replay holds now.
    pub fn replay_rows(&self) -> usize {
        self.replay.iter().map(|r| r.rows).sum()
    }

    /// Scores the batch's latents, then takes the steps; returns the figures. `physics_at` is
    /// where z starts in the critic row (its σ there gives the raw units).
    pub fn update(
        &mut self,
        policy: &Policy,
        b: &EncoderBatch,
        physics_at: usize,
    ) -> Result<EncoderStats, LearnerError> {
        let enc = encoder_of(policy)?;
        let (hd, p) = (enc.shape.history_dim(), enc.shape.latent);
        let rows = b.targets.len() / p.max(1);
        if rows == 0 || b.histories.len() != rows * hd || b.latents.len() != rows * p {
            return Err(LearnerError::Batch(format!(
                "encoder batch: {} history, {} latent and {} target values",
                b.histories.len(),
                b.latents.len(),
                b.targets.len()
            )));
        }
        let fields = field_errors(&policy.critic_norm, physics_at, &b.latents, &b.targets, p);
        let loss = if self.config.replay == 0 {
            self.fresh_steps(policy, b, hd, p)?
        } else {
            self.replay_steps(policy, b, physics_at, hd, p)?
        };
        Ok(EncoderStats { loss, fields })
    }

    /// `epochs` passes over the fresh batch in `minibatches` shuffled parts; L_enc of the last
    /// pass.
    fn fresh_steps(
        &mut self,
        policy: &Policy,
        b: &EncoderBatch,
        hd: usize,
        p: usize,
    ) -> Result<f64, LearnerError> {
        let rows = b.targets.len() / p;
        let mut h = b.histories.clone();
        policy.history_norm.normalize(&mut h);
        let mb = rows.div_ceil(self.config.minibatches).max(1);
        let mut order: Vec<usize> = (0..rows).collect();
        let mut loss = 0.0;
        for _ in 0..self.config.epochs {
            order.shuffle(&mut self.rng);
            let (mut sum, mut count) = (0.0, 0usize);
            for idx in order.chunks(mb) {
                let pick = |v: &[f32], w: usize| -> Vec<f32> {
                    idx.iter()
                        .flat_map(|&i| v[i * w..(i + 1) * w].iter().copied())
                        .collect()
                };
                sum += self.step(policy, pick(&h, hd), pick(&b.targets, p), idx.len())?;
                count += 1;
            }
            loss = sum / count.max(1) as f64;
        }
        Ok(loss)
    }

    /// The same number of steps and rows per step as [`Self::fresh_steps`], each minibatch
    /// drawn without replacement from the fresh batch and the kept ones; the fresh batch goes
    /// into the replay (raw: z back through the critic's normalizer) and the oldest beyond
    /// `replay` leaves it. L_enc of the last `minibatches` steps.
    fn replay_steps(
        &mut self,
        policy: &Policy,
        b: &EncoderBatch,
        physics_at: usize,
        hd: usize,
        p: usize,
    ) -> Result<f64, LearnerError> {
        let rows = b.targets.len() / p;
        let norm = &policy.critic_norm;
        let (mean, sd): (Vec<f64>, Vec<f64>) = (0..p)
            .map(|i| {
                let m = norm.mean.get(physics_at + i).copied().unwrap_or(0.0);
                let v = norm.var.get(physics_at + i).copied().unwrap_or(1.0);
                (m, v.sqrt() + vms_policy::Normalizer::EPS)
            })
            .unzip();
        let physics: Vec<f32> = b
            .targets
            .chunks_exact(p)
            .flat_map(|r| {
                r.iter()
                    .enumerate()
                    .map(|(i, &z)| (z as f64 * sd[i] + mean[i]) as f32)
                    .collect::<Vec<_>>()
            })
            .collect();
        self.replay.push_back(Replayed {
            rows,
            histories: b.histories.clone(),
            physics,
        });
        while self.replay.len() > self.config.replay + 1 {
            self.replay.pop_front();
        }
        // (batch, row) of every pooled row.
        let pool: Vec<(usize, usize)> = self
            .replay
            .iter()
            .enumerate()
            .flat_map(|(k, r)| (0..r.rows).map(move |i| (k, i)))
            .collect();
        let mb = rows
            .div_ceil(self.config.minibatches)
            .max(1)
            .min(pool.len());
        let steps = self.config.epochs * self.config.minibatches;
        let (mut sum, mut count) = (0.0, 0usize);
        for s in 0..steps {
            let picked = rand::seq::index::sample(&mut self.rng, pool.len(), mb);
            let mut h = Vec::with_capacity(mb * hd);
            let mut z = Vec::with_capacity(mb * p);
            for j in picked.iter() {
                let (k, i) = pool[j];
                let r = &self.replay[k];
                h.extend_from_slice(&r.histories[i * hd..(i + 1) * hd]);
                z.extend(
                    r.physics[i * p..(i + 1) * p]
                        .iter()
                        .enumerate()
                        .map(|(c, &x)| {
                            (((x as f64 - mean[c]) / sd[c]).clamp(-norm.clip, norm.clip)) as f32
                        }),
                );
            }
            policy.history_norm.normalize(&mut h);
            let l = self.step(policy, h, z, mb)?;
            if s + self.config.minibatches >= steps {
                sum += l;
                count += 1;
            }
        }
        Ok(sum / count.max(1) as f64)
    }

    /// One Adam step on L_enc of `n` normalized histories and targets; the loss before it.
    fn step(
        &mut self,
        policy: &Policy,
        h: Vec<f32>,
        z: Vec<f32>,
        n: usize,
    ) -> Result<f64, LearnerError> {
        let enc = encoder_of(policy)?;
        let (hd, p) = (enc.shape.history_dim(), enc.shape.latent);
        let dev = policy.device().clone();
        let x = Tensor::from_vec(h, (n, hd), &dev)?;
        let y = Tensor::from_vec(z, (n, p), &dev)?;
        let l = (enc.forward(&x)? - y)?.sqr()?.mean_all()?;
        let grads = l.backward()?;
        self.opt.step(&grads)?;
        Ok(l.to_scalar::<f32>()? as f64)
    }
}

/// The policy's history encoder, or the error that it has none.
fn encoder_of(policy: &Policy) -> Result<&vms_policy::HistoryEncoder, LearnerError> {
    policy
        .encoder
        .as_ref()
        .ok_or_else(|| LearnerError::Batch("the policy has no history encoder".into()))
}

/// Per physics field, the error of `latents` and of the batch-mean constant against `targets`
/// (rows × p, under the critic's normalizer `norm`, z at `offset` of its rows), also in raw
/// units (× the normalizer's σ + ε).
pub fn field_errors(
    norm: &vms_policy::Normalizer,
    offset: usize,
    latents: &[f32],
    targets: &[f32],
    p: usize,
) -> Vec<FieldError> {
    let rows = targets.len() / p.max(1);
    let n = rows.max(1) as f64;
    let mut mean = vec![0.0f64; p];
    for r in targets.chunks_exact(p) {
        for (m, &y) in mean.iter_mut().zip(r) {
            *m += y as f64 / n;
        }
    }
    let scale: Vec<f64> = (0..p)
        .map(|i| {
            let v = norm.var.get(offset + i).copied().unwrap_or(1.0);
            v.sqrt() + vms_policy::Normalizer::EPS
        })
        .collect();
    let (mut se, mut sc, mut re, mut rc) = (vec![0.0; p], vec![0.0; p], vec![0.0; p], vec![0.0; p]);
    for (zr, yr) in latents.chunks_exact(p).zip(targets.chunks_exact(p)) {
        for i in 0..p {
            let e = (zr[i] - yr[i]) as f64;
            let c = mean[i] - yr[i] as f64;
            se[i] += e * e;
            sc[i] += c * c;
            re[i] += (e * scale[i]).powi(2);
            rc[i] += (c * scale[i]).powi(2);
        }
    }
    let layout = physics_layout(p);
    layout
        .iter()
        .map(|(name, at, dim)| {
            let sum = |v: &[f64]| v[*at..at + dim].iter().sum::<f64>() / (n * *dim as f64);
            FieldError {
                name: name.to_string(),
                mse: sum(&se),
                constant_mse: sum(&sc),
                rmse: sum(&re).sqrt(),
                constant_rmse: sum(&rc).sqrt(),
            }
        })
        .collect()
}

/// (name, offset, dim) of each physics field in z ([μ, Δm, k_τ, Δq₀], the privileged layout's
/// first fields; all of z as one field where `p` is not the G1's 2 + 2 · 23).
fn physics_layout(p: usize) -> Vec<(&'static str, usize, usize)> {
    let fields = physics_fields();
    if fields.last().map(|(_, at, d)| at + d) != Some(p) {
        return vec![("physics", 0, p)];
    }
    fields
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, StandardNormal};
    use vms_policy::{ActorConfig, EncoderShape, PolicyShape};

    /// A policy whose encoder reads K = 4 steps of F = 3 features into |ẑ| = 2.
    fn policy() -> Policy {
        seeded_policy(0)
    }

    /// The small encoder policy, its networks drawn from `seed`.
    fn seeded_policy(seed: u64) -> Policy {
        let shape = PolicyShape {
            actor: ActorConfig {
                kind: vms_config::ActorKind::Mlp,
                ..ActorConfig::default()
            },
            critic_hidden: vec![8],
            actor_dim: 5,
            critic_dim: 4,
            action_dim: 2,
            encoder: Some(EncoderShape {
                config: EncoderConfig {
                    enabled: true,
                    channels: 16,
                    kernel: 2,
                    stride: 1,
                    learning_rate: 3e-3,
                    ..EncoderConfig::default()
                },
                steps: 4,
                features: 3,
                latent: 2,
                offset: 5,
            }),
        };
        Policy::seeded(shape, candle_core::Device::Cpu, seed).unwrap()
    }

    /// Histories with a hidden physics: z₀ scales feature 0 at every step, z₁ is the drift of
    /// feature 1 over time.
    fn batch(policy: &Policy, rows: usize, rng: &mut ChaCha8Rng) -> EncoderBatch {
        let mut b = EncoderBatch::default();
        for _ in 0..rows {
            let z: [f32; 2] = [StandardNormal.sample(rng), StandardNormal.sample(rng)];
            for k in 0..4 {
                let noise: f32 = StandardNormal.sample(rng);
                b.histories
                    .extend([z[0] * (1.0 + noise * 0.1), z[1] * k as f32, noise]);
            }
            b.targets.extend(z);
        }
        b.latents = policy.latents(&b.histories, rows).unwrap();
        b
    }

    #[test]
    fn the_encoder_learns_the_hidden_physics_and_beats_the_constant() {
        let p = policy();
        let mut trainer =
            EncoderTrainer::new(&p, p.shape.encoder.clone().unwrap().config, 3).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let first = trainer.update(&p, &batch(&p, 256, &mut rng), 0).unwrap();
        assert_eq!(first.fields.len(), 1);
        assert!(first.fields[0].relative() > 0.5, "{:?}", first.fields);
        let mut last = first.clone();
        for _ in 0..150 {
            last = trainer.update(&p, &batch(&p, 256, &mut rng), 0).unwrap();
        }
        // Scored on a fresh batch before its own steps: a held-out figure.
        let f = &last.fields[0];
        assert!(f.relative() < 0.1, "{f:?}");
        assert!(f.rmse < f.constant_rmse, "{f:?}");
        assert!(
            last.loss < first.loss / 5.0,
            "{} → {}",
            first.loss,
            last.loss
        );
    }

    /// A batch of `rows` histories with only `draws` distinct physics, as an iteration of
    /// envs whose physics is drawn once per episode.
    fn few_draws(policy: &Policy, rows: usize, draws: usize, rng: &mut ChaCha8Rng) -> EncoderBatch {
        let zs: Vec<[f32; 2]> = (0..draws)
            .map(|_| [StandardNormal.sample(rng), StandardNormal.sample(rng)])
            .collect();
        let mut b = EncoderBatch::default();
        for r in 0..rows {
            let z = zs[r % draws];
            // A nuisance of the row's own (its pose, say) that hides z₀ unless it is subtracted.
            let u: f32 = StandardNormal.sample(rng);
            for k in 0..4 {
                let noise: f32 = StandardNormal.sample(rng);
                b.histories
                    .extend([0.3 * z[0] + u, z[1] * k as f32, u + 0.01 * noise]);
            }
            b.targets.extend(z);
        }
        b.latents = policy.latents(&b.histories, rows).unwrap();
        b
    }

    const DRAWS: usize = 1;

    /// E's relative error on fresh many-draw batches (scored, not trained on), averaged over
    /// the last 10 of `iterations` batches of `DRAWS` draws each, for networks and data drawn
    /// from `seed`; the rows its replay then holds.
    fn after_few_draw_batches(replay: usize, iterations: usize, seed: u64) -> (f64, usize) {
        let p = seeded_policy(seed);
        let config = EncoderConfig {
            replay,
            ..p.shape.encoder.clone().unwrap().config
        };
        let mut trainer = EncoderTrainer::new(&p, config, 3 + seed).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1 + seed);
        let mut held_out = 0.0;
        for it in 0..iterations {
            trainer
                .update(&p, &few_draws(&p, 256, DRAWS, &mut rng), 0)
                .unwrap();
            if it + 10 >= iterations {
                let t = few_draws(&p, 1024, 1024, &mut rng);
                held_out +=
                    field_errors(&p.critic_norm, 0, &t.latents, &t.targets, 2)[0].relative() / 10.0;
            }
        }
        (held_out, trainer.replay_rows())
    }

    /// Over four seeds (networks, data and minibatches), since one initialization can make
    /// either figure lucky: the replay's mean error is small and it at least halves the error of
    /// fresh batches only at every seed.
    #[test]
    fn a_replay_of_past_batches_learns_what_few_draws_per_batch_do_not() {
        let mut mean = 0.0;
        for seed in 0..4 {
            let (without, kept) = after_few_draw_batches(0, 120, seed);
            assert_eq!(kept, 0);
            let (with, kept) = after_few_draw_batches(30, 120, seed);
            // The fresh batch and 30 past ones.
            assert_eq!(kept, 31 * 256);
            eprintln!("seed {seed}: relative mse after 120 batches of one draw each: {without:.3} fresh only, {with:.3} with a replay of 30");
            assert!(with < 0.5 * without, "seed {seed}: {with} vs {without}");
            mean += with / 4.0;
        }
        assert!(mean < 0.1, "{mean}");
    }

    #[test]
    fn field_errors_split_the_g1_physics_and_use_raw_units() {
        let p = 2 + 2 * vms_config::G1_DOF;
        let mut norm = vms_policy::Normalizer::new(p);
        norm.var = vec![4.0; p]; // σ = 2
        let targets: Vec<f32> = (0..2 * p).map(|i| if i < p { 1.0 } else { -1.0 }).collect();
        let latents = vec![0.5f32; 2 * p];
        let f = field_errors(&norm, 0, &latents, &targets, p);
        let names: Vec<&str> = f.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(names, vms_config::obs::PHYSICS_FIELDS);
        for x in &f {
            // Errors 0.5 and 1.5 → mse 1.25; the mean 0 is off by 1 → 1.
            assert!((x.mse - 1.25).abs() < 1e-9, "{x:?}");
            assert!((x.constant_mse - 1.0).abs() < 1e-9, "{x:?}");
            assert!((x.rmse - 1.25f64.sqrt() * 2.01).abs() < 1e-6, "{x:?}");
        }
    }
}
