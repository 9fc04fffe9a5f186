//! DAgger rollouts (paper §III-D, Ross et al. 2011): N envs driven by the student π_stu on its
//! own observation [s_stu, g_stu], except that in each env and step the frozen teacher's action
//! is executed instead with probability β; the teacher labels every visited state with its
//! deterministic action μ_tea from its own (privileged) observation of that same state. The
//! result is a [`DaggerChunk`]: the student's raw observations and the labels, which is all the
//! regression (`vms_learner::distill`) needs, plus what replays each episode. With a history
//! encoder the teacher reads its K-step history too, and the student the frozen encoder's
//! latent of its own (the history is its state, so its raw observation is still all it needs).
//! With several teachers (the many-teacher route, `vms_config::teachers`) each env's state is
//! labelled by the teacher of the clip its episode runs, and that teacher's action is the one
//! executed under β.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vms_policy::Policy;
use vms_proto::DaggerChunk;

use crate::collect::{start, ChunkSource, EpisodeTally};
use crate::environment::{Environment, SimEnv};
use crate::error::ActorError;

pub struct DaggerCollector {
    pub env: SimEnv,
    /// The frozen teachers (actors on the teacher observation): one, or one per motion cluster.
    pub teachers: Vec<Policy>,
    /// The teacher of each of the envs' reference motions (an index into `teachers`).
    teacher_of: Vec<usize>,
    /// The student being distilled (actor on the student observation), version
    /// `student.version`.
    pub student: Policy,
    pub source: ChunkSource,
    /// Sequence number of the next chunk.
    pub sequence: u64,
    rng: ChaCha8Rng,
    tally: EpisodeTally,
}

impl DaggerCollector {
    /// `seed` drives the β coin flips (the envs have their own seeds).
    pub fn new(
        env: SimEnv,
        teacher: Policy,
        student: Policy,
        source: ChunkSource,
        seed: u64,
    ) -> Result<DaggerCollector, ActorError> {
        let motions = env.0.envs[0].motions();
        Self::with_teachers(env, vec![teacher], vec![0; motions], student, source, seed)
    }

    /// Several teachers: `teacher_of[m]` labels the envs' reference motion m.
    pub fn with_teachers(
        env: SimEnv,
        teachers: Vec<Policy>,
        teacher_of: Vec<usize>,
        student: Policy,
        source: ChunkSource,
        seed: u64,
    ) -> Result<DaggerCollector, ActorError> {
        let l = env.0.envs[0].layouts();
        let (td, sd) = (l.teacher_dim(), l.student_dim());
        for (k, t) in teachers.iter().enumerate() {
            if t.shape.actor_dim != td {
                return Err(ActorError::Config(format!(
                    "teacher {k} reads {} observation values, the teacher observation has {td}",
                    t.shape.actor_dim
                )));
            }
        }
        if student.shape.actor_dim != sd {
            return Err(ActorError::Config(format!(
                "student reads {} observation values, the student observation has {sd}",
                student.shape.actor_dim
            )));
        }
        let motions = env.0.envs[0].motions();
        if teacher_of.len() != motions || teacher_of.iter().any(|&k| k >= teachers.len()) {
            return Err(ActorError::Config(format!(
                "{} teacher labels for {motions} motions and {} teachers",
                teacher_of.len(),
                teachers.len()
            )));
        }
        let n = env.num_envs();
        Ok(DaggerCollector {
            env,
            teachers,
            teacher_of,
            student,
            source,
            sequence: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            tally: EpisodeTally::new(n),
        })
    }

    /// Every env's label μ_tea (envs × actions): from the teacher of the clip its episode runs,
    /// on that teacher's observation (with its history where it has an encoder).
    fn labels(&self) -> Result<Vec<f32>, ActorError> {
        let n = self.env.num_envs();
        if let [t] = self.teachers.as_slice() {
            let obs = match t.encoder {
                Some(_) => self.env.0.teacher_history_obs(),
                None => self.env.0.teacher_obs(),
            };
            return Ok(t.mean_action(&obs, n)?);
        }
        // Each kind of teacher observation built once per step, for the teachers that read it.
        let plain = self
            .teachers
            .iter()
            .any(|t| t.encoder.is_none())
            .then(|| self.env.0.teacher_obs());
        let history = self
            .teachers
            .iter()
            .any(|t| t.encoder.is_some())
            .then(|| self.env.0.teacher_history_obs());
        let a = self.env.action_dim();
        let mut out = vec![0.0f32; n * a];
        for (k, t) in self.teachers.iter().enumerate() {
            let rows: Vec<usize> = (0..n)
                .filter(|&e| self.teacher_of[self.env.0.envs[e].episode.motion] == k)
                .collect();
            if rows.is_empty() {
                continue;
            }
            let obs = match t.encoder {
                Some(_) => history.as_deref(),
                None => plain.as_deref(),
            }
            .expect("built above for every teacher that reads it");
            let w = obs.len() / n;
            let sub: Vec<f32> = rows
                .iter()
                .flat_map(|&e| obs[e * w..(e + 1) * w].iter().copied())
                .collect();
            let l = t.mean_action(&sub, rows.len())?;
            for (j, &e) in rows.iter().enumerate() {
                out[e * a..(e + 1) * a].copy_from_slice(&l[j * a..(j + 1) * a]);
            }
        }
        Ok(out)
    }

    /// Follows the learner's student version `w` (its parameters, normalizers and version).
    pub fn apply_weights(&mut self, w: &vms_proto::PolicyWeights) -> Result<(), ActorError> {
        let hash = self.env.layout_hash();
        crate::weights::apply(&mut self.student, w, &hash)
    }

    /// Steps every env `steps` times, executing the teacher's action with probability `beta`
    /// (per env and step) and the student's deterministic action otherwise.
    pub fn collect(&mut self, steps: usize, beta: f64) -> Result<DaggerChunk, ActorError> {
        if !(0.0..=1.0).contains(&beta) {
            return Err(ActorError::Config(format!(
                "beta {beta} is not a probability"
            )));
        }
        let n = self.env.num_envs();
        let a = self.env.action_dim();
        let sd = self.student.shape.actor_dim;
        let mut c = DaggerChunk {
            header: Some(self.source.header(
                self.sequence,
                self.student.version,
                self.env.layout_hash(),
                n,
                steps,
            )),
            student_dim: sd as u32,
            action_dim: a as u32,
            beta,
            ..DaggerChunk::default()
        };
        c.student_obs.reserve(steps * n * sd);
        c.teacher_actions.reserve(steps * n * a);
        c.episodes = (0..n)
            .map(|e| start(e as u32, 0, self.env.episode(e)))
            .collect();
        for t in 0..steps {
            let sobs = self.env.0.student_obs();
            let labels = self.labels()?;
            let coins: Vec<bool> = (0..n).map(|_| self.rng.random_bool(beta)).collect();
            let exec = if coins.iter().all(|&x| x) {
                labels.clone()
            } else {
                let mut mixed = self.student.mean_action(&sobs, n)?;
                for (e, &teacher) in coins.iter().enumerate() {
                    if teacher {
                        mixed[e * a..(e + 1) * a].copy_from_slice(&labels[e * a..(e + 1) * a]);
                    }
                }
                mixed
            };
            let b = self.env.step(&exec);
            c.student_obs.extend_from_slice(&sobs);
            c.teacher_actions.extend_from_slice(&labels);
            c.teacher_executed.extend(coins.iter().map(|&x| x as u8));
            self.tally
                .record(&b, t, steps, &self.env, &mut c.finished, &mut c.episodes);
        }
        self.sequence += 1;
        Ok(c)
    }
}
