//! Prometheus exposition: every role's `--metrics ADDR` serves `GET /metrics` (OpenMetrics
//! text, which Prometheus scrapes) from a `prometheus_client` registry that the role fills.
//! Metric names are `vms_<role>_<what>` with the unit as suffix (`_seconds`, `_bytes`);
//! counters end in `_total`.

use std::net::SocketAddr;
use std::sync::Arc;

use tokio_util::sync::CancellationToken;

pub use prometheus_client::metrics::counter::Counter;
pub use prometheus_client::metrics::family::Family;
pub use prometheus_client::metrics::gauge::Gauge;
pub use prometheus_client::metrics::histogram::{exponential_buckets, linear_buckets, Histogram};
pub use prometheus_client::registry::Registry;

/// A gauge of floating-point values (rates, seconds).
pub type GaugeF = Gauge<f64, std::sync::atomic::AtomicU64>;

/// The registry in the OpenMetrics text format.
pub fn encode(registry: &Registry) -> String {
    let mut s = String::new();
    if let Err(e) = prometheus_client::encoding::text::encode(&mut s, registry) {
        tracing::warn!("metrics encoding: {e}");
    }
    s
}

/// Binds `addr` and serves `registry` at `/metrics` until `stop` is cancelled. Binding errors are
/// returned here (a port in use is the operator's mistake to see at start).
pub async fn serve(
    addr: SocketAddr,
    registry: Arc<Registry>,
    stop: CancellationToken,
) -> std::io::Result<tokio::task::JoinHandle<()>> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    let bound = listener.local_addr()?;
    tracing::info!(addr = %bound, "metrics at http://{bound}/metrics");
    let app = axum::Router::new().route(
        "/metrics",
        axum::routing::get(move || {
            let r = registry.clone();
            async move {
                (
                    [(
                        "content-type",
                        "application/openmetrics-text; version=1.0.0; charset=utf-8",
                    )],
                    encode(&r),
                )
            }
        }),
    );
    Ok(tokio::spawn(async move {
        let shutdown = stop.cancelled_owned();
        if let Err(e) = axum::serve(listener, app)
            .with_graceful_shutdown(shutdown)
            .await
        {
            tracing::warn!("metrics server: {e}");
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counters_gauges_and_histograms_encode() {
        let mut r = Registry::default();
        let c = Counter::<u64>::default();
        let g = GaugeF::default();
        let h = Histogram::new(exponential_buckets(0.01, 2.0, 4));
        r.register("vms_test_chunks", "chunks", c.clone());
        r.register("vms_test_rate", "rate", g.clone());
        r.register("vms_test_update_seconds", "update", h.clone());
        c.inc_by(3);
        g.set(2.5);
        h.observe(0.03);
        let text = encode(&r);
        assert!(text.contains("vms_test_chunks_total 3"), "{text}");
        assert!(text.contains("vms_test_rate 2.5"), "{text}");
        assert!(text.contains("vms_test_update_seconds_count 1"), "{text}");
        assert!(text.trim_end().ends_with("# EOF"), "{text}");
    }
}
