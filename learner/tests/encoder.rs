//! The history encoder through the teacher's loop on the G1 envs: the actor acts on
//! [s_tea, g_tea, h], the chunk carries the histories compactly and the learner rebuilds every
//! window exactly (episode ends included), computes the same actor inputs x = [ŝ, ẑ] the actor
//! acted on, trains E beside PPO (per-field errors against the constant predictor), and
//! checkpoints the encoder with its history statistics so that a loaded policy and a resumed
//! learner act identically.

use std::sync::{Arc, Mutex};
use vms_learner::Stage;

use vms_actor::collect::ChunkSource;
use vms_actor::environment::{EpisodeRecord, SimEnv};
use vms_actor::{Collector, Environment, StepBatch};
use vms_config::TrainConfig;
use vms_learner::history::HistoryReplay;
use vms_learner::PpoStage;
use vms_policy::Policy;
use vms_robot::Robot;
use vms_sim::vec_env::VecEnv;

/// The G1 envs, recording every history the collector reads.
struct Recording {
    env: SimEnv,
    seen: Mutex<Vec<Vec<f32>>>,
}

impl Environment for Recording {
    fn num_envs(&self) -> usize {
        self.env.num_envs()
    }
    fn actor_dim(&self) -> usize {
        self.env.actor_dim()
    }
    fn critic_dim(&self) -> usize {
        self.env.critic_dim()
    }
    fn action_dim(&self) -> usize {
        self.env.action_dim()
    }
    fn layout_hash(&self) -> String {
        self.env.layout_hash()
    }
    fn critic_obs(&self) -> Vec<f32> {
        self.env.critic_obs()
    }
    fn step(&mut self, actions: &[f32]) -> StepBatch {
        self.env.step(actions)
    }
    fn set_penalty_scale(&mut self, scale: f64) {
        self.env.set_penalty_scale(scale)
    }
    fn episode(&self, env: usize) -> EpisodeRecord {
        self.env.episode(env)
    }
    fn history(&self) -> Vec<f32> {
        let h = self.env.history();
        self.seen.lock().unwrap().push(h.clone());
        h
    }
}

fn config() -> TrainConfig {
    let mut cfg = TrainConfig::preset("smoke").unwrap();
    cfg.num_envs = 24;
    cfg.motions = vec!["builtin:squat".into(), "builtin:kick".into()];
    cfg.runner.steps_per_env = 32;
    cfg.actor.expert_hidden = vec![32];
    cfg.actor.feature_dim = 16;
    cfg.actor.router_hidden = vec![16];
    cfg.actor.head_hidden = vec![16];
    cfg.ppo.critic_hidden = vec![32];
    cfg.ppo.epochs = 1;
    // Randomized physics, so that the encoder has something to estimate.
    cfg.env.randomization.enabled = true;
    cfg.encoder.enabled = true;
    cfg.validate().unwrap();
    cfg
}

#[test]
fn histories_travel_exactly_and_the_encoder_trains_checkpoints_and_resumes() {
    let cfg = config();
    let robot = Robot::g1();
    let refs =
        Arc::new(vms_actor::motions::references(&cfg.motions, robot, &|_: &str| None).unwrap());
    let mut learn = PpoStage::from_config(&cfg).unwrap();
    let spec = learn.spec().clone();
    let h = spec.history.expect("a history spec with the encoder on");
    let env = Recording {
        env: SimEnv(VecEnv::new(robot, refs, cfg.env.clone(), cfg.num_envs, 5)),
        seen: Mutex::new(Vec::new()),
    };
    let policy = Policy::new(learn.ppo.policy.shape.clone(), candle_core::Device::Cpu).unwrap();
    let mut collector = Collector::new(env, policy, ChunkSource::default(), 9);
    collector
        .apply_weights(&learn.weights("enc", 0, false).unwrap())
        .unwrap();
    let chunk = collector.collect(spec.steps).unwrap();
    let seen = collector.env.seen.lock().unwrap().clone();
    let (n, t_len) = (cfg.num_envs, spec.steps);
    assert_eq!(seen.len(), t_len);

    // Some episode ends inside the chunk (so that the refill after a reset is exercised).
    let ends = (0..(t_len - 1) * n)
        .filter(|&i| chunk.terminated[i] != 0 || chunk.truncated[i] != 0)
        .count();
    assert!(ends > 0, "no episode ended within the chunk");
    let mut replay = HistoryReplay::new(&chunk, h);
    for (t, want) in seen.iter().enumerate() {
        assert_eq!(replay.step(t), want.as_slice(), "windows of step {t}");
    }
    assert!(
        chunk.history.len() * h.steps == seen.concat().len(),
        "the chunk carries one step of features per step, not whole windows"
    );

    // The learner's actor inputs are the ones the actor acted on.
    let (ad, cd) = (spec.actor_dim, spec.critic_dim);
    let (st, _, batch) = learn.storage(std::slice::from_ref(&chunk)).unwrap();
    let batch = batch.expect("an encoder batch");
    let p = &learn.ppo.policy;
    for (t, hist) in seen.iter().enumerate() {
        let rows: Vec<f32> = chunk.critic_obs[t * n * cd..(t + 1) * n * cd]
            .chunks_exact(cd)
            .zip(hist.chunks_exact(h.dim()))
            .flat_map(|(c, w)| c[..ad].iter().chain(w).copied())
            .collect();
        let x = p.actor_inputs(&rows, n).unwrap();
        let w = st.actor_dim;
        assert_eq!(x, st.actor_obs[t * n * w..(t + 1) * n * w], "step {t}");
    }
    assert_eq!(batch.histories, seen.concat());

    // One update trains E and reports every physics field against the constant predictor.
    let stats = learn.update(std::slice::from_ref(&chunk)).unwrap();
    let e = stats.encoder.expect("encoder figures");
    let names: Vec<&str> = e.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, vms_config::obs::PHYSICS_FIELDS);
    for f in &e.fields {
        assert!(f.mse.is_finite() && f.constant_mse > 0.0, "{f:?}");
    }
    assert!(e.loss.is_finite() && e.loss > 0.0);
    assert!(learn.ppo.policy.history_norm.count > 0.0);

    // The checkpoint holds E and its statistics: loaded and resumed policies act the same.
    let dir = tempfile::tempdir().unwrap();
    let (base, _) = learn.save(dir.path()).unwrap();
    let loaded = vms_policy::load(&base).unwrap();
    assert_eq!(loaded.policy.history_norm, learn.ppo.policy.history_norm);
    let rows: Vec<f32> = chunk.critic_obs[..n * cd]
        .chunks_exact(cd)
        .zip(seen[0].chunks_exact(h.dim()))
        .flat_map(|(c, w)| c[..ad].iter().chain(w).copied())
        .collect();
    let ours = learn.ppo.policy.mean_action(&rows, n).unwrap();
    assert_eq!(loaded.act(&rows, n).unwrap(), ours);
    let mut resumed = PpoStage::from_config(&cfg).unwrap();
    resumed.resume(&base).unwrap();
    assert_eq!(resumed.ppo.policy.mean_action(&rows, n).unwrap(), ours);
    assert_eq!(resumed.ppo.policy.version, learn.ppo.policy.version);
}
