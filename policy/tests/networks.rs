//! Gram–Schmidt, actor sizes, the Gaussian head, the normalizer and checkpoints.

use candle_core::{DType, Device, Module, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use vms_policy::checkpoint::{self, CheckpointMeta};
use vms_policy::{gram_schmidt, ActorConfig, ActorKind, GaussianActor, Normalizer, PolicyError};

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
}

#[test]
fn gram_schmidt_is_orthonormal_per_sample() {
    let (b, m, d) = (16, 4, 32);
    let mut s = 1;
    let data: Vec<f32> = (0..b * m * d).map(|_| lcg(&mut s) as f32).collect();
    let u = Tensor::from_vec(data, (b, m, d), &Device::Cpu).unwrap();
    let v = gram_schmidt(&u).unwrap();
    let gram = v.matmul(&v.transpose(1, 2).unwrap()).unwrap(); // (B, M, M) = V Vᵀ per sample
    let eye = Tensor::eye(m, DType::F32, &Device::Cpu).unwrap();
    let err = gram
        .broadcast_sub(&eye)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!(err < 1e-4, "max |VᵀV − I| = {err}");
}

#[test]
fn gram_schmidt_is_safe_for_near_dependent_features() {
    let u1: Vec<f32> = (0..8).map(|i| i as f32 + 1.0).collect();
    let mut data = u1.clone();
    data.extend(u1.iter().map(|x| x * 2.0 + 1e-7)); // u2 ∥ u1
    data.extend(vec![0.0f32; 8]); // u3 = 0
    let u = Tensor::from_vec(data, (1, 3, 8), &Device::Cpu).unwrap();
    let v = gram_schmidt(&u)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    assert!(v.iter().all(|x| x.is_finite()), "{v:?}");
}

#[test]
fn gram_schmidt_gradient_matches_finite_differences() {
    let (b, m, d) = (2, 3, 4);
    let mut s = 5;
    let data: Vec<f64> = (0..b * m * d).map(|_| lcg(&mut s)).collect();
    let w: Vec<f64> = (0..b * m * d).map(|_| lcg(&mut s)).collect();
    let wt = Tensor::from_vec(w.clone(), (b, m, d), &Device::Cpu).unwrap();
    let loss = |x: &Tensor| (gram_schmidt(x).unwrap() * &wt).unwrap().sum_all().unwrap();
    let u = Var::from_tensor(&Tensor::from_vec(data.clone(), (b, m, d), &Device::Cpu).unwrap())
        .unwrap();
    let grads = loss(u.as_tensor()).backward().unwrap();
    let g = grads
        .get(u.as_tensor())
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f64>()
        .unwrap();
    let h = 1e-6;
    for k in 0..data.len() {
        let mut p = data.clone();
        p[k] += h;
        let mut q = data.clone();
        q[k] -= h;
        let fp = loss(&Tensor::from_vec(p, (b, m, d), &Device::Cpu).unwrap())
            .to_scalar::<f64>()
            .unwrap();
        let fq = loss(&Tensor::from_vec(q, (b, m, d), &Device::Cpu).unwrap())
            .to_scalar::<f64>()
            .unwrap();
        let fd = (fp - fq) / (2.0 * h);
        assert!(
            (fd - g[k]).abs() < 1e-6 * (1.0 + fd.abs()),
            "component {k}: autograd {} vs finite difference {fd}",
            g[k]
        );
    }
}

#[test]
fn the_three_actors_have_equal_parameter_counts() {
    let (input, output) = (800, 23);
    let count = |kind| {
        let cfg = ActorConfig {
            kind,
            ..ActorConfig::default()
        };
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let a = GaussianActor::new(&cfg, input, output, vb).unwrap();
        let x = Tensor::zeros((3, input), DType::F32, &Device::Cpu).unwrap();
        assert_eq!(a.mean(&x).unwrap().dims(), &[3, output]);
        let n: usize = vm.all_vars().iter().map(|v| v.elem_count()).sum();
        assert_eq!(n, cfg.params(input, output) + output, "{kind:?}");
        n as f64
    };
    let (o, m, l) = (
        count(ActorKind::Omoe),
        count(ActorKind::Moe),
        count(ActorKind::Mlp),
    );
    assert_eq!(o, m);
    assert!((l - o).abs() / o < 0.05, "mlp {l} vs omoe {o}");
}

