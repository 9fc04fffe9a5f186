//! Batch assembly from trajectory chunks: the learner's gate between the transport and PPO.
//! A chunk is taken when its observation layout and sizes are the job's, its values are finite,
//! its (lease, sequence) has not been seen, and its policy version is within the allowed lag of
//! the current one; the others are dropped and counted. A batch is one chunk per work unit, all
//! acted by versions within the lag; it is ready when every unit of the job has contributed.

use std::collections::{BTreeMap, HashSet};

use vms_proto::TrajectoryChunk;

/// What every chunk of the job must agree on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChunkSpec {
    pub layout_hash: String,
    pub actor_dim: usize,
    pub critic_dim: usize,
    pub action_dim: usize,
    pub steps: usize,
}

/// Counters of every chunk offered (what the learner reports as progress).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ChunkCounters {
    /// Taken into a batch.
    pub consumed: u64,
    /// Acted by a policy version older than the lag allows.
    pub stale: u64,
    /// A (lease, sequence) already seen, or a second chunk of a unit for the same batch.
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

pub struct BatchAssembler {
    pub spec: ChunkSpec,
    /// Work units that make a batch.
    pub units: usize,
    /// Largest policy lag taken (0 = on-policy).
    pub max_lag: u64,
    pub counters: ChunkCounters,
    /// Policy lag (current version − acting version) of each chunk of the last batch taken.
    pub last_lags: Vec<u64>,
    seen: HashSet<(String, u64)>,
    pending: BTreeMap<u32, TrajectoryChunk>,
}

impl BatchAssembler {
    pub fn new(spec: ChunkSpec, units: usize, max_lag: u64) -> BatchAssembler {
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

    /// Checks a chunk's layout, sizes and values.
    pub fn check(&self, c: &TrajectoryChunk) -> Result<(), String> {
        let s = &self.spec;
        if c.layout_hash != s.layout_hash {
            return Err(format!(
                "observation layout {} (the job's is {})",
                c.layout_hash, s.layout_hash
            ));
        }
        let dims = (
            c.actor_dim as usize,
            c.critic_dim as usize,
            c.action_dim as usize,
        );
        if dims != (s.actor_dim, s.critic_dim, s.action_dim) || c.steps as usize != s.steps {
            return Err(format!(
                "sizes (actor {}, critic {}, action {}, steps {}), expected ({}, {}, {}, {})",
                dims.0, dims.1, dims.2, c.steps, s.actor_dim, s.critic_dim, s.action_dim, s.steps
            ));
        }
        let (n, t) = (c.num_envs as usize, c.steps as usize);
        if n == 0 || c.unit as usize >= self.units {
            return Err(format!(
                "unit {} with {n} envs (the job has {} units)",
                c.unit, self.units
            ));
        }
        let rows = n * t;
        let lens = [
            ("critic_obs", c.critic_obs.len(), rows * s.critic_dim),
            ("actions", c.actions.len(), rows * s.action_dim),
            ("means", c.means.len(), rows * s.action_dim),
            ("log_probs", c.log_probs.len(), rows),
            ("rewards", c.rewards.len(), rows),
            ("terminated", c.terminated.len(), rows),
            ("truncated", c.truncated.len(), rows),
            ("stds", c.stds.len(), s.action_dim),
            ("bootstrap_obs", c.bootstrap_obs.len(), n * s.critic_dim),
        ];
        for (name, got, want) in lens {
            if got != want {
                return Err(format!("{name} has {got} values, expected {want}"));
            }
        }
        for (name, v) in [
            ("critic_obs", &c.critic_obs),
            ("actions", &c.actions),
            ("means", &c.means),
            ("log_probs", &c.log_probs),
            ("rewards", &c.rewards),
            ("stds", &c.stds),
            ("bootstrap_obs", &c.bootstrap_obs),
        ] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(format!("{name}[{i}] is not finite"));
            }
        }
        Ok(())
    }

    /// Offers a chunk for the batch of policy version `current`.
    pub fn offer(&mut self, c: TrajectoryChunk, current: u64) -> Result<(), Refusal> {
        if let Err(why) = self.check(&c) {
            self.counters.rejected += 1;
            return Err(Refusal::Rejected(why));
        }
        let key = (c.lease_id.clone(), c.sequence);
        if self.seen.contains(&key) || self.pending.contains_key(&c.unit) {
            self.counters.duplicate += 1;
            return Err(Refusal::Duplicate);
        }
        if c.policy_version > current || current - c.policy_version > self.max_lag {
            self.counters.stale += 1;
            return Err(Refusal::Stale {
                version: c.policy_version,
                current,
            });
        }
        self.seen.insert(key);
        self.pending.insert(c.unit, c);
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
        self.pending.len()
    }

    /// The batch (by unit) for policy version `current`, when ready.
    pub fn take(&mut self, current: u64) -> Option<Vec<TrajectoryChunk>> {
        if !self.ready() {
            return None;
        }
        let batch: Vec<TrajectoryChunk> = std::mem::take(&mut self.pending).into_values().collect();
        self.last_lags = batch
            .iter()
            .map(|c| current.saturating_sub(c.policy_version))
            .collect();
        self.counters.consumed += batch.len() as u64;
        Some(batch)
    }

    /// Drops pending chunks that the new current version makes stale.
    pub fn advance(&mut self, current: u64) {
        let lag = self.max_lag;
        let before = self.pending.len();
        self.pending
            .retain(|_, c| c.policy_version <= current && current - c.policy_version <= lag);
        self.counters.stale += (before - self.pending.len()) as u64;
    }
}
