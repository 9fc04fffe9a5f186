//! The connection to a coordinator that every client command shares: `--coordinator URL`
//! (with `--token-file` and TLS), following a job's events to its end, and the names of job
//! states and gRPC errors.

use std::path::PathBuf;

use clap::Args;
use futures::StreamExt;
use vms_proto::net::Client;
use vms_proto::{Job, JobState, WatchJobRequest};

#[derive(Args, Clone)]
pub struct Conn {
    /// Coordinator URL, e.g. http://127.0.0.1:50051.
    #[arg(long, default_value = "http://127.0.0.1:50051")]
    pub coordinator: String,
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// `--tls-ca` for an `https://` coordinator; `--tls-cert/--tls-key` where it requires
    /// client certificates.
    #[command(flatten)]
    pub tls: crate::role_cmd::TlsArgs,
}

impl Conn {
    pub fn client(&self) -> anyhow::Result<Client> {
        let token = crate::role_cmd::read_token(self.token_file.as_deref())?;
        let tls = self.tls.files(&Default::default())?;
        Ok(vms_proto::net::client(&self.coordinator, token, &tls)?)
    }
}

pub fn state_name(s: i32) -> &'static str {
    JobState::try_from(s)
        .map(|s| s.as_str_name())
        .unwrap_or("UNKNOWN")
}

pub(crate) fn status(e: tonic::Status) -> anyhow::Error {
    anyhow::anyhow!("{:?}: {}", e.code(), e.message())
}

/// Follows a job until it ends; Ok(state).
pub async fn follow(
    client: &mut Client,
    job: &str,
    mut on_event: impl FnMut(&Job),
) -> anyhow::Result<JobState> {
    let mut s = client
        .watch_job(WatchJobRequest {
            job_id: job.to_string(),
        })
        .await
        .map_err(status)?
        .into_inner();
    let mut last = JobState::Unspecified;
    while let Some(ev) = s.next().await {
        let Some(j) = ev.map_err(status)?.job else {
            continue;
        };
        last = JobState::try_from(j.state).unwrap_or(JobState::Unspecified);
        on_event(&j);
    }
    Ok(last)
}
