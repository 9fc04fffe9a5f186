//! The actor process, stateless: it registers with the coordinator, leases a work unit (an
//! actor slot of a job: env count, seed, motion shard), builds its envs, follows the job's
//! policy weights on `vms/<job>/policy` (querying the latest on start), collects one chunk per
//! policy version (more when the job allows lag) and publishes it on
//! `vms/<job>/rollout/<actor>`: PPO trajectory chunks for `TRAIN_TEACHER`, DAgger chunks
//! (the student acting, β-mixed with the job's teacher, which labels every state) for
//! `DISTILL_STUDENT`; evaluation and curation units run `eval_unit`. A teacher unit also
//! publishes what its env 0 did during each chunk on `vms/<job>/view/<actor>` (`EnvView`, for
//! `vms view --job`). It heartbeats its lease,
//! and stops the unit when the lease is lost (expired, cancelled, job ended) or the learner
//! sends its last version. The lifecycle around a unit (register, lease, heartbeat, surviving
//! a coordinator restart) is `vms_worker::run`'s; any number of actors may come and go.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use prost::Message;
use vms_config::{DistillJob, TrainConfig};
use vms_policy::LoadedPolicy;
use vms_proto::acting::{version_for_chunk, Acting};
use vms_proto::net::Client;
use vms_proto::{Headed, JobKind, PolicyWeights, WorkAssignment, WorkerRole};
use vms_robot::Robot;
use vms_worker::{CancellationToken, Connection, Lease, LeaseEnd, Outcome, Role};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

use crate::acting::{Seeds, StudentActing, TeacherActing};
use crate::collect::ChunkSource;
use crate::error::ActorError;
use crate::fetch::{fetch_checkpoint, fetch_datasets};
use crate::metrics::ActorMetrics;

#[derive(Debug, Clone)]
pub struct ActorOptions {
    /// The coordinator and zenoh endpoints.
    pub connection: Connection,
    /// Worker threads for the envs (0 = all cores).
    pub threads: usize,
    /// Largest env count of a unit this actor leases (0 = any).
    pub max_envs: usize,
}

fn zerr(e: impl std::fmt::Display) -> ActorError {
    ActorError::Zenoh(e.to_string())
}

/// Runs the actor until `shutdown` is cancelled, keeping `metrics` current. The lifecycle
/// (register, lease, heartbeat, re-register) is [`vms_worker::run`]'s; this is what an actor
/// does with a unit.
pub async fn run(
    opts: ActorOptions,
    shutdown: &CancellationToken,
    metrics: ActorMetrics,
) -> Result<(), ActorError> {
    let Some((session, client)) = opts
        .connection
        .open(shutdown)
        .await
        .map_err(|e| ActorError::Config(e.to_string()))?
    else {
        return Ok(());
    };
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(opts.threads)
            .build()
            .map_err(|e| ActorError::Config(e.to_string()))?,
    );
    let role = Role {
        role: WorkerRole::Actor,
        host: opts.connection.host.clone(),
        capacity_envs: opts.max_envs as u32,
    };
    // The worker ids this process ran units under (one, or more after re-registering): their
    // caches go when the actor stops.
    let workers = Arc::new(std::sync::Mutex::new(std::collections::BTreeSet::new()));
    vms_worker::run(&role, client, shutdown, |lease| {
        let (session, pool, metrics) = (session.clone(), pool.clone(), metrics.clone());
        if let Ok(mut w) = workers.lock() {
            w.insert(lease.worker_id.clone());
        }
        async move {
            metrics.leases_active.set(1);
            metrics.leases_taken.inc();
            let outcome = unit(lease, session, pool, metrics.clone()).await;
            metrics.leases_active.set(0);
            outcome
        }
    })
    .await;
    let workers = std::mem::take(&mut *workers.lock().unwrap_or_else(|e| e.into_inner()));
    for w in &workers {
        crate::fetch::remove_cache(w);
    }
    session.close().await.map_err(zerr)?;
    Ok(())
}

