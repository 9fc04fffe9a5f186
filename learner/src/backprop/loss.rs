//! The PPO loss of one minibatch on the outputs of the networks (μ, log σ, V) and its gradient,
//! the same quantities as `ppo::{surrogate_loss, value_loss, gaussian_kl}` and the Gaussian head
//! compute with candle (`vms_policy::GaussianActor`):
//!
//! log π = −½ Σ_a ((a − μ)/σ)² − Σ_a log σ − ½ A log 2π,  ρ = exp(log π − log π_old),
//! L = −mean(min(ρ Â, clip(ρ) Â)) + c_V mean(max((V − R)², (V_old + clip(V − V_old) − R)²))
//!     − c_H Σ_a (log σ + ½ log 2πe) + c_im mean(‖μ − a_ref‖² / A),
//! with log σ clamped to [LOG_STD_MIN, LOG_STD_MAX] (the last, imitation term only with c_im > 0).

use vms_policy::actor::{LOG_STD_MAX, LOG_STD_MIN};

/// The minibatch's rows of the rollout (row-major, A = action dim).
#[derive(Debug, Default)]
pub struct Targets {
    pub actions: Vec<f32>,
    pub mu_old: Vec<f32>,
    pub sigma_old: Vec<f32>,
    pub log_prob_old: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    pub values_old: Vec<f32>,
    /// a_ref, the imitation term's labels (rows × A; read only with c_im > 0).
    pub reference_actions: Vec<f32>,
    /// Per row, whether its KL counts (empty: every row's does; see `RolloutStorage::kl_rows`).
    pub kl_mask: Vec<bool>,
}

/// Coefficients of the loss.
#[derive(Debug, Clone, Copy)]
pub struct LossConfig {
    pub clip: f32,
    pub value_coef: f32,
    pub entropy_coef: f32,
    pub clip_value_loss: bool,
    /// c_im (0: no imitation term).
    pub imitation_coef: f32,
}

/// Loss terms of one minibatch (before the step).
#[derive(Debug, Clone, Copy, Default)]
pub struct LossStats {
    pub surrogate: f64,
    pub value: f64,
    pub entropy: f64,
    pub kl: f64,
    /// Fraction of the behaviour policy's own rows (all rows without mirrors) whose ratio lies
    /// outside [1 − ε, 1 + ε].
    pub clip_fraction: f64,
    /// The same over the mirrored rows of a symmetry-augmented batch (0 without them).
    pub clip_fraction_mirror: f64,
    /// mean(‖μ − a_ref‖² / A) (0 without the imitation term).
    pub imitation: f64,
}

