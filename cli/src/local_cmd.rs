//! `vms local`: the whole service on this machine over loopback — a coordinator, a learner and
//! N actors as child processes of this binary (the same code paths as on a cluster), zenoh with
//! multicast scouting off and explicit `tcp/127.0.0.1` endpoints, free ports chosen and printed
//! (or pinned). It submits the job, shows its progress, leaves `DIR/metrics.csv`, TensorBoard
//! scalars, `DIR/curve.png` and the checkpoints as `vms train` does, and stops every process on
//! Ctrl-C/SIGTERM or when the job ends. Each process logs to `DIR/logs/<role>.log`.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use vms_proto::{CancelJobRequest, JobState, ListJobsRequest, SubmitJobRequest};
use vms_worker::supervisor::Children;

#[derive(Args)]
pub struct LocalArgs {
    #[arg(long, conflicts_with = "config")]
    pub preset: Option<String>,
    /// TOML training config.
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long)]
    pub iterations: Option<i64>,
    #[arg(long)]
    pub out: PathBuf,
    /// Actor processes (= work units).
    #[arg(long, default_value_t = 2)]
    pub actors: usize,
    /// Env threads per actor (default: cores / actors, at least 1).
    #[arg(long)]
    pub threads: Option<usize>,
    /// gRPC address of the coordinator (default: a free 127.0.0.1 port).
    #[arg(long)]
    pub listen: Option<SocketAddr>,
    /// zenoh endpoint of the learner (default: tcp/127.0.0.1:<free port>).
    #[arg(long)]
    pub zenoh_listen: Option<String>,
    /// Lease time-to-live [ms].
    #[arg(long, default_value_t = 5000)]
    pub lease_ttl_ms: u64,
    /// Largest policy lag (0: on-policy).
    #[arg(long, default_value_t = 0)]
    pub max_lag: i64,
}

/// A free TCP port on 127.0.0.1.
pub fn free_port() -> anyhow::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(l.local_addr()?.port())
}

/// Starts `vms ARGS` (this binary) as child `name`, its output in `logs/NAME.log`.
fn spawn(children: &mut Children, name: &str, args: &[String], logs: &Path) -> anyhow::Result<()> {
    let mut cmd = Command::new(std::env::current_exe()?);
    cmd.args(args);
    children
        .spawn(name, cmd, &logs.join(format!("{name}.log")))
        .with_context(|| format!("starting {name}"))
}

pub fn run(a: LocalArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.actors > 0, "--actors must be positive");
    // Validate the config here first: a bad one should fail before any process starts.
    let cfg = crate::train_cmd::load_config(
        a.config.as_deref(),
        a.preset.as_deref(),
        a.iterations.map(|n| n.max(0) as usize),
    )?;
    let spec = crate::client_cmd::train_spec(
        a.preset.as_deref(),
        a.config.as_deref(),
        a.iterations,
        Some(a.actors as i64),
        Some(a.max_lag),
    )?;
    let service = a.out.join(".service");
    let logs = a.out.join("logs");
    std::fs::create_dir_all(&service)?;
    std::fs::create_dir_all(&logs)?;
    let listen = match a.listen {
        Some(l) => l,
        None => SocketAddr::from(([127, 0, 0, 1], free_port()?)),
    };
    let zenoh = a
        .zenoh_listen
        .clone()
        .unwrap_or(format!("tcp/127.0.0.1:{}", free_port()?));
    let url = format!("http://{listen}");
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let threads = a.threads.unwrap_or((cores / a.actors).max(1));
    eprintln!(
        "coordinator: {url}\nlearner zenoh endpoint: {zenoh}\nlogs: {}",
        logs.display()
    );
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let mut children = Children::default();
    spawn(
        &mut children,
        "coordinator",
        &s(&[
            "coordinator",
            "--listen",
            &listen.to_string(),
            "--db",
            &service.join("vms.db").to_string_lossy(),
            "--artifacts",
            &service.join("artifacts").to_string_lossy(),
            "--lease-ttl-ms",
            &a.lease_ttl_ms.to_string(),
        ]),
        &logs,
    )?;
    spawn(
        &mut children,
        "learner",
        &s(&[
            "learner",
            "--coordinator",
            &url,
            "--zenoh-listen",
            &zenoh,
            "--work-dir",
            &service.join("learner").to_string_lossy(),
        ]),
        &logs,
    )?;
    for i in 0..a.actors {
        spawn(
            &mut children,
            &format!("actor-{i}"),
            &s(&[
                "actor",
                "--coordinator",
                &url,
                "--zenoh-connect",
                &zenoh,
                "--threads",
                &threads.to_string(),
            ]),
            &logs,
        )?;
    }
    let rt = crate::role_cmd::runtime()?;
    let stop = vms_worker::on_signals();
    let out = a.out.clone();
    let result = rt.block_on(async {
        let mut client = vms_proto::net::client(&url, None, &Default::default())?;
        let t0 = Instant::now();
        while client.list_jobs(ListJobsRequest {}).await.is_err() {
            if let Some((n, st)) = children.exited() {
                bail!("{n} exited ({st}) before the coordinator was up; see {}", logs.join(format!("{n}.log")).display());
            }
            if t0.elapsed() > Duration::from_secs(60) {
                bail!("the coordinator did not answer at {url} within 60 s");
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let job = client.submit_job(SubmitJobRequest { spec: Some(spec) }).await.map_err(|e| anyhow::anyhow!("{}", e.message()))?.into_inner();
        eprintln!("job: {}", job.id);
        let bar = ProgressBar::new(cfg.runner.iterations as u64);
        bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} iterations, eta {eta}  {msg}").expect("valid template"));
        let mut watch_client = client.clone();
        let job_id = job.id.clone();
        let follow = crate::coordinator_conn::follow(&mut watch_client, &job_id, |j| {
            let p = j.progress.unwrap_or_default();
            bar.set_position(p.iteration);
            bar.set_message(format!("v{} reward {:.4} ep len {:.1} {:.0} samples/s", p.policy_version, p.mean_reward, p.mean_episode_length, p.samples_per_s));
        });
        tokio::pin!(follow);
        let state = loop {
            tokio::select! {
                r = &mut follow => break r?,
                _ = tokio::time::sleep(Duration::from_millis(200)) => {
                    if stop.is_cancelled() {
                        let _ = client.cancel_job(CancelJobRequest { job_id: job_id.clone(), reason: "vms local stopped".into() }).await;
                        bar.abandon();
                        bail!("stopped: job {job_id} cancelled");
                    }
                    if let Some((n, st)) = children.exited() {
                        bail!("{n} exited ({st}); see {}", logs.join(format!("{n}.log")).display());
                    }
                }
            }
        };
        bar.finish_and_clear();
        if state != JobState::Succeeded {
            let j = client.get_job(vms_proto::GetJobRequest { job_id: job_id.clone() }).await.map_err(|e| anyhow::anyhow!("{}", e.message()))?.into_inner();
            bail!("job {job_id} ended {}: {}", state.as_str_name(), j.reason);
        }
        let names = vms_proto::job_artifacts::pull_job(&mut client, &job.id, &out).await?;
        tracing::info!("job {} succeeded; {} artifacts in {}", job.id, names.len(), out.display());
        Ok(job.id.clone())
    });
    children.stop(Duration::from_secs(10));
    let job = result?;
    std::fs::write(a.out.join("config.toml"), toml::to_string_pretty(&cfg)?)?;
    std::fs::write(a.out.join("job.txt"), format!("{job}\n"))?;
    crate::train_cmd::draw_curve(&a.out);
    Ok(())
}
