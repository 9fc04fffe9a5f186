//! The learner process: it registers with the coordinator, leases a `TRAIN_TEACHER` or
//! `DISTILL_STUDENT` job's learner unit (PPO on trajectory chunks, or DAgger's regression on
//! labelled chunks from the job's teacher checkpoint), resumes from the job's last checkpoint
//! in the artifact store (with the policy version still increasing), subscribes to
//! `vms/<job>/rollout/*`, publishes versioned weights on `vms/<job>/policy` (and answers
//! queries for the latest), runs the same loop as `vms train` / `vms distill`
//! ([`crate::train_loop`]), writes metrics and checkpoints locally and to the artifact store,
//! reports progress, and completes the job. Garbage on the rollout key, foreign
//! layouts, stale and duplicate chunks are dropped and counted.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use prost::Message;
use tokio::runtime::Handle;
use vms_config::{DistillJob, TrainConfig};
use vms_proto::net::Client;
use vms_proto::{
    GetJobRequest, JobKind, PolicyWeights, Progress, ReportProgressRequest, WorkAssignment,
    WorkerRole,
};
use vms_worker::{CancellationToken, Connection, LeaseEnd, Outcome, Role};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

use crate::batch::{BatchAssembler, Chunk, ChunkCounters};
use crate::distill::Distill;
use crate::error::LearnerError;
use crate::metrics::{LearnerMetrics, Throughput};
use crate::outputs::{Figures, Iteration, Outputs};
use crate::ppo_stage::PpoStage;
use crate::stats::{DistillStats, IterationStats};
use crate::train_loop::{self, Ended, Incoming, Stage, Transport};

#[derive(Debug, Clone)]
pub struct LearnerOptions {
    /// The coordinator and zenoh endpoints.
    pub connection: Connection,
    /// Local directory for each job's metrics, event files and checkpoints (`DIR/<job>/`).
    pub work_dir: PathBuf,
}

fn zerr(e: impl std::fmt::Display) -> LearnerError {
    LearnerError::Batch(format!("zenoh: {e}"))
}
fn gerr(e: tonic::Status) -> LearnerError {
    LearnerError::Batch(format!("coordinator: {}", e.message()))
}

/// Runs the learner until `shutdown` is cancelled, keeping `metrics` current. The lifecycle
/// (register, lease, heartbeat, re-register, complete) is [`vms_worker::run`]'s; a job that
/// ran to its budget completes as done, one that failed as failed, one whose lease was lost
/// (or that the shutdown stopped, after its last checkpoint) is not completed.
pub async fn run(
    opts: LearnerOptions,
    shutdown: &CancellationToken,
    metrics: LearnerMetrics,
) -> Result<(), LearnerError> {
    let Some((session, client)) = opts
        .connection
        .open(shutdown)
        .await
        .map_err(|e| LearnerError::Batch(e.to_string()))?
    else {
        return Ok(());
    };
    let role = Role {
        role: WorkerRole::Learner,
        host: opts.connection.host.clone(),
        capacity_envs: 0,
    };
    vms_worker::run(&role, client, shutdown, |lease| {
        let job = JobRun {
            session: session.clone(),
            client: lease.client.clone(),
            handle: Handle::current(),
            work_dir: opts.work_dir.join(&lease.assignment.job_id),
            a: lease.assignment,
            end: lease.end,
            metrics: metrics.clone(),
        };
        async move {
            let end = job.end.clone();
            match tokio::task::spawn_blocking(move || job.run()).await {
                Ok(Ok(Ended::Done)) => Outcome::Done("done".into()),
                Ok(Ok(Ended::Stopped)) => {
                    Outcome::Interrupted(end.why().unwrap_or_else(|| "learner stopping".into()))
                }
                Ok(Err(e)) => Outcome::Failed(e.to_string()),
                Err(e) => Outcome::Failed(format!("learner thread: {e}")),
            }
        }
    })
    .await;
    session.close().await.map_err(zerr)?;
    Ok(())
}

struct JobRun {
    session: zenoh::Session,
    client: Client,
    handle: Handle,
    a: WorkAssignment,
    work_dir: PathBuf,
    /// Cancelled when the lease is lost or the learner stops.
    end: LeaseEnd,
    metrics: LearnerMetrics,
}

/// A gRPC call from the blocking thread, bounded in time.
fn call<T>(
    handle: &Handle,
    f: impl std::future::Future<Output = Result<tonic::Response<T>, tonic::Status>>,
) -> Result<T, tonic::Status> {
    handle.block_on(async {
        match tokio::time::timeout(Duration::from_secs(5), f).await {
            Ok(r) => r.map(|r| r.into_inner()),
            Err(_) => Err(tonic::Status::deadline_exceeded(
                "coordinator did not answer in 5 s",
            )),
        }
    })
}

