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
