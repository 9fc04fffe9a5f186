//! Serving: binds the address, opens the store and the artifacts, registers the Coordinator,
//! `grpc.health.v1.Health` and server reflection, checks the bearer token on every Coordinator
//! call when one is configured, serves over TLS (mutual with a CA) when it has a certificate,
//! expires leases and refreshes its metrics in the background, and stops on the shutdown
//! future.

use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::net::TcpListener;
use tonic::transport::Server;
use tonic::{Request, Status};
use vms_proto::coordinator_server::CoordinatorServer;

use crate::artifacts::Artifacts;
use crate::error::CoordinatorError;
use crate::service::CoordinatorService;
use crate::store::Store;

#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub db: PathBuf,
    pub artifacts: PathBuf,
    /// `authorization: Bearer <token>` required on every Coordinator call when set.
    pub token: Option<String>,
    /// A lease without a heartbeat for this long expires.
    pub lease_ttl: Duration,
    /// Certificate, key and (for mutual TLS) client CA; none: plain HTTP/2.
    pub tls: vms_proto::net::TlsFiles,
    /// The metrics to keep current (served by the caller at `--metrics`).
    pub metrics: Option<crate::metrics::CoordinatorMetrics>,
}

/// Checks `authorization: Bearer <token>`.
fn check_token(token: &str, req: &Request<()>) -> Result<(), Status> {
    let got = req
        .metadata()
        .get("authorization")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "));
    match got {
        Some(t) if t == token => Ok(()),
        Some(_) => Err(Status::unauthenticated("wrong bearer token")),
        None => Err(Status::unauthenticated(
            "missing `authorization: Bearer <token>`",
        )),
    }
}

/// Serves on `listener` until `shutdown` resolves.
pub async fn serve(
    listener: TcpListener,
    cfg: ServerConfig,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), CoordinatorError> {
    let db = cfg.db.to_string_lossy().to_string();
    let store = Store::open(&db)?;
    let ttl_ms = cfg.lease_ttl.as_millis() as i64;
    let kept = store.extend_all_leases(ttl_ms)?;
    if kept > 0 {
        tracing::info!(
            "{kept} active leases kept from before the restart (renewed for {ttl_ms} ms)"
        );
    }
    let tls = cfg
        .tls
        .server()
        .map_err(|e| CoordinatorError::Invalid(e.to_string()))?;
    let store = Arc::new(Mutex::new(store));
    let service = Arc::new(CoordinatorService {
        store: store.clone(),
        artifacts: Artifacts::local(&cfg.artifacts)?,
        events: tokio::sync::broadcast::channel(1024).0,
        lease_ttl_ms: ttl_ms,
        heartbeat_ms: (ttl_ms / 4).max(50),
    });
    let expiry = {
        let s = service.clone();
        let period = Duration::from_millis((ttl_ms / 4).max(50) as u64);
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(period);
            loop {
                tick.tick().await;
                s.expire();
            }
        })
    };
    let metrics = cfg.metrics.clone().map(|m| {
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_millis(500));
            loop {
                tick.tick().await;
                m.update(&store);
            }
        })
    });
    let (health, health_service) = tonic_health::server::health_reporter();
    health
        .set_serving::<CoordinatorServer<Arc<CoordinatorService>>>()
        .await;
    let reflection = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(vms_proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()
        .map_err(|e| CoordinatorError::Invalid(format!("reflection: {e}")))?;
    let token = cfg.token.clone();
    let coordinator = CoordinatorServer::from_arc(service)
        .max_decoding_message_size(64 << 20)
        .max_encoding_message_size(64 << 20);
    let coordinator = tonic::service::interceptor::InterceptedService::new(
        coordinator,
        move |req: Request<()>| match &token {
            Some(t) => check_token(t, &req).map(|_| req),
            None => Ok(req),
        },
    );
    let addr: SocketAddr = listener.local_addr()?;
    tracing::info!(%addr, db = %db, artifacts = %cfg.artifacts.display(), auth = cfg.token.is_some(), tls = tls.is_some(), mtls = tls.is_some() && cfg.tls.ca.is_some(), "coordinator serving");
    let mut builder = Server::builder();
    if let Some(t) = tls {
        builder = builder
            .tls_config(t)
            .map_err(|e| CoordinatorError::Invalid(format!("TLS: {e}")))?;
    }
    let r = builder
        .add_service(health_service)
        .add_service(reflection)
        .add_service(coordinator)
        .serve_with_incoming_shutdown(
            tokio_stream::wrappers::TcpListenerStream::new(listener),
            shutdown,
        )
        .await;
    expiry.abort();
    if let Some(m) = metrics {
        m.abort();
    }
    tracing::info!("coordinator stopped");
    Ok(r?)
}
