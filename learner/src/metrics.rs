//! The learner's Prometheus metrics (`vms learner --metrics ADDR`): samples and env steps per
//! second, chunks received / consumed / dropped / duplicated, the policy lag of consumed chunks,
//! bytes received, PPO update time, the current policy version.

use vms_proto::metrics::{
    exponential_buckets, linear_buckets, Counter, Family, Gauge, GaugeF, Histogram, Registry,
};

use crate::batch::ChunkCounters;
use crate::stats::IterationStats;

type ReasonLabel = [(&'static str, &'static str); 1];

/// An iteration's throughput figures, whatever the stage.
#[derive(Debug, Clone, Copy, Default)]
pub struct Throughput {
    pub transitions: u64,
    pub samples_per_s: f64,
    /// Wall time waiting for the batch [s].
    pub collect_s: f64,
    /// Wall time of the update [s].
    pub learn_s: f64,
}

impl From<&IterationStats> for Throughput {
    fn from(s: &IterationStats) -> Throughput {
        Throughput {
            transitions: s.transitions,
            samples_per_s: s.samples_per_s,
            collect_s: s.collect_s,
            learn_s: s.learn_s,
        }
    }
}

impl From<&crate::stats::DistillStats> for Throughput {
    fn from(s: &crate::stats::DistillStats) -> Throughput {
        Throughput {
            transitions: s.transitions,
            samples_per_s: s.samples_per_s,
            collect_s: s.collect_s,
            learn_s: s.learn_s,
        }
    }
}

#[derive(Clone, Debug)]
pub struct LearnerMetrics {
    /// Transitions trained on.
    pub samples: Counter,
    /// The last iteration's transitions over its wall time (collection + update).
    pub samples_per_second: GaugeF,
    /// The last batch's transitions over the time it took to gather (the actors' delivery rate).
    pub env_steps_per_second: GaugeF,
    /// Messages on the job's rollout keys, decodable or not.
    pub chunks_received: Counter,
    pub chunks_consumed: Counter,
    /// Chunks dropped, by `reason` (stale, rejected).
    pub chunks_dropped: Family<ReasonLabel, Counter>,
    pub chunks_duplicated: Counter,
    /// Current version − acting version of every consumed chunk.
    pub policy_lag: Histogram,
    pub bytes_received: Counter,
    /// Wall time of one PPO update (GAE + epochs) [s].
    pub update_seconds: Histogram,
    pub iterations: Counter,
    pub policy_version: Gauge,
    seen: std::sync::Arc<std::sync::Mutex<ChunkCounters>>,
}

impl Default for LearnerMetrics {
    fn default() -> LearnerMetrics {
        LearnerMetrics {
            samples: Counter::default(),
            samples_per_second: GaugeF::default(),
            env_steps_per_second: GaugeF::default(),
            chunks_received: Counter::default(),
            chunks_consumed: Counter::default(),
            chunks_dropped: Family::default(),
            chunks_duplicated: Counter::default(),
            policy_lag: Histogram::new(linear_buckets(0.0, 1.0, 8)),
            bytes_received: Counter::default(),
            update_seconds: Histogram::new(exponential_buckets(0.05, 2.0, 12)),
            iterations: Counter::default(),
            policy_version: Gauge::default(),
            seen: Default::default(),
        }
    }
}

impl LearnerMetrics {
    /// A registry holding these metrics.
    pub fn registry(&self) -> Registry {
        let mut r = Registry::default();
        r.register(
            "vms_learner_samples",
            "Transitions trained on",
            self.samples.clone(),
        );
        r.register(
            "vms_learner_samples_per_second",
            "Transitions per second of the last iteration (collection + update)",
            self.samples_per_second.clone(),
        );
        r.register(
            "vms_learner_env_steps_per_second",
            "Env steps per second the actors delivered for the last batch",
            self.env_steps_per_second.clone(),
        );
        r.register(
            "vms_learner_chunks_received",
            "Messages received on the job's rollout keys",
            self.chunks_received.clone(),
        );
        r.register(
            "vms_learner_chunks_consumed",
            "Trajectory chunks taken into a batch",
            self.chunks_consumed.clone(),
        );
        r.register(
            "vms_learner_chunks_dropped",
            "Trajectory chunks dropped, by reason",
            self.chunks_dropped.clone(),
        );
        r.register(
            "vms_learner_chunks_duplicated",
            "Trajectory chunks seen twice (dropped)",
            self.chunks_duplicated.clone(),
        );
        r.register(
            "vms_learner_policy_lag",
            "Policy versions between a consumed chunk's actor and the learner",
            self.policy_lag.clone(),
        );
        r.register(
            "vms_learner_received_bytes",
            "Bytes received on the rollout keys",
            self.bytes_received.clone(),
        );
        r.register(
            "vms_learner_update_seconds",
            "Wall time of one PPO update",
            self.update_seconds.clone(),
        );
        r.register(
            "vms_learner_iterations",
            "PPO iterations done",
            self.iterations.clone(),
        );
        r.register(
            "vms_learner_policy_version",
            "Current policy version",
            self.policy_version.clone(),
        );
        r
    }

    /// Records one message of `bytes` on a rollout key.
    pub fn received(&self, bytes: u64) {
        self.chunks_received.inc();
        self.bytes_received.inc_by(bytes);
    }

    /// Records an iteration: its figures, the assembler's counters (the increase since the
    /// last call), the lags of its batch and the version after it.
    pub fn iteration(&self, s: &Throughput, counters: ChunkCounters, lags: &[u64], version: u64) {
        let transitions = s.transitions;
        self.iterations.inc();
        self.samples.inc_by(transitions);
        self.samples_per_second.set(s.samples_per_s);
        if s.collect_s > 0.0 {
            self.env_steps_per_second
                .set(transitions as f64 / s.collect_s);
        }
        self.update_seconds.observe(s.learn_s);
        for &l in lags {
            self.policy_lag.observe(l as f64);
        }
        self.policy_version.set(version as i64);
        self.counters(counters);
    }

    /// A new job's assembler starts its counters at zero.
    pub fn new_job(&self) {
        if let Ok(mut seen) = self.seen.lock() {
            *seen = ChunkCounters::default();
        }
    }

    /// Brings the chunk counters up to the assembler's.
    pub fn counters(&self, c: ChunkCounters) {
        let Ok(mut seen) = self.seen.lock() else {
            return;
        };
        let d = |now: u64, was: u64| now.saturating_sub(was);
        self.chunks_consumed.inc_by(d(c.consumed, seen.consumed));
        self.chunks_duplicated
            .inc_by(d(c.duplicate, seen.duplicate));
        self.chunks_dropped
            .get_or_create(&[("reason", "stale")])
            .inc_by(d(c.stale, seen.stale));
        self.chunks_dropped
            .get_or_create(&[("reason", "rejected")])
            .inc_by(d(c.rejected, seen.rejected));
        *seen = c;
    }
}
