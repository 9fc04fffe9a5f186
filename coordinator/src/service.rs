//! The `vms.v1.Coordinator` service: request validation, the job store behind a lock, lease
//! expiry, and the broadcast of job changes that `WatchJob` streams. A bad request gets a status
//! naming what is wrong (INVALID_ARGUMENT with the field, NOT_FOUND, FAILED_PRECONDITION,
//! ALREADY_EXISTS for an output that would overwrite a dataset); it never stops the server.

use std::pin::Pin;
use std::sync::{Arc, Mutex};

use bytes::{Bytes, BytesMut};
use futures::{Stream, StreamExt};
use tokio::sync::broadcast;
use tonic::{Request, Response, Status, Streaming};
use vms_config::curate::CurateJob;
use vms_config::eval::{merge_shards, EvalJob, EvalShard};
use vms_config::{MotionSource, TrainConfig};
use vms_proto::coordinator_server::Coordinator;
use vms_proto::*;

use crate::artifacts::Artifacts;
use crate::error::CoordinatorError;
use crate::store::{new_id, LeaseCheck, Store, UnitSpec};

/// Largest artifact accepted in one put [bytes].
pub const MAX_ARTIFACT_BYTES: usize = 1 << 30;
/// Size of the chunks `GetArtifact` streams.
const GET_CHUNK: usize = 1 << 20;

pub struct CoordinatorService {
    pub store: Arc<Mutex<Store>>,
    pub artifacts: Artifacts,
    pub events: broadcast::Sender<Job>,
    pub lease_ttl_ms: i64,
    pub heartbeat_ms: i64,
}

fn terminal(state: i32) -> bool {
    matches!(
        JobState::try_from(state),
        Ok(JobState::Succeeded | JobState::Failed | JobState::Cancelled)
    )
}

impl CoordinatorService {
    fn with_store<T>(
        &self,
        f: impl FnOnce(&mut Store) -> Result<T, CoordinatorError>,
    ) -> Result<T, Status> {
        let mut s = self
            .store
            .lock()
            .map_err(|_| Status::internal("job store lock poisoned"))?;
        f(&mut s).map_err(Status::from)
    }

    fn publish(&self, job_id: &str) {
        if let Ok(job) = self.with_store(|s| s.job(job_id)) {
            let _ = self.events.send(job);
        }
    }

    /// Expires overdue leases (their units go back to the pool); returns how many.
    pub fn expire(&self) -> usize {
        match self.with_store(|s| s.expire_leases()) {
            Ok(expired) => {
                for (lease, job) in &expired {
                    tracing::warn!(lease = %lease, job = %job, "lease expired without heartbeat; its unit is free again");
                }
                expired.len()
            }
            Err(e) => {
                tracing::error!("expiring leases: {e}");
                0
            }
        }
    }

    /// Resolves and validates a job spec into the stored config and its units.
    fn plan(&self, spec: &JobSpec) -> Result<Plan, Status> {
        let kind = JobKind::try_from(spec.kind).map_err(|_| {
            Status::invalid_argument(format!("spec.kind: unknown job kind {}", spec.kind))
        })?;
        match kind {
            JobKind::TrainTeacher => self.plan_train(spec),
            JobKind::Evaluate => self.plan_eval(spec, false),
            JobKind::CurateDataset => self.plan_eval(spec, true),
            JobKind::DistillStudent => self.plan_distill(spec),
            JobKind::Unspecified => Err(Status::invalid_argument(
                "spec.kind: give a job kind (TRAIN_TEACHER, DISTILL_STUDENT, EVALUATE, CURATE_DATASET)",
            )),
        }
    }

    fn work_units(spec: &JobSpec) -> Result<usize, Status> {
        if spec.work_units < 0 {
            return Err(Status::invalid_argument(format!(
                "spec.work_units: must not be negative, got {}",
                spec.work_units
            )));
        }
        Ok(if spec.work_units == 0 {
            2
        } else {
            spec.work_units as usize
        })
    }

