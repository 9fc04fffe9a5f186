//! Batch assembly from chunks: the learner's gate between the transport and the update (PPO's
//! trajectory chunks, DAgger's labelled ones). A chunk is taken when its observation layout
//! and sizes are the job's, its values are finite, its unit is one of the job's, its (lease,
//! sequence) has not been seen, and its policy version is within the allowed lag of the
//! current one; the others are dropped and counted. A batch is one chunk per work unit, all
//! acted by versions within the lag; it is ready when every unit of the job has contributed.

use std::collections::{BTreeMap, HashSet, VecDeque};

use vms_proto::{DaggerChunk, Headed, TrajectoryChunk};

use crate::history::HistorySpec;

/// What the assembler needs of a chunk; `Spec` is what every chunk of a job must agree on.
pub trait Chunk: prost::Message + Default + Send + Headed + 'static {
    type Spec: Clone + std::fmt::Debug + Send;
    /// The message's name in errors.
    const NAME: &'static str;
    /// Layout, sizes and finiteness against the job's spec (the error says what is wrong).
    fn check(&self, spec: &Self::Spec) -> Result<(), String>;
    /// Env steps in the chunk.
    fn transitions(&self) -> u64 {
        self.head().transitions()
    }
}

/// The index of the first non-finite value of any of `fields`, named.
fn non_finite(fields: &[(&str, &[f32])]) -> Result<(), String> {
    for (name, v) in fields {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("{name}[{i}] is not finite"));
        }
    }
    Ok(())
}

/// Each field's length against what the spec implies.
fn lengths(fields: &[(&str, usize, usize)]) -> Result<(), String> {
    for (name, got, want) in fields {
        if got != want {
            return Err(format!("{name} has {got} values, expected {want}"));
        }
    }
    Ok(())
}

impl Chunk for TrajectoryChunk {
    type Spec = ChunkSpec;
    const NAME: &'static str = "TrajectoryChunk";

    fn check(&self, s: &ChunkSpec) -> Result<(), String> {
        let c = self;
        let h = c.header.as_ref().ok_or("no header")?;
        if h.layout_hash != s.layout_hash {
            return Err(format!(
                "observation layout {} (the job's is {})",
                h.layout_hash, s.layout_hash
            ));
        }
        let dims = (
            c.actor_dim as usize,
            c.critic_dim as usize,
            c.action_dim as usize,
        );
        if dims != (s.actor_dim, s.critic_dim, s.action_dim) || h.steps as usize != s.steps {
            return Err(format!(
                "sizes (actor {}, critic {}, action {}, steps {}), expected ({}, {}, {}, {})",
                dims.0, dims.1, dims.2, h.steps, s.actor_dim, s.critic_dim, s.action_dim, s.steps
            ));
        }
        let (n, t) = (h.num_envs as usize, h.steps as usize);
        let rows = n * t;
        lengths(&[
            ("critic_obs", c.critic_obs.len(), rows * s.critic_dim),
            ("actions", c.actions.len(), rows * s.action_dim),
            ("means", c.means.len(), rows * s.action_dim),
            ("log_probs", c.log_probs.len(), rows),
            ("rewards", c.rewards.len(), rows),
            ("terminated", c.terminated.len(), rows),
            ("truncated", c.truncated.len(), rows),
            ("stds", c.stds.len(), s.action_dim),
            ("bootstrap_obs", c.bootstrap_obs.len(), n * s.critic_dim),
        ])?;
        // Required when the job's imitation term reads them and was on for the weights that
        // acted the chunk (c_im > 0; none are sent once it has been annealed to 0); otherwise
        // ignored unless sent.
        if (s.reference_actions && c.imitation_coef > 0.0) || !c.reference_actions.is_empty() {
            lengths(&[(
                "reference_actions",
                c.reference_actions.len(),
                rows * s.action_dim,
            )])?;
        }
        if let Some(h) = s.history {
            crate::history::check(c, h)?;
        }
        non_finite(&[
            ("reference_actions", &c.reference_actions),
            ("history", &c.history),
            ("history_start", &c.history_start),
            ("critic_obs", &c.critic_obs),
            ("actions", &c.actions),
            ("means", &c.means),
            ("log_probs", &c.log_probs),
            ("rewards", &c.rewards),
            ("stds", &c.stds),
            ("bootstrap_obs", &c.bootstrap_obs),
        ])
    }
}

impl Chunk for DaggerChunk {
    type Spec = DistillSpec;
    const NAME: &'static str = "DaggerChunk";

    fn check(&self, s: &DistillSpec) -> Result<(), String> {
        let c = self;
        let h = c.header.as_ref().ok_or("no header")?;
        if h.layout_hash != s.layout_hash {
            return Err(format!(
                "observation layout {} (the student's is {})",
                h.layout_hash, s.layout_hash
            ));
        }
        if c.student_dim as usize != s.student_dim || c.action_dim as usize != s.action_dim {
            return Err(format!(
                "sizes (student {}, action {}), expected ({}, {})",
                c.student_dim, c.action_dim, s.student_dim, s.action_dim
            ));
        }
        let rows = h.steps as usize * h.num_envs as usize;
        lengths(&[
            ("student_obs", c.student_obs.len(), rows * s.student_dim),
            (
                "teacher_actions",
                c.teacher_actions.len(),
                rows * s.action_dim,
            ),
            ("teacher_executed", c.teacher_executed.len(), rows),
        ])?;
        non_finite(&[
            ("student_obs", &c.student_obs),
            ("teacher_actions", &c.teacher_actions),
        ])?;
        if !(0.0..=1.0).contains(&c.beta) {
            return Err(format!("beta {} is not a probability", c.beta));
        }
        Ok(())
    }
}

