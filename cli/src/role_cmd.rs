//! The service roles: `vms coordinator`, `vms actor`, `vms learner`, `vms router`. Each reads
//! an optional TOML config (`--config FILE`, the same keys as the flags, with `_` for `-`);
//! flags override it. Every role takes `--tls-cert/--tls-key/--tls-ca` and `--metrics ADDR`,
//! and shuts down cleanly on Ctrl-C or SIGTERM.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use serde::Deserialize;
use vms_worker::CancellationToken;

/// Reads `--token-file`: the bearer token, trimmed.
pub fn read_token(path: Option<&Path>) -> anyhow::Result<Option<String>> {
    match path {
        None => Ok(None),
        Some(p) => {
            let t = std::fs::read_to_string(p)
                .with_context(|| format!("reading token file {}", p.display()))?;
            let t = t.trim().to_string();
            anyhow::ensure!(!t.is_empty(), "token file {} is empty", p.display());
            Ok(Some(t))
        }
    }
}

pub(crate) fn read_toml<T: serde::de::DeserializeOwned + Default>(
    path: Option<&Path>,
) -> anyhow::Result<T> {
    match path {
        None => Ok(T::default()),
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            vms_config::toml_text::parse(&text, "")
                .map_err(|e| anyhow::anyhow!("{}: invalid config: {e}", p.display()))
        }
    }
}

pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?)
}

/// The TLS files (every role and every client command).
#[derive(Args, Clone, Default)]
pub struct TlsArgs {
    /// This role's certificate chain (PEM): served by the coordinator and zenoh listeners,
    /// presented to servers that require mutual TLS.
    #[arg(long)]
    pub tls_cert: Option<PathBuf>,
    /// The private key of --tls-cert (PEM).
    #[arg(long)]
    pub tls_key: Option<PathBuf>,
    /// The CA that signed the deployment's certificates (PEM): clients trust only it; a server
    /// with it requires client certificates (mutual TLS).
    #[arg(long)]
    pub tls_ca: Option<PathBuf>,
}

impl TlsArgs {
    /// The files, each flag over the config file's key, checked now (a typo stops the role at
    /// start).
    pub fn files(&self, f: &CommonToml) -> anyhow::Result<vms_proto::net::TlsFiles> {
        let tls = vms_proto::net::TlsFiles {
            cert: self.tls_cert.clone().or(f.tls_cert.clone()),
            key: self.tls_key.clone().or(f.tls_key.clone()),
            ca: self.tls_ca.clone().or(f.tls_ca.clone()),
        };
        tls.validate()?;
        Ok(tls)
    }
}

/// Flags every role shares: TLS files and the Prometheus endpoint.
#[derive(Args, Clone, Default)]
pub struct CommonArgs {
    #[command(flatten)]
    pub tls: TlsArgs,
    /// Serve Prometheus metrics at http://ADDR/metrics (e.g. 0.0.0.0:9100).
    #[arg(long)]
    pub metrics: Option<SocketAddr>,
}

/// The same keys in a role's TOML file.
#[derive(Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
pub struct CommonToml {
    tls_cert: Option<PathBuf>,
    tls_key: Option<PathBuf>,
    tls_ca: Option<PathBuf>,
    metrics: Option<SocketAddr>,
}

/// Flags over file: the TLS files (checked now, so a typo stops the role at start) and the
/// metrics address.
pub(crate) fn common(
    a: CommonArgs,
    f: CommonToml,
) -> anyhow::Result<(vms_proto::net::TlsFiles, Option<SocketAddr>)> {
    let tls = a.tls.files(&f)?;
    Ok((tls, a.metrics.or(f.metrics)))
}

/// Runs `role` with `registry` served at `addr` (when given); when the role ends, cancels
/// `stop` and waits for the metrics server to close.
pub(crate) async fn with_metrics<T>(
    addr: Option<SocketAddr>,
    registry: vms_proto::metrics::Registry,
    stop: &CancellationToken,
    role: impl std::future::Future<Output = T>,
) -> anyhow::Result<T> {
    let server = match addr {
        None => None,
        Some(a) => Some(
            vms_proto::metrics::serve(a, Arc::new(registry), stop.clone())
                .await
                .with_context(|| format!("--metrics {a}"))?,
        ),
    };
    let r = role.await;
    stop.cancel();
    if let Some(h) = server {
        let _ = h.await;
    }
    Ok(r)
}