/// Computes the loss terms and writes dL/dμ (rows × A), dL/dlog σ (A) and dL/dV (rows).
#[allow(clippy::too_many_arguments)]
pub fn ppo_loss(
    mu: &[f32],
    log_std: &[f32],
    values: &[f32],
    t: &Targets,
    cfg: LossConfig,
    d_mu: &mut [f32],
    d_log_std: &mut [f32],
    d_values: &mut [f32],
) -> LossStats {
    let a_dim = log_std.len();
    let rows = values.len();
    let inv_b = 1.0 / rows as f32;
    let ls: Vec<f32> = log_std
        .iter()
        .map(|&l| l.clamp(LOG_STD_MIN as f32, LOG_STD_MAX as f32))
        .collect();
    let sigma: Vec<f32> = ls.iter().map(|l| l.exp()).collect();
    let log_norm: f32 =
        ls.iter().sum::<f32>() + 0.5 * a_dim as f32 * (2.0 * std::f32::consts::PI).ln();
    let mut st = LossStats::default();
    let mut kl_count = 0usize;
    let mut d_ls = vec![0.0f64; a_dim];
    let (eps, lo, hi) = (cfg.clip, 1.0 - cfg.clip, 1.0 + cfg.clip);
    for r in 0..rows {
        let row = r * a_dim..(r + 1) * a_dim;
        let (mu_r, act) = (&mu[row.clone()], &t.actions[row.clone()]);
        let (mo, so) = (&t.mu_old[row.clone()], &t.sigma_old[row.clone()]);
        let mut quad = 0.0f32;
        let mut kl = 0.0f32;
        for a in 0..a_dim {
            let z = (act[a] - mu_r[a]) / sigma[a];
            quad += z * z;
            let dm = mo[a] - mu_r[a];
            kl += (sigma[a] / so[a]).ln() + (so[a] * so[a] + dm * dm) / (2.0 * sigma[a] * sigma[a])
                - 0.5;
        }
        let own = t.kl_mask.is_empty() || t.kl_mask[r];
        if own {
            st.kl += kl as f64;
            kl_count += 1;
        }
        let log_prob = -0.5 * quad - log_norm;
        let ratio = (log_prob - t.log_prob_old[r]).exp();
        let adv = t.advantages[r];
        let clipped = ratio.clamp(lo, hi);
        let (un, cl) = (ratio * adv, clipped * adv);
        st.surrogate -= un.min(cl) as f64;
        if (ratio - 1.0).abs() > eps {
            if own {
                st.clip_fraction += 1.0;
            } else {
                st.clip_fraction_mirror += 1.0;
            }
        }
        // d(min(ρÂ, clip(ρ)Â))/dρ: Â on the unclipped branch (or a tie), 0 once clipped.
        let dmin_dratio = if un <= cl || (lo..=hi).contains(&ratio) {
            adv
        } else {
            0.0
        };
        let d_log_prob = -inv_b * dmin_dratio * ratio;
        for a in 0..a_dim {
            let diff = act[a] - mu_r[a];
            let var = sigma[a] * sigma[a];
            d_mu[r * a_dim + a] = d_log_prob * diff / var;
            d_ls[a] += (d_log_prob * (diff * diff / var - 1.0)) as f64;
        }
        if cfg.imitation_coef > 0.0 {
            let reference = &t.reference_actions[row.clone()];
            let w = cfg.imitation_coef * inv_b / a_dim as f32;
            let mut sq = 0.0f32;
            for a in 0..a_dim {
                let e = mu_r[a] - reference[a];
                sq += e * e;
                d_mu[r * a_dim + a] += 2.0 * w * e;
            }
            st.imitation += (sq / a_dim as f32) as f64;
        }
        // Value loss.
        let (v, ret, v_old) = (values[r], t.returns[r], t.values_old[r]);
        let plain = (v - ret) * (v - ret);
        let mut dv = 2.0 * (v - ret);
        let mut lv = plain;
        if cfg.clip_value_loss {
            let delta = v - v_old;
            let vc = v_old + delta.clamp(-eps, eps);
            let clipped = (vc - ret) * (vc - ret);
            if clipped > plain {
                lv = clipped;
                dv = if delta.abs() < eps {
                    2.0 * (vc - ret)
                } else {
                    0.0
                };
            }
        }
        st.value += lv as f64;
        d_values[r] = cfg.value_coef * inv_b * dv;
    }
    let entropy = ls.iter().sum::<f32>()
        + 0.5 * a_dim as f32 * (2.0 * std::f32::consts::PI * std::f32::consts::E).ln();
    for a in 0..a_dim {
        let inside = (LOG_STD_MIN as f32..=LOG_STD_MAX as f32).contains(&log_std[a]);
        d_log_std[a] = if inside {
            (d_ls[a] - cfg.entropy_coef as f64) as f32
        } else {
            0.0
        };
    }
    st.surrogate /= rows as f64;
    st.value /= rows as f64;
    st.kl /= kl_count.max(1) as f64;
    st.clip_fraction /= kl_count.max(1) as f64;
    st.clip_fraction_mirror /= (rows - kl_count).max(1) as f64;
    st.imitation /= rows as f64;
    st.entropy = entropy as f64;
    st
}
