//! Client commands: `vms submit train-teacher|distill|many-teacher|evaluate|curate`, `vms jobs`, `vms watch`, `vms cancel`,
//! `vms fetch`. Each talks to `--coordinator URL` (with `--token-file F` when the coordinator
//! requires a token).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand};
use vms_proto::{
    CancelJobRequest, Job, JobKind, JobSpec, JobState, ListJobsRequest, SubmitJobRequest,
};

use crate::coordinator_conn::status;
use crate::coordinator_conn::{follow, state_name, Conn};

#[derive(Subcommand)]
pub enum SubmitCmd {
    /// A TRAIN_TEACHER job.
    TrainTeacher(SubmitArgs),
    /// An EVALUATE job: a checkpoint on every clip, sharded over actors (report: `eval.json`).
    Evaluate(EvalSubmitArgs),
    /// A CURATE_DATASET job: static filters, then the oracle on every clip of a dataset
    /// artifact; writes the curated dataset artifact and `curation_report.json`.
    Curate(CurateSubmitArgs),
    /// A DISTILL_STUDENT job: the DAgger student of a teacher checkpoint, rolled out by the
    /// actors (the teacher labels every state), regressed by the learner; student
    /// checkpoints `model_N` of the job.
    Distill(DistillSubmitArgs),
    /// The many-teacher route as a pipeline: a TRAIN_TEACHER job per motion cluster (all at
    /// once), then a DISTILL_STUDENT job labelled by their final checkpoints.
    ManyTeacher(crate::many_teacher_cmd::ManyTeacherArgs),
}

#[derive(Args)]
pub struct DistillSubmitArgs {
    #[command(flatten)]
    conn: Conn,
    #[command(flatten)]
    teachers: crate::distill_cmd::TeacherChoice,
    /// TOML with any of the distillation settings (the `vms distill --config` file; sent as
    /// text, the coordinator validates it).
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, allow_negative_numbers = true)]
    iterations: Option<i64>,
    /// Clips: `builtin:NAME`, `artifact:NAME` or a dataset directory (default: the teacher's).
    #[arg(long, num_args = 1..)]
    motions: Vec<String>,
    /// Actor slots the envs are split over (default 2).
    #[arg(long, allow_negative_numbers = true)]
    work_units: Option<i64>,
    /// Largest policy lag of a chunk (0: on-policy).
    #[arg(long, allow_negative_numbers = true)]
    max_lag: Option<i64>,
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct EvalSubmitArgs {
    #[command(flatten)]
    conn: Conn,
    /// `JOB_ID/model_N` (a training job's checkpoint artifact) or a path the actors read.
    #[arg(long)]
    checkpoint: String,
    /// Clips: `builtin:NAME`, `artifact:NAME` or a dataset directory (default: the
    /// checkpoint's training motions).
    #[arg(long, num_args = 1..)]
    motions: Vec<String>,
    #[arg(long, default_value_t = 1)]
    rollouts: u32,
    /// Domain randomization, pushes and RSI noise (the config's ranges, on even where training
    /// had them off).
    #[arg(long)]
    randomize: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Shards (actor units) the clips are split over (default 2).
    #[arg(long, allow_negative_numbers = true)]
    work_units: Option<i64>,
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct CurateSubmitArgs {
    #[command(flatten)]
    conn: Conn,
    /// The oracle: `JOB_ID/model_N` or a checkpoint path the actors read.
    #[arg(long)]
    oracle: String,
    /// The source dataset, `artifact:NAME` (upload with `vms push-dataset`).
    #[arg(long)]
    dataset: String,
    /// Name of the curated dataset artifact to write.
    #[arg(long)]
    output: String,
    /// Lowest oracle success rate a clip keeps its place with.
    #[arg(long, default_value_t = 1.0)]
    min_success: f64,
    #[arg(long, default_value_t = 1)]
    rollouts: u32,
    #[arg(long)]
    randomize: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, allow_negative_numbers = true)]
    work_units: Option<i64>,
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct SubmitArgs {
    #[command(flatten)]
    conn: Conn,
    #[arg(long, conflicts_with = "config")]
    preset: Option<String>,
    /// TOML training config (sent as text; the coordinator validates it).
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, allow_negative_numbers = true)]
    iterations: Option<i64>,
    /// Actor slots the envs are split over (default 2).
    #[arg(long, allow_negative_numbers = true)]
    work_units: Option<i64>,
    /// Largest policy lag of a chunk (0: on-policy).
    #[arg(long, allow_negative_numbers = true)]
    max_lag: Option<i64>,
    #[arg(long)]
    json: bool,
}

