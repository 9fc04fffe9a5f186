//! Acting on the fused kernels (`vms_policy::fused`, what `Policy::act`, `mean_action` and
//! `values_normalized` run on the CPU) equals acting on candle tensors for every actor
//! architecture, with and without the history encoder, and follows the policy's parameters
//! when they change.

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use vms_config::TrainConfig;
use vms_policy::{ActorKind, Policy, PolicyKind, Sampled};

/// |a − b| ≤ 1e-5 (1 + |b|) elementwise, with the worst element named on failure.
fn assert_close(what: &str, a: &[f32], b: &[f32]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let (i, err) = a
        .iter()
        .zip(b)
        .map(|(x, y)| ((x - y).abs() / (1.0 + y.abs())) as f64)
        .enumerate()
        .fold((0, 0.0f64), |w, (i, e)| if e > w.1 { (i, e) } else { w });
    assert!(
        err <= 1e-5,
        "{what}: element {i}: fused {} vs candle {} (relative {err:.2e})",
        a[i],
        b[i]
    );
}

fn policy(preset: &str, kind: ActorKind, student: bool) -> Policy {
    let cfg = TrainConfig::preset(preset).unwrap();
    let pk = if student {
        PolicyKind::Student
    } else {
        PolicyKind::Teacher
    };
    let mut shape = vms_policy::shape_of(&cfg, pk);
    shape.actor.kind = kind;
    let mut p = Policy::new(shape, Device::Cpu).unwrap();
    // Normalizer statistics that are not the identity, and a σ that is not the initial one.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let rows: Vec<f32> = (0..64 * p.shape.actor_dim)
        .map(|_| 3.0 * Distribution::<f32>::sample(&StandardNormal, &mut rng) + 0.5)
        .collect();
    p.actor_norm.update(&rows);
    let a = p.shape.action_dim;
    let log_std: Vec<f32> = (0..a).map(|j| -1.0 + 0.05 * j as f32).collect();
    let var = p.vars.data().lock().unwrap()["actor.log_std"].clone();
    var.set(&Tensor::from_slice(&log_std, a, &Device::Cpu).unwrap())
        .unwrap();
    p.weights_changed();
    p
}

fn raw_rows(p: &Policy, n: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n * p.shape.row_dim())
        .map(|_| StandardNormal.sample(&mut rng))
        .collect()
}

/// Fused `act` and `mean_action` against candle on the same inputs and draws.
fn check(p: &Policy, what: &str) {
    // 37 rows: more than one block of rows per thread, and a ragged last block.
    let n = 37;
    let raw = raw_rows(p, n, 9);
    let x = p.actor_inputs(&raw, n).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let got: Sampled = p.act(&raw, n, &mut rng).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let noise: Vec<f32> = (0..n * p.shape.action_dim)
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    let want = p.sample_candle(&x, n, &noise).unwrap();
    assert_close(&format!("{what}: μ"), &got.means, &want.means);
    assert_close(&format!("{what}: actions"), &got.actions, &want.actions);
    assert_close(&format!("{what}: log π"), &got.log_probs, &want.log_probs);
    assert_close(&format!("{what}: σ"), &got.stds, &want.stds);
    let mean = p.mean_action(&raw, n).unwrap();
    assert_close(
        &format!("{what}: mean_action"),
        &mean,
        &p.mean_candle(&x, n).unwrap(),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let critic: Vec<f32> = (0..n * p.shape.critic_dim)
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    assert_close(
        &format!("{what}: V"),
        &p.values_normalized(&critic, n).unwrap(),
        &p.values_candle(&critic, n).unwrap(),
    );
}

#[test]
fn fused_acting_equals_candle_for_every_actor() {
    for kind in [ActorKind::Omoe, ActorKind::Moe, ActorKind::Mlp] {
        // smoke: no history encoder; default: the teacher's encoder, and the student's.
        check(&policy("smoke", kind, false), &format!("smoke {kind:?}"));
        let p = policy("default", kind, false);
        assert!(p.encoder.is_some());
        check(&p, &format!("default teacher {kind:?}"));
        check(
            &policy("default", kind, true),
            &format!("default student {kind:?}"),
        );
    }
}

#[test]
fn fused_acting_follows_the_parameters() {
    let p = policy("smoke", ActorKind::Omoe, false);
    let n = 20;
    let raw = raw_rows(&p, n, 1);
    let before = p.mean_action(&raw, n).unwrap();
    // New weights through set_params (how an actor receives a version).
    let params: Vec<_> = p
        .named_params()
        .unwrap()
        .into_iter()
        .map(|(name, shape, v)| {
            let v = match name.starts_with("actor.head") {
                true => v.iter().map(|x| x * 1.5 + 0.01).collect(),
                false => v,
            };
            (name, shape, v)
        })
        .collect();
    p.set_params(&params).unwrap();
    let after = p.mean_action(&raw, n).unwrap();
    assert!(
        before.iter().zip(&after).any(|(a, b)| (a - b).abs() > 1e-4),
        "set_params changes the actions"
    );
    check(&p, "after set_params");
    // Weights written into the variables directly (an optimizer step), then announced.
    let var = p.vars.data().lock().unwrap()["actor.head.0.bias"].clone();
    let bumped = (var.as_tensor() + 0.2).unwrap();
    var.set(&bumped).unwrap();
    p.weights_changed();
    let bumped = p.mean_action(&raw, n).unwrap();
    assert!(bumped.iter().zip(&after).any(|(a, b)| (a - b).abs() > 1e-4));
    check(&p, "after weights_changed");
}

#[test]
fn fused_acting_refuses_a_wrong_row_count() {
    let p = policy("smoke", ActorKind::Omoe, false);
    let raw = raw_rows(&p, 4, 2);
    let x = p.actor_inputs(&raw, 4).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let e = p.act_normalized(&x, 5, &mut rng).unwrap_err().to_string();
    assert!(e.contains("rows"), "{e}");
}