    /// Whether the shared dataset space holds a dataset `name` (its manifest).
    fn dataset_artifact_exists(&self, name: &str) -> Result<bool, Status> {
        let manifest = format!("{name}/manifest.json");
        Ok(self
            .with_store(|s| s.artifacts(""))?
            .iter()
            .any(|a| a.name == manifest))
    }

    /// A dataset manifest (`NAME/manifest.json` in the shared space) is taken only after every
    /// clip file it lists: a present manifest is a complete dataset, so a job never starts on a
    /// half-uploaded one (`vms_proto::dataset_transfer` uploads the manifest last).
    fn check_dataset_manifest(&self, name: &str, data: &[u8]) -> Result<(), Status> {
        let Some(dataset) = name.strip_suffix("/manifest.json") else {
            return Ok(());
        };
        let files = vms_proto::dataset_transfer::manifest_files(data, name)
            .map_err(|e| Status::invalid_argument(e.to_string()))?;
        let stored: std::collections::HashSet<String> = self
            .with_store(|s| s.artifacts(""))?
            .into_iter()
            .map(|a| a.name)
            .collect();
        let missing: Vec<String> = files
            .iter()
            .map(|f| format!("{dataset}/{f}"))
            .filter(|f| !stored.contains(f))
            .collect();
        if let Some(first) = missing.first() {
            return Err(Status::failed_precondition(format!(
                "`{name}` lists {} clip file(s) not uploaded yet, first `{first}`: upload a \
                 dataset's clips before its manifest (`vms push-dataset`)",
                missing.len()
            )));
        }
        Ok(())
    }