/// The JobSpec of `--preset`/`--config`.
pub fn train_spec(
    preset: Option<&str>,
    config: Option<&Path>,
    iterations: Option<i64>,
    work_units: Option<i64>,
    max_lag: Option<i64>,
) -> anyhow::Result<JobSpec> {
    let config_toml = match config {
        Some(p) => {
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?
        }
        None => String::new(),
    };
    Ok(JobSpec {
        kind: JobKind::TrainTeacher as i32,
        preset: preset.unwrap_or_default().to_string(),
        config_toml,
        iterations: iterations.unwrap_or(0),
        work_units: work_units.unwrap_or(0),
        max_lag: max_lag.unwrap_or(0),
        ..JobSpec::default()
    })
}

pub fn job_json(j: &Job) -> serde_json::Value {
    let p = j.progress.unwrap_or_default();
    serde_json::json!({
        "id": j.id,
        "state": JobState::try_from(j.state).map(|s| s.as_str_name()).unwrap_or("UNKNOWN"),
        "reason": j.reason,
        "kind": j.spec.as_ref().and_then(|s| JobKind::try_from(s.kind).ok()).map(|k| k.as_str_name()).unwrap_or("UNKNOWN"),
        "progress": {
            "iteration": p.iteration, "total_iterations": p.total_iterations,
            "policy_version": p.policy_version, "samples": p.samples,
            "mean_reward": finite(p.mean_reward), "mean_episode_length": finite(p.mean_episode_length),
            "action_mse": finite(p.action_mse),
            "samples_per_s": finite(p.samples_per_s),
            "chunks_consumed": p.chunks_consumed, "chunks_stale": p.chunks_stale,
            "chunks_duplicate": p.chunks_duplicate, "chunks_rejected": p.chunks_rejected,
        },
        "artifacts": j.artifacts.iter().map(|a| serde_json::json!({"name": a.name, "size": a.size})).collect::<Vec<_>>(),
        "created_unix_ms": j.created_unix_ms,
        "updated_unix_ms": j.updated_unix_ms,
    })
}

fn finite(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::Value::Null
    }
}

pub fn submit(c: SubmitCmd) -> anyhow::Result<()> {
    let (conn, json, spec) = match c {
        SubmitCmd::ManyTeacher(a) => return crate::many_teacher_cmd::run(a),
        SubmitCmd::TrainTeacher(a) => {
            anyhow::ensure!(
                a.preset.is_some() || a.config.is_some(),
                "give --preset NAME or --config FILE"
            );
            let spec = train_spec(
                a.preset.as_deref(),
                a.config.as_deref(),
                a.iterations,
                a.work_units,
                a.max_lag,
            )?;
            (a.conn, a.json, spec)
        }
        SubmitCmd::Evaluate(a) => {
            let spec = JobSpec {
                kind: JobKind::Evaluate as i32,
                checkpoint: a.checkpoint,
                motions: a.motions,
                rollouts: a.rollouts,
                randomize: a.randomize,
                seed: a.seed,
                work_units: a.work_units.unwrap_or(0),
                ..JobSpec::default()
            };
            (a.conn, a.json, spec)
        }
        SubmitCmd::Distill(a) => {
            let config_toml = match &a.config {
                Some(p) => std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?,
                None => String::new(),
            };
            let teachers_toml = match &a.teachers.teachers {
                Some(p) => std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?,
                None => String::new(),
            };
            let spec = JobSpec {
                kind: JobKind::DistillStudent as i32,
                checkpoint: a.teachers.teacher.unwrap_or_default(),
                teachers_toml,
                config_toml,
                iterations: a.iterations.unwrap_or(0),
                motions: a.motions,
                work_units: a.work_units.unwrap_or(0),
                max_lag: a.max_lag.unwrap_or(0),
                ..JobSpec::default()
            };
            (a.conn, a.json, spec)
        }
        SubmitCmd::Curate(a) => {
            let spec = JobSpec {
                kind: JobKind::CurateDataset as i32,
                checkpoint: a.oracle,
                motions: vec![a.dataset],
                output: a.output,
                min_success: a.min_success,
                rollouts: a.rollouts,
                randomize: a.randomize,
                seed: a.seed,
                work_units: a.work_units.unwrap_or(0),
                ..JobSpec::default()
            };
            (a.conn, a.json, spec)
        }
    };
    crate::role_cmd::runtime()?.block_on(async move {
        let job = conn
            .client()?
            .submit_job(SubmitJobRequest { spec: Some(spec) })
            .await
            .map_err(status)?
            .into_inner();
        if json {
            println!("{}", job_json(&job));
        } else {
            println!("{}", job.id);
        }
        Ok(())
    })
}

