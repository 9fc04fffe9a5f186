//! ONNX export round trip: a teacher checkpoint of each actor kind (OMoE, soft MoE, MLP), a
//! student's (OMoE on the student observation), and both with a history encoder, exported and run
//! by a pure-Rust ONNX runtime (tract), gives the project's own deterministic actions to 1e-5
//! on observations recorded from the G1 environment, with normalization inside the graph; the
//! metadata carries the layout, joint order and gains.

use std::sync::Arc;

use tract_onnx::prelude::*;
use vms_actor::loaded::load_policy;
use vms_config::{ActorKind, TrainConfig};
use vms_policy::checkpoint::{self, CheckpointMeta};
use vms_policy::shape_of;
use vms_policy::{Policy, PolicyKind};
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::Reference;
use vms_sim::vec_env::VecEnv;

fn config(kind: ActorKind) -> TrainConfig {
    let mut cfg = TrainConfig::preset("smoke").unwrap();
    cfg.actor.kind = kind;
    cfg.actor.experts = 3;
    cfg.actor.expert_hidden = vec![32];
    cfg.actor.feature_dim = 16;
    cfg.actor.router_hidden = vec![16];
    cfg.actor.head_hidden = vec![16];
    cfg.actor.output_init_scale = 1.0;
    cfg.ppo.critic_hidden = vec![16];
    cfg
}

/// The policy's rows (teacher, teacher with history, or student) of 8 envs over 6 steps of its
/// sampled actions.
fn recorded(policy: &Policy, cfg: &TrainConfig, kind: PolicyKind) -> Vec<f32> {
    let robot = Robot::g1();
    let refs: Vec<Reference> = ["walk_forward", "squat"]
        .iter()
        .map(|n| {
            let spec = vms_motion::builtin::catalog()
                .iter()
                .find(|s| s.name == *n)
                .unwrap();
            Reference::new(vms_motion::builtin::generate(spec, robot).unwrap(), robot)
        })
        .collect();
    let mut env = VecEnv::new(robot, Arc::new(refs), cfg.env.clone(), 8, 3);
    let mut rng = rand::rng();
    let mut rows = Vec::new();
    for _ in 0..6 {
        let obs = match (kind, cfg.encoder.enabled) {
            (PolicyKind::Teacher, false) => env.teacher_obs(),
            (PolicyKind::Teacher, true) => env.teacher_history_obs(),
            (PolicyKind::Student, _) => env.student_obs(),
        };
        rows.extend_from_slice(&obs);
        let a = policy.act(&obs, 8, &mut rng).unwrap();
        env.step(&a.actions);
    }
    rows
}