/// What every chunk of the job must agree on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChunkSpec {
    pub layout_hash: String,
    pub actor_dim: usize,
    pub critic_dim: usize,
    pub action_dim: usize,
    pub steps: usize,
    /// The K-step histories every chunk carries (policies with a history encoder).
    pub history: Option<HistorySpec>,
    /// The job's imitation term reads reference actions (c_im > 0 at its start): every chunk
    /// acted while the term is on (its `imitation_coef` > 0) carries them.
    pub reference_actions: bool,
}

/// What every chunk of a distillation must match.
#[derive(Debug, Clone, PartialEq)]
pub struct DistillSpec {
    pub layout_hash: String,
    pub student_dim: usize,
    pub action_dim: usize,
}

/// Counters of every chunk offered (what the learner reports as progress).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ChunkCounters {
    /// Taken into a batch.
    pub consumed: u64,
    /// Acted by a policy version older than the lag allows.
    pub stale: u64,
    /// A (lease, sequence) already seen, or a unit's chunk beyond the σ + 1 that may wait
    /// (σ = `max_lag`).
    pub duplicate: u64,
    /// Foreign layout hash, wrong sizes, non-finite values, or bytes that do not decode.
    pub rejected: u64,
}

/// Why a chunk was not taken.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    Stale { version: u64, current: u64 },
    Duplicate,
    Rejected(String),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::Stale { version, current } => {
                write!(f, "stale: acted by version {version}, current {current}")
            }
            Refusal::Duplicate => write!(f, "duplicate"),
            Refusal::Rejected(why) => write!(f, "rejected: {why}"),
        }
    }
}

pub struct BatchAssembler<C: Chunk = TrajectoryChunk> {
    pub spec: C::Spec,
    /// Work units that make a batch.
    pub units: usize,
    /// Largest policy lag taken (0 = on-policy).
    pub max_lag: u64,
    pub counters: ChunkCounters,
    /// Policy lag (current version − acting version) of each chunk of the last batch taken.
    pub last_lags: Vec<u64>,
    seen: HashSet<(String, u64)>,
    /// Each unit's chunks in arrival order: up to σ + 1 of them, since a unit acts up to σ
    /// chunks ahead of the batch being taken (`vms_proto::acting::version_for_chunk`).
    pending: BTreeMap<u32, VecDeque<C>>,
}

impl<C: Chunk> BatchAssembler<C> {
    pub fn new(spec: C::Spec, units: usize, max_lag: u64) -> BatchAssembler<C> {
        BatchAssembler {
            spec,
            units,
            max_lag,
            counters: ChunkCounters::default(),
            last_lags: Vec::new(),
            seen: HashSet::new(),
            pending: BTreeMap::new(),
        }
    }

    /// Checks a chunk's layout, sizes, values and unit.
    pub fn check(&self, c: &C) -> Result<(), String> {
        c.check(&self.spec)?;
        let h = c.head();
        if h.num_envs == 0 || h.unit as usize >= self.units {
            return Err(format!(
                "unit {} with {} envs (the job has {} units)",
                h.unit, h.num_envs, self.units
            ));
        }
        Ok(())
    }

    /// Offers a chunk for the batch of policy version `current`.
    pub fn offer(&mut self, c: C, current: u64) -> Result<(), Refusal> {
        if let Err(why) = self.check(&c) {
            self.counters.rejected += 1;
            return Err(Refusal::Rejected(why));
        }
        let h = c.head();
        let (unit, version) = (h.unit, h.policy_version);
        let key = (h.lease_id.clone(), h.sequence);
        let waiting = self.pending.get(&unit).map_or(0, VecDeque::len) as u64;
        if self.seen.contains(&key) || waiting > self.max_lag {
            self.counters.duplicate += 1;
            return Err(Refusal::Duplicate);
        }
        if version > current || current - version > self.max_lag {
            self.counters.stale += 1;
            return Err(Refusal::Stale { version, current });
        }
        self.seen.insert(key);
        self.pending.entry(unit).or_default().push_back(c);
        Ok(())
    }

    /// Records a (lease, sequence) that failed to decode or arrived garbled.
    pub fn count_garbage(&mut self) {
        self.counters.rejected += 1;
    }

    /// Whether every unit has a chunk.
    pub fn ready(&self) -> bool {
        self.pending.len() >= self.units
    }

    /// Chunks waiting for the batch.
    pub fn pending(&self) -> usize {
        self.pending.values().map(VecDeque::len).sum()
    }

    /// The batch (by unit) for policy version `current`, when ready.
    pub fn take(&mut self, current: u64) -> Option<Vec<C>> {
        if !self.ready() {
            return None;
        }
        // Each unit's oldest chunk; the rest wait for the next batch.
        let batch: Vec<C> = self
            .pending
            .values_mut()
            .filter_map(VecDeque::pop_front)
            .collect();
        self.pending.retain(|_, q| !q.is_empty());
        self.last_lags = batch
            .iter()
            .map(|c| current.saturating_sub(c.head().policy_version))
            .collect();
        self.counters.consumed += batch.len() as u64;
        Some(batch)
    }

    /// Drops pending chunks that the new current version makes stale.
    pub fn advance(&mut self, current: u64) {
        let lag = self.max_lag;
        let before = self.pending();
        for q in self.pending.values_mut() {
            q.retain(|c| {
                let v = c.head().policy_version;
                v <= current && current - v <= lag
            });
        }
        self.pending.retain(|_, q| !q.is_empty());
        self.counters.stale += (before - self.pending()) as u64;
    }
}
