//! Connections every role makes: a zenoh session with explicit endpoints and multicast
//! scouting off (never rely on a LAN being there, never reach past it), and a coordinator
//! client that sends the bearer token on every call; both over TLS when the role has its files
//! ([`crate::tls`]).

use std::time::Duration;

use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Channel, Endpoint};
use tonic::{Request, Status};

use crate::coordinator_client::CoordinatorClient;
pub use crate::tls::{TlsError, TlsFiles};

/// How a zenoh session takes part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZenohMode {
    /// Actors, the learner, outside subscribers: a zenoh *peer* when it listens (others
    /// connect to it: the learner without a router), a zenoh *client* when it only connects
    /// (to a router or to a listening peer), which is how zenoh routes through a router.
    Member,
    /// `vms router`: the meeting point of members on other hosts.
    Router,
}

/// A zenoh session listening on `listen` and connecting to `connect` (zenohd's flag names;
/// `tcp/HOST:PORT` or `tls/HOST:PORT`), with multicast scouting and gossip off: a session
/// meets exactly the endpoints it is given. Connections to endpoints that are not up yet are
/// retried in the background, so roles may start in any order. `tls` sets the `tls/`
/// transport's certificate, key and CA.
pub fn zenoh_config(
    mode: ZenohMode,
    listen: &[String],
    connect: &[String],
    tls: &TlsFiles,
) -> Result<zenoh::Config, TlsError> {
    let z = |e: zenoh::Error| TlsError::Zenoh(e.to_string());
    let mut c = zenoh::Config::default();
    let m = match mode {
        ZenohMode::Member if listen.is_empty() => "\"client\"",
        ZenohMode::Member => "\"peer\"",
        ZenohMode::Router => "\"router\"",
    };
    c.insert_json5("mode", m).map_err(z)?;
    c.insert_json5("scouting/multicast/enabled", "false")
        .map_err(z)?;
    c.insert_json5("scouting/gossip/enabled", "false")
        .map_err(z)?;
    let list = |v: &[String]| {
        format!(
            "[{}]",
            v.iter()
                .map(|e| format!("\"{e}\""))
                .collect::<Vec<_>>()
                .join(",")
        )
    };
    c.insert_json5("listen/endpoints", &list(listen))
        .map_err(z)?;
    c.insert_json5("connect/endpoints", &list(connect))
        .map_err(z)?;
    // Peers and routers keep retrying their connect endpoints in the background (an actor may
    // start before its learner or router); a client's open gives up after a second and
    // [`open_session`] opens it again.
    c.insert_json5(
        "connect/timeout_ms",
        "{ router: -1, peer: -1, client: 1000 }",
    )
    .map_err(z)?;
    c.insert_json5(
        "connect/exit_on_failure",
        "{ router: false, peer: false, client: false }",
    )
    .map_err(z)?;
    c.insert_json5(
        "connect/retry",
        "{ period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2 }",
    )
    .map_err(z)?;
    if tls.is_set() {
        tls.apply_zenoh(&mut c)?;
    }
    Ok(c)
}

/// Opens a zenoh session; a client (a session that only connects) tries its endpoints for a
/// second at a time until one answers or `stop` is raised. None: stopped.
pub async fn open_session(
    config: zenoh::Config,
    stop: &std::sync::atomic::AtomicBool,
) -> zenoh::Result<Option<zenoh::Session>> {
    let mut wait = Duration::from_millis(100);
    loop {
        match zenoh::open(config.clone()).await {
            Ok(s) => return Ok(Some(s)),
            Err(e) => {
                if stop.load(std::sync::atomic::Ordering::SeqCst) {
                    return Ok(None);
                }
                if !format!("{e}").contains("Unable to connect") {
                    return Err(e);
                }
                tracing::warn!("zenoh: {e} (retrying)");
            }
        }
        tokio::time::sleep(wait).await;
        wait = (wait * 2).min(Duration::from_secs(1));
        if stop.load(std::sync::atomic::Ordering::SeqCst) {
            return Ok(None);
        }
    }
}

/// Adds `authorization: Bearer <token>` to every request.
#[derive(Clone)]
pub struct BearerToken(pub Option<String>);

impl tonic::service::Interceptor for BearerToken {
    fn call(&mut self, mut req: Request<()>) -> Result<Request<()>, Status> {
        if let Some(t) = &self.0 {
            let v = format!("Bearer {t}")
                .parse()
                .map_err(|_| Status::invalid_argument("token is not a valid header value"))?;
            req.metadata_mut().insert("authorization", v);
        }
        Ok(req)
    }
}

pub type Client = CoordinatorClient<InterceptedService<Channel, BearerToken>>;

/// Why a coordinator client could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error("coordinator address {url}: {source}")]
    Address {
        url: String,
        source: tonic::transport::Error,
    },
    #[error("coordinator {url}: https:// needs --tls-ca (the CA that signed its certificate)")]
    NoCa { url: String },
    #[error("coordinator {url}: --tls-ca is given but the URL is http:// (use https://)")]
    NotHttps { url: String },
    #[error(transparent)]
    Tls(#[from] TlsError),
}

