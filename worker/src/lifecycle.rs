//! Register → lease → heartbeat → complete, for every worker role.

use std::future::Future;
use std::time::Duration;

use tokio_util::sync::CancellationToken;
use vms_proto::net::Client;
use vms_proto::{CompleteWorkRequest, LeaseWorkRequest, RegisterWorkerRequest, WorkerRole};

use crate::lease::{heartbeat, Lease, LeaseEnd};
use crate::retry::{retry, sleep_or_cancelled};

/// Who this worker is, as it registers.
#[derive(Debug, Clone)]
pub struct Role {
    pub role: WorkerRole,
    /// The host name it reports.
    pub host: String,
    /// Largest env count of a unit it takes (0 = any; actors).
    pub capacity_envs: u32,
}

/// How a unit ended, and so what the lifecycle tells the coordinator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// The unit's work is done: completed as a success with this message.
    Done(String),
    /// The unit's work failed: completed as failed with this message (which fails its job).
    Failed(String),
    /// The lease was lost or the worker is stopping: not completed (the coordinator leases
    /// the unit again, or the job already ended).
    Interrupted(String),
    /// The unit could not run here (an error of this worker, logged): not completed, so the
    /// lease expires and the unit goes to another worker.
    Abandoned(String),
}

/// Pause between lease requests that found no work.
const IDLE: Duration = Duration::from_millis(300);
/// Pause after a lease request that failed (a coordinator restarting).
const UNREACHABLE: Duration = Duration::from_millis(500);

/// Runs a worker until `shutdown` is cancelled: registers as `role` (retrying with backoff
/// while the coordinator is unreachable), leases units one at a time and runs `unit` on each
/// while a heartbeat renews the lease, completes the unit as its [`Outcome`] says, and
/// registers again under the same id when a restarted coordinator no longer knows it.
pub async fn run<F, Fut>(role: &Role, client: Client, shutdown: &CancellationToken, mut unit: F)
where
    F: FnMut(Lease) -> Fut,
    Fut: Future<Output = Outcome>,
{
    let register = |id: String| {
        let mut c = client.clone();
        let req = RegisterWorkerRequest {
            role: role.role as i32,
            host: role.host.clone(),
            capacity_envs: role.capacity_envs,
            worker_id: id,
        };
        async move { c.register_worker(req).await.map(|r| r.into_inner()) }
    };
    let name = role.role.as_str_name();
    let Some(reg) = retry("register", shutdown, || register(String::new())).await else {
        return;
    };
    let worker_id = reg.worker_id.clone();
    let period = Duration::from_millis(reg.heartbeat_ms.max(50) as u64);
    tracing::info!(worker = %worker_id, role = name, "registered");
    while !shutdown.is_cancelled() {
        let req = LeaseWorkRequest {
            worker_id: worker_id.clone(),
            role: role.role as i32,
        };
        let mut c = client.clone();
        let leased = tokio::select! {
            _ = shutdown.cancelled() => break,
            r = c.lease_work(req) => r,
        };
        let a = match leased {
            Ok(r) => r.into_inner().assignment,
            Err(e) if e.code() == tonic::Code::NotFound => {
                tracing::info!(worker = %worker_id, "the coordinator forgot this worker (a new database): registering again");
                retry("register", shutdown, || register(worker_id.clone())).await;
                continue;
            }
            Err(e) => {
                tracing::warn!("lease: {} (coordinator unreachable? retrying)", e.message());
                sleep_or_cancelled(shutdown, UNREACHABLE).await;
                continue;
            }
        };
        let Some(a) = a else {
            sleep_or_cancelled(shutdown, IDLE).await;
            continue;
        };
        tracing::info!(job = %a.job_id, lease = %a.lease_id, unit = a.unit, "unit leased");
        let end = LeaseEnd::under(shutdown);
        let hb = tokio::spawn(heartbeat(
            client.clone(),
            worker_id.clone(),
            a.lease_id.clone(),
            period,
            end.clone(),
        ));
        let lease = Lease {
            assignment: a.clone(),
            worker_id: worker_id.clone(),
            client: client.clone(),
            end: end.clone(),
        };
        let outcome = unit(lease).await;
        // The heartbeat stops with the lease's token; the lease itself ends here.
        end.token().cancel();
        let _ = hb.await;
        let complete = |success: bool, message: &str| CompleteWorkRequest {
            lease_id: a.lease_id.clone(),
            success,
            message: message.to_string(),
        };
        let report = match &outcome {
            Outcome::Done(m) => {
                tracing::info!(job = %a.job_id, lease = %a.lease_id, "unit done: {m}");
                Some(complete(true, m))
            }
            Outcome::Failed(m) => {
                tracing::error!(job = %a.job_id, lease = %a.lease_id, "unit failed: {m}");
                Some(complete(false, m))
            }
            Outcome::Interrupted(m) => {
                tracing::info!(job = %a.job_id, lease = %a.lease_id, "unit interrupted: {m}");
                None
            }
            Outcome::Abandoned(m) => {
                tracing::error!(job = %a.job_id, lease = %a.lease_id, "unit abandoned: {m}");
                None
            }
        };
        if let Some(req) = report {
            if let Err(e) = client.clone().complete_work(req).await {
                tracing::error!(job = %a.job_id, lease = %a.lease_id, "completing: {}", e.message());
            }
        }
    }
    tracing::info!(worker = %worker_id, role = name, "stopped");
}
