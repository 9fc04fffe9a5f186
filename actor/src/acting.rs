//! The acting side of a unit, built once for every caller: a teacher's PPO rollouts or a
//! student's DAgger rollouts, each with its env batch and acting policy and one seed rule.
//! The actor service follows the learner's versions with one ([`crate::worker`]); `vms train`,
//! `vms distill` and the benches drive the same type in process.

use std::sync::Arc;

use vms_config::{BetaSchedule, DistillConfig, TrainConfig};
use vms_policy::{Policy, PolicyKind};
use vms_proto::acting::{Acting, ActingError};
use vms_proto::{DaggerChunk, EnvView, PolicyWeights, TrajectoryChunk};
use vms_robot::Robot;
use vms_sim::env::Reference;
use vms_sim::vec_env::{episode_seed, VecEnv};

use crate::collect::{ChunkSource, Collector};
use crate::dagger::DaggerCollector;
use crate::environment::SimEnv;
use crate::error::ActorError;

/// The seeds of a unit's acting side, from one base seed (the run's, or the unit's the
/// coordinator assigns) and the iteration the run starts at, so that a resumed run does not
/// replay the env draws and action noise of its first iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seeds {
    /// The env batch (motion sampling, randomization, pushes, noised starts).
    pub envs: u64,
    /// The acting policy's sampler (teacher) or the β coin (student).
    pub actions: u64,
}

impl Seeds {
    pub fn of(base: u64, start_iteration: u64) -> Seeds {
        Seeds {
            envs: episode_seed(base, 0, start_iteration),
            actions: episode_seed(base, usize::MAX, start_iteration),
        }
    }
}

/// The acting policy of a trainer config: where the networks run (CPU: acting is batched
/// over the envs of one unit).
fn device() -> candle_core::Device {
    candle_core::Device::Cpu
}

/// A teacher unit: PPO rollouts with actions sampled from π(a | s_tea, g_tea).
pub struct TeacherActing {
    collector: Collector<SimEnv>,
    steps: usize,
}

impl TeacherActing {
    /// `num_envs` envs of `cfg` over `refs`, collecting `cfg.runner.steps_per_env` steps per
    /// chunk.
    pub fn new(
        cfg: &TrainConfig,
        refs: Arc<Vec<Reference>>,
        num_envs: usize,
        seeds: Seeds,
        source: ChunkSource,
    ) -> Result<TeacherActing, ActorError> {
        let env = SimEnv(VecEnv::new(
            Robot::g1(),
            refs,
            cfg.env.clone(),
            num_envs,
            seeds.envs,
        ));
        let mut policy = Policy::new(vms_policy::shape_of(cfg, PolicyKind::Teacher), device())?;
        if policy.device().is_cpu() {
            policy.set_precision(vms_policy::fused::Precision::resolve(cfg.ppo.precision)?);
        }
        let collector = Collector::new(env, policy, source, seeds.actions)
            .with_reference_actions(cfg.ppo.reference_actions());
        Ok(TeacherActing {
            collector,
            steps: cfg.runner.steps_per_env,
        })
    }

    /// Records env 0's steps of every chunk for the live viewer ([`Acting::view`]).
    pub fn with_view(mut self, on: bool) -> TeacherActing {
        self.collector.set_view(on);
        self
    }

    /// The collector (for benches that time its phases).
    pub fn collector(&mut self) -> &mut Collector<SimEnv> {
        &mut self.collector
    }
}

impl Acting for TeacherActing {
    type Chunk = TrajectoryChunk;
    fn apply(&mut self, w: &PolicyWeights) -> Result<(), ActingError> {
        Ok(self.collector.apply_weights(w)?)
    }
    fn collect(&mut self) -> Result<TrajectoryChunk, ActingError> {
        Ok(self.collector.collect(self.steps)?)
    }
    fn view(&mut self) -> Option<EnvView> {
        let steps = self.collector.take_view()?;
        Some(EnvView {
            job_id: self.collector.source.job_id.clone(),
            actor_id: self.collector.source.actor_id.clone(),
            policy_version: self.collector.policy.version,
            steps,
        })
    }
}

/// The frozen teachers of a distillation and the teacher of each reference motion.
pub struct Teachers {
    pub policies: Vec<Policy>,
    pub teacher_of: Vec<usize>,
}

impl Teachers {
    /// One teacher labelling all `motions` reference motions.
    pub fn one(teacher: Policy, motions: usize) -> Teachers {
        Teachers {
            policies: vec![teacher],
            teacher_of: vec![0; motions],
        }
    }
}

/// A student unit: DAgger rollouts, the student acting on (s_stu, g_stu) and the teacher's
/// action executed with probability β (from the followed version's iteration), every state
/// labelled by the frozen teacher.
pub struct StudentActing {
    collector: DaggerCollector,
    steps: usize,
    schedule: BetaSchedule,
    beta: f64,
}

impl StudentActing {
    /// `num_envs` envs of the student's config `tc` (`distill.student_config(teacher, …)`)
    /// over `refs`, labelled by `teacher`.
    pub fn new(
        distill: &DistillConfig,
        tc: &TrainConfig,
        teacher: Policy,
        refs: Arc<Vec<Reference>>,
        num_envs: usize,
        seeds: Seeds,
        source: ChunkSource,
    ) -> Result<StudentActing, ActorError> {
        let teachers = Teachers::one(teacher, refs.len());
        Self::with_teachers(distill, tc, teachers, refs, num_envs, seeds, source)
    }

    /// The same with one teacher per motion cluster (`teachers.teacher_of[m]` labels
    /// reference m of `refs`).
    pub fn with_teachers(
        distill: &DistillConfig,
        tc: &TrainConfig,
        teachers: Teachers,
        refs: Arc<Vec<Reference>>,
        num_envs: usize,
        seeds: Seeds,
        source: ChunkSource,
    ) -> Result<StudentActing, ActorError> {
        let env = SimEnv(VecEnv::new(
            Robot::g1(),
            refs,
            tc.env.clone(),
            num_envs,
            seeds.envs,
        ));
        let student = Policy::new(vms_policy::shape_of(tc, PolicyKind::Student), device())?;
        let collector = DaggerCollector::with_teachers(
            env,
            teachers.policies,
            teachers.teacher_of,
            student,
            source,
            seeds.actions,
        )?;
        Ok(StudentActing {
            collector,
            steps: distill.steps_per_env,
            schedule: distill.beta.clone(),
            beta: 1.0,
        })
    }
}

impl Acting for StudentActing {
    type Chunk = DaggerChunk;
    fn apply(&mut self, w: &PolicyWeights) -> Result<(), ActingError> {
        self.collector.apply_weights(w)?;
        self.beta = self.schedule.beta(w.iteration as usize);
        Ok(())
    }
    fn collect(&mut self) -> Result<DaggerChunk, ActingError> {
        Ok(self.collector.collect(self.steps, self.beta)?)
    }
}
