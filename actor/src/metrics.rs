//! The actor's Prometheus metrics (`vms actor --metrics ADDR`): simulation throughput, chunks
//! and bytes sent, collection time, the policy version being acted, leases held.

use vms_proto::metrics::{exponential_buckets, Counter, Gauge, GaugeF, Histogram, Registry};

#[derive(Clone, Debug)]
pub struct ActorMetrics {
    /// Policy steps simulated over all envs (one per env per 20 ms of motion).
    pub env_steps: Counter,
    /// The last chunk's env steps over its collection time.
    pub env_steps_per_second: GaugeF,
    pub chunks_sent: Counter,
    pub bytes_sent: Counter,
    /// Wall time of one chunk's collection (acting + stepping) [s].
    pub collect_seconds: Histogram,
    /// The policy version whose actions the envs follow now.
    pub policy_version: Gauge,
    /// Units leased (0 or 1: an actor works one unit at a time).
    pub leases_active: Gauge,
    /// Units leased since the start.
    pub leases_taken: Counter,
}

impl Default for ActorMetrics {
    fn default() -> ActorMetrics {
        ActorMetrics {
            env_steps: Counter::default(),
            env_steps_per_second: GaugeF::default(),
            chunks_sent: Counter::default(),
            bytes_sent: Counter::default(),
            collect_seconds: Histogram::new(exponential_buckets(0.05, 2.0, 12)),
            policy_version: Gauge::default(),
            leases_active: Gauge::default(),
            leases_taken: Counter::default(),
        }
    }
}

impl ActorMetrics {
    /// A registry holding these metrics.
    pub fn registry(&self) -> Registry {
        let mut r = Registry::default();
        r.register(
            "vms_actor_env_steps",
            "Policy steps simulated over all envs",
            self.env_steps.clone(),
        );
        r.register(
            "vms_actor_env_steps_per_second",
            "Env steps per second of the last chunk",
            self.env_steps_per_second.clone(),
        );
        r.register(
            "vms_actor_chunks_sent",
            "Trajectory chunks published",
            self.chunks_sent.clone(),
        );
        r.register(
            "vms_actor_sent_bytes",
            "Bytes of trajectory chunks published",
            self.bytes_sent.clone(),
        );
        r.register(
            "vms_actor_collect_seconds",
            "Wall time of one chunk's collection",
            self.collect_seconds.clone(),
        );
        r.register(
            "vms_actor_policy_version",
            "Policy version acted now",
            self.policy_version.clone(),
        );
        r.register(
            "vms_actor_leases_active",
            "Work units held now",
            self.leases_active.clone(),
        );
        r.register(
            "vms_actor_leases_taken",
            "Work units leased since the start",
            self.leases_taken.clone(),
        );
        r
    }

    /// Records one published chunk of `env_steps` transitions, `bytes` long, collected in
    /// `seconds`.
    pub fn chunk(&self, env_steps: u64, bytes: u64, seconds: f64) {
        self.env_steps.inc_by(env_steps);
        self.chunks_sent.inc();
        self.bytes_sent.inc_by(bytes);
        self.collect_seconds.observe(seconds);
        if seconds > 0.0 {
            self.env_steps_per_second.set(env_steps as f64 / seconds);
        }
    }
}
