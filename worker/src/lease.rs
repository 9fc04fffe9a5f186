//! One leased unit: its assignment, the heartbeat that renews it, and how it ends.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio_util::sync::CancellationToken;
use vms_proto::net::Client;
use vms_proto::{HeartbeatRequest, WorkAssignment};

/// How a lease ends, shared by the unit (which may run on a blocking thread) and the
/// heartbeat: cancelled when the coordinator reports the lease invalid (expired, cancelled,
/// its job ended) or when the worker shuts down.
#[derive(Debug, Clone)]
pub struct LeaseEnd {
    token: CancellationToken,
    lost: Arc<Mutex<Option<String>>>,
}

impl LeaseEnd {
    /// The end of a lease held under `shutdown`.
    pub fn under(shutdown: &CancellationToken) -> Self {
        Self {
            token: shutdown.child_token(),
            lost: Arc::new(Mutex::new(None)),
        }
    }

    /// True once the lease is lost or the worker is stopping: the unit should stop.
    pub fn is_over(&self) -> bool {
        self.token.is_cancelled()
    }

    /// The token cancelled at the end (for `select!` and loops that take a token).
    pub fn token(&self) -> &CancellationToken {
        &self.token
    }

    /// Why the coordinator ended the lease, when it did.
    pub fn lost(&self) -> Option<String> {
        self.lost.lock().map(|l| l.clone()).unwrap_or(None)
    }

    /// Why the unit should stop: the lease lost (with the coordinator's reason), else the
    /// worker stopping; None while the lease holds.
    pub fn why(&self) -> Option<String> {
        if let Some(why) = self.lost() {
            return Some(format!("lease lost: {why}"));
        }
        self.is_over().then(|| "worker stopping".to_string())
    }

    /// Records that the coordinator ended the lease, and cancels it.
    pub fn lose(&self, why: String) {
        if let Ok(mut l) = self.lost.lock() {
            l.get_or_insert(why);
        }
        self.token.cancel();
    }
}

/// A unit leased by this worker.
#[derive(Debug, Clone)]
pub struct Lease {
    /// What the coordinator assigned (job, unit, envs, seed, motions, config).
    pub assignment: WorkAssignment,
    /// This worker's id.
    pub worker_id: String,
    /// The coordinator client (cheap to clone).
    pub client: Client,
    /// How the lease ends.
    pub end: LeaseEnd,
}

/// Renews `lease` every `period` until the coordinator reports it invalid (then records why
/// and cancels the lease) or the lease ends otherwise. Calls that fail (a coordinator
/// restarting) are retried at the next tick.
pub(crate) async fn heartbeat(
    mut client: Client,
    worker: String,
    lease: String,
    period: Duration,
    end: LeaseEnd,
) {
    let mut tick = tokio::time::interval(period);
    loop {
        tokio::select! {
            _ = end.token().cancelled() => return,
            _ = tick.tick() => {}
        }
        let req = HeartbeatRequest {
            worker_id: worker.clone(),
            lease_ids: vec![lease.clone()],
        };
        let r = tokio::select! {
            _ = end.token().cancelled() => return,
            r = client.heartbeat(req) => r,
        };
        match r {
            Ok(r) => {
                if let Some(s) = r.into_inner().leases.into_iter().find(|s| !s.valid) {
                    end.lose(s.reason);
                    return;
                }
            }
            Err(e) => tracing::warn!("heartbeat: {} (retrying)", e.message()),
        }
    }
}