#[test]
fn gaussian_head_log_prob_and_clamped_std() {
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F64, &Device::Cpu);
    let cfg = ActorConfig {
        kind: ActorKind::Mlp,
        init_std: 0.5,
        ..ActorConfig::default()
    };
    let a = GaussianActor::new(&cfg, 4, 2, vb).unwrap();
    let mean = Tensor::new(&[[0.0f64, 1.0]], &Device::Cpu).unwrap();
    let act = Tensor::new(&[[0.5f64, 0.0]], &Device::Cpu).unwrap();
    let lp = a.log_prob(&mean, &act).unwrap().to_vec1::<f64>().unwrap()[0];
    // N(0.5 | 0, 0.5²) · N(0 | 1, 0.5²), by hand
    let one = |x: f64, m: f64, s: f64| {
        -0.5 * ((x - m) / s).powi(2) - s.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln()
    };
    assert!((lp - (one(0.5, 0.0, 0.5) + one(0.0, 1.0, 0.5))).abs() < 1e-12);
    // a log σ pushed far out of range stays clamped: σ finite and positive
    let vars = vm.all_vars();
    let ls = vars.iter().find(|v| v.dims() == [2]).unwrap();
    ls.set(&Tensor::new(&[-100.0f64, 100.0], &Device::Cpu).unwrap())
        .unwrap();
    let s = a.std().unwrap().to_vec1::<f64>().unwrap();
    assert!(s.iter().all(|x| x.is_finite() && *x > 0.0), "{s:?}");
    assert!(a.entropy().unwrap().to_scalar::<f64>().unwrap().is_finite());
    let _ = a
        .actor
        .forward(&Tensor::zeros((1, 4), DType::F64, &Device::Cpu).unwrap())
        .unwrap();
}

#[test]
fn normalizer_matches_batch_statistics_and_freezes() {
    let mut n = Normalizer::new(2);
    let a: Vec<f32> = vec![1.0, 10.0, 3.0, 20.0];
    let b: Vec<f32> = vec![5.0, 30.0, 7.0, 40.0, 9.0, 50.0];
    n.update(&a);
    n.update(&b);
    // all five samples: x0 = 1,3,5,7,9 (mean 5, var 8); x1 = 10..50 (mean 30, var 200)
    assert!((n.mean[0] - 5.0).abs() < 1e-12 && (n.var[0] - 8.0).abs() < 1e-12);
    assert!((n.mean[1] - 30.0).abs() < 1e-12 && (n.var[1] - 200.0).abs() < 1e-9);
    n.frozen = true;
    n.update(&[100.0, 100.0]);
    assert_eq!(n.count, 5.0);
    let mut x = vec![5.0f32, 30.0];
    n.normalize(&mut x);
    assert!(x.iter().all(|v| v.abs() < 1e-6));
    // x̂ = (x − μ)/(σ + 0.01): one σ above the mean is just under 1.
    let mut x = vec![5.0 + 8f32.sqrt(), 30.0];
    n.normalize(&mut x);
    assert!((x[0] as f64 - 8f64.sqrt() / (8f64.sqrt() + 0.01)).abs() < 1e-5);
}

#[test]
fn normalizer_does_not_amplify_a_nearly_constant_input() {
    let mut n = Normalizer::new(1);
    let batch: Vec<f32> = (0..100).map(|i| 1.0 + 1e-6 * (i % 2) as f32).collect();
    n.update(&batch);
    let mut x = vec![1.000001f32];
    n.normalize(&mut x);
    assert!(x[0].abs() < 1e-3, "jitter of 1e-6 became {}", x[0]);
}

fn meta(hash: &str, cfg: &ActorConfig) -> CheckpointMeta {
    CheckpointMeta {
        kind: vms_policy::checkpoint::PolicyKind::Teacher,
        learning_rate: Some(3e-4),
        penalty_scale: Some(0.5),
        actor: cfg.clone(),
        critic_hidden: vec![64],
        actor_input: 10,
        critic_input: 12,
        action_dim: 3,
        layout_hash: hash.into(),
        actor_normalizer: Normalizer::new(10),
        critic_normalizer: Normalizer::new(12),
        history_normalizer: None,
        policy_version: 7,
        training_step: 1234,
        trainer: None,
        config: serde_json::json!({"lr": 1e-3}),
    }
}

#[test]
fn checkpoint_round_trip_is_bit_exact_and_layout_checked() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path().join("ckpt");
    let cfg = ActorConfig {
        experts: 2,
        expert_hidden: vec![8],
        feature_dim: 6,
        router_hidden: vec![4],
        head_hidden: vec![5],
        ..ActorConfig::default()
    };
    let vm = VarMap::new();
    let a = GaussianActor::new(
        &cfg,
        10,
        3,
        VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu).pp("actor"),
    )
    .unwrap();
    checkpoint::save(&base, &vm, &meta("abc123", &cfg)).unwrap();
    let m = checkpoint::read_meta(&base, "abc123").unwrap();
    assert_eq!(m, meta("abc123", &cfg));
    let mut vm2 = VarMap::new();
    let b = GaussianActor::new(
        &m.actor,
        10,
        3,
        VarBuilder::from_varmap(&vm2, DType::F32, &Device::Cpu).pp("actor"),
    )
    .unwrap();
    checkpoint::load_weights(&base, &mut vm2).unwrap();
    let x = Tensor::from_vec(
        (0..20).map(|i| i as f32 * 0.1).collect::<Vec<_>>(),
        (2, 10),
        &Device::Cpu,
    )
    .unwrap();
    let (ya, yb) = (
        a.mean(&x)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap(),
        b.mean(&x)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap(),
    );
    assert_eq!(
        ya.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        yb.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let e = checkpoint::read_meta(&base, "ffff").unwrap_err();
    assert!(matches!(e, PolicyError::LayoutMismatch { .. }));
    let msg = e.to_string();
    assert!(msg.contains("abc123") && msg.contains("ffff"), "{msg}");
}