#[derive(Args)]
pub struct CoordinatorArgs {
    /// TOML config with any of: listen, db, artifacts, token_file, lease_ttl_ms.
    #[arg(long)]
    config: Option<PathBuf>,
    /// gRPC address, e.g. 127.0.0.1:50051.
    #[arg(long)]
    listen: Option<SocketAddr>,
    /// SQLite job store (created if missing).
    #[arg(long)]
    db: Option<PathBuf>,
    /// Artifact directory (object_store local filesystem).
    #[arg(long)]
    artifacts: Option<PathBuf>,
    /// Require `authorization: Bearer <token>` on every call (token read from this file).
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// A lease without a heartbeat for this long expires [ms].
    #[arg(long)]
    lease_ttl_ms: Option<u64>,
    #[command(flatten)]
    common: CommonArgs,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct CoordinatorToml {
    listen: Option<SocketAddr>,
    db: Option<PathBuf>,
    artifacts: Option<PathBuf>,
    token_file: Option<PathBuf>,
    lease_ttl_ms: Option<u64>,
    #[serde(flatten)]
    common: CommonToml,
}

pub fn coordinator(a: CoordinatorArgs) -> anyhow::Result<()> {
    let f: CoordinatorToml = read_toml(a.config.as_deref())?;
    let (tls, metrics_addr) = common(a.common, f.common)?;
    let metrics = vms_coordinator::metrics::CoordinatorMetrics::default();
    let listen = a
        .listen
        .or(f.listen)
        .unwrap_or_else(|| "127.0.0.1:50051".parse().expect("address"));
    let cfg = vms_coordinator::ServerConfig {
        db: a.db.or(f.db).unwrap_or_else(|| "vms.db".into()),
        artifacts: a
            .artifacts
            .or(f.artifacts)
            .unwrap_or_else(|| "artifacts".into()),
        token: read_token(a.token_file.or(f.token_file).as_deref())?,
        lease_ttl: Duration::from_millis(a.lease_ttl_ms.or(f.lease_ttl_ms).unwrap_or(10_000)),
        tls,
        metrics: Some(metrics.clone()),
    };
    run_role(metrics_addr, metrics.registry(), move |stop| async move {
        let listener = tokio::net::TcpListener::bind(listen)
            .await
            .with_context(|| format!("binding {listen}"))?;
        Ok(vms_coordinator::serve(listener, cfg, stop.cancelled_owned()).await?)
    })
}

/// Flags every zenoh-speaking role shares (zenohd's names).
#[derive(Args, Clone, Default)]
pub struct ZenohArgs {
    /// Endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long = "zenoh-listen")]
    pub zenoh_listen: Vec<String>,
    /// Endpoint to connect to (a learner, a router or a peer; repeatable).
    #[arg(long = "zenoh-connect")]
    pub zenoh_connect: Vec<String>,
}

/// Flags every worker role (actor, learner) shares.
#[derive(Args)]
pub struct WorkerArgs {
    /// Coordinator URL, e.g. http://127.0.0.1:50051.
    #[arg(long)]
    coordinator: Option<String>,
    #[arg(long)]
    token_file: Option<PathBuf>,
    #[command(flatten)]
    zenoh: ZenohArgs,
    #[command(flatten)]
    common: CommonArgs,
}

/// The same keys in a worker's TOML file (flattened into each worker's file beside
/// [`CommonToml`]; the worker's file refuses unknown keys).
#[derive(Deserialize, Default)]
struct WorkerToml {
    coordinator: Option<String>,
    token_file: Option<PathBuf>,
    #[serde(default)]
    zenoh_listen: Vec<String>,
    #[serde(default)]
    zenoh_connect: Vec<String>,
}

#[derive(Args)]
pub struct ActorArgs {
    /// TOML config with any of: coordinator, token_file, zenoh_listen, zenoh_connect, envs, threads.
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    worker: WorkerArgs,
    /// Lease only units of at most this many envs (0: any).
    #[arg(long)]
    envs: Option<usize>,
    /// Threads for the envs (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ActorToml {
    #[serde(flatten)]
    worker: WorkerToml,
    #[serde(flatten)]
    common: CommonToml,
    envs: Option<usize>,
    threads: Option<usize>,
}

pub(crate) fn pick(flags: Vec<String>, file: Vec<String>) -> Vec<String> {
    if flags.is_empty() {
        file
    } else {
        flags
    }
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "localhost".into())
}

/// A worker's connections (flags over file, the token read, this host's name) and its
/// metrics address; `needs_zenoh`: what to say when neither zenoh endpoint is given.
fn connection(
    a: WorkerArgs,
    (f, common_toml): (WorkerToml, CommonToml),
    needs_zenoh: &str,
) -> anyhow::Result<(vms_worker::Connection, Option<SocketAddr>)> {
    let (tls, metrics_addr) = common(a.common, common_toml)?;
    let connection = vms_worker::Connection {
        coordinator: a
            .coordinator
            .or(f.coordinator)
            .context("give --coordinator URL")?,
        token: read_token(a.token_file.or(f.token_file).as_deref())?,
        zenoh_listen: pick(a.zenoh.zenoh_listen, f.zenoh_listen),
        zenoh_connect: pick(a.zenoh.zenoh_connect, f.zenoh_connect),
        host: host(),
        tls,
    };
    anyhow::ensure!(connection.has_zenoh(), "{needs_zenoh}");
    Ok((connection, metrics_addr))
}

