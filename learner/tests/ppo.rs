//! PPO math on tiny hand-computed batches, and a bandit that PPO must solve.

use candle_core::{Device, Tensor};
use vms_learner::ppo::{adaptive_learning_rate, gaussian_kl, surrogate_loss, value_loss};
use vms_learner::{gae, Ppo, PpoConfig, RolloutStorage, Schedule};
use vms_policy::{ActorConfig, ActorKind};

#[test]
fn gae_by_hand() {
    // 3 steps, 1 env, γ = 0.9, λ = 0.8; an episode ends at step 1.
    let r = [1.0, 2.0, 3.0];
    let v = [0.5, 1.0, 1.5];
    let d = [false, true, false];
    let (adv, ret) = gae(&r, &v, &d, &[2.0], 0.9, 0.8);
    let d2 = 3.0 + 0.9 * 2.0 - 1.5; // δ_2 = 3.3
    let d1 = 2.0 - 1.0; // δ_1 = 1.0 (done: no bootstrap)
    let d0 = 1.0 + 0.9 * 1.0 - 0.5; // δ_0 = 1.4
    let a2 = d2;
    let a1 = d1;
    let a0 = d0 + 0.9 * 0.8 * a1;
    for (got, want) in adv.iter().zip([a0, a1, a2]) {
        assert!((got - want as f32).abs() < 1e-6, "{adv:?}");
    }
    assert!((ret[0] - (a0 as f32 + 0.5)).abs() < 1e-6);
    // two envs interleaved by step
    let (adv2, _) = gae(
        &[1.0, 0.0, 1.0, 0.0],
        &[0.0; 4],
        &[false; 4],
        &[0.0, 0.0],
        0.5,
        1.0,
    );
    assert_eq!(adv2, vec![1.5, 0.0, 1.0, 0.0]);
}

fn t(v: &[f32]) -> Tensor {
    Tensor::from_slice(v, v.len(), &Device::Cpu).unwrap()
}

#[test]
fn ratio_clipping_by_hand() {
    // ρ = [0.5, 1.0, 1.5], Â = [1, −1, 1], ε = 0.2
    // min(ρÂ, clip(ρ)Â) = [min(0.5, 0.8)=0.5, min(−1, −1)=−1, min(1.5, 1.2)=1.2] → L = −(0.7)/3
    let l = surrogate_loss(&t(&[0.5, 1.0, 1.5]), &t(&[1.0, -1.0, 1.0]), 0.2)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!((l - (-0.7 / 3.0)).abs() < 1e-6, "{l}");
    // negative advantage with ρ below 1 − ε: the clipped (larger-magnitude) loss is taken
    let l = surrogate_loss(&t(&[0.5]), &t(&[-1.0]), 0.2)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!((l - 0.8).abs() < 1e-6, "{l}");
}

#[test]
fn value_clipping_by_hand() {
    // V = 2, V_old = 1, R = 3, ε = 0.2: clipped V = 1.2 → max((2−3)², (1.2−3)²) = 3.24
    let l = value_loss(&t(&[2.0]), &t(&[1.0]), &t(&[3.0]), Some(0.2))
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!((l - 3.24).abs() < 1e-5, "{l}");
    let l = value_loss(&t(&[2.0]), &t(&[1.0]), &t(&[3.0]), None)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!((l - 1.0).abs() < 1e-6);
    // when the clipped value is better, the unclipped error still bounds the loss from below
    let l = value_loss(&t(&[2.0]), &t(&[1.0]), &t(&[1.1]), Some(0.2))
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!((l - 0.81).abs() < 1e-5, "{l}");
}

#[test]
fn adaptive_kl_rule_and_gaussian_kl() {
    assert!((adaptive_learning_rate(1e-3, 0.03, 0.01) - 1e-3 / 1.5).abs() < 1e-12);
    assert!((adaptive_learning_rate(1e-3, 0.001, 0.01) - 1.5e-3).abs() < 1e-12);
    assert_eq!(adaptive_learning_rate(1e-3, 0.01, 0.01), 1e-3);
    assert_eq!(adaptive_learning_rate(1e-5, 1.0, 0.01), 1e-5);
    assert_eq!(adaptive_learning_rate(1e-2, 1e-6, 0.01), 1e-2);
    let m = |v: &[f32]| Tensor::from_slice(v, (1, v.len()), &Device::Cpu).unwrap();
    // KL(N(0,1) ‖ N(1,2)) = ln 2 + (1 + 1)/8 − ½
    let kl = gaussian_kl(&m(&[0.0]), &m(&[1.0]), &m(&[1.0]), &m(&[2.0]))
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!((kl as f64 - (2f64.ln() + 0.25 - 0.5)).abs() < 1e-6, "{kl}");
}

#[test]
fn ppo_solves_a_bandit() {
    // One-step episodes; reward −‖a − a*‖². PPO must move the mean toward a* and raise the reward.
    let target = [0.5f32, -0.3];
    let cfg = ActorConfig {
        kind: ActorKind::Mlp,
        expert_hidden: vec![16],
        feature_dim: 8,
        router_hidden: vec![8],
        head_hidden: vec![8],
        experts: 2,
        init_std: 0.5,
        output_init_scale: 1.0,
    };
    let pcfg = PpoConfig {
        critic_hidden: vec![16],
        learning_rate: 3e-3,
        schedule: Schedule::Fixed,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(&cfg, 3, 3, 2, pcfg, 0).unwrap();
    let (steps, envs) = (8, 32);
    let obs: Vec<f32> = (0..envs).flat_map(|_| [1.0f32, 0.0, -1.0]).collect();
    let mut mean_rewards = Vec::new();
    for _ in 0..40 {
        let mut s = RolloutStorage::new(steps, envs, 3, 3, 2);
        for _ in 0..steps {
            let sampled = ppo.act(&obs, envs).unwrap();
            let (a, lp, mu, sd) = (
                sampled.actions,
                sampled.log_probs,
                sampled.means,
                sampled.stds,
            );
            let v = ppo.values(&obs, envs).unwrap();
            let r: Vec<f32> = a
                .chunks(2)
                .map(|x| -((x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2)))
                .collect();
            s.actor_obs.extend(&obs);
            s.critic_obs.extend(&obs);
            s.actions.extend(a);
            s.log_probs.extend(lp);
            s.means.extend(mu);
            s.stds.extend(sd);
            s.values.extend(v);
            s.rewards.extend(&r);
            s.dones.extend(std::iter::repeat_n(true, envs));
        }
        s.compute_returns(&vec![0.0; envs], 0.99, 0.95);
        mean_rewards.push(s.rewards.iter().sum::<f32>() / s.len() as f32);
        let st = ppo.update(&s).unwrap();
        assert!(st.kl.is_finite() && st.value_loss.is_finite());
    }
    let first: f32 = mean_rewards[..5].iter().sum::<f32>() / 5.0;
    let last: f32 = mean_rewards[35..].iter().sum::<f32>() / 5.0;
    assert!(last > first + 0.1, "reward {first} → {last}");
    let x = Tensor::from_slice(&[1.0f32, 0.0, -1.0], (1, 3), &Device::Cpu).unwrap();
    let mu = ppo
        .policy
        .actor
        .mean(&x)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    assert!(
        (mu[0] - target[0]).abs() < 0.15 && (mu[1] - target[1]).abs() < 0.15,
        "mean {mu:?}"
    );
}
