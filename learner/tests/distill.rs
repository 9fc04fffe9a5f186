//! DAgger distillation on the G1 (fixed seeds): the student's action error against the teacher,
//! measured on the states it visits itself, falls as the iterations go; β = 1 executes only the
//! teacher's actions and β = 0 only the student's; the student checkpoint reads back as a
//! student (its observation, evaluation, ONNX metadata) and resumes; foreign or corrupt chunks
//! are refused with the field named.

use std::sync::Arc;
use vms_learner::Stage;
use vms_proto::Headed;

use vms_actor::collect::ChunkSource;
use vms_actor::dagger::DaggerCollector;
use vms_actor::evaluate::{evaluate, Driver, EvalOptions, ObservationKind};
use vms_actor::loaded::{load_policy, observation_of};
use vms_actor::SimEnv;
use vms_config::{BetaSchedule, DistillConfig, TrainConfig};
use vms_learner::{Distill, DistillSpec};
use vms_policy::shape_of;
use vms_policy::{Policy, PolicyKind};
use vms_robot::{Robot, G1_DOF};
use vms_sim::vec_env::VecEnv;

fn setup() -> (TrainConfig, DaggerCollector, Distill) {
    let mut cfg = TrainConfig::preset("smoke").unwrap();
    cfg.actor.expert_hidden = vec![64];
    cfg.actor.feature_dim = 32;
    cfg.actor.router_hidden = vec![32];
    cfg.actor.head_hidden = vec![32];
    // A teacher whose actions vary with the state (not the near-zero head of a fresh smoke actor).
    cfg.actor.output_init_scale = 1.0;
    cfg.motions = vec!["builtin:stand".into(), "builtin:squat".into()];
    let robot = Robot::g1();
    let refs = Arc::new(vms_actor::motions::references(&cfg.motions, robot, &|_| None).unwrap());
    let teacher = Policy::new(
        shape_of(&cfg, PolicyKind::Teacher),
        candle_core::Device::Cpu,
    )
    .unwrap();
    let shape = shape_of(&cfg, PolicyKind::Student);
    let student = Policy::new(shape.clone(), candle_core::Device::Cpu).unwrap();
    assert_eq!(student.copy_params_from(&teacher, "critic.").unwrap(), 6);
    let layouts = vms_config::g1_layouts(&cfg.env);
    let dc = DistillConfig {
        iterations: 8,
        num_envs: 16,
        steps_per_env: 16,
        epochs: 5,
        minibatches: 4,
        beta: BetaSchedule {
            start: 1.0,
            end: 0.0,
            hold: 0,
            decay: 4,
        },
        seed: 5,
        ..DistillConfig::default()
    };
    let distill = Distill::new(
        student,
        DistillSpec {
            layout_hash: layouts.hash(),
            student_dim: layouts.student_dim(),
            action_dim: G1_DOF,
        },
        dc,
        serde_json::to_value(&cfg).unwrap(),
        "test-teacher".into(),
    )
    .unwrap();
    let env = SimEnv(VecEnv::new(robot, refs, cfg.env.clone(), 16, 11));
    let acting = Policy::new(shape, candle_core::Device::Cpu).unwrap();
    let collector = DaggerCollector::new(env, teacher, acting, ChunkSource::default(), 3).unwrap();
    (cfg, collector, distill)
}

fn sync(dst: &mut Policy, src: &Policy) {
    dst.set_params(&src.named_params().unwrap()).unwrap();
    dst.actor_norm = src.actor_norm.clone();
    dst.version = src.version;
}

#[test]
fn dagger_lowers_the_student_teacher_action_error_and_the_student_checkpoint_reads_back() {
    let (cfg, mut collector, mut distill) = setup();
    let mut mse = Vec::new();
    for it in 0..distill.config.iterations {
        let beta = distill.config.beta.beta(it);
        let chunk = collector.collect(16, beta).unwrap();
        assert_eq!(chunk.head().policy_version, it as u64);
        let executed: usize = chunk.teacher_executed.iter().map(|&f| f as usize).sum();
        match it {
            0 => assert_eq!(
                executed,
                16 * 16,
                "β = 1 executes the teacher's actions only"
            ),
            i if i >= 4 => assert_eq!(executed, 0, "β = 0 executes the student's actions only"),
            _ => {}
        }
        let s = distill.update(std::slice::from_ref(&chunk)).unwrap();
        assert!(s.loss.is_finite() && s.action_mse.is_finite());
        mse.push(s.action_mse);
        sync(&mut collector.student, &distill.student);
    }
    let (first, last) = (mse[0], *mse.last().unwrap());
    assert!(
        last < 0.5 * first,
        "action error should fall by half or more: {mse:?}"
    );

    // The checkpoint is a student: it reads its own observation and evaluates like a teacher.
    let dir = tempfile::tempdir().unwrap();
    let (base, _) = distill.save(dir.path()).unwrap();
    let loaded = load_policy(&base).unwrap();
    assert_eq!(loaded.kind(), PolicyKind::Student);
    assert_eq!(observation_of(&loaded), ObservationKind::Student);
    assert_eq!(loaded.meta.policy_version, 8);
    let robot = Robot::g1();
    let refs = Arc::new(vms_actor::motions::references(&cfg.motions, robot, &|_| None).unwrap());
    let opts = EvalOptions {
        env: cfg.env.clone(),
        rollouts: 1,
        randomize: false,
        seed: 0,
        batch: 2,
    };
    let act = |obs: &[f32], n: usize| loaded.act(obs, n).map_err(vms_actor::ActorError::from);
    let results = evaluate(
        robot,
        refs,
        &[0, 1],
        &opts,
        &Driver::Policy {
            observation: observation_of(&loaded),
            act: &act,
        },
        &mut |_| true,
    )
    .unwrap();
    assert!(results.iter().all(|r| r.rollouts[0].frames > 0));
    assert_eq!(opts.header(&loaded, "s").policy_kind, "student");
    let meta = vms_actor::export::metadata(&loaded, robot);
    let get = |k: &str| meta.iter().find(|(n, _)| n == k).unwrap().1.clone();
    assert_eq!(get("vms.policy_kind"), "student");
    assert_eq!(get("vms.observation"), "student");
    let layouts = vms_config::g1_layouts(&cfg.env);
    assert_eq!(get("vms.obs_dim"), layouts.student_dim().to_string());

    // Resume restores the version and the iteration.
    let (_, _, mut again) = setup();
    again.resume(&base).unwrap();
    assert_eq!((again.iteration, again.student.version), (8, 8));
    assert_eq!(again.student.actor_norm, distill.student.actor_norm);
}

