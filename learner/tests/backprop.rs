//! The fused CPU update (`vms_learner::backprop`) computes the gradients candle's autodiff computes,
//! for every actor architecture and for the layouts its strided buffers must handle.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vms_learner::{Backend, Ppo, PpoConfig, RolloutStorage};
use vms_policy::{ActorConfig, ActorKind};

const ACTOR_IN: usize = 19;
const CRITIC_IN: usize = 23;
const ACTIONS: usize = 5;

fn storage(rows: usize, seed: u64) -> RolloutStorage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut r = |n: usize, scale: f32| -> Vec<f32> {
        (0..n)
            .map(|_| rng.random_range(-1.0..1.0f32) * scale)
            .collect()
    };
    let mut s = RolloutStorage::new(rows, 1, ACTOR_IN, CRITIC_IN, ACTIONS);
    s.actor_obs = r(rows * ACTOR_IN, 2.0);
    s.critic_obs = r(rows * CRITIC_IN, 2.0);
    s.actions = r(rows * ACTIONS, 1.5);
    s.means = r(rows * ACTIONS, 1.0);
    s.stds = r(rows * ACTIONS, 0.3).iter().map(|x| 0.8 + x).collect();
    // Old log-probabilities near the current ones, so that some ratios are clipped and some not.
    s.log_probs = r(rows, 1.0).iter().map(|x| x - 8.0).collect();
    s.values = r(rows, 1.0);
    s.rewards = r(rows, 1.0);
    s.dones = (0..rows).map(|i| i % 7 == 0).collect();
    s.compute_returns(&[0.0], 0.9, 0.9);
    s.reference_actions = r(rows * ACTIONS, 2.0);
    s
}

fn norm(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64 * x as f64).sum::<f64>().sqrt()
}

fn check(actor: ActorConfig, clip_value_loss: bool) {
    check_with(actor, clip_value_loss, 0.0);
}

/// Fused against autodiff gradients with the imitation weight c_im.
fn check_with(actor: ActorConfig, clip_value_loss: bool, imitation_coef: f64) {
    let config = PpoConfig {
        critic_hidden: vec![16, 8],
        clip_value_loss,
        backend: Backend::Autodiff,
        imitation_coef,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(&actor, ACTOR_IN, CRITIC_IN, ACTIONS, config, 3).unwrap();
    assert_eq!(ppo.imitation_coef, imitation_coef);
    let s = storage(64, 11);
    let chunk: Vec<usize> = (0..64).rev().step_by(2).collect();
    let want = ppo
        .minibatch_gradients(&s, &chunk, Backend::Autodiff)
        .unwrap();
    let mut got = ppo.minibatch_gradients(&s, &chunk, Backend::Fused).unwrap();
    got.sort_by(|a, b| a.0.cmp(&b.0));
    let names = |v: &[(String, Vec<f32>)]| v.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&got), names(&want), "{actor:?}");
    for ((name, g), (_, w)) in got.iter().zip(&want) {
        let diff: Vec<f32> = g.iter().zip(w).map(|(a, b)| a - b).collect();
        assert!(norm(w) > 0.0, "{name}: zero reference gradient ({actor:?})");
        assert!(
            norm(&diff) <= 1e-4 * norm(w) + 1e-7,
            "{name}: |fused − autodiff| = {:.3e}, |autodiff| = {:.3e} ({actor:?})",
            norm(&diff),
            norm(w)
        );
    }
}

fn small(kind: ActorKind) -> ActorConfig {
    ActorConfig {
        kind,
        experts: 3,
        expert_hidden: vec![12],
        feature_dim: 6,
        router_hidden: vec![7],
        head_hidden: vec![9],
        init_std: 0.7,
        ..ActorConfig::default()
    }
}

#[test]
fn fused_gradients_equal_autodiff_for_omoe_moe_and_mlp() {
    for kind in [ActorKind::Omoe, ActorKind::Moe, ActorKind::Mlp] {
        check(small(kind), true);
        check(small(kind), false);
    }
}