#[derive(Args)]
pub struct JobsArgs {
    #[command(flatten)]
    conn: Conn,
    #[arg(long)]
    json: bool,
}

pub fn jobs(a: JobsArgs) -> anyhow::Result<()> {
    crate::role_cmd::runtime()?.block_on(async move {
        let jobs = a
            .conn
            .client()?
            .list_jobs(ListJobsRequest {})
            .await
            .map_err(status)?
            .into_inner()
            .jobs;
        if a.json {
            println!(
                "{}",
                serde_json::Value::Array(jobs.iter().map(job_json).collect())
            );
        } else {
            println!(
                "{:<24} {:<14} {:>11} {:>8}  reason",
                "job", "state", "iteration", "version"
            );
            for j in &jobs {
                let p = j.progress.unwrap_or_default();
                println!(
                    "{:<24} {:<14} {:>5}/{:<5} {:>8}  {}",
                    j.id,
                    state_name(j.state),
                    p.iteration,
                    p.total_iterations,
                    p.policy_version,
                    j.reason
                );
            }
        }
        Ok(())
    })
}

#[derive(Args)]
pub struct JobArgs {
    #[command(flatten)]
    conn: Conn,
    job: String,
}

pub fn watch(a: JobArgs) -> anyhow::Result<()> {
    let state = crate::role_cmd::runtime()?.block_on(async move {
        let mut c = a.conn.client()?;
        follow(&mut c, &a.job, |j| {
            let p = j.progress.unwrap_or_default();
            // A distillation has no reward; its figure is the student's action error.
            let figure = if p.mean_reward.is_nan() && p.action_mse != 0.0 {
                format!("action mse {:.5}", p.action_mse)
            } else {
                format!("reward {:.4}", p.mean_reward)
            };
            println!(
                "{} {} iteration {}/{} version {} samples {} {figure} episode length {:.1}{}",
                j.id,
                state_name(j.state),
                p.iteration,
                p.total_iterations,
                p.policy_version,
                p.samples,
                p.mean_episode_length,
                if j.reason.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", j.reason)
                }
            );
        })
        .await
    })?;
    anyhow::ensure!(
        state == JobState::Succeeded,
        "job ended {}",
        state.as_str_name()
    );
    Ok(())
}

pub fn cancel(a: JobArgs) -> anyhow::Result<()> {
    crate::role_cmd::runtime()?.block_on(async move {
        let j = a
            .conn
            .client()?
            .cancel_job(CancelJobRequest {
                job_id: a.job.clone(),
                reason: String::new(),
            })
            .await
            .map_err(status)?
            .into_inner();
        println!("{} {}", j.id, state_name(j.state));
        Ok(())
    })
}

#[derive(Args)]
pub struct FetchArgs {
    #[command(flatten)]
    conn: Conn,
    job: String,
    #[arg(long)]
    out: PathBuf,
}

pub fn fetch(a: FetchArgs) -> anyhow::Result<()> {
    crate::role_cmd::runtime()?.block_on(async move {
        let mut c = a.conn.client()?;
        for n in vms_proto::job_artifacts::pull_job(&mut c, &a.job, &a.out).await? {
            println!("{}", a.out.join(n).display());
        }
        Ok(())
    })
}

#[derive(Args)]
pub struct PushArgs {
    #[command(flatten)]
    conn: Conn,
    /// A dataset directory (`vms motion import` / `vms motion builtin`).
    dir: PathBuf,
    /// Name under which jobs find it (`motions = ["artifact:NAME"]`).
    #[arg(long)]
    name: String,
}

/// Uploads a dataset (its clip files, then its manifest) to the coordinator's shared dataset
/// space, so that actors on hosts without the directory can train on it.
pub fn push_dataset(a: PushArgs) -> anyhow::Result<()> {
    // Validated here, so that a broken dataset is refused before anything is uploaded.
    vms_motion::Dataset::open(&a.dir).with_context(|| format!("dataset {}", a.dir.display()))?;
    crate::role_cmd::runtime()?.block_on(async move {
        let mut c = a.conn.client()?;
        let n = vms_proto::dataset_transfer::push_dataset(&mut c, &a.dir, &a.name).await?;
        println!("artifact:{} ({n} clips)", a.name);
        Ok(())
    })
}