    /// Every `motions` entry names something that exists (`field` names the list in errors).
    fn check_motions(&self, motions: &[String], field: &str) -> Result<(), Status> {
        for (i, m) in motions.iter().enumerate() {
            match MotionSource::parse(m) {
                MotionSource::Dataset(dir)
                    if !std::path::Path::new(&dir).join("manifest.json").is_file() =>
                {
                    return Err(Status::invalid_argument(format!(
                        "{field}[{i}]: no dataset at `{dir}` (no manifest.json)"
                    )))
                }
                MotionSource::Artifact(name) if !self.dataset_artifact_exists(&name)? => {
                    return Err(Status::invalid_argument(format!(
                        "{field}[{i}]: no dataset artifact `{name}` (upload it with `vms push-dataset DIR --name {name}`)"
                    )))
                }
                MotionSource::Builtin(name)
                    if !vms_config::BUILTIN_MOTIONS.contains(&name.as_str()) =>
                {
                    return Err(Status::invalid_argument(format!(
                        "{field}[{i}]: unknown built-in motion `{name}` (built-in: {})",
                        vms_config::BUILTIN_MOTIONS.join(", ")
                    )))
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The actor units that split `num_envs` envs (seeds derived from `seed`) and the learner
    /// unit of a learning job.
    fn learning_units(
        units: usize,
        num_envs: usize,
        seed: u64,
        motions: &[String],
    ) -> Vec<UnitSpec> {
        let mut out = Vec::with_capacity(units + 1);
        let (base, extra) = (num_envs / units, num_envs % units);
        for u in 0..units {
            out.push(UnitSpec {
                unit: u as u32,
                role: WorkerRole::Actor,
                num_envs: (base + usize::from(u < extra)) as u32,
                seed: seed.wrapping_add(1_000_003u64.wrapping_mul(u as u64 + 1)),
                motions: motions.to_vec(),
            });
        }
        out.push(UnitSpec {
            unit: 0,
            role: WorkerRole::Learner,
            num_envs: num_envs as u32,
            seed,
            motions: motions.to_vec(),
        });
        out
    }

    fn check_lag(spec: &JobSpec) -> Result<(), Status> {
        if spec.max_lag < 0 {
            return Err(Status::invalid_argument(format!(
                "spec.max_lag: must not be negative, got {}",
                spec.max_lag
            )));
        }
        Ok(())
    }

    /// `DISTILL_STUDENT`: the teacher checkpoint (`spec.checkpoint`), the distillation config
    /// (`spec.config_toml`, the defaults where empty; `spec.iterations` overrides), the clips
    /// (`spec.motions`, the teacher's where empty); actor units that split the envs and a
    /// learner unit, as for training.
    fn plan_distill(&self, spec: &JobSpec) -> Result<Plan, Status> {
        let clusters = if spec.teachers_toml.is_empty() {
            Vec::new()
        } else {
            vms_config::TeachersFile::from_toml(&spec.teachers_toml)
                .map_err(|e| {
                    Status::invalid_argument(format!(
                        "spec.teachers_toml: {}: {}",
                        e.field, e.message
                    ))
                })?
                .cluster
        };
        if clusters.is_empty() {
            if spec.checkpoint.is_empty() {
                return Err(Status::invalid_argument(
                    "spec.checkpoint: give the teacher (`JOB_ID/model_N` or a checkpoint path) or spec.teachers_toml",
                ));
            }
            self.check_checkpoint(&spec.checkpoint, "spec.checkpoint")?;
        } else {
            if !spec.checkpoint.is_empty() || !spec.motions.is_empty() {
                return Err(Status::invalid_argument(
                    "spec.teachers_toml: the teachers and the clips come from its clusters; leave spec.checkpoint and spec.motions empty",
                ));
            }
            for (i, c) in clusters.iter().enumerate() {
                let field = format!("spec.teachers_toml: cluster[{i}]");
                self.check_checkpoint(&c.teacher, &format!("{field}.teacher"))?;
                self.check_motions(&c.motions, &format!("{field}.motions"))?;
            }
        }
        if !spec.preset.is_empty() {
            return Err(Status::invalid_argument(
                "spec.preset: a distillation takes its settings from spec.config_toml",
            ));
        }
        let toml = (!spec.config_toml.is_empty()).then_some(spec.config_toml.as_str());
        let iterations = (spec.iterations != 0).then_some(spec.iterations);
        let distill = vms_config::DistillConfig::resolve(toml, iterations)
            .map_err(|e| Status::invalid_argument(format!("spec.{}: {}", e.field, e.message)))?;
        Self::check_lag(spec)?;
        let units = Self::work_units(spec)?;
        if units > distill.num_envs {
            return Err(Status::invalid_argument(format!(
                "spec.work_units: {units} units for {} envs (each unit needs at least one env)",
                distill.num_envs
            )));
        }
        self.check_motions(&spec.motions, "spec.motions")?;
        let job = vms_config::DistillJob {
            teacher: clusters
                .first()
                .map_or_else(|| spec.checkpoint.clone(), |c| c.teacher.clone()),
            motions: if clusters.is_empty() {
                spec.motions.clone()
            } else {
                clusters.iter().flat_map(|c| c.motions.clone()).collect()
            },
            distill,
            clusters,
        };
        Ok(Plan {
            config_json: serde_json::to_string(&job)
                .map_err(|e| Status::internal(e.to_string()))?,
            total: job.distill.iterations as u64,
            units: Self::learning_units(
                units,
                job.distill.num_envs,
                job.distill.seed,
                &job.motions,
            ),
        })
    }

    fn plan_train(&self, spec: &JobSpec) -> Result<Plan, Status> {
        let preset = (!spec.preset.is_empty()).then_some(spec.preset.as_str());
        let toml = (!spec.config_toml.is_empty()).then_some(spec.config_toml.as_str());
        let iterations = (spec.iterations != 0).then_some(spec.iterations);
        let cfg = TrainConfig::resolve(preset, toml, iterations)
            .map_err(|e| Status::invalid_argument(format!("spec.{}: {}", e.field, e.message)))?;
        let units = Self::work_units(spec)?;
        Self::check_lag(spec)?;
        if units > cfg.num_envs {
            return Err(Status::invalid_argument(format!(
                "spec.work_units: {units} units for {} envs (each unit needs at least one env)",
                cfg.num_envs
            )));
        }
        self.check_motions(&cfg.motions, "spec.motions")?;
        let out = Self::learning_units(units, cfg.num_envs, cfg.runner.seed, &cfg.motions);
        Ok(Plan {
            config_json: serde_json::to_string(&cfg)
                .map_err(|e| Status::internal(e.to_string()))?,
            total: cfg.runner.iterations as u64,
            units: out,
        })
    }

    /// `EVALUATE` / `CURATE_DATASET`: actor units only, each evaluating the clips i with
    /// i mod units = unit; the job ends when every unit has reported its shard.
    fn plan_eval(&self, spec: &JobSpec, curate: bool) -> Result<Plan, Status> {
        if spec.checkpoint.is_empty() {
            return Err(Status::invalid_argument(
                "spec.checkpoint: give the policy (`JOB_ID/model_N` or a checkpoint path)",
            ));
        }
        self.check_checkpoint(&spec.checkpoint, "spec.checkpoint")?;
        self.check_motions(&spec.motions, "spec.motions")?;
        let units = Self::work_units(spec)?;
        if units > 256 {
            return Err(Status::invalid_argument(format!(
                "spec.work_units: at most 256 evaluation shards, got {units}"
            )));
        }
        let curate = if curate {
            let source =
                match spec.motions.as_slice() {
                    [one] => match MotionSource::parse(one) {
                        MotionSource::Artifact(name) => name,
                        _ => return Err(Status::invalid_argument(
                            "spec.motions: curation reads one dataset artifact, `artifact:NAME`",
                        )),
                    },
                    _ => {
                        return Err(Status::invalid_argument(format!(
                    "spec.motions: curation reads exactly one dataset (`artifact:NAME`), got {}",
                    spec.motions.len()
                )))
                    }
                };
            if spec.output.is_empty() || spec.output == source {
                return Err(Status::invalid_argument(
                    "spec.output: name the curated dataset artifact (not the source's name)",
                ));
            }
            crate::artifacts::check_name(&format!("{}/manifest.json", spec.output))
                .map_err(|e| Status::invalid_argument(format!("spec.output: {e}")))?;
            if self.dataset_artifact_exists(&spec.output)? {
                return Err(Status::already_exists(format!(
                    "spec.output: a dataset artifact `{}` exists already",
                    spec.output
                )));
            }
            if !(0.0..=1.0).contains(&spec.min_success) {
                return Err(Status::invalid_argument(format!(
                    "spec.min_success: a rate in [0, 1], got {}",
                    spec.min_success
                )));
            }
            Some(CurateJob {
                source,
                output: spec.output.clone(),
                min_success: spec.min_success,
                filters: Default::default(),
            })
        } else {
            None
        };
        let job = EvalJob {
            checkpoint: spec.checkpoint.clone(),
            motions: spec.motions.clone(),
            rollouts: spec.rollouts.max(1) as usize,
            randomize: spec.randomize,
            seed: spec.seed,
            curate,
        };
        let out = (0..units)
            .map(|u| UnitSpec {
                unit: u as u32,
                role: WorkerRole::Actor,
                num_envs: 1,
                seed: spec.seed,
                motions: spec.motions.clone(),
            })
            .collect();
        Ok(Plan {
            config_json: serde_json::to_string(&job)
                .map_err(|e| Status::internal(e.to_string()))?,
            total: units as u64,
            units: out,
        })
    }

    /// A checkpoint is `JOB_ID/NAME` with `NAME.json` among the job's artifacts, or a path
    /// with a `.json` beside it.
    fn check_checkpoint(&self, c: &str, field: &str) -> Result<(), Status> {
        if let Some((job, name)) = c.split_once('/') {
            if let Ok(list) = self.with_store(|s| s.artifacts(job)) {
                if list.iter().any(|a| a.name == format!("{name}.json")) {
                    return Ok(());
                }
            }
        }
        let base = std::path::Path::new(c);
        if base.with_extension("json").is_file() {
            return Ok(());
        }
        Err(Status::invalid_argument(format!(
            "{field}: `{c}` is neither a checkpoint artifact (JOB_ID/model_N with model_N.json) nor a checkpoint path with a .json"
        )))
    }

    /// Every unit of an evaluation or curation job has reported: merge the shards into
    /// `eval.json` (and for curation write the curated dataset and `curation_report.json`),
    /// then end the job.
    async fn finish_eval(&self, job_id: &str) -> Result<String, Status> {
        let job = self.with_store(|s| s.job(job_id))?;
        let cfg: EvalJob = serde_json::from_str(&job.config_json)
            .map_err(|e| Status::internal(format!("job {job_id}: config: {e}")))?;
        let mut shards = Vec::new();
        for a in self.with_store(|s| s.artifacts(job_id))? {
            if a.name.starts_with("shard_") && a.name.ends_with(".json") {
                let bytes = self.artifacts.get(job_id, &a.name).await?;
                let shard: EvalShard = serde_json::from_slice(&bytes)
                    .map_err(|e| Status::invalid_argument(format!("{}: {e}", a.name)))?;
                shards.push(shard);
            }
        }
        let report =
            merge_shards(&shards).ok_or_else(|| Status::internal("no evaluation shard"))?;
        self.put_json(job_id, "eval.json", &report).await?;
        let mut summary = format!(
            "{} clips, success {:.1} %, E_mpkpe {:.1} mm",
            report.clips.len(),
            100.0 * report.metrics.success_rate,
            report.metrics.e_mpkpe_mm
        );
        if let Some(c) = &cfg.curate {
            let cur = crate::curation::write_curated(&self.artifacts, c, &cfg.checkpoint, &shards)
                .await?;
            for name in &cur.written {
                self.with_store(|s| s.put_artifact("", &name.0, name.1))?;
            }
            self.put_json(job_id, "curation_report.json", &cur.report)
                .await?;
            summary = format!(
                "kept {} of {} clips in `{}`; {summary}",
                cur.report.clips_kept, cur.report.clips_in, c.output
            );
        }
        Ok(summary)
    }

    async fn put_json<T: serde::Serialize>(
        &self,
        job_id: &str,
        name: &str,
        value: &T,
    ) -> Result<(), Status> {
        let bytes = Bytes::from(
            serde_json::to_vec_pretty(value).map_err(|e| Status::internal(e.to_string()))?,
        );
        let size = self.artifacts.put(job_id, name, bytes).await?;
        self.with_store(|s| s.put_artifact(job_id, name, size))
    }

    /// Whether a job is run by actors alone (evaluation, curation).
    fn actors_only(&self, job_id: &str) -> Result<bool, Status> {
        let job = self.with_store(|s| s.job(job_id))?;
        Ok(job
            .spec
            .is_some_and(|s| JobKind::try_from(s.kind).is_ok_and(JobKind::actors_only)))
    }

    fn check_lease(&self, lease: &str, ttl: Option<i64>) -> Result<LeaseCheck, Status> {
        self.with_store(|s| s.renew(lease, ttl))
    }
}

/// A planned job: the config every worker reads, the progress total, the units.
struct Plan {
    config_json: String,
    total: u64,
    units: Vec<UnitSpec>,
}

type EventStream = Pin<Box<dyn Stream<Item = Result<JobEvent, Status>> + Send>>;
type ArtifactStream = Pin<Box<dyn Stream<Item = Result<ArtifactChunk, Status>> + Send>>;

#[tonic::async_trait]
impl Coordinator for CoordinatorService {
    async fn submit_job(&self, req: Request<SubmitJobRequest>) -> Result<Response<Job>, Status> {
        let spec = req
            .into_inner()
            .spec
            .ok_or_else(|| Status::invalid_argument("spec: missing"))?;
        let plan = self.plan(&spec)?;
        let job =
            self.with_store(|s| s.insert_job(&spec, &plan.config_json, plan.total, &plan.units))?;
        tracing::info!(job = %job.id, kind = JobKind::try_from(spec.kind).map(|k| k.as_str_name()).unwrap_or("?"), units = plan.units.len(), total = plan.total, "job submitted");
        let _ = self.events.send(job.clone());
        Ok(Response::new(job))
    }

    async fn get_job(&self, req: Request<GetJobRequest>) -> Result<Response<Job>, Status> {
        let id = req.into_inner().job_id;
        Ok(Response::new(self.with_store(|s| s.job(&id))?))
    }

    async fn list_jobs(
        &self,
        _req: Request<ListJobsRequest>,
    ) -> Result<Response<ListJobsResponse>, Status> {
        Ok(Response::new(ListJobsResponse {
            jobs: self.with_store(|s| s.jobs())?,
        }))
    }

    async fn cancel_job(&self, req: Request<CancelJobRequest>) -> Result<Response<Job>, Status> {
        let r = req.into_inner();
        let reason = if r.reason.is_empty() {
            "cancelled by request".to_string()
        } else {
            r.reason
        };
        let job = self.with_store(|s| s.cancel(&r.job_id, &reason))?;
        tracing::info!(job = %job.id, "job cancelled");
        let _ = self.events.send(job.clone());
        Ok(Response::new(job))
    }

    type WatchJobStream = EventStream;

    async fn watch_job(
        &self,
        req: Request<WatchJobRequest>,
    ) -> Result<Response<EventStream>, Status> {
        let id = req.into_inner().job_id;
        // Subscribe before reading the current state, so that no change falls in between.
        let rx = self.events.subscribe();
        let now = self.with_store(|s| s.job(&id))?;
        let done = terminal(now.state);
        let first = futures::stream::once(async move { Ok(JobEvent { job: Some(now) }) });
        if done {
            return Ok(Response::new(Box::pin(first)));
        }
        // Forward this job's changes up to and including its first terminal state, then end.
        let (tx, out) = tokio::sync::mpsc::channel(64);
        let mut rx = rx;
        tokio::spawn(async move {
            loop {
                match rx.recv().await {
                    Ok(job) if job.id == id => {
                        let end = terminal(job.state);
                        if tx.send(Ok(JobEvent { job: Some(job) })).await.is_err() || end {
                            return;
                        }
                    }
                    Ok(_) => {}
                    Err(broadcast::error::RecvError::Lagged(_)) => {}
                    Err(broadcast::error::RecvError::Closed) => return,
                }
            }
        });
        let updates = tokio_stream::wrappers::ReceiverStream::new(out);
        Ok(Response::new(Box::pin(first.chain(updates))))
    }

    async fn register_worker(
        &self,
        req: Request<RegisterWorkerRequest>,
    ) -> Result<Response<RegisterWorkerResponse>, Status> {
        let r = req.into_inner();
        let role = WorkerRole::try_from(r.role).unwrap_or(WorkerRole::Unspecified);
        if role == WorkerRole::Unspecified {
            return Err(Status::invalid_argument("role: ACTOR or LEARNER"));
        }
        let id = if r.worker_id.is_empty() {
            new_id("worker")
        } else {
            r.worker_id
        };
        self.with_store(|s| s.register_worker(&id, role, &r.host, r.capacity_envs))?;
        tracing::info!(worker = %id, role = role.as_str_name(), host = %r.host, "worker registered");
        Ok(Response::new(RegisterWorkerResponse {
            worker_id: id,
            heartbeat_ms: self.heartbeat_ms,
            lease_ttl_ms: self.lease_ttl_ms,
        }))
    }

    async fn heartbeat(
        &self,
        req: Request<HeartbeatRequest>,
    ) -> Result<Response<HeartbeatResponse>, Status> {
        let r = req.into_inner();
        if !self.with_store(|s| s.worker_exists(&r.worker_id))? {
            return Err(Status::not_found(format!(
                "no worker `{}` (register first)",
                r.worker_id
            )));
        }
        self.with_store(|s| s.touch_worker(&r.worker_id))?;
        let mut leases = Vec::with_capacity(r.lease_ids.len());
        for id in r.lease_ids {
            let st = match self.check_lease(&id, Some(self.lease_ttl_ms))? {
                LeaseCheck::Valid { .. } => LeaseStatus {
                    lease_id: id,
                    valid: true,
                    reason: String::new(),
                },
                LeaseCheck::Invalid(reason) => LeaseStatus {
                    lease_id: id,
                    valid: false,
                    reason,
                },
            };
            leases.push(st);
        }
        Ok(Response::new(HeartbeatResponse { leases }))
    }

    async fn lease_work(
        &self,
        req: Request<LeaseWorkRequest>,
    ) -> Result<Response<LeaseWorkResponse>, Status> {
        let r = req.into_inner();
        let role = WorkerRole::try_from(r.role).unwrap_or(WorkerRole::Unspecified);
        if role == WorkerRole::Unspecified {
            return Err(Status::invalid_argument("role: ACTOR or LEARNER"));
        }
        if !self.with_store(|s| s.worker_exists(&r.worker_id))? {
            return Err(Status::not_found(format!(
                "no worker `{}` (register first)",
                r.worker_id
            )));
        }
        self.expire();
        let a = self.with_store(|s| s.lease(&r.worker_id, role, self.lease_ttl_ms))?;
        if let Some(a) = &a {
            tracing::info!(job = %a.job_id, lease = %a.lease_id, worker = %r.worker_id, unit = a.unit, role = role.as_str_name(), "work leased");
            self.publish(&a.job_id);
        }
        Ok(Response::new(LeaseWorkResponse { assignment: a }))
    }

    async fn report_progress(
        &self,
        req: Request<ReportProgressRequest>,
    ) -> Result<Response<ReportProgressResponse>, Status> {
        let r = req.into_inner();
        let p = r
            .progress
            .ok_or_else(|| Status::invalid_argument("progress: missing"))?;
        match self.check_lease(&r.lease_id, Some(self.lease_ttl_ms))? {
            LeaseCheck::Valid {
                job_id,
                role: WorkerRole::Learner,
            } => {
                self.with_store(|s| s.set_progress(&job_id, &p))?;
                self.publish(&job_id);
                Ok(Response::new(ReportProgressResponse { valid: true }))
            }
            LeaseCheck::Valid { .. } => Err(Status::permission_denied(
                "only the learner's lease reports job progress",
            )),
            LeaseCheck::Invalid(_) => Ok(Response::new(ReportProgressResponse { valid: false })),
        }
    }

    async fn complete_work(
        &self,
        req: Request<CompleteWorkRequest>,
    ) -> Result<Response<CompleteWorkResponse>, Status> {
        let r = req.into_inner();
        match self.check_lease(&r.lease_id, None)? {
            LeaseCheck::Valid {
                job_id,
                role: WorkerRole::Learner,
            } => {
                self.with_store(|s| s.complete(&job_id, r.success, &r.message))?;
                tracing::info!(job = %job_id, success = r.success, message = %r.message, "job ended");
                self.publish(&job_id);
                Ok(Response::new(CompleteWorkResponse {}))
            }
            LeaseCheck::Valid {
                job_id,
                role: WorkerRole::Actor,
            } if self.actors_only(&job_id)? => {
                let (job_id, done, total) =
                    self.with_store(|s| s.finish_unit(&r.lease_id, r.success, &r.message))?;
                tracing::info!(job = %job_id, lease = %r.lease_id, success = r.success, done, total, "unit finished");
                if !r.success {
                    self.with_store(|s| {
                        s.complete(&job_id, false, &format!("unit failed: {}", r.message))
                    })?;
                } else {
                    self.with_store(|s| {
                        s.set_progress(
                            &job_id,
                            &Progress {
                                iteration: done as u64,
                                total_iterations: total as u64,
                                ..Default::default()
                            },
                        )
                    })?;
                    if done == total {
                        match self.finish_eval(&job_id).await {
                            Ok(summary) => {
                                tracing::info!(job = %job_id, "job ended: {summary}");
                                self.with_store(|s| s.complete(&job_id, true, &summary))?
                            }
                            Err(e) => {
                                tracing::error!(job = %job_id, "merging the shards: {e}");
                                self.with_store(|s| {
                                    s.complete(&job_id, false, &format!("merging the shards: {e}"))
                                })?
                            }
                        }
                    }
                }
                self.publish(&job_id);
                Ok(Response::new(CompleteWorkResponse {}))
            }
            LeaseCheck::Valid { .. } => Ok(Response::new(CompleteWorkResponse {})),
            LeaseCheck::Invalid(why) => Err(Status::failed_precondition(format!(
                "lease `{}`: {why}",
                r.lease_id
            ))),
        }
    }

    async fn put_artifact(
        &self,
        req: Request<Streaming<ArtifactChunk>>,
    ) -> Result<Response<Artifact>, Status> {
        let mut stream = req.into_inner();
        let first = stream
            .message()
            .await?
            .ok_or_else(|| Status::invalid_argument("empty artifact stream"))?;
        let (job_id, name) = (first.job_id.clone(), first.name.clone());
        if !job_id.is_empty() {
            self.with_store(|s| s.job(&job_id))?;
        }
        crate::artifacts::check_name(&name).map_err(Status::from)?;
        let mut data = BytesMut::from(first.data.as_slice());
        while let Some(c) = stream.message().await? {
            if data.len() + c.data.len() > MAX_ARTIFACT_BYTES {
                return Err(Status::resource_exhausted(format!(
                    "artifact `{name}` exceeds {MAX_ARTIFACT_BYTES} bytes"
                )));
            }
            data.extend_from_slice(&c.data);
        }
        if job_id.is_empty() {
            self.check_dataset_manifest(&name, &data)?;
        }
        let size = self.artifacts.put(&job_id, &name, data.freeze()).await?;
        self.with_store(|s| s.put_artifact(&job_id, &name, size))?;
        tracing::debug!(job = %job_id, name = %name, size, "artifact stored");
        Ok(Response::new(Artifact { job_id, name, size }))
    }

    type GetArtifactStream = ArtifactStream;

    async fn get_artifact(
        &self,
        req: Request<GetArtifactRequest>,
    ) -> Result<Response<ArtifactStream>, Status> {
        let r = req.into_inner();
        if !r.job_id.is_empty() {
            self.with_store(|s| s.job(&r.job_id))?;
        }
        let data: Bytes = self.artifacts.get(&r.job_id, &r.name).await?;
        let (job_id, name) = (r.job_id, r.name);
        let n = data.len().div_ceil(GET_CHUNK).max(1);
        let chunks = (0..n).map(move |i| {
            let part = data.slice(i * GET_CHUNK..((i + 1) * GET_CHUNK).min(data.len()));
            Ok(ArtifactChunk {
                job_id: if i == 0 {
                    job_id.clone()
                } else {
                    String::new()
                },
                name: if i == 0 { name.clone() } else { String::new() },
                data: part.to_vec(),
            })
        });
        Ok(Response::new(Box::pin(futures::stream::iter(chunks))))
    }
}