impl JobRun {
    fn io(&self, path: &Path) -> impl Fn(std::io::Error) -> LearnerError + '_ {
        let path = path.to_path_buf();
        move |source| LearnerError::Io {
            path: path.clone(),
            source,
        }
    }

    /// Uploads local files as artifacts of the job (name = file name).
    fn upload(&self, files: &[PathBuf]) -> Result<(), LearnerError> {
        for f in files {
            let data = std::fs::read(f).map_err(self.io(f))?;
            let name = f
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            let mut c = self.client.clone();
            self.handle
                .block_on(vms_proto::net::put_artifact(
                    &mut c,
                    &self.a.job_id,
                    &name,
                    &data,
                ))
                .map_err(gerr)?;
        }
        Ok(())
    }

    fn download(&self, job: &str, name: &str, to: &Path) -> Result<(), LearnerError> {
        let mut c = self.client.clone();
        let data = self
            .handle
            .block_on(vms_proto::net::get_artifact(&mut c, job, name))
            .map_err(gerr)?;
        std::fs::write(to, data).map_err(self.io(to))
    }

    /// The local base of a checkpoint named as a job names it: a path this host reads, or a
    /// `JOB_ID/NAME` artifact (fetched into `DIR/<this job>/checkpoints/JOB_ID/`).
    fn checkpoint(&self, c: &str) -> Result<PathBuf, LearnerError> {
        let mut client = self.client.clone();
        let cache = self.work_dir.join("checkpoints");
        self.handle
            .block_on(vms_worker::fetch_checkpoint(&mut client, c, &cache))
            .map_err(|e| LearnerError::Batch(e.to_string()))
    }

    /// Restores the job's newest checkpoint, if it has one; the version continues past the
    /// last one the job reported.
    fn resume<S: Stage>(&self, learn: &mut S) -> Result<(), LearnerError> {
        let mut c = self.client.clone();
        let job = call(
            &self.handle,
            c.get_job(GetJobRequest {
                job_id: self.a.job_id.clone(),
            }),
        )
        .map_err(gerr)?;
        let has = |n: &str| job.artifacts.iter().any(|a| a.name == n);
        // Checkpoints whose JSON (uploaded last) and weights are in the store, newest first.
        let mut ks: Vec<u64> = vms_proto::job_artifacts::checkpoint_iterations(&job)
            .into_iter()
            .filter(|k| has(&format!("model_{k}.safetensors")))
            .collect();
        ks.sort_unstable_by(|a, b| b.cmp(a));
        let dir = self.work_dir.join("resume");
        std::fs::create_dir_all(&dir).map_err(self.io(&dir))?;
        let mut restored = None;
        for k in ks {
            let names: Vec<String> = ["json", "safetensors", "optim.safetensors"]
                .iter()
                .map(|e| format!("model_{k}.{e}"))
                .filter(|n| has(n))
                .collect();
            let fetched: Result<(), LearnerError> = names
                .iter()
                .try_for_each(|n| self.download(&self.a.job_id, n, &dir.join(n)));
            match fetched.and_then(|_| learn.resume(&dir.join(format!("model_{k}")))) {
                Ok(()) => {
                    restored = Some(k);
                    break;
                }
                // A learner killed while uploading leaves a checkpoint without all its files.
                Err(e) => {
                    tracing::warn!(job = %self.a.job_id, "checkpoint model_{k} unusable ({e}); trying an older one")
                }
            }
        }
        let Some(k) = restored else { return Ok(()) };
        let reported = job.progress.map(|p| p.policy_version).unwrap_or(0);
        if reported >= learn.version() {
            learn.set_version(reported + 1);
        }
        tracing::info!(job = %self.a.job_id, "resumed from checkpoint model_{k}: iteration {}, version {}", learn.iteration(), learn.version());
        Ok(())
    }

    fn run(self) -> Result<Ended, LearnerError> {
        std::fs::create_dir_all(&self.work_dir).map_err(self.io(&self.work_dir))?;
        match JobKind::try_from(self.a.kind) {
            Ok(JobKind::DistillStudent) => self.distill(),
            _ => self.train(),
        }
    }

    /// `TRAIN_TEACHER`: PPO on trajectory chunks.
    fn train(&self) -> Result<Ended, LearnerError> {
        let cfg: TrainConfig = serde_json::from_str(&self.a.config_json)
            .map_err(|e| LearnerError::Batch(format!("job config: {e}")))?;
        let mut learn = PpoStage::from_config(&cfg)?;
        let spec = learn.spec().clone();
        self.resume(&mut learn)?;
        self.stage(
            &mut learn,
            spec,
            cfg.runner.iterations,
            cfg.runner.save_every,
        )
    }

    /// `DISTILL_STUDENT`: DAgger regression of the student on labelled chunks, from the job's
    /// teacher checkpoint.
    fn distill(&self) -> Result<Ended, LearnerError> {
        let job: DistillJob = serde_json::from_str(&self.a.config_json)
            .map_err(|e| LearnerError::Batch(format!("job config: {e}")))?;
        let teacher = vms_policy::load(&self.checkpoint(&job.teacher)?)?;
        let name = if job.clusters.is_empty() {
            job.teacher.clone()
        } else {
            vms_config::teachers::label(&job.clusters)
        };
        let mut distill = Distill::from_teacher(&teacher, name, job.distill.clone(), &job.motions)?;
        self.resume(&mut distill)?;
        let spec = distill.spec().clone();
        self.stage(
            &mut distill,
            spec,
            job.distill.iterations,
            job.distill.save_every,
        )
    }

    /// Runs a stage's loop over zenoh with the run's outputs (`vms_learner::outputs`: the
    /// job's metrics.csv, TensorBoard and checkpoints in `DIR/<job>/`; every checkpoint
    /// uploaded, progress reported and metrics kept after each iteration); at the end of the
    /// budget, saves and uploads the final checkpoint with metrics.csv and the event file, and
    /// reports the last figures.
    fn stage<S: Reported>(
        &self,
        learn: &mut S,
        spec: <S::Chunk as Chunk>::Spec,
        iterations: usize,
        save_every: usize,
    ) -> Result<Ended, LearnerError>
    where
        S::Stats: Figures,
        for<'s> &'s S::Stats: Into<Throughput>,
    {
        let mut batches: BatchAssembler<S::Chunk> =
            BatchAssembler::new(spec, self.a.units as usize, self.a.max_lag as u64);
        let job = self.a.job_id.clone();
        let sub = self
            .session
            .declare_subscriber(vms_proto::rollout_key_all(&job))
            .wait()
            .map_err(zerr)?;
        let publisher = self
            .session
            .declare_publisher(vms_proto::policy_key(&job))
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(zerr)?;
        let latest: Arc<Mutex<Vec<u8>>> = Arc::new(Mutex::new(Vec::new()));
        let _queryable = {
            let latest = latest.clone();
            let key = vms_proto::policy_key(&job);
            self.session
                .declare_queryable(vms_proto::policy_key(&job))
                .callback(move |q| {
                    let bytes = latest.lock().map(|b| b.clone()).unwrap_or_default();
                    if !bytes.is_empty() {
                        if let Err(e) = q.reply(&key, bytes).wait() {
                            tracing::warn!("policy query: {e}");
                        }
                    }
                })
                .wait()
                .map_err(zerr)?
        };
        let mut transport = Zenoh {
            sub,
            publisher,
            latest,
            last_put: Instant::now(),
            metrics: self.metrics.clone(),
            chunk: std::marker::PhantomData,
        };
        self.metrics.new_job();
        self.metrics.policy_version.set(learn.version() as i64);
        let total = iterations as u64;
        let mut outputs = Outputs::create(
            &self.work_dir,
            &job,
            learn.iteration() > 0,
            save_every,
            iterations,
            |it: Iteration<'_, S>| {
                let c = it.batches.counters;
                self.metrics.iteration(
                    &it.stats.into(),
                    c,
                    &it.batches.last_lags,
                    it.stage.version(),
                );
                tracing::info!(job = %job, "{}", it.stage.log_line(it.stats, c));
                self.report_progress(it.stage.progress(it.stats, c, total));
                if let Some(files) = &it.saved {
                    if let Err(e) = self.upload(files) {
                        tracing::warn!("checkpoint upload: {e} (kept locally)");
                    }
                }
                Ok(())
            },
        )?
        .on_idle(|b| self.metrics.counters(b.counters));
        let ended = train_loop::run(
            learn,
            &mut batches,
            &mut transport,
            &mut outputs,
            &job,
            iterations,
            self.end.token(),
        )?;
        if ended == Ended::Done {
            let (_, mut files) = outputs.finish(learn)?;
            files.extend(outputs.files());
            self.upload(&files)?;
            // The final report keeps the last iteration's figures.
            if let Some(s) = outputs.last.take() {
                self.report_progress(learn.progress(&s, batches.counters, total));
            }
        }
        Ok(ended)
    }

    fn report_progress(&self, p: Progress) {
        let mut client = self.client.clone();
        let req = ReportProgressRequest {
            lease_id: self.a.lease_id.clone(),
            progress: Some(p),
        };
        if let Err(e) = call(&self.handle, client.report_progress(req)) {
            tracing::warn!("progress: {}", e.message());
        }
    }
}