#[test]
fn fused_experts_equal_each_expert_run_alone() {
    use vms_policy::Actor;
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F64, &Device::Cpu);
    let cfg = ActorConfig {
        kind: ActorKind::Moe,
        experts: 3,
        expert_hidden: vec![7, 5],
        feature_dim: 4,
        ..ActorConfig::default()
    };
    let actor = Actor::new(&cfg, 6, 2, vb).unwrap();
    let mut seed = 3u64;
    let data: Vec<f64> = (0..5 * 6).map(|_| lcg(&mut seed)).collect();
    let x = Tensor::from_vec(data, (5, 6), &Device::Cpu).unwrap();
    let fused = actor.expert_features(&x).unwrap().unwrap();
    let Actor::Mixture { experts, .. } = &actor else {
        panic!("mixture")
    };
    let alone = Tensor::stack(
        &experts
            .iter()
            .map(|e| e.forward(&x).unwrap())
            .collect::<Vec<_>>(),
        1,
    )
    .unwrap();
    assert_eq!(fused.dims(), &[5, 3, 4]);
    let diff = (fused - alone)
        .unwrap()
        .abs()
        .unwrap()
        .max_all()
        .unwrap()
        .to_scalar::<f64>()
        .unwrap();
    assert!(diff < 1e-12, "fused experts differ by {diff}");
}

#[test]
fn layers_start_as_pytorch_linear() {
    // Weights and biases uniform in ±1/√fan_in (σ = 1/√(3 fan_in)).
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F64, &Device::Cpu);
    let _ = vms_policy::Mlp::new(&[400, 300], false, vb).unwrap();
    let data = vm.data().lock().unwrap();
    let w = data["0.weight"]
        .as_tensor()
        .flatten_all()
        .unwrap()
        .to_vec1::<f64>()
        .unwrap();
    let bound = 1.0 / 400f64.sqrt();
    assert!(w.iter().all(|x| x.abs() <= bound));
    let sd = (w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64).sqrt();
    assert!((sd - bound / 3f64.sqrt()).abs() < 0.02 * bound, "σ {sd}");
    let b = data["0.bias"].as_tensor().to_vec1::<f64>().unwrap();
    assert!(b.iter().all(|x| x.abs() <= bound) && b.iter().any(|x| x.abs() > 0.5 * bound));
}

/// Sampling splits a large batch's forward passes over the pool's threads; the draws are made
/// first, in env order, so the actions, log-probabilities and means agree whatever the split
/// (and the means with the one-batch deterministic path).
#[test]
fn sampled_actions_do_not_depend_on_the_thread_split() {
    use rand::SeedableRng;
    let cfg = vms_config::TrainConfig::preset("smoke").unwrap();
    let shape = vms_policy::shape_of(&cfg, vms_policy::PolicyKind::Teacher);
    let policy = vms_policy::Policy::new(shape.clone(), Device::Cpu).unwrap();
    let n = 100;
    let mut seed = 7u64;
    let raw: Vec<f32> = (0..n * shape.row_dim())
        .map(|_| lcg(&mut seed) as f32)
        .collect();
    let act = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        pool.install(|| policy.act(&raw, n, &mut rng).unwrap())
    };
    let one = act(1);
    assert_eq!(one.actions.len(), n * shape.action_dim);
    assert_eq!(one.log_probs.len(), n);
    for threads in [2, 3, 4] {
        let s = act(threads);
        let close = |a: &[f32], b: &[f32]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| (x - y).abs() <= 1e-5 * (1.0 + x.abs()))
        };
        assert!(
            close(&one.actions, &s.actions),
            "{threads} threads: actions"
        );
        assert!(close(&one.means, &s.means), "{threads} threads: means");
        assert!(
            close(&one.log_probs, &s.log_probs),
            "{threads} threads: log-probs"
        );
        assert_eq!(one.stds, s.stds);
    }
    let mean = policy.mean_action(&raw, n).unwrap();
    assert!(mean
        .iter()
        .zip(&one.means)
        .all(|(x, y)| (x - y).abs() <= 1e-5 * (1.0 + x.abs())));
    // Different draws give different actions (the noise is really there).
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let other = policy.act(&raw, n, &mut rng).unwrap();
    assert_ne!(other.actions, one.actions);
}
