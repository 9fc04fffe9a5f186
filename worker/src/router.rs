//! The zenoh router role (`vms router`): zenoh's router mode, as `zenohd` runs it, with
//! multicast scouting off, where the learner, the actors and outside subscribers on other
//! hosts meet — each connects to it as a zenoh client. Its metrics: the sessions connected
//! (from its admin space, read locally) and the messages and bytes it routes on `vms/**`, by
//! kind.

use std::time::Duration;

use tokio_util::sync::CancellationToken;
use vms_proto::metrics::{Counter, Family, Gauge, Registry};
use vms_proto::net::{TlsError, TlsFiles, ZenohMode};

/// Why the router could not run.
#[derive(Debug, thiserror::Error)]
pub enum RouterError {
    #[error("give --listen ENDPOINT (e.g. tcp/0.0.0.0:7447)")]
    NoListen,
    #[error("router config: {0}")]
    Config(String),
    #[error(transparent)]
    Tls(#[from] TlsError),
    #[error("zenoh router on {listen:?}: {message}")]
    Open {
        listen: Vec<String>,
        message: String,
    },
    #[error("zenoh router: {0}")]
    Zenoh(String),
}

type Label = [(&'static str, &'static str); 1];

/// What `vms_router_*` shows.
#[derive(Clone, Default)]
pub struct RouterMetrics {
    /// Sessions connected now, by `mode` (client, peer, router).
    sessions: Family<Label, Gauge>,
    /// Messages and bytes routed on `vms/**`, by `kind` (rollout, policy, other).
    messages: Family<Label, Counter>,
    bytes: Family<Label, Counter>,
}

impl RouterMetrics {
    /// A registry holding these metrics (for `--metrics ADDR`).
    pub fn registry(&self) -> Registry {
        let mut r = Registry::default();
        r.register(
            "vms_router_sessions",
            "zenoh sessions connected now, by mode",
            self.sessions.clone(),
        );
        r.register(
            "vms_router_messages",
            "Messages routed on vms/**, by kind",
            self.messages.clone(),
        );
        r.register(
            "vms_router_bytes",
            "Payload bytes routed on vms/**, by kind",
            self.bytes.clone(),
        );
        r
    }
}

/// The kind of a `vms/<job>/…` key.
pub fn kind(key: &str) -> &'static str {
    let mut parts = key.split('/').skip(2);
    match parts.next() {
        Some("rollout") => "rollout",
        Some("policy") => "policy",
        _ => "other",
    }
}

/// Where the router listens and what it connects to.
#[derive(Debug, Clone)]
pub struct RouterOptions {
    /// Endpoints to listen on (`tcp/0.0.0.0:7447`, `tls/…`); at least one.
    pub listen: Vec<String>,
    /// Other routers to connect to.
    pub connect: Vec<String>,
    pub tls: TlsFiles,
}

/// The router's zenoh config: router mode, the endpoints, and its admin space readable (for
/// the session counts).
pub fn config(opts: &RouterOptions) -> Result<zenoh::Config, RouterError> {
    if opts.listen.is_empty() {
        return Err(RouterError::NoListen);
    }
    let mut c =
        vms_proto::net::zenoh_config(ZenohMode::Router, &opts.listen, &opts.connect, &opts.tls)?;
    c.insert_json5("adminspace/enabled", "true")
        .and_then(|_| c.insert_json5("adminspace/permissions", "{ read: true, write: false }"))
        .map_err(|e| RouterError::Config(e.to_string()))?;
    Ok(c)
}

/// The router's sessions by mode (client, peer, router), from its admin space
/// (`@/<zid>/router`), set on the gauges.
async fn count_sessions(session: &zenoh::Session, m: &RouterMetrics) -> [i64; 3] {
    const MODES: [&str; 3] = ["client", "peer", "router"];
    let mut counts = [0i64; 3];
    let key = format!("@/{}/router", session.zid());
    if let Ok(replies) = session.get(&key).timeout(Duration::from_secs(1)).await {
        while let Ok(reply) = replies.recv_async().await {
            let Ok(sample) = reply.result() else { continue };
            let Ok(v) = serde_json::from_slice::<serde_json::Value>(&sample.payload().to_bytes())
            else {
                continue;
            };
            for s in v["sessions"].as_array().into_iter().flatten() {
                let w = s["whatami"].as_str().unwrap_or_default();
                if let Some(i) = MODES.iter().position(|m| *m == w) {
                    counts[i] += 1;
                }
            }
        }
    }
    for (mode, n) in MODES.iter().zip(counts) {
        m.sessions.get_or_create(&[("mode", mode)]).set(n);
    }
    counts
}

/// Runs the router until `shutdown` is cancelled, keeping `m` current.
pub async fn run(
    opts: &RouterOptions,
    shutdown: &CancellationToken,
    m: &RouterMetrics,
) -> Result<(), RouterError> {
    let config = config(opts)?;
    let session = zenoh::open(config).await.map_err(|e| RouterError::Open {
        listen: opts.listen.clone(),
        message: e.to_string(),
    })?;
    tracing::info!(listen = ?opts.listen, connect = ?opts.connect, zid = %session.zid(), tls = opts.tls.is_set(), "router serving");
    let meter = {
        let m = m.clone();
        session
            .declare_subscriber("vms/**")
            .callback(move |s| {
                let k = kind(s.key_expr().as_str());
                m.messages.get_or_create(&[("kind", k)]).inc();
                m.bytes
                    .get_or_create(&[("kind", k)])
                    .inc_by(s.payload().len() as u64);
            })
            .await
            .map_err(|e| RouterError::Zenoh(format!("meter: {e}")))?
    };
    let mut last = None;
    while !shutdown.is_cancelled() {
        let now = count_sessions(&session, m).await;
        if last != Some(now) {
            tracing::info!(
                clients = now[0],
                peers = now[1],
                routers = now[2],
                "router sessions"
            );
            last = Some(now);
        }
        crate::retry::sleep_or_cancelled(shutdown, Duration::from_millis(500)).await;
    }
    drop(meter);
    session
        .close()
        .await
        .map_err(|e| RouterError::Zenoh(format!("closing: {e}")))?;
    tracing::info!("router stopped");
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn keys_are_sorted_by_kind() {
        assert_eq!(super::kind("vms/job-1/rollout/worker-2"), "rollout");
        assert_eq!(super::kind("vms/job-1/policy"), "policy");
        assert_eq!(super::kind("vms/x"), "other");
    }

    #[test]
    fn a_router_without_listen_endpoints_is_refused() {
        let opts = super::RouterOptions {
            listen: vec![],
            connect: vec![],
            tls: Default::default(),
        };
        let e = super::config(&opts).unwrap_err();
        assert!(e.to_string().contains("--listen"), "{e}");
    }
}