/// One leased unit: an evaluation or curation shard, or a teacher's or student's rollouts.
async fn unit(
    mut lease: Lease,
    session: zenoh::Session,
    pool: Arc<rayon::ThreadPool>,
    metrics: ActorMetrics,
) -> Outcome {
    let a = lease.assignment.clone();
    if JobKind::try_from(a.kind).is_ok_and(JobKind::actors_only) {
        return crate::eval_unit::run(&mut lease, pool).await;
    }
    let prepared = match prepare(&mut lease.client, &a, &lease.worker_id).await {
        Ok(p) => p,
        Err(e) => {
            // Give the coordinator a moment before this worker leases again.
            vms_worker::sleep_or_cancelled(lease.end.token(), Duration::from_secs(1)).await;
            return Outcome::Abandoned(e.to_string());
        }
    };
    let end = lease.end.clone();
    let worker = lease.worker_id.clone();
    let ran = tokio::task::spawn_blocking(move || {
        let unit = Unit {
            session: &session,
            a: &a,
            worker: &worker,
            end: &end,
            metrics: &metrics,
        };
        pool.install(|| unit.run(prepared))
    })
    .await;
    match ran {
        Ok(Ok(why)) => Outcome::Interrupted(why),
        Ok(Err(e)) => Outcome::Abandoned(e.to_string()),
        Err(e) => Outcome::Abandoned(format!("unit thread: {e}")),
    }
}

fn decode_weights(bytes: &[u8]) -> Option<PolicyWeights> {
    match PolicyWeights::decode(bytes) {
        Ok(w) => Some(w),
        Err(e) => {
            tracing::warn!("policy weights that do not decode dropped: {e}");
            None
        }
    }
}

/// What a unit needs fetched before it starts: its datasets, and for a student the teacher.
pub(crate) enum Prepared {
    Teacher {
        cfg: Box<TrainConfig>,
        datasets: Vec<(String, PathBuf)>,
    },
    Student {
        job: Box<DistillJob>,
        /// The teacher, or each cluster's (the first's env and config are the student's).
        teachers: Vec<LoadedPolicy>,
        datasets: Vec<(String, PathBuf)>,
    },
}

/// Reads the unit's job config and fetches what it needs (errors name the job and what).
async fn prepare(
    client: &mut Client,
    a: &WorkAssignment,
    worker: &str,
) -> Result<Prepared, ActorError> {
    let bad = |e: serde_json::Error| ActorError::Config(format!("job {}: {e}", a.job_id));
    if JobKind::try_from(a.kind) == Ok(JobKind::DistillStudent) {
        let job: DistillJob = serde_json::from_str(&a.config_json).map_err(bad)?;
        let teachers = if job.clusters.is_empty() {
            let base = fetch_checkpoint(client, &job.teacher, worker).await?;
            vec![crate::loaded::load_policy(&base)?]
        } else {
            let mut bases = Vec::new();
            for c in &job.clusters {
                bases.push(fetch_checkpoint(client, &c.teacher, worker).await?);
            }
            crate::teachers::load(&job.clusters, &bases)?
        };
        let motions = teachers[0].motions_or(&job.motions);
        let datasets = fetch_datasets(client, &motions, worker)
            .await
            .map_err(|e| ActorError::Motion(format!("the unit's datasets: {e}")))?;
        return Ok(Prepared::Student {
            job: Box::new(job),
            teachers,
            datasets,
        });
    }
    let cfg: TrainConfig = serde_json::from_str(&a.config_json).map_err(bad)?;
    let datasets = fetch_datasets(client, &a.motions, worker)
        .await
        .map_err(|e| ActorError::Motion(format!("the unit's datasets: {e}")))?;
    Ok(Prepared::Teacher {
        cfg: Box::new(cfg),
        datasets,
    })
}

/// One leased unit, run on a blocking thread inside the env pool.
struct Unit<'a> {
    session: &'a zenoh::Session,
    a: &'a WorkAssignment,
    worker: &'a str,
    end: &'a LeaseEnd,
    metrics: &'a ActorMetrics,
}