#[test]
fn fused_gradients_equal_autodiff_with_the_imitation_term() {
    for kind in [ActorKind::Omoe, ActorKind::Moe, ActorKind::Mlp] {
        check_with(small(kind), true, 1.5);
    }
    // The term changes the actor's gradient (and only the actor's); one instance, as the
    // initial weights are random.
    let config = PpoConfig {
        critic_hidden: vec![16, 8],
        imitation_coef: 1.0,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(
        &small(ActorKind::Omoe),
        ACTOR_IN,
        CRITIC_IN,
        ACTIONS,
        config,
        3,
    )
    .unwrap();
    let s = storage(32, 2);
    let chunk: Vec<usize> = (0..32).collect();
    let mut grads = |c: f64| {
        ppo.imitation_coef = c;
        ppo.minibatch_gradients(&s, &chunk, Backend::Fused).unwrap()
    };
    let (off, on) = (grads(0.0), grads(1.0));
    let changed = |prefix: &str| {
        off.iter().zip(&on).any(|((n, a), (_, b))| {
            n.starts_with(prefix) && a.iter().zip(b).any(|(x, y)| (x - y).abs() > 1e-6)
        })
    };
    assert!(changed("actor."));
    assert!(!changed("critic."));
}

/// With zero advantages the surrogate has no gradient: the imitation term alone moves the
/// actor's mean, and it moves it toward a_ref.
#[test]
fn the_imitation_term_pulls_the_mean_toward_the_reference_action() {
    let mut s = storage(64, 8);
    s.advantages = vec![0.0; 64];
    for backend in [Backend::Fused, Backend::Autodiff] {
        let config = PpoConfig {
            critic_hidden: vec![16, 8],
            epochs: 4,
            minibatches: 2,
            learning_rate: 1e-2,
            schedule: vms_learner::Schedule::Fixed,
            imitation_coef: 1.0,
            backend,
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(
            &small(ActorKind::Mlp),
            ACTOR_IN,
            CRITIC_IN,
            ACTIONS,
            config,
            3,
        )
        .unwrap();
        let first = ppo.update(&s).unwrap();
        assert_eq!(first.imitation_coef, 1.0);
        let mut last = first;
        for _ in 0..10 {
            last = ppo.update(&s).unwrap();
        }
        assert!(
            last.imitation_loss < 0.5 * first.imitation_loss,
            "{backend:?}: {} → {}",
            first.imitation_loss,
            last.imitation_loss
        );
        // Without the term the update reports none.
        ppo.imitation_coef = 0.0;
        let off = ppo.update(&s).unwrap();
        assert_eq!(off.imitation_loss, 0.0);
    }
    // The adaptive rule is suspended while the term is on: the mean moves far (KL ≫ 2 KL*)
    // and the rate stays the configured one; without the term the same KL cuts it.
    let config = PpoConfig {
        critic_hidden: vec![16, 8],
        learning_rate: 1e-2,
        desired_kl: 1e-4,
        imitation_coef: 1.0,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(
        &small(ActorKind::Mlp),
        ACTOR_IN,
        CRITIC_IN,
        ACTIONS,
        config,
        3,
    )
    .unwrap();
    let on = ppo.update(&s).unwrap();
    assert!(on.kl > 2e-4, "{}", on.kl);
    assert_eq!(on.learning_rate, 1e-2);
    ppo.imitation_coef = 0.0;
    assert!(ppo.update(&s).unwrap().learning_rate < 1e-2);
}

#[test]
fn fused_gradients_equal_autodiff_for_every_mixture_layout() {
    for kind in [ActorKind::Omoe, ActorKind::Moe] {
        // Experts and router without hidden layers: features and logits are column blocks of
        // the first layer's buffer.
        check(
            ActorConfig {
                expert_hidden: vec![],
                router_hidden: vec![],
                head_hidden: vec![],
                ..small(kind)
            },
            true,
        );
        // Deeper experts, router and head.
        check(
            ActorConfig {
                expert_hidden: vec![10, 8],
                router_hidden: vec![6, 5],
                head_hidden: vec![8, 7],
                ..small(kind)
            },
            true,
        );
    }
}

#[test]
fn fused_and_autodiff_updates_agree_on_the_statistics_and_move_the_same_way() {
    let actor = small(ActorKind::Omoe);
    let s = storage(64, 5);
    let run = |backend| {
        let config = PpoConfig {
            critic_hidden: vec![16, 8],
            epochs: 1,
            minibatches: 1,
            backend,
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(&actor, ACTOR_IN, CRITIC_IN, ACTIONS, config, 3).unwrap();
        // Same weights for both runs, by name.
        let mut named: Vec<(String, candle_core::Var)> = ppo
            .policy
            .vars
            .data()
            .lock()
            .unwrap()
            .iter()
            .map(|(n, v)| (n.clone(), v.clone()))
            .collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let mut before = Vec::new();
        for (i, (name, var)) in named.iter().enumerate() {
            let n = var.elem_count();
            let v: Vec<f32> = (0..n)
                .map(|k| ((i * 31 + k) as f32 * 0.7).sin() * 0.3)
                .collect();
            var.set(
                &candle_core::Tensor::from_vec(v.clone(), var.shape(), &candle_core::Device::Cpu)
                    .unwrap(),
            )
            .unwrap();
            before.push((name.clone(), var.clone(), v));
        }
        let stats = ppo.update(&s).unwrap();
        (before, stats)
    };
    let (a0, sa) = run(Backend::Autodiff);
    let (f0, sf) = run(Backend::Fused);
    for (x, y) in [
        (sa.surrogate_loss, sf.surrogate_loss),
        (sa.value_loss, sf.value_loss),
        (sa.entropy, sf.entropy),
        (sa.kl, sf.kl),
        (sa.clip_fraction, sf.clip_fraction),
        (sa.grad_norm, sf.grad_norm),
        (sa.learning_rate, sf.learning_rate),
    ] {
        assert!((x - y).abs() <= 1e-4 * x.abs().max(1.0), "{sa:?} vs {sf:?}");
    }
    let steps = |vars: &[(String, candle_core::Var, Vec<f32>)]| -> Vec<(String, f64)> {
        vars.iter()
            .map(|(name, var, b)| {
                let now: Vec<f32> = var.flatten_all().unwrap().to_vec1().unwrap();
                let step: Vec<f32> = now.iter().zip(b).map(|(x, y)| x - y).collect();
                (name.clone(), norm(&step))
            })
            .collect()
    };
    let (sa_steps, sf_steps) = (steps(&a0), steps(&f0));
    for ((n, x), (_, y)) in sa_steps.iter().zip(&sf_steps) {
        assert!(*x > 0.0, "{n} did not move");
        // Adam's first step is ≈ lr·sign(g): equal up to the gradients' rounding.
        assert!(
            (x - y).abs() <= 0.02 * x,
            "{n}: step {x:.4e} (autodiff) vs {y:.4e} (fused)"
        );
    }
}

#[test]
fn a_missing_parameter_is_an_error_naming_it() {
    let config = PpoConfig {
        critic_hidden: vec![16, 8],
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(
        &small(ActorKind::Omoe),
        ACTOR_IN,
        CRITIC_IN,
        ACTIONS,
        config,
        3,
    )
    .unwrap();
    let s = storage(64, 2);
    let removed = ppo
        .policy
        .vars
        .data()
        .lock()
        .unwrap()
        .remove("critic.1.bias")
        .unwrap();
    let err = ppo.update(&s).unwrap_err().to_string();
    assert!(err.contains("critic.1.bias"), "{err}");
    // Put back, the next update runs.
    ppo.policy
        .vars
        .data()
        .lock()
        .unwrap()
        .insert("critic.1.bias".into(), removed);
    assert!(ppo.update(&s).is_ok());
}

/// bf16 products (`ppo.precision = "bf16"`: bf16 operands, f32 accumulation) against f32 on
/// the same minibatch, with inputs wide enough for two inner blocks of the bf16 kernel: every
/// parameter's gradient within 3 % (relative L2 norm) and one update's losses within 2 % —
/// bf16 keeps 8 bits of mantissa, so each product carries a relative error of about 2⁻⁹ that
/// the f32 accumulation averages over the inner dimension. Runs where the CPU has AVX-512 BF16.
#[test]
fn bf16_products_give_the_f32_gradients_and_losses_within_tolerance() {
    if !vms_policy::fused::bf16::available() {
        eprintln!("skipped: this CPU has no AVX-512 BF16 (avx512_bf16); the bf16 path is not built for it");
        return;
    }
    let (a_in, c_in, rows) = (600, 650, 256);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut r = |n: usize, scale: f32| -> Vec<f32> {
        (0..n)
            .map(|_| rng.random_range(-1.0..1.0f32) * scale)
            .collect()
    };
    let mut s = RolloutStorage::new(rows, 1, a_in, c_in, ACTIONS);
    s.actor_obs = r(rows * a_in, 1.0);
    s.critic_obs = r(rows * c_in, 1.0);
    s.actions = r(rows * ACTIONS, 1.5);
    s.means = r(rows * ACTIONS, 1.0);
    s.stds = vec![0.9; rows * ACTIONS];
    s.log_probs = r(rows, 1.0).iter().map(|x| x - 6.0).collect();
    s.values = r(rows, 1.0);
    s.rewards = r(rows, 1.0);
    s.dones = (0..rows).map(|i| i % 7 == 0).collect();
    s.compute_returns(&[0.0], 0.9, 0.9);
    let actor = ActorConfig {
        kind: ActorKind::Omoe,
        experts: 4,
        expert_hidden: vec![128],
        feature_dim: 64,
        router_hidden: vec![64],
        head_hidden: vec![64],
        ..ActorConfig::default()
    };
    let ppo = |precision| {
        let config = PpoConfig {
            critic_hidden: vec![256, 128],
            precision,
            epochs: 1,
            minibatches: 1,
            ..PpoConfig::default()
        };
        Ppo::new(&actor, a_in, c_in, ACTIONS, config, 3).unwrap()
    };
    let (mut f32p, mut bf16p) = (
        ppo(vms_config::PrecisionChoice::Fp32),
        ppo(vms_config::PrecisionChoice::Bf16),
    );
    assert_eq!(bf16p.precision, vms_policy::fused::Precision::Bf16);
    let chunk: Vec<usize> = (0..rows).collect();
    let want = f32p
        .minibatch_gradients(&s, &chunk, Backend::Fused)
        .unwrap();
    let got = bf16p
        .minibatch_gradients(&s, &chunk, Backend::Fused)
        .unwrap();
    let mut worst = (0.0f64, String::new());
    for ((name, g), (_, w)) in got.iter().zip(&want) {
        let diff: Vec<f32> = g.iter().zip(w).map(|(a, b)| a - b).collect();
        let rel = norm(&diff) / norm(w).max(1e-12);
        if rel > worst.0 {
            worst = (rel, name.clone());
        }
        // A bf16 product differs from the f32 one; an f32 one would agree to ~1e-6.
        assert!(rel < 0.03, "{name}: relative gradient error {rel:.2e}");
    }
    assert!(
        worst.0 > 1e-5,
        "the bf16 path computed f32 products ({worst:?})"
    );
    let (a, b) = (f32p.update(&s).unwrap(), bf16p.update(&s).unwrap());
    eprintln!(
        "bf16 against f32: worst gradient {:.2e} ({}); surrogate {:.5} / {:.5}, value {:.5} / {:.5}",
        worst.0, worst.1, a.surrogate_loss, b.surrogate_loss, a.value_loss, b.value_loss
    );
    for (what, x, y) in [
        ("surrogate", a.surrogate_loss, b.surrogate_loss),
        ("value", a.value_loss, b.value_loss),
        ("entropy", a.entropy, b.entropy),
    ] {
        assert!(
            (x - y).abs() <= 0.02 * x.abs().max(1e-3),
            "{what}: f32 {x} against bf16 {y}"
        );
    }
}