#[test]
fn foreign_and_corrupt_dagger_chunks_are_refused_with_the_field_named() {
    let (_, mut collector, mut distill) = setup();
    let good = collector.collect(2, 0.5).unwrap();
    let mut foreign = good.clone();
    foreign.head_mut().layout_hash = "0000".into();
    let e = distill.update(&[foreign]).unwrap_err().to_string();
    assert!(e.contains("observation layout 0000"), "{e}");
    let mut nan = good.clone();
    nan.teacher_actions[3] = f32::NAN;
    let e = distill.update(&[nan]).unwrap_err().to_string();
    assert!(e.contains("teacher_actions"), "{e}");
    let mut short = good.clone();
    short.student_obs.pop();
    assert!(distill.update(&[short]).is_err());
    let headless = vms_proto::DaggerChunk {
        header: None,
        ..good.clone()
    };
    let e = distill.update(&[headless]).unwrap_err().to_string();
    assert!(e.contains("no header"), "{e}");
    assert_eq!(distill.iteration, 0, "a refused batch changes nothing");
    distill.update(&[good]).unwrap();
    assert_eq!(distill.iteration, 1);
}

/// A policy with `p`'s parameters times `sign` (and its normalizer).
fn copy_of(p: &Policy, sign: f32) -> Policy {
    let mut q = Policy::new(p.shape.clone(), candle_core::Device::Cpu).unwrap();
    let params: Vec<vms_policy::NamedParam> = p
        .named_params()
        .unwrap()
        .into_iter()
        .map(|(n, s, v)| (n, s, v.into_iter().map(|x| sign * x).collect()))
        .collect();
    q.set_params(&params).unwrap();
    q.actor_norm = p.actor_norm.clone();
    q
}

/// The many-teacher route: with a teacher per clip, every env's state is labelled (and, under
/// β = 1, driven) by the teacher of the clip its episode runs.
#[test]
fn each_env_is_labelled_by_the_teacher_of_its_clip() {
    let (_, collector, _) = setup();
    // A second teacher: the first with every parameter negated (other actions for any state).
    let (a, b) = (
        copy_of(&collector.teachers[0], 1.0),
        copy_of(&collector.teachers[0], -1.0),
    );
    let mut two = DaggerCollector::with_teachers(
        collector.env,
        vec![a, b],
        vec![0, 1],
        collector.student,
        ChunkSource::default(),
        3,
    )
    .unwrap();
    let n = two.env.0.len();
    let motions: Vec<usize> = (0..n).map(|e| two.env.0.envs[e].episode.motion).collect();
    assert!(motions.contains(&0) && motions.contains(&1), "{motions:?}");
    let tobs = two.env.0.teacher_obs();
    let by = [
        two.teachers[0].mean_action(&tobs, n).unwrap(),
        two.teachers[1].mean_action(&tobs, n).unwrap(),
    ];
    let chunk = two.collect(1, 1.0).unwrap();
    // The labels of an env's rows, computed in a smaller batch: equal to float rounding.
    let gap = |x: &[f32], y: &[f32]| {
        x.iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f32::max)
    };
    for (e, &m) in motions.iter().enumerate() {
        let r = e * G1_DOF..(e + 1) * G1_DOF;
        let row = &chunk.teacher_actions[r.clone()];
        assert!(gap(row, &by[m][r.clone()]) < 1e-5, "env {e} on clip {m}");
        assert!(gap(row, &by[1 - m][r]) > 1e-2, "env {e} on clip {m}");
    }
    // A label per motion, each naming an existing teacher.
    let (_, c, _) = setup();
    let t = copy_of(&c.teachers[0], 1.0);
    let err = DaggerCollector::with_teachers(
        c.env,
        vec![t],
        vec![0, 1],
        c.student,
        ChunkSource::default(),
        3,
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("teacher labels"), "{err}");
}