impl Unit<'_> {
    /// Builds the unit's envs and collector; runs it until its lease ends; returns why it
    /// ended.
    fn run(&self, prepared: Prepared) -> Result<String, ActorError> {
        let a = self.a;
        let robot = Robot::g1();
        let source = ChunkSource {
            job_id: a.job_id.clone(),
            actor_id: self.worker.to_string(),
            lease_id: a.lease_id.clone(),
            unit: a.unit,
        };
        let seeds = Seeds::of(a.seed, 0);
        let n = a.num_envs as usize;
        match prepared {
            Prepared::Teacher { cfg, datasets } => {
                let refs = Arc::new(crate::motions::references(
                    &a.motions,
                    robot,
                    &crate::motions::fetched(&datasets),
                )?);
                self.follow(TeacherActing::new(&cfg, refs, n, seeds, source)?.with_view(true))
            }
            Prepared::Student {
                job,
                teachers,
                datasets,
            } => {
                let tc = job
                    .distill
                    .student_config(&teachers[0].config, &job.motions);
                let (refs, teachers) = crate::teachers::references_and_teachers(
                    &job.clusters,
                    &tc.motions,
                    teachers,
                    robot,
                    &crate::motions::fetched(&datasets),
                )?;
                self.follow(StudentActing::with_teachers(
                    &job.distill,
                    &tc,
                    teachers,
                    refs,
                    n,
                    seeds,
                    source,
                )?)
            }
        }
    }

    /// Follows the job's weights on `vms/<job>/policy` and publishes a chunk per version
    /// (more within the lag) until the lease ends or the learner's last version arrives.
    fn follow<A: Acting>(&self, mut acting: A) -> Result<String, ActorError> {
        let Unit {
            session,
            a,
            worker,
            end,
            metrics,
        } = *self;
        let key = vms_proto::policy_key(&a.job_id);
        let sub = session.declare_subscriber(&key).wait().map_err(zerr)?;
        let publisher = session
            .declare_publisher(vms_proto::rollout_key(&a.job_id, worker))
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(zerr)?;
        // The live view: one small message per chunk, dropped rather than ever slowing the unit.
        let view = session
            .declare_publisher(vms_proto::view_key(&a.job_id, worker))
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(zerr)?;
        let mut latest: Option<PolicyWeights> = None;
        // The latest version, if the learner is up already.
        if let Ok(replies) = session.get(&key).timeout(Duration::from_secs(2)).wait() {
            while let Ok(r) = replies.recv_timeout(Duration::from_secs(2)) {
                match r {
                    Some(reply) => {
                        if let Ok(s) = reply.result() {
                            latest = decode_weights(&s.payload().to_bytes());
                        }
                    }
                    None => break,
                }
            }
        }
        let mut applied: Option<u64> = None;
        // The count rule (`version_for_chunk`): `sent` chunks since version `first`; a
        // version past `first` means one of them was taken.
        let (mut first, mut sent) = (0u64, 0u64);
        loop {
            if let Some(why) = end.why() {
                return Ok(why);
            }
            while let Ok(Some(s)) = sub.try_recv() {
                if let Some(w) = decode_weights(&s.payload().to_bytes()) {
                    if latest.as_ref().is_none_or(|l| w.version >= l.version) {
                        latest = Some(w);
                    }
                }
            }
            let Some(w) = latest.as_ref() else {
                if let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(200)) {
                    latest = decode_weights(&s.payload().to_bytes());
                }
                continue;
            };
            if w.last {
                return Ok(format!(
                    "the learner published its last version ({})",
                    w.version
                ));
            }
            if applied != Some(w.version) {
                acting.apply(w).map_err(ActorError::Acting)?;
                // One version per chunk of ours taken: more versions than chunks sent (the
                // first, or a learner that resumed past versions it had) count from this one.
                if applied.is_none() || w.version.saturating_sub(first) > sent {
                    first = w.version.saturating_sub(sent);
                }
                applied = Some(w.version);
                metrics.policy_version.set(w.version as i64);
            }
            if w.version < version_for_chunk(first, sent, w.max_lag as u64) {
                // Ahead of the learner by the lag: wait for the next version.
                if let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(200)) {
                    if let Some(n) = decode_weights(&s.payload().to_bytes()) {
                        if n.version >= w.version {
                            latest = Some(n);
                        }
                    }
                }
                continue;
            }
            let t0 = std::time::Instant::now();
            let chunk = acting.collect().map_err(ActorError::Acting)?;
            let seconds = t0.elapsed().as_secs_f64();
            let head = chunk.head();
            let (transitions, version, sequence) =
                (head.transitions(), head.policy_version, head.sequence);
            let bytes = chunk.encode_to_vec();
            sent += 1;
            let len = bytes.len() as u64;
            publisher.put(bytes).wait().map_err(zerr)?;
            if let Some(v) = acting.view() {
                if let Err(e) = view.put(v.encode_to_vec()).wait() {
                    tracing::debug!("live view dropped: {e}");
                }
            }
            metrics.chunk(transitions, len, seconds);
            tracing::debug!(version, seq = sequence, "chunk published");
        }
    }
}
