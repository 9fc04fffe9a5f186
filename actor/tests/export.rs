//! ONNX export round trip: a teacher checkpoint of each actor kind (OMoE, soft MoE, MLP), a
//! student's (OMoE on the student observation), and both with a history encoder, exported and run
//! by ONNX Runtime (the reference implementation robot runtimes use; `onnx_run.py` beside this
//! file, `pip install -r tests/python-requirements.txt`), gives the project's own deterministic
//! actions to 1e-5 on observations recorded from the G1 environment, with normalization inside
//! the graph; the metadata carries the layout, joint order and gains, read back both by the
//! project's reader and by ONNX Runtime. Where onnxruntime is not installed the comparison is
//! skipped with a printed reason, except under CI (`CI` set), where that is a failure.

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;
use std::sync::Arc;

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
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(11);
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

/// `model` run by ONNX Runtime on `obs` (`n` rows of `d`): its first output and the metadata it
/// reads, or `None` (after saying why) where onnxruntime cannot be imported outside CI.
fn onnx_runtime(
    dir: &Path,
    model: &[u8],
    obs: &[f32],
    n: usize,
    d: usize,
) -> Option<(Vec<f32>, HashMap<String, String>)> {
    let (m, i, o, j) = (
        dir.join("model.onnx"),
        dir.join("obs.f32"),
        dir.join("action.f32"),
        dir.join("meta.json"),
    );
    std::fs::write(&m, model).unwrap();
    let raw: Vec<u8> = obs.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(&i, raw).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/onnx_run.py");
    let run = Command::new("python3")
        .arg(&script)
        .args([&m, &i])
        .args([n.to_string(), d.to_string()])
        .args([&o, &j])
        .output();
    let missing = match &run {
        Err(e) => Some(format!("python3 cannot be started: {e}")),
        Ok(r) if r.status.code() == Some(3) => {
            Some(String::from_utf8_lossy(&r.stderr).trim().to_string())
        }
        Ok(_) => None,
    };
    if let Some(why) = missing {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must run the ONNX Runtime check: {why} (pip install -r tests/python-requirements.txt)"
        );
        println!(
            "SKIP: ONNX Runtime comparison ({why}; pip install -r tests/python-requirements.txt)"
        );
        return None;
    }
    let r = run.unwrap();
    assert!(
        r.status.success(),
        "{} failed: {}",
        script.display(),
        String::from_utf8_lossy(&r.stderr)
    );
    let action = std::fs::read(&o)
        .unwrap()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let meta = serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    Some((action, meta))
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
        // The action's meaning travels with the policy (residual actions need the reference).
        if encoder {
            cfg.env.action = vms_config::ActionMode::Residual;
        }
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
        let ours = loaded.policy.mean_action(&obs, n).unwrap();
        let scale = ours.iter().map(|x| x.abs()).fold(0.0f32, f32::max);
        assert!(
            scale > 1e-3,
            "{kind:?}: actions should not be trivially zero"
        );
        let props: HashMap<String, String> = vms_policy::onnx::read_metadata(&bytes)
            .unwrap()
            .into_iter()
            .collect();
        let ort = onnx_runtime(dir.path(), &bytes, &obs, n, d);
        if let Some((onnx, ort_meta)) = &ort {
            assert_eq!(onnx.len(), n * G1_DOF);
            let worst = onnx
                .iter()
                .zip(&ours)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(
                worst <= 1e-5,
                "{kind:?}: max |onnx − vms| = {worst} (actions up to {scale})"
            );
            assert_eq!(
                ort_meta, &props,
                "{kind:?}: ONNX Runtime reads other metadata than the project's reader"
            );
        }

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
        let mode = if encoder { "residual" } else { "absolute" };
        assert_eq!(props["vms.action_mode"], mode, "{kind:?} {pk:?}");
        let joints: Vec<String> = serde_json::from_str(&props["vms.joint_names"]).unwrap();
        assert_eq!(joints.len(), G1_DOF);
        assert_eq!(joints[0], Robot::g1().model.dof_names()[0]);
        let kp: Vec<f64> = serde_json::from_str(&props["vms.kp"]).unwrap();
        assert_eq!(kp.len(), G1_DOF);
        let layout: serde_json::Value = serde_json::from_str(&props["vms.obs_layout"]).unwrap();
        assert_eq!(layout["teacher_state"][0]["name"], "q");
        assert_eq!(layout["horizon"], cfg.env.horizon);
        // The spec a runtime builds the row from (`obs_spec.rs` checks its content).
        let spec: serde_json::Value = serde_json::from_str(&props["vms.obs_spec"]).unwrap();
        assert_eq!(spec["version"], vms_actor::obs_spec::OBS_SPEC_VERSION);
        assert_eq!(spec["observation"], observation);
        assert_eq!(spec["dim"], d);
        assert_eq!(spec["action"]["mode"], mode);
        let armature: Vec<f64> = serde_json::from_str(&props["vms.armature"]).unwrap();
        assert_eq!(armature.len(), G1_DOF);
        assert!(armature.iter().all(|&a| a > 0.0), "{armature:?}");
        assert!(!props.contains_key("vms.quaternion"));
    }
}
