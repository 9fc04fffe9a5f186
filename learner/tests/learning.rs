//! collect + learn learns: a fixed-seed PPO run on a small reaching task (a point mass must move to
//! a random goal; reward 0.1 exp(−‖x − g‖² / 0.1)) raises the reward, and every late update lowers the
//! value loss from its first epoch to its last, within a few seconds of training. The G1
//! counterpart is the documented `vms train --preset smoke` run.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vms_actor::collect::ChunkSource;
use vms_actor::{Collector, Environment, StepBatch};
use vms_config::RunnerConfig;
use vms_learner::error::LearnerError;
use vms_learner::in_process::InProcess;
use vms_learner::stats::IterationStats;
use vms_learner::train_loop::{self, Ended, Hooks};
use vms_learner::Stage;
use vms_learner::{
    BatchAssembler, ChunkCounters, ChunkSpec, PenaltyCurriculum, PpoConfig, PpoStage, Refusal,
};
use vms_policy::{ActorConfig, ActorKind, Policy};
use vms_proto::acting::{Acting, ActingError};
use vms_proto::{Headed, PolicyWeights, TrajectoryChunk};

const HORIZON: usize = 40;

struct Reach {
    x: Vec<[f32; 2]>,
    goal: Vec<[f32; 2]>,
    t: Vec<usize>,
    rng: ChaCha8Rng,
    /// Serves reference actions (the direction to the goal) for the imitation term.
    reference: bool,
}

impl Reach {
    fn new(n: usize, seed: u64) -> Reach {
        let mut r = Reach {
            x: vec![[0.0; 2]; n],
            goal: vec![[0.0; 2]; n],
            t: vec![0; n],
            rng: ChaCha8Rng::seed_from_u64(seed),
            reference: false,
        };
        for e in 0..n {
            r.reset(e);
        }
        r
    }
    fn reset(&mut self, e: usize) {
        self.x[e] = [0.0, 0.0];
        self.goal[e] = [
            self.rng.random_range(-1.0..1.0),
            self.rng.random_range(-1.0..1.0),
        ];
        self.t[e] = 0;
    }
    fn obs(&self) -> Vec<f32> {
        self.x
            .iter()
            .zip(&self.goal)
            .flat_map(|(x, g)| [x[0], x[1], g[0] - x[0], g[1] - x[1]])
            .collect()
    }
}

