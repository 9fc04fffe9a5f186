//! The coordinator's Prometheus metrics (`vms coordinator --metrics ADDR`): jobs by state,
//! active and expired leases, live workers — counted from the job store once a second, so they
//! are right after a restart too.

use std::sync::{Arc, Mutex};

use vms_proto::metrics::{Counter, Family, Gauge, Registry};
use vms_proto::JobState;

use crate::store::Store;

/// A worker counts as live when it was heard from within this long [ms].
pub const WORKER_LIVE_MS: i64 = 30_000;

type StateLabel = [(&'static str, &'static str); 1];

#[derive(Clone, Default, Debug)]
pub struct CoordinatorMetrics {
    /// Jobs in each state (`state` = queued, running, succeeded, failed, cancelled).
    pub jobs: Family<StateLabel, Gauge>,
    pub leases_active: Gauge,
    pub leases_expired: Counter,
    pub workers: Gauge,
}

fn state_name(s: JobState) -> &'static str {
    match s {
        JobState::Unspecified => "unspecified",
        JobState::Queued => "queued",
        JobState::Running => "running",
        JobState::Succeeded => "succeeded",
        JobState::Failed => "failed",
        JobState::Cancelled => "cancelled",
    }
}

impl CoordinatorMetrics {
    /// A registry holding these metrics.
    pub fn registry(&self) -> Registry {
        let mut r = Registry::default();
        r.register("vms_coordinator_jobs", "Jobs by state", self.jobs.clone());
        r.register(
            "vms_coordinator_leases_active",
            "Work-unit leases held now",
            self.leases_active.clone(),
        );
        r.register(
            "vms_coordinator_leases_expired",
            "Leases that ran out without a heartbeat (their units were leased again)",
            self.leases_expired.clone(),
        );
        r.register(
            "vms_coordinator_workers",
            "Workers heard from in the last 30 s",
            self.workers.clone(),
        );
        r
    }

    /// Refreshes every metric from the store.
    pub fn update(&self, store: &Arc<Mutex<Store>>) {
        let census = match store.lock() {
            Ok(s) => s.census(WORKER_LIVE_MS),
            Err(_) => return,
        };
        let c = match census {
            Ok(c) => c,
            Err(e) => {
                tracing::warn!("metrics: {e}");
                return;
            }
        };
        for s in [
            JobState::Queued,
            JobState::Running,
            JobState::Succeeded,
            JobState::Failed,
            JobState::Cancelled,
        ] {
            let n = c
                .jobs
                .iter()
                .find(|(st, _)| *st == s as i32)
                .map(|(_, n)| *n)
                .unwrap_or(0);
            self.jobs.get_or_create(&[("state", state_name(s))]).set(n);
        }
        self.leases_active.set(c.leases_active);
        let seen = self.leases_expired.get() as i64;
        if c.leases_expired > seen {
            self.leases_expired.inc_by((c.leases_expired - seen) as u64);
        }
        self.workers.set(c.workers);
    }
}