#[test]
fn exported_policies_match_the_project_inference_and_carry_their_metadata() {
    let dir = tempfile::tempdir().unwrap();
    for (kind, pk, encoder) in [
        (ActorKind::Omoe, PolicyKind::Teacher, false),
        (ActorKind::Moe, PolicyKind::Teacher, false),
        (ActorKind::Mlp, PolicyKind::Teacher, false),
        (ActorKind::Omoe, PolicyKind::Student, false),
        (ActorKind::Omoe, PolicyKind::Teacher, true),
        (ActorKind::Mlp, PolicyKind::Student, true),
    ] {
        let mut cfg = config(kind);
        cfg.encoder.enabled = encoder;
        let mut policy = Policy::new(shape_of(&cfg, pk), candle_core::Device::Cpu).unwrap();
        let obs = recorded(&policy, &cfg, pk);
        let layouts = vms_config::g1_layouts(&cfg.env);
        let d = policy.shape.row_dim();
        let ad = policy.shape.actor_dim;
        // Non-trivial normalization: statistics of the recorded rows (and of their histories).
        let rows: Vec<f32> = obs
            .chunks_exact(d)
            .flat_map(|r| r[..ad].iter().copied())
            .collect();
        policy.actor_norm.update(&rows);
        let history = policy.shape.encoder.clone().map(|e| {
            let h: Vec<f32> = obs
                .chunks_exact(d)
                .flat_map(|r| r[e.offset..e.offset + e.history_dim()].iter().copied())
                .collect();
            policy.history_norm.update(&h);
            policy.history_norm.clone()
        });
        assert_eq!(history.is_some(), encoder);
        policy.version = 42;
        let tag = if encoder { "-encoder" } else { "" };
        let base = dir.path().join(format!("{kind:?}-{}{tag}", pk.name()));
        let meta = CheckpointMeta {
            kind: pk,
            actor: cfg.actor.clone(),
            critic_hidden: cfg.ppo.critic_hidden.clone(),
            actor_input: ad,
            critic_input: layouts.critic_dim(),
            action_dim: G1_DOF,
            layout_hash: layouts.hash(),
            actor_normalizer: policy.actor_norm.clone(),
            critic_normalizer: policy.critic_norm.clone(),
            history_normalizer: history,
            policy_version: 42,
            training_step: 7,
            learning_rate: None,
            penalty_scale: None,
            trainer: None,
            config: serde_json::to_value(&cfg).unwrap(),
        };
        checkpoint::save(&base, &policy.vars, &meta).unwrap();
        let loaded = load_policy(&base).unwrap();
        let bytes = vms_actor::export::onnx(&loaded, Robot::g1()).unwrap();

        let n = obs.len() / d;
        let model = tract_onnx::onnx()
            .model_for_read(&mut std::io::Cursor::new(&bytes))
            .unwrap()
            .with_input_fact(0, f32::fact([n, d]).into())
            .unwrap()
            .into_optimized()
            .unwrap()
            .into_runnable()
            .unwrap();
        let input: Tensor = tract_ndarray::Array2::from_shape_vec((n, d), obs.clone())
            .unwrap()
            .into();
        let out = model.run(tvec!(input.into())).unwrap();
        let onnx: Vec<f32> = out[0]
            .to_array_view::<f32>()
            .unwrap()
            .iter()
            .copied()
            .collect();
        let ours = loaded.policy.mean_action(&obs, n).unwrap();
        assert_eq!(onnx.len(), n * G1_DOF);
        let worst = onnx
            .iter()
            .zip(&ours)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        let scale = ours.iter().map(|x| x.abs()).fold(0.0f32, f32::max);
        assert!(
            worst <= 1e-5,
            "{kind:?}: max |onnx − vms| = {worst} (actions up to {scale})"
        );
        assert!(
            scale > 1e-3,
            "{kind:?}: actions should not be trivially zero"
        );

        let props: std::collections::HashMap<String, String> =
            vms_policy::onnx::read_metadata(&bytes)
                .unwrap()
                .into_iter()
                .collect();
        assert_eq!(props["vms.obs_layout_hash"], layouts.hash());
        assert_eq!(props["vms.policy_version"], "42");
        assert_eq!(props["vms.obs_dim"], d.to_string());
        assert_eq!(props["vms.policy_kind"], pk.name());
        let observation = match (pk, encoder) {
            (PolicyKind::Teacher, true) => "teacher+history",
            _ => pk.name(),
        };
        assert_eq!(props["vms.observation"], observation);
        assert_eq!(props.contains_key("vms.encoder"), encoder);
        if encoder {
            let e: serde_json::Value = serde_json::from_str(&props["vms.encoder"]).unwrap();
            assert_eq!(e["history_dim"], layouts.student_state.dim());
            assert_eq!(e["latent"], layouts.physics_dim());
        }
        assert_eq!(props["vms.control_hz"], "50");
        let joints: Vec<String> = serde_json::from_str(&props["vms.joint_names"]).unwrap();
        assert_eq!(joints.len(), G1_DOF);
        assert_eq!(joints[0], Robot::g1().model.dof_names()[0]);
        let kp: Vec<f64> = serde_json::from_str(&props["vms.kp"]).unwrap();
        assert_eq!(kp.len(), G1_DOF);
        let layout: serde_json::Value = serde_json::from_str(&props["vms.obs_layout"]).unwrap();
        assert_eq!(layout["teacher_state"][0]["name"], "q");
        assert_eq!(layout["horizon"], cfg.env.horizon);
    }
}
