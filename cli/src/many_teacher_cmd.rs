//! `vms submit many-teacher --clusters FILE (--preset NAME | --config FILE) …`: the many-teacher
//! route as a pipeline of jobs through the coordinator (Humanoid-GPT, BumbleBee): one
//! `TRAIN_TEACHER` job per motion cluster, all submitted at once (the coordinator spreads them
//! over the actors), each the given training config on its cluster's clips; once every teacher
//! has succeeded, the teachers file of their final checkpoints (`JOB_ID/model_N`) and one
//! `DISTILL_STUDENT` job labelled by them (`spec.teachers_toml`).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use vms_config::{TeachersFile, TrainConfig};
use vms_proto::net::Client;
use vms_proto::{GetJobRequest, Job, JobKind, JobSpec, JobState, SubmitJobRequest};

use crate::coordinator_conn::{follow, state_name, Conn};

#[derive(Args)]
pub struct ManyTeacherArgs {
    #[command(flatten)]
    conn: Conn,
    /// The clusters: `[[cluster]]` tables of `name` and `motions` (a teachers file without
    /// teachers; `vms_config::teachers`).
    #[arg(long)]
    clusters: PathBuf,
    /// Every teacher's training config: a preset …
    #[arg(long, conflicts_with = "config")]
    preset: Option<String>,
    /// … or a TOML file (its `motions` replaced by each cluster's).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Overrides every teacher's runner.iterations.
    #[arg(long)]
    iterations: Option<usize>,
    /// Actor slots each teacher's envs are split over (default 2).
    #[arg(long, allow_negative_numbers = true)]
    work_units: Option<i64>,
    /// The distillation's settings (the `vms distill --config` file).
    #[arg(long)]
    distill_config: Option<PathBuf>,
    /// Overrides the distillation's iterations.
    #[arg(long, allow_negative_numbers = true)]
    distill_iterations: Option<i64>,
    /// Also write the resolved teachers file here (cluster → `JOB_ID/model_N`).
    #[arg(long)]
    teachers_out: Option<PathBuf>,
}

/// The newest checkpoint artifact of a finished training job, `JOB_ID/model_N`.
fn final_checkpoint(job: &Job) -> anyhow::Result<String> {
    vms_proto::job_artifacts::checkpoint_iterations(job)
        .into_iter()
        .max()
        .map(|n| format!("{}/model_{n}", job.id))
        .with_context(|| format!("job {} ended without a checkpoint artifact", job.id))
}

async fn get(c: &mut Client, id: &str) -> anyhow::Result<Job> {
    c.get_job(GetJobRequest {
        job_id: id.to_string(),
    })
    .await
    .map_err(|e| anyhow::anyhow!("job {id}: {:?}: {}", e.code(), e.message()))
    .map(|r| r.into_inner())
}

async fn submit(c: &mut Client, spec: JobSpec, what: &str) -> anyhow::Result<String> {
    Ok(c.submit_job(SubmitJobRequest { spec: Some(spec) })
        .await
        .map_err(|e| anyhow::anyhow!("{what}: {:?}: {}", e.code(), e.message()))?
        .into_inner()
        .id)
}

/// Follows `id` to its end, a line per iteration; the finished job, or an error naming `what`.
async fn wait(c: &mut Client, id: &str, what: &str) -> anyhow::Result<Job> {
    let mut last = u64::MAX;
    let state = follow(c, id, |j| {
        let p = j.progress.unwrap_or_default();
        if p.iteration != last {
            last = p.iteration;
            tracing::info!(
                "{what} ({id}): {} iteration {}/{}, episode length {:.1}",
                state_name(j.state),
                p.iteration,
                p.total_iterations,
                p.mean_episode_length
            );
        }
    })
    .await?;
    let job = get(c, id).await?;
    anyhow::ensure!(
        state == JobState::Succeeded,
        "{what} (job {id}) ended {}: {}",
        state.as_str_name(),
        job.reason
    );
    Ok(job)
}

pub fn run(a: ManyTeacherArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.clusters)
        .with_context(|| format!("reading {}", a.clusters.display()))?;
    let mut file = TeachersFile::clusters_from_toml(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.clusters.display()))?;
    anyhow::ensure!(
        a.preset.is_some() || a.config.is_some(),
        "give every teacher's training config: --preset NAME or --config FILE"
    );
    let base_toml = match &a.config {
        Some(p) => {
            Some(std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?)
        }
        None => None,
    };
    let base = TrainConfig::resolve(
        a.preset.as_deref(),
        base_toml.as_deref(),
        a.iterations.map(|n| n as i64),
    )
    .map_err(|e| anyhow::anyhow!("the teachers' config: {e}"))?;
    let distill_toml = match &a.distill_config {
        Some(p) => {
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?
        }
        None => String::new(),
    };
    crate::role_cmd::runtime()?.block_on(async move {
        let mut c = a.conn.client()?;
        // Every cluster's teacher at once.
        let mut jobs = Vec::new();
        for cl in &file.cluster {
            let cfg = TrainConfig {
                motions: cl.motions.clone(),
                ..base.clone()
            };
            let spec = JobSpec {
                kind: JobKind::TrainTeacher as i32,
                config_toml: toml::to_string(&cfg)?,
                work_units: a.work_units.unwrap_or(0),
                name: format!("teacher-{}", cl.name),
                ..JobSpec::default()
            };
            let id = submit(&mut c, spec, &format!("cluster `{}`", cl.name)).await?;
            println!("cluster {}: TRAIN_TEACHER {id}", cl.name);
            jobs.push(id);
        }
        for (cl, id) in file.cluster.iter_mut().zip(&jobs) {
            let done = wait(&mut c, id, &format!("cluster `{}`", cl.name)).await?;
            cl.teacher = final_checkpoint(&done)?;
            println!("cluster {}: teacher {}", cl.name, cl.teacher);
        }
        let teachers = toml::to_string(&file)?;
        if let Some(p) = &a.teachers_out {
            std::fs::write(p, &teachers).with_context(|| format!("writing {}", p.display()))?;
        }
        let spec = JobSpec {
            kind: JobKind::DistillStudent as i32,
            teachers_toml: teachers,
            config_toml: distill_toml,
            iterations: a.distill_iterations.unwrap_or(0),
            work_units: a.work_units.unwrap_or(0),
            name: "student-many".into(),
            ..JobSpec::default()
        };
        let id = submit(&mut c, spec, "the distillation").await?;
        println!("DISTILL_STUDENT {id}");
        let done = wait(&mut c, &id, "the distillation").await?;
        println!("student {}", final_checkpoint(&done)?);
        Ok(())
    })
}
