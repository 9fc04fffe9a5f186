//! `vms view`: the browser viewer (see `vms_view::server`). Sources: a checkpoint's rollouts,
//! computed clip by clip with the code of `vms eval` and streamed as they run (`vms view
//! CHECKPOINT --motions M…`, `--replay`, `--pd-baseline`), or rollouts recorded by `vms eval
//! --out DIR --record` (`vms view --eval DIR`), or a running training job live (`vms view --job
//! JOB --coordinator URL --zenoh-connect EP`: what its actors' env 0 does, actor by actor).
//! Serves on 127.0.0.1:8088 unless `--listen` says otherwise, until Ctrl-C or SIGTERM.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use vms_robot::Robot;
use vms_view::server::{serve, Source};

use crate::eval_cmd::DriveArgs;

#[derive(Args)]
pub struct ViewArgs {
    #[command(flatten)]
    drive: DriveArgs,
    /// Views the rollouts recorded by `vms eval --out DIR --record` instead of running any.
    #[arg(long, conflicts_with_all = ["checkpoint", "replay", "pd_baseline"])]
    eval: Option<PathBuf>,
    /// Follows a running training job live instead (needs --zenoh-connect: the learner's or a
    /// router's endpoint, as its actors use).
    #[arg(long, conflicts_with_all = ["checkpoint", "replay", "pd_baseline", "eval"])]
    job: Option<String>,
    #[command(flatten)]
    conn: crate::coordinator_conn::Conn,
    /// zenoh endpoint to connect to for --job (repeatable).
    #[arg(long = "zenoh-connect")]
    zenoh_connect: Vec<String>,
    /// Address to serve on (loopback unless you mean to share it).
    #[arg(long, default_value = "127.0.0.1:8088")]
    listen: SocketAddr,
}

/// The live source of job `job`: checked with the coordinator, then its actors' views over
/// zenoh.
async fn live(
    a: &ViewArgs,
    job: &str,
    stop: &tokio_util::sync::CancellationToken,
) -> anyhow::Result<Option<(String, Source)>> {
    anyhow::ensure!(
        !a.zenoh_connect.is_empty(),
        "--job {job}: give --zenoh-connect (the learner's or a router's endpoint, as the job's actors use)"
    );
    let mut client = a.conn.client()?;
    let j = client
        .get_job(vms_proto::GetJobRequest {
            job_id: job.to_string(),
        })
        .await
        .map_err(|s| anyhow::anyhow!("--job {job}: {} ({})", s.message(), a.conn.coordinator))?
        .into_inner();
    let kind = j
        .spec
        .as_ref()
        .and_then(|s| vms_proto::JobKind::try_from(s.kind).ok())
        .map_or("job", |k| k.as_str_name());
    let tls = a.conn.tls.files(&Default::default())?;
    let config = vms_proto::net::zenoh_config(
        vms_proto::net::ZenohMode::Member,
        &[],
        &a.zenoh_connect,
        &tls,
    )?;
    let Some(session) = vms_worker::open_session(config, stop)
        .await
        .map_err(|e| anyhow::anyhow!("zenoh {:?}: {e}", a.zenoh_connect))?
    else {
        return Ok(None);
    };
    let feed = vms_view::live::LiveFeed::open(session, job, stop.clone()).await?;
    Ok(Some((
        format!("live: {kind} job {job}"),
        Source::Live(feed),
    )))
}

pub fn run(a: ViewArgs) -> anyhow::Result<()> {
    let robot = Robot::g1();
    let rt = tokio::runtime::Runtime::new().context("starting the runtime")?;
    let stop = vms_worker::on_signals();
    let (title, source) = match (&a.job, &a.eval) {
        (Some(job), _) => match rt.block_on(live(&a, job, &stop))? {
            Some(s) => s,
            None => return Ok(()),
        },
        (None, Some(dir)) => (
            format!("recorded rollouts of {}", dir.display()),
            Source::Recorded(vms_view::recording::read_dir(dir)?),
        ),
        (None, None) => {
            let spec = a.drive.spec(1, 1)?;
            let title = match (&spec.checkpoint, spec.kind) {
                (_, vms_actor::eval_run::DriverKind::Replay { shift }) => {
                    format!("reference replayed (shift {shift})")
                }
                (_, vms_actor::eval_run::DriverKind::PdBaseline) => "PD baseline".into(),
                (Some(c), _) => c.clone(),
                (None, _) => "policy".into(),
            };
            (title, Source::Rollout(Box::new(spec)))
        }
    };
    let served = rt.block_on(async move {
        let viewer = serve(a.listen, robot, title, source, stop.clone()).await?;
        println!("viewer at http://{}/ (Ctrl-C to stop)", viewer.addr);
        tracing::info!("viewer listening on {}", viewer.addr);
        viewer.task.await.context("viewer task")?;
        tracing::info!("viewer stopped");
        anyhow::Ok(())
    });
    // A rollout still running for a page that went away finishes its clip on a blocking
    // thread; the process does not wait for it (the listener is already closed).
    rt.shutdown_timeout(std::time::Duration::from_millis(500));
    served
}