/// Runs a role on a fresh runtime until it ends or Ctrl-C/SIGTERM cancels the token it is
/// given, serving `registry` at `metrics_addr` meanwhile.
fn run_role<F>(
    metrics_addr: Option<SocketAddr>,
    registry: vms_proto::metrics::Registry,
    role: impl FnOnce(CancellationToken) -> F,
) -> anyhow::Result<()>
where
    F: std::future::Future<Output = anyhow::Result<()>>,
{
    runtime()?.block_on(async move {
        let stop = vms_worker::on_signals();
        let running = role(stop.clone());
        with_metrics(metrics_addr, registry, &stop, running).await?
    })
}

pub fn actor(a: ActorArgs) -> anyhow::Result<()> {
    let f: ActorToml = read_toml(a.config.as_deref())?;
    let (connection, metrics_addr) = connection(
        a.worker,
        (f.worker, f.common),
        "give --zenoh-connect ENDPOINT (the learner's or a router's endpoint)",
    )?;
    let opts = vms_actor::worker::ActorOptions {
        connection,
        threads: a.threads.or(f.threads).unwrap_or(0),
        max_envs: a.envs.or(f.envs).unwrap_or(0),
    };
    let metrics = vms_actor::metrics::ActorMetrics::default();
    run_role(metrics_addr, metrics.registry(), move |stop| async move {
        Ok(vms_actor::worker::run(opts, &stop, metrics).await?)
    })
}

#[derive(Args)]
pub struct LearnerArgs {
    /// TOML config with any of: coordinator, token_file, zenoh_listen, zenoh_connect, work_dir.
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    worker: WorkerArgs,
    /// Local directory for each job's metrics and checkpoints (DIR/<job>/).
    #[arg(long)]
    work_dir: Option<PathBuf>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct LearnerToml {
    #[serde(flatten)]
    worker: WorkerToml,
    #[serde(flatten)]
    common: CommonToml,
    work_dir: Option<PathBuf>,
}

pub fn learner(a: LearnerArgs) -> anyhow::Result<()> {
    let f: LearnerToml = read_toml(a.config.as_deref())?;
    let (connection, metrics_addr) = connection(
        a.worker,
        (f.worker, f.common),
        "give --zenoh-listen ENDPOINT (where actors connect) or --zenoh-connect ENDPOINT (a router)",
    )?;
    let opts = vms_learner::worker::LearnerOptions {
        connection,
        work_dir: a
            .work_dir
            .or(f.work_dir)
            .unwrap_or_else(|| "learner-work".into()),
    };
    let metrics = vms_learner::metrics::LearnerMetrics::default();
    run_role(metrics_addr, metrics.registry(), move |stop| async move {
        Ok(vms_learner::worker::run(opts, &stop, metrics).await?)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deploy(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../deploy/config")
            .join(name)
    }

    /// The deployment's configs use only keys the roles know (unknown keys are errors).
    #[test]
    fn deploy_configs_parse() {
        let c: CoordinatorToml = read_toml(Some(&deploy("coordinator.toml"))).unwrap();
        assert!(c.listen.is_some() && c.common.metrics.is_some());
        let l: LearnerToml = read_toml(Some(&deploy("learner.toml"))).unwrap();
        assert_eq!(l.worker.zenoh_connect, vec!["tcp/router:7447".to_string()]);
        let a: ActorToml = read_toml(Some(&deploy("actor.toml"))).unwrap();
        assert!(a.worker.coordinator.is_some());
        let bad = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(
            bad.path(),
            "listen = \"0.0.0.0:1\"\nmetrix = \"0.0.0.0:2\"\n",
        )
        .unwrap();
        let Err(e) = read_toml::<CoordinatorToml>(Some(bad.path())) else {
            panic!("an unknown key was accepted");
        };
        assert!(format!("{e:#}").contains("metrix"), "{e:#}");
        // The keys every worker shares and the actor's own, then a typo among them.
        std::fs::write(
            bad.path(),
            "coordinator = \"http://127.0.0.1:1\"\nenvs = 8\nmetrics = \"127.0.0.1:2\"\n",
        )
        .unwrap();
        let a: ActorToml = read_toml(Some(bad.path())).unwrap();
        assert_eq!(a.envs, Some(8));
        assert!(a.common.metrics.is_some());
        std::fs::write(bad.path(), "envs = 8\ncordinator = \"x\"\n").unwrap();
        let Err(e) = read_toml::<ActorToml>(Some(bad.path())) else {
            panic!("an unknown actor key was accepted");
        };
        assert!(format!("{e:#}").contains("cordinator"), "{e:#}");
    }
}