/// A client of the coordinator at `url` (`http://127.0.0.1:50051`, or `https://HOST:PORT`
/// with `tls.ca`, checking the certificate's name against HOST). The channel connects lazily
/// and reconnects by itself after the coordinator restarts.
pub fn client(url: &str, token: Option<String>, tls: &TlsFiles) -> Result<Client, ClientError> {
    let address = |source| ClientError::Address {
        url: url.to_string(),
        source,
    };
    let mut ep = Endpoint::from_shared(url.to_string())
        .map_err(address)?
        .connect_timeout(Duration::from_secs(2))
        .timeout(Duration::from_secs(30));
    let https = url.starts_with("https://");
    match (https, tls.ca.is_some()) {
        (true, false) => {
            return Err(ClientError::NoCa {
                url: url.to_string(),
            })
        }
        (false, true) => {
            return Err(ClientError::NotHttps {
                url: url.to_string(),
            })
        }
        _ => {}
    }
    if https {
        let host = ep.uri().host().unwrap_or_default().to_string();
        if let Some(c) = tls.client(host.trim_start_matches('[').trim_end_matches(']'))? {
            ep = ep.tls_config(c).map_err(address)?;
        }
    }
    let ch = ep.connect_lazy();
    Ok(
        CoordinatorClient::with_interceptor(ch, BearerToken(Some(token).flatten()))
            .max_decoding_message_size(64 << 20)
            .max_encoding_message_size(64 << 20),
    )
}

/// Renews `lease` every `period` until it is reported invalid; then records why in `lost` and
/// returns. Calls that fail (a coordinator restarting) are retried at the next tick.
pub async fn heartbeat_loop(
    mut client: Client,
    worker: String,
    lease: String,
    period: Duration,
    lost: std::sync::Arc<std::sync::Mutex<Option<String>>>,
) {
    let mut tick = tokio::time::interval(period);
    loop {
        tick.tick().await;
        let req = crate::HeartbeatRequest {
            worker_id: worker.clone(),
            lease_ids: vec![lease.clone()],
        };
        match client.heartbeat(req).await {
            Ok(r) => {
                if let Some(s) = r.into_inner().leases.into_iter().find(|s| !s.valid) {
                    if let Ok(mut l) = lost.lock() {
                        *l = Some(s.reason);
                    }
                    return;
                }
            }
            Err(e) => tracing::warn!("heartbeat: {} (retrying)", e.message()),
        }
    }
}

/// Uploads `data` as artifact `name` of `job_id` (an empty job id: the shared dataset space),
/// streamed in 1 MiB chunks.
pub async fn put_artifact(
    client: &mut Client,
    job_id: &str,
    name: &str,
    data: &[u8],
) -> Result<crate::Artifact, Status> {
    let mut chunks: Vec<crate::ArtifactChunk> = data
        .chunks(1 << 20)
        .map(|c| crate::ArtifactChunk {
            job_id: String::new(),
            name: String::new(),
            data: c.to_vec(),
        })
        .collect();
    if chunks.is_empty() {
        chunks.push(crate::ArtifactChunk::default());
    }
    chunks[0].job_id = job_id.to_string();
    chunks[0].name = name.to_string();
    Ok(client
        .put_artifact(tokio_stream_iter(chunks))
        .await?
        .into_inner())
}

fn tokio_stream_iter(
    v: Vec<crate::ArtifactChunk>,
) -> impl tonic::codegen::tokio_stream::Stream<Item = crate::ArtifactChunk> + Send + 'static {
    tonic::codegen::tokio_stream::iter(v)
}

/// Why a checkpoint named by a job could not be made local.
#[derive(Debug, thiserror::Error)]
pub enum FetchError {
    #[error("checkpoint `{0}`: not a file here and not JOB_ID/NAME")]
    Name(String),
    #[error("checkpoint `{name}`: {source}")]
    Coordinator { name: String, source: Status },
    #[error("{}: {source}", path.display())]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
}

/// The local base path of a checkpoint as jobs name it: `c` itself when this host has
/// `c.json` (or `c` is the `.json`), else the artifact `JOB_ID/NAME` (its `.safetensors`, then
/// its `.json`) downloaded into `cache/JOB_ID/`.
pub async fn fetch_checkpoint(
    client: &mut Client,
    c: &str,
    cache: &std::path::Path,
) -> Result<std::path::PathBuf, FetchError> {
    let local = std::path::Path::new(c);
    if local.with_extension("json").is_file() {
        return Ok(local.to_path_buf());
    }
    let (job, name) = c
        .split_once('/')
        .ok_or_else(|| FetchError::Name(c.to_string()))?;
    let dir = cache.join(job);
    let io = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| FetchError::Io { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    for ext in ["safetensors", "json"] {
        let file = format!("{name}.{ext}");
        let data =
            get_artifact(client, job, &file)
                .await
                .map_err(|source| FetchError::Coordinator {
                    name: c.to_string(),
                    source,
                })?;
        let path = dir.join(&file);
        std::fs::write(&path, data).map_err(io(&path))?;
    }
    Ok(dir.join(name))
}

/// Downloads artifact `name` of `job_id` (an empty job id: the shared dataset space).
pub async fn get_artifact(
    client: &mut Client,
    job_id: &str,
    name: &str,
) -> Result<Vec<u8>, Status> {
    let req = crate::GetArtifactRequest {
        job_id: job_id.to_string(),
        name: name.to_string(),
    };
    let mut s = client.get_artifact(req).await?.into_inner();
    let mut out = Vec::new();
    while let Some(c) = s.message().await? {
        out.extend_from_slice(&c.data);
    }
    Ok(out)
}

/// Retries `f` with exponential backoff (100 ms → 2 s) until it succeeds or `stop` is raised.
pub async fn retry<T, F, Fut>(
    what: &str,
    stop: &std::sync::atomic::AtomicBool,
    mut f: F,
) -> Option<T>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Result<T, tonic::Status>>,
{
    let mut wait = Duration::from_millis(100);
    loop {
        if stop.load(std::sync::atomic::Ordering::SeqCst) {
            return None;
        }
        match f().await {
            Ok(v) => return Some(v),
            Err(e) => {
                tracing::warn!("{what}: {} (retrying in {:?})", e.message(), wait);
                tokio::time::sleep(wait).await;
                wait = (wait * 2).min(Duration::from_secs(2));
            }
        }
    }
}