impl Environment for Reach {
    fn num_envs(&self) -> usize {
        self.x.len()
    }
    fn actor_dim(&self) -> usize {
        4
    }
    fn critic_dim(&self) -> usize {
        4
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn layout_hash(&self) -> String {
        "reach".into()
    }
    fn critic_obs(&self) -> Vec<f32> {
        self.obs()
    }
    fn set_penalty_scale(&mut self, _: f64) {}
    fn reference_actions(&self) -> Vec<f32> {
        if !self.reference {
            return Vec::new();
        }
        self.x
            .iter()
            .zip(&self.goal)
            .flat_map(|(x, g)| [g[0] - x[0], g[1] - x[1]])
            .collect()
    }
    fn step(&mut self, actions: &[f32]) -> StepBatch {
        let n = self.num_envs();
        let mut b = StepBatch::default();
        for e in 0..n {
            for k in 0..2 {
                self.x[e][k] += 0.1 * actions[2 * e + k].clamp(-1.0, 1.0);
            }
            let d2 =
                (self.x[e][0] - self.goal[e][0]).powi(2) + (self.x[e][1] - self.goal[e][1]).powi(2);
            self.t[e] += 1;
            let out = self.x[e][0].abs() > 3.0 || self.x[e][1].abs() > 3.0;
            let timeout = self.t[e] >= HORIZON;
            // Scaled like the G1 rewards (Δt-scaled, returns O(1)).
            b.rewards.push(0.1 * (-d2 / 0.1).exp());
            b.terminated.push(out);
            b.truncated.push(timeout && !out);
            if out || timeout {
                self.reset(e);
            }
        }
        b
    }
}

/// The reach task's stage (OMoE actor, no curriculum) and a collector of 32 envs.
fn reach_setup() -> (PpoStage, Collector<Reach>, ChunkSpec) {
    let env = Reach::new(32, 7);
    let actor = ActorConfig {
        kind: ActorKind::Omoe,
        experts: 2,
        expert_hidden: vec![32],
        feature_dim: 16,
        router_hidden: vec![16],
        head_hidden: vec![16],
        init_std: 1.0,
        output_init_scale: 1.0,
    };
    let ppo = PpoConfig {
        critic_hidden: vec![32, 32],
        learning_rate: 3e-4,
        ..PpoConfig::default()
    };
    let cfg = RunnerConfig {
        steps_per_env: 24,
        iterations: 40,
        penalty_curriculum: PenaltyCurriculum {
            enabled: false,
            ..PenaltyCurriculum::default()
        },
        ..RunnerConfig::default()
    };
    let spec = ChunkSpec {
        layout_hash: env.layout_hash(),
        actor_dim: 4,
        critic_dim: 4,
        action_dim: 2,
        steps: cfg.steps_per_env,
        history: None,
        reference_actions: false,
    };
    let learn = PpoStage::new(spec.clone(), actor, ppo, cfg, serde_json::Value::Null).unwrap();
    let policy = Policy::new(learn.ppo.policy.shape.clone(), candle_core::Device::Cpu).unwrap();
    let collector = Collector::new(env, policy, ChunkSource::default(), 11);
    (learn, collector, spec)
}

#[test]
fn fixed_seed_run_raises_reward_and_lowers_value_loss() {
    let (mut learn, mut collector, spec) = reach_setup();
    let mut batches = BatchAssembler::new(spec, 1, 0);
    let stats: Vec<_> = (0..40)
        .map(|_| {
            collector
                .apply_weights(&learn.weights("reach", 0, false).unwrap())
                .unwrap();
            let chunk = collector.collect(24).unwrap();
            batches.offer(chunk, learn.version()).unwrap();
            learn
                .update(&batches.take(learn.version()).unwrap())
                .unwrap()
        })
        .collect();
    assert_eq!(learn.version(), 40);
    assert_eq!(batches.counters.consumed, 40);
    let mean = |r: &[vms_learner::stats::IterationStats],
                f: fn(&vms_learner::stats::IterationStats) -> f64| {
        r.iter().map(f).sum::<f64>() / r.len() as f64
    };
    let (first, last) = (&stats[..5], &stats[35..]);
    let r0 = mean(first, |s| s.mean_reward);
    let r1 = mean(last, |s| s.mean_reward);
    // Within each late update the value loss falls from the first epoch to the last.
    let v0 = mean(last, |s| s.update.value_loss_first_epoch);
    let v1 = mean(last, |s| s.update.value_loss_last_epoch);
    eprintln!("reward {r0:.3} -> {r1:.3}; value loss within an update {v0:.4} -> {v1:.4}");
    assert!(
        r1 > 2.0 * r0 && r1 > r0 + 0.02,
        "reward did not rise: {r0:.3} -> {r1:.3}"
    );
    assert!(r1 <= 0.1, "mean reward {r1} exceeds the per-step maximum");
    assert!(v1 < 0.9 * v0, "value loss did not fall: {v0:.4} -> {v1:.4}");
}

/// The reach collector as the acting side of the in-process loop.
struct ReachActing(Collector<Reach>);

impl Acting for ReachActing {
    type Chunk = TrajectoryChunk;
    fn apply(&mut self, w: &PolicyWeights) -> Result<(), ActingError> {
        Ok(self.0.apply_weights(w)?)
    }
    fn collect(&mut self) -> Result<TrajectoryChunk, ActingError> {
        Ok(self.0.collect(24)?)
    }
}

/// Each iteration's mean reward and the policy lags of its batch.
#[derive(Default)]
struct Record {
    rewards: Vec<f64>,
    lags: Vec<Vec<u64>>,
}

impl Hooks<PpoStage> for Record {
    fn on_iteration(
        &mut self,
        s: &IterationStats,
        _: &PpoStage,
        b: &BatchAssembler,
    ) -> Result<(), LearnerError> {
        self.rewards.push(s.mean_reward);
        self.lags.push(b.last_lags.clone());
        Ok(())
    }
}

/// 40 iterations of the reach task through the in-process transport with policy lag σ, from
/// the saved state `init` (candle draws fresh networks from an unseeded generator).
fn reach_in_process(max_lag: u64, init: &std::path::Path) -> (Record, ChunkCounters) {
    let (mut learn, collector, spec) = reach_setup();
    learn.resume(init).unwrap();
    let mut transport = InProcess::new(ReachActing(collector), max_lag);
    let mut batches = BatchAssembler::new(spec, 1, max_lag);
    let mut record = Record::default();
    let stop = vms_worker::CancellationToken::new();
    let ended = train_loop::run(
        &mut learn,
        &mut batches,
        &mut transport,
        &mut record,
        "reach",
        40,
        &stop,
    )
    .unwrap();
    assert_eq!(ended, Ended::Done);
    assert_eq!(learn.version(), 40);
    (record, batches.counters)
}

/// Collection overlapping the update (σ = 1): the loop takes exactly one chunk per version,
/// none refused, the first acted by the current version and every later one by the version
/// before; it learns as the on-policy loop does, and two runs give the same figures.
#[test]
fn the_overlapped_loop_takes_one_chunk_per_version_one_behind_and_learns() {
    let dir = tempfile::tempdir().unwrap();
    let (init, _) = reach_setup().0.save(dir.path()).unwrap();
    let (over, counters) = reach_in_process(1, &init);
    let every_one = ChunkCounters {
        consumed: 40,
        ..ChunkCounters::default()
    };
    assert_eq!(counters, every_one);
    assert_eq!(over.lags[0], [0]);
    assert!(over.lags[1..].iter().all(|l| l == &[1]), "{:?}", over.lags);
    let mean = |r: &[f64]| r.iter().sum::<f64>() / r.len() as f64;
    let (r0, r1) = (mean(&over.rewards[..5]), mean(&over.rewards[35..]));
    eprintln!("overlapped: reward {r0:.3} -> {r1:.3}");
    assert!(
        r1 > 2.0 * r0 && r1 > r0 + 0.02,
        "reward did not rise: {r0:.3} -> {r1:.3}"
    );
    let (again, _) = reach_in_process(1, &init);
    assert_eq!(over.rewards, again.rewards, "two overlapped runs differ");
    // On-policy through the same transport: every batch by the current version.
    let (on, counters) = reach_in_process(0, &init);
    assert_eq!(counters, every_one);
    assert!(on.lags.iter().all(|l| l == &[0]), "{:?}", on.lags);
    assert_ne!(on.rewards, over.rewards, "the lag changed nothing");
}

/// The assembler holds up to σ + 1 chunks of a unit (a unit acts up to σ chunks ahead of the
/// batch), takes each unit's oldest first, and refuses what the lag does not allow.
#[test]
fn the_assembler_queues_a_units_chunks_up_to_the_lag() {
    let (learn, mut collector, spec) = reach_setup();
    collector
        .apply_weights(&learn.weights("reach", 1, false).unwrap())
        .unwrap();
    let c: Vec<TrajectoryChunk> = (0..3).map(|_| collector.collect(24).unwrap()).collect();
    let seq = |b: &[TrajectoryChunk]| b[0].head().sequence;
    let mut lag1 = BatchAssembler::new(spec.clone(), 1, 1);
    lag1.offer(c[0].clone(), 0).unwrap();
    lag1.offer(c[1].clone(), 0).unwrap();
    assert_eq!(lag1.offer(c[2].clone(), 0), Err(Refusal::Duplicate));
    assert_eq!(lag1.pending(), 2);
    assert_eq!(seq(&lag1.take(0).unwrap()), c[0].head().sequence);
    // At version 1 the second chunk (version 0) is one behind: kept, then taken.
    lag1.advance(1);
    assert_eq!(lag1.pending(), 1);
    assert_eq!(seq(&lag1.take(1).unwrap()), c[1].head().sequence);
    assert_eq!(lag1.last_lags, [1]);
    assert_eq!(lag1.offer(c[0].clone(), 1), Err(Refusal::Duplicate));
    // On-policy: one chunk per unit, and a version-0 chunk is stale at version 1.
    let mut on = BatchAssembler::new(spec, 1, 0);
    on.offer(c[2].clone(), 0).unwrap();
    assert_eq!(on.offer(c[1].clone(), 0), Err(Refusal::Duplicate));
    on.advance(1);
    assert_eq!((on.pending(), on.counters.stale), (0, 1));
    assert_eq!(
        on.offer(c[1].clone(), 1),
        Err(Refusal::Stale {
            version: 0,
            current: 1
        })
    );
}

/// The imitation term end to end: the collector sends every step's reference action, the
/// learner stores it with its row and fits the mean to it (its loss falls); a job whose term is
/// on refuses a chunk without reference actions, naming the field; one whose term is off gets
/// chunks without them.
#[test]
fn the_imitation_term_fits_the_mean_to_the_chunks_reference_actions() {
    let actor = ActorConfig {
        kind: ActorKind::Mlp,
        experts: 2,
        expert_hidden: vec![32],
        feature_dim: 16,
        router_hidden: vec![16],
        head_hidden: vec![16],
        init_std: 0.5,
        output_init_scale: 0.01,
    };
    let ppo = PpoConfig {
        critic_hidden: vec![16],
        learning_rate: 3e-3,
        schedule: vms_learner::Schedule::Fixed,
        imitation_coef: 5.0,
        ..PpoConfig::default()
    };
    let cfg = RunnerConfig {
        steps_per_env: 16,
        iterations: 15,
        penalty_curriculum: PenaltyCurriculum {
            enabled: false,
            ..PenaltyCurriculum::default()
        },
        ..RunnerConfig::default()
    };
    let spec = ChunkSpec {
        layout_hash: "reach".into(),
        actor_dim: 4,
        critic_dim: 4,
        action_dim: 2,
        steps: cfg.steps_per_env,
        history: None,
        reference_actions: true,
    };
    let mut env = Reach::new(16, 3);
    env.reference = true;
    let mut learn = PpoStage::new(
        spec.clone(),
        actor.clone(),
        ppo,
        cfg.clone(),
        serde_json::Value::Null,
    )
    .unwrap();
    let policy = Policy::new(learn.ppo.policy.shape.clone(), candle_core::Device::Cpu).unwrap();
    let mut collector = Collector::new(env, policy, ChunkSource::default(), 5);
    let mut batches = BatchAssembler::new(spec.clone(), 1, 0);
    let losses: Vec<f64> = (0..15)
        .map(|_| {
            collector
                .apply_weights(&learn.weights("reach", 0, false).unwrap())
                .unwrap();
            let chunk = collector.collect(16).unwrap();
            assert_eq!(chunk.reference_actions.len(), 16 * 16 * 2);
            batches.offer(chunk, learn.version()).unwrap();
            let s = learn
                .update(&batches.take(learn.version()).unwrap())
                .unwrap();
            assert_eq!(s.update.imitation_coef, 5.0);
            s.update.imitation_loss
        })
        .collect();
    eprintln!("imitation loss {:.4} -> {:.4}", losses[0], losses[14]);
    assert!(losses[0] > 0.05, "{losses:?}");
    assert!(losses[14] < 0.3 * losses[0], "{losses:?}");
    // A chunk without reference actions is refused by a job that needs them.
    let policy = Policy::new(learn.ppo.policy.shape.clone(), candle_core::Device::Cpu).unwrap();
    let mut plain = Collector::new(Reach::new(16, 4), policy, ChunkSource::default(), 6);
    plain
        .apply_weights(&learn.weights("reach", 0, false).unwrap())
        .unwrap();
    let mut batches = BatchAssembler::new(spec.clone(), 1, 0);
    let e = batches
        .offer(plain.collect(16).unwrap(), learn.version())
        .unwrap_err();
    assert!(e.to_string().contains("reference_actions"), "{e}");
    // A job whose term is off does not ask for them: a collector told so sends none even from
    // envs that have them, and such a job takes its chunks.
    let mut env = Reach::new(16, 4);
    env.reference = true;
    let policy = Policy::new(learn.ppo.policy.shape.clone(), candle_core::Device::Cpu).unwrap();
    let mut off =
        Collector::new(env, policy, ChunkSource::default(), 7).with_reference_actions(false);
    off.apply_weights(&learn.weights("reach", 0, false).unwrap())
        .unwrap();
    let chunk = off.collect(16).unwrap();
    assert!(chunk.reference_actions.is_empty());
    assert_eq!(chunk.actions.len(), 16 * 16 * 2);
    let mut batches = BatchAssembler::new(
        ChunkSpec {
            reference_actions: false,
            ..spec.clone()
        },
        1,
        0,
    );
    batches.offer(chunk, learn.version()).unwrap();
    // Annealed over 2 iterations: the weights carry c_im; while it is above 0 the chunks carry
    // a_ref, after it none are computed or sent, and the job takes them.
    let annealed = PpoConfig {
        imitation_iterations: 2,
        ..learn.ppo.config.clone()
    };
    let mut learn =
        PpoStage::new(spec.clone(), actor, annealed, cfg, serde_json::Value::Null).unwrap();
    let mut env = Reach::new(16, 8);
    env.reference = true;
    let policy = Policy::new(learn.ppo.policy.shape.clone(), candle_core::Device::Cpu).unwrap();
    let mut collector = Collector::new(env, policy, ChunkSource::default(), 9);
    let mut batches = BatchAssembler::new(spec.clone(), 1, 0);
    let mut sent = Vec::new();
    for _ in 0..4 {
        let w = learn.weights("reach", 0, false).unwrap();
        collector.apply_weights(&w).unwrap();
        let chunk = collector.collect(16).unwrap();
        sent.push((w.imitation_coef, chunk.reference_actions.len()));
        batches.offer(chunk, learn.version()).unwrap();
        let s = learn
            .update(&batches.take(learn.version()).unwrap())
            .unwrap();
        assert_eq!(s.update.imitation_coef, w.imitation_coef);
    }
    assert_eq!(
        sent,
        vec![(5.0, 16 * 16 * 2), (2.5, 16 * 16 * 2), (0.0, 0), (0.0, 0)]
    );
}

/// A checkpoint holds what an exact resume needs: a learner resumed from iteration 2 makes the
/// same third update, bit for bit, as the one that never stopped (the Adam moments and the
/// minibatch-shuffling stream are restored; without either the parameters differ).
#[test]
fn resume_from_a_checkpoint_is_exact() {
    let actor = ActorConfig {
        kind: ActorKind::Omoe,
        experts: 2,
        expert_hidden: vec![16],
        feature_dim: 8,
        router_hidden: vec![8],
        head_hidden: vec![8],
        init_std: 1.0,
        output_init_scale: 1.0,
    };
    let ppo = PpoConfig {
        critic_hidden: vec![16],
        ..PpoConfig::default()
    };
    let cfg = RunnerConfig {
        steps_per_env: 8,
        ..RunnerConfig::default()
    };
    let spec = ChunkSpec {
        layout_hash: "reach".into(),
        actor_dim: 4,
        critic_dim: 4,
        action_dim: 2,
        steps: 8,
        history: None,
        reference_actions: false,
    };
    let new_learn = || {
        PpoStage::new(
            spec.clone(),
            actor.clone(),
            ppo.clone(),
            cfg.clone(),
            serde_json::Value::Null,
        )
        .unwrap()
    };
    let mut a = new_learn();
    let policy = Policy::new(a.ppo.policy.shape.clone(), candle_core::Device::Cpu).unwrap();
    let mut collector = Collector::new(Reach::new(8, 3), policy, ChunkSource::default(), 5);
    let mut chunk = |l: &PpoStage| {
        collector
            .apply_weights(&l.weights("reach", 0, false).unwrap())
            .unwrap();
        collector.collect(8).unwrap()
    };
    for _ in 0..2 {
        let c = chunk(&a);
        a.update(&[c]).unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let (base, files) = a.save(dir.path()).unwrap();
    assert!(files
        .iter()
        .any(|f| f.to_string_lossy().ends_with(".optim.safetensors")));
    let third = chunk(&a);
    a.update(std::slice::from_ref(&third)).unwrap();
    let mut b = new_learn();
    b.resume(&base).unwrap();
    assert_eq!((b.iteration, b.version()), (2, 2));
    b.update(&[third]).unwrap();
    let (pa, pb) = (
        a.ppo.policy.named_params().unwrap(),
        b.ppo.policy.named_params().unwrap(),
    );
    assert_eq!(pa, pb, "the resumed learner's third update differs");
    assert_eq!(a.ppo.policy.actor_norm, b.ppo.policy.actor_norm);

    // The JSON is the last file written (an uploader in this order publishes whole
    // checkpoints), and a checkpoint without its optimizer file is refused without changing
    // the learner that tried it.
    assert!(files.last().unwrap().to_string_lossy().ends_with(".json"));
    std::fs::remove_file(base.with_extension("optim.safetensors")).unwrap();
    let mut c = new_learn();
    let fresh = c.ppo.policy.named_params().unwrap();
    assert!(c.resume(&base).is_err());
    assert_eq!((c.iteration, c.version(), c.samples), (0, 0, 0));
    assert_eq!(c.ppo.policy.named_params().unwrap(), fresh);
}

/// Episodes of a fixed length that all end the same way: by time-out or by termination.
struct Clock {
    t: Vec<usize>,
    len: usize,
    terminate: bool,
    /// The assist scale the collector last set.
    assist: f64,
    /// The termination slack the collector last set.
    slack: f64,
}

impl Environment for Clock {
    fn num_envs(&self) -> usize {
        self.t.len()
    }
    fn actor_dim(&self) -> usize {
        4
    }
    fn critic_dim(&self) -> usize {
        4
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn layout_hash(&self) -> String {
        "clock".into()
    }
    fn critic_obs(&self) -> Vec<f32> {
        self.t
            .iter()
            .flat_map(|&t| [t as f32 / 40.0, 0.0, 0.0, 0.0])
            .collect()
    }
    fn set_penalty_scale(&mut self, _: f64) {}
    fn set_assist_scale(&mut self, scale: f64) {
        self.assist = scale;
    }
    fn set_termination_slack(&mut self, slack: f64) {
        self.slack = slack;
    }
    fn step(&mut self, _actions: &[f32]) -> StepBatch {
        let mut b = StepBatch::default();
        for t in &mut self.t {
            *t += 1;
            let end = *t >= self.len;
            b.rewards.push(0.01);
            b.terminated.push(end && self.terminate);
            b.truncated.push(end && !self.terminate);
            if end {
                *t = 0;
            }
        }
        b
    }
}

/// A small MLP stage under `cfg` (48 steps per env) on the clock task, and a collector of 16
/// envs whose 40-step episodes all end by time-out or all by termination.
fn clock_stage(cfg: RunnerConfig, terminate: bool) -> (PpoStage, Collector<Clock>, ChunkSpec) {
    let actor = ActorConfig {
        kind: ActorKind::Mlp,
        experts: 2,
        expert_hidden: vec![8],
        feature_dim: 8,
        router_hidden: vec![8],
        head_hidden: vec![8],
        init_std: 1.0,
        output_init_scale: 1.0,
    };
    let spec = ChunkSpec {
        layout_hash: "clock".into(),
        actor_dim: 4,
        critic_dim: 4,
        action_dim: 2,
        steps: 48,
        history: None,
        reference_actions: false,
    };
    let learn = PpoStage::new(
        spec.clone(),
        actor,
        PpoConfig {
            critic_hidden: vec![8],
            ..PpoConfig::default()
        },
        RunnerConfig {
            steps_per_env: 48,
            ..cfg
        },
        serde_json::Value::Null,
    )
    .unwrap();
    let policy = Policy::new(learn.ppo.policy.shape.clone(), candle_core::Device::Cpu).unwrap();
    let env = Clock {
        t: (0..16).map(|e| e % 40).collect(),
        len: 40,
        terminate,
        assist: f64::NAN,
        slack: f64::NAN,
    };
    (
        learn,
        Collector::new(env, policy, ChunkSource::default(), 5),
        spec,
    )
}

/// The penalty curriculum follows how episodes end, not how long they are: on 40-step
/// episodes (far below the 150-step level it once had) that all end by time-out, the scale
/// rises every iteration; when every episode is a termination it falls.
#[test]
fn penalty_curriculum_rises_on_short_episodes_that_end_by_time_out() {
    for terminate in [false, true] {
        let cfg = RunnerConfig {
            penalty_curriculum: PenaltyCurriculum::default(),
            ..RunnerConfig::default()
        };
        let (mut learn, mut collector, spec) = clock_stage(cfg, terminate);
        let mut batches = BatchAssembler::new(spec, 1, 0);
        let s0 = learn.penalty_scale;
        for _ in 0..3 {
            collector
                .apply_weights(&learn.weights("clock", 0, false).unwrap())
                .unwrap();
            batches
                .offer(collector.collect(48).unwrap(), learn.version())
                .unwrap();
            let s = learn
                .update(&batches.take(learn.version()).unwrap())
                .unwrap();
            assert!(s.mean_episode_length <= 40.0);
            assert_eq!(s.timeout_fraction, if terminate { 0.0 } else { 1.0 });
        }
        let want = s0 * if terminate { 0.98f64 } else { 1.02 }.powi(3);
        assert!(
            (learn.penalty_scale - want).abs() < 1e-12,
            "terminate {terminate}: {} vs {want}",
            learn.penalty_scale
        );
    }
}

/// The assist curriculum (`runner.assist`) and the termination curriculum
/// (`runner.termination_curriculum`): each learner's scale s reaches the envs with the weights,
/// falls by δ per iteration while episodes end by time-out and rises while they fail, is
/// reported per iteration, saved in the checkpoint and restored on resume; off, it is 0.
#[test]
fn the_assist_and_termination_scales_anneal_reach_the_envs_and_survive_a_resume() {
    use vms_config::{AssistCurriculum, TerminationCurriculum};
    for terminate in [false, true] {
        let cfg = RunnerConfig {
            assist: AssistCurriculum {
                enabled: true,
                initial: 0.5,
                step: 0.1,
                ..AssistCurriculum::default()
            },
            termination_curriculum: TerminationCurriculum {
                enabled: true,
                initial: 1.0,
                step: 0.25,
                ..TerminationCurriculum::default()
            },
            ..RunnerConfig::default()
        };
        let (mut learn, mut collector, spec) = clock_stage(cfg.clone(), terminate);
        assert_eq!((learn.assist_scale, learn.termination_slack), (0.5, 1.0));
        let mut batches = BatchAssembler::new(spec, 1, 0);
        let mut seen = Vec::new();
        for _ in 0..3 {
            collector
                .apply_weights(&learn.weights("clock", 0, false).unwrap())
                .unwrap();
            let chunk = collector.collect(48).unwrap();
            assert_eq!(collector.env.assist, learn.assist_scale);
            assert_eq!(chunk.assist_scale, learn.assist_scale);
            assert_eq!(collector.env.slack, learn.termination_slack);
            assert_eq!(chunk.termination_slack, learn.termination_slack);
            batches.offer(chunk, learn.version()).unwrap();
            let s = learn
                .update(&batches.take(learn.version()).unwrap())
                .unwrap();
            seen.push((s.assist_scale, s.termination_slack));
        }
        // Time-outs take help away (0.5, 0.4, 0.3 → 0.2 and 1, 0.75, 0.5 → 0.25); failures
        // give it back up to s0.
        let want: Vec<(f64, f64)> = if terminate {
            vec![(0.5, 1.0); 3]
        } else {
            vec![(0.5, 1.0), (0.4, 0.75), (0.3, 0.5)]
        };
        for (a, b) in seen.iter().zip(&want) {
            assert!(
                (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12,
                "terminate {terminate}: {seen:?} vs {want:?}"
            );
        }
        let now = (learn.assist_scale, learn.termination_slack);
        let end = if terminate { (0.5, 1.0) } else { (0.2, 0.25) };
        assert!(
            (now.0 - end.0).abs() < 1e-12 && (now.1 - end.1).abs() < 1e-12,
            "{now:?}"
        );
        let dir = tempfile::tempdir().unwrap();
        let (base, _) = learn.save(dir.path()).unwrap();
        let mut resumed = clock_stage(cfg.clone(), terminate).0;
        resumed.resume(&base).unwrap();
        assert_eq!((resumed.assist_scale, resumed.termination_slack), now);
        // A run resumed with the curricula off has neither.
        let off_cfg = RunnerConfig {
            assist: AssistCurriculum::default(),
            termination_curriculum: TerminationCurriculum::default(),
            ..cfg.clone()
        };
        let mut off = clock_stage(off_cfg, terminate).0;
        off.resume(&base).unwrap();
        assert_eq!((off.assist_scale, off.termination_slack), (0.0, 0.0));
        let w = off.weights("clock", 0, false).unwrap();
        assert_eq!((w.assist_scale, w.termination_slack), (0.0, 0.0));
    }
}

/// Symmetry augmentation (`ppo.symmetry`): with the reach task's mirror (y ↦ −y, exact for
/// this task) every batch holds each transition and, after it, its mirror — the mirrored
/// observation normalized as the original is, the mirrored action, the same value, return and
/// advantage, and μ_old, σ_old, log π_old of the pre-update policy at the mirrored state, so
/// that every ratio, mirrored rows included, is 1 before the update's first step (with all
/// advantages positive the surrogate is then −mean Â < 0; reusing the original's log π_old
/// made the mirrors' ratios anything); the KL that adapts the rate is the originals' alone —
/// and the run learns.
#[test]
fn symmetry_augmentation_appends_each_transitions_mirror_and_learns() {
    use vms_config::symmetry::SignedPermutation;
    let (mut learn, mut collector, spec) = reach_setup();
    let critic = SignedPermutation {
        index: vec![0, 1, 2, 3],
        sign: vec![1.0, -1.0, 1.0, -1.0],
    };
    let action = SignedPermutation {
        index: vec![0, 1],
        sign: vec![1.0, -1.0],
    };
    let err = learn
        .set_symmetry(action.clone(), action.clone())
        .unwrap_err()
        .to_string();
    assert!(err.contains("ppo.symmetry"), "{err}");
    learn.set_symmetry(critic.clone(), action.clone()).unwrap();
    let mut batches = BatchAssembler::new(spec, 1, 0);
    let mut rewards = Vec::new();
    for k in 0..40 {
        collector
            .apply_weights(&learn.weights("reach", 0, false).unwrap())
            .unwrap();
        let chunk = collector.collect(24).unwrap();
        if k == 3 {
            let (st, _, _) = learn.storage(std::slice::from_ref(&chunk)).unwrap();
            let n = 24 * 32;
            assert_eq!((st.len(), st.steps, st.envs), (2 * n, 48, 32));
            // The learning rate adapts on the behaviour policy's own transitions only.
            assert_eq!(st.kl_rows, Some(n));
            let halves = |v: &[f32], d: usize| (v[..n * d].to_vec(), v[n * d..].to_vec());
            let (a, b) = halves(&st.actions, 2);
            let mut m = Vec::new();
            action.apply_rows(&a, &mut m);
            assert_eq!(m, b);
            for v in [&st.values, &st.advantages, &st.returns] {
                let (a, b) = halves(v, 1);
                assert_eq!(a, b);
            }
            let mut want = Vec::new();
            critic.apply_rows(&chunk.critic_obs, &mut want);
            learn.ppo.policy.actor_norm.normalize(&mut want);
            assert_eq!(&st.actor_obs[n * 4..], &want[..]);
            // μ_old of a mirror is the policy's at the mirrored state, not the mirrored mean
            // (the policy is not symmetric: the two differ), σ_old the policy's own.
            let mu = learn.ppo.policy.mean_normalized(&want, n).unwrap();
            assert_eq!(&st.means[n * 2..], &mu[..]);
            let (mo, _) = halves(&st.means, 2);
            let mut mirrored_mean = Vec::new();
            action.apply_rows(&mo, &mut mirrored_mean);
            let gap = mirrored_mean
                .iter()
                .zip(&mu)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0f32, f32::max);
            assert!(gap > 1e-3, "the policy is already symmetric: {gap}");
            let sigma = learn.ppo.policy.std().unwrap();
            assert!(st.stds[n * 2..].chunks(2).all(|s| s == &sigma[..]));
            // Every ratio starts at 1, and with positive advantages the surrogate is negative.
            let rho = learn.ppo.ratios(&st).unwrap();
            let worst = rho.iter().map(|r| (r - 1.0).abs()).fold(0.0f32, f32::max);
            assert!(worst < 1e-4, "a ratio is {worst} from 1 before any step");
            let surrogate = -rho
                .iter()
                .zip(&st.advantages)
                .map(|(r, a)| (r * a.abs()).min(r.clamp(0.8, 1.2) * a.abs()) as f64)
                .sum::<f64>()
                / rho.len() as f64;
            assert!(surrogate < 0.0, "{surrogate}");
        }
        batches.offer(chunk, learn.version()).unwrap();
        rewards.push(
            learn
                .update(&batches.take(learn.version()).unwrap())
                .unwrap()
                .mean_reward,
        );
    }
    let (r0, r1) = (
        rewards[..5].iter().sum::<f64>() / 5.0,
        rewards[35..].iter().sum::<f64>() / 5.0,
    );
    assert!(
        r1 > 2.0 * r0 && r1 > r0 + 0.02,
        "reward did not rise: {r0:.3} -> {r1:.3}"
    );
}