/// Weights out and chunks (of type `C`) in over zenoh.
struct Zenoh<C> {
    sub: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    publisher: zenoh::pubsub::Publisher<'static>,
    latest: Arc<Mutex<Vec<u8>>>,
    last_put: Instant,
    metrics: LearnerMetrics,
    chunk: std::marker::PhantomData<C>,
}

impl<C: Chunk> Transport<C> for Zenoh<C> {
    fn publish(&mut self, w: &PolicyWeights) -> Result<(), LearnerError> {
        let bytes = w.encode_to_vec();
        *self.latest.lock().expect("latest weights") = bytes.clone();
        self.publisher.put(bytes).wait().map_err(zerr)?;
        self.last_put = Instant::now();
        tracing::debug!(version = w.version, "weights published");
        Ok(())
    }

    fn next(&mut self, timeout: Duration) -> Result<Option<Incoming<C>>, LearnerError> {
        // Actors that joined after the last put (or missed it) get the current version again.
        if self.last_put.elapsed() > Duration::from_secs(1) {
            let bytes = self.latest.lock().expect("latest weights").clone();
            if !bytes.is_empty() {
                self.publisher.put(bytes).wait().map_err(zerr)?;
            }
            self.last_put = Instant::now();
        }
        match self.sub.recv_timeout(timeout) {
            Ok(Some(s)) => {
                let key = s.key_expr().as_str().to_string();
                self.metrics.received(s.payload().len() as u64);
                Ok(Some(match C::decode(&*s.payload().to_bytes()) {
                    Ok(c) => Incoming::Chunk(Box::new(c)),
                    Err(e) => Incoming::Garbage(format!(
                        "{key}: {} bytes that are no {}: {e}",
                        s.payload().len(),
                        C::NAME
                    )),
                }))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(zerr(e)),
        }
    }
}

/// What the service reports and logs of a stage's iteration.
trait Reported: Stage {
    /// Samples consumed so far and this iteration's figures.
    fn figures(&self, s: &Self::Stats) -> StageFigures;
    fn log_line(&self, s: &Self::Stats, c: ChunkCounters) -> String;
    /// The progress report of an iteration (`total`: the job's iterations).
    fn progress(&self, s: &Self::Stats, c: ChunkCounters, total: u64) -> Progress {
        let f = self.figures(s);
        Progress {
            iteration: self.iteration() as u64,
            total_iterations: total,
            policy_version: self.version(),
            samples: f.samples,
            mean_reward: f.mean_reward,
            mean_episode_length: f.mean_episode_length,
            chunks_consumed: c.consumed,
            chunks_stale: c.stale,
            chunks_duplicate: c.duplicate,
            chunks_rejected: c.rejected,
            samples_per_s: f.samples_per_s,
            action_mse: f.action_mse,
        }
    }
}

/// A stage's figures of one iteration (NaN where the stage has none).
struct StageFigures {
    samples: u64,
    mean_reward: f64,
    mean_episode_length: f64,
    samples_per_s: f64,
    action_mse: f64,
}

fn chunks(c: ChunkCounters) -> String {
    format!(
        "chunks {} (stale {}, dup {}, rejected {})",
        c.consumed, c.stale, c.duplicate, c.rejected
    )
}

impl Reported for PpoStage {
    fn figures(&self, s: &IterationStats) -> StageFigures {
        StageFigures {
            samples: self.samples,
            mean_reward: s.mean_reward,
            mean_episode_length: s.mean_episode_length,
            samples_per_s: s.samples_per_s,
            action_mse: f64::NAN,
        }
    }
    fn log_line(&self, s: &IterationStats, c: ChunkCounters) -> String {
        format!(
            "it {:>5}  v{}  {:>6.0} samples/s (collect {:.2} s, learn {:.2} s)  reward {:>7.4}  ep len {:>6.1}  {}",
            s.iteration, self.version(), s.samples_per_s, s.collect_s, s.learn_s, s.mean_reward,
            s.mean_episode_length, chunks(c)
        )
    }
}

impl Reported for Distill {
    fn figures(&self, s: &DistillStats) -> StageFigures {
        StageFigures {
            samples: self.samples,
            mean_reward: f64::NAN,
            mean_episode_length: s.mean_episode_length,
            samples_per_s: s.samples_per_s,
            action_mse: s.action_mse,
        }
    }
    fn log_line(&self, s: &DistillStats, c: ChunkCounters) -> String {
        format!(
            "it {:>5}  v{}  β {:.2} (teacher acted {:>5.1} %)  action mse {:.5}  loss {:.5}  ep len {:>6.1}  {:>6.0} samples/s  {}",
            s.iteration, self.student.version, s.beta, 100.0 * s.teacher_fraction, s.action_mse, s.loss,
            s.mean_episode_length, s.samples_per_s, chunks(c)
        )
    }
}
