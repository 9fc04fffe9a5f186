//! `vms router`: a zenoh router (zenoh's router mode, as `zenohd` runs it, with multicast
//! scouting off) where the learner, the actors and outside subscribers on other hosts meet —
//! each connects to it as a zenoh client. Its metrics: the sessions connected (from its
//! admin space, read locally) and the messages and bytes it routes on `vms/**`, by kind.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

use clap::Args;
use serde::Deserialize;
use vms_proto::metrics::{Counter, Family, Gauge, Registry};

use crate::role_cmd::{
    common, pick, read_toml, runtime, stop_on_signals, with_metrics, CommonArgs, CommonToml,
};

#[derive(Args)]
pub struct RouterArgs {
    /// TOML config with any of: listen, connect, tls_cert, tls_key, tls_ca, metrics.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Endpoint to listen on, e.g. tcp/0.0.0.0:7447 or tls/0.0.0.0:7447 (repeatable).
    #[arg(long = "listen")]
    listen: Vec<String>,
    /// Another router to connect to (repeatable).
    #[arg(long = "connect")]
    connect: Vec<String>,
    #[command(flatten)]
    common: CommonArgs,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RouterToml {
    #[serde(default)]
    listen: Vec<String>,
    #[serde(default)]
    connect: Vec<String>,
    #[serde(flatten)]
    common: CommonToml,
}

type Label = [(&'static str, &'static str); 1];

/// What `vms_router_*` shows.
#[derive(Clone, Default)]
struct RouterMetrics {
    /// Sessions connected now, by `mode` (client, peer, router).
    sessions: Family<Label, Gauge>,
    /// Messages and bytes routed on `vms/**`, by `kind` (rollout, policy, other).
    messages: Family<Label, Counter>,
    bytes: Family<Label, Counter>,
}

impl RouterMetrics {
    fn registry(&self) -> Registry {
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
fn kind(key: &str) -> &'static str {
    let mut parts = key.split('/').skip(2);
    match parts.next() {
        Some("rollout") => "rollout",
        Some("policy") => "policy",
        _ => "other",
    }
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

pub fn router(a: RouterArgs) -> anyhow::Result<()> {
    let f: RouterToml = read_toml(a.config.as_deref())?;
    let (tls, metrics_addr) = common(a.common, f.common)?;
    let listen = pick(a.listen, f.listen);
    let connect = pick(a.connect, f.connect);
    anyhow::ensure!(
        !listen.is_empty(),
        "give --listen ENDPOINT (e.g. tcp/0.0.0.0:7447)"
    );
    let mut config =
        vms_proto::net::zenoh_config(vms_proto::net::ZenohMode::Router, &listen, &connect, &tls)?;
    // The admin space, read-only, for the session counts.
    config
        .insert_json5("adminspace/enabled", "true")
        .and_then(|_| config.insert_json5("adminspace/permissions", "{ read: true, write: false }"))
        .map_err(|e| anyhow::anyhow!("router config: {e}"))?;
    runtime()?.block_on(async move {
        let stop = stop_on_signals();
        let session = zenoh::open(config)
            .await
            .map_err(|e| anyhow::anyhow!("zenoh router on {listen:?}: {e}"))?;
        tracing::info!(listen = ?listen, connect = ?connect, zid = %session.zid(), tls = tls.is_set(), "router serving");
        let m = RouterMetrics::default();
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
                .map_err(|e| anyhow::anyhow!("router meter: {e}"))?
        };
        let watch = async {
            let mut last = None;
            while !stop.load(Ordering::SeqCst) {
                let now = count_sessions(&session, &m).await;
                if last != Some(now) {
                    tracing::info!(clients = now[0], peers = now[1], routers = now[2], "router sessions");
                    last = Some(now);
                }
                tokio::time::sleep(Duration::from_millis(500)).await;
            }
        };
        with_metrics(metrics_addr, m.registry(), &stop, watch).await?;
        drop(meter);
        session
            .close()
            .await
            .map_err(|e| anyhow::anyhow!("closing the router: {e}"))?;
        tracing::info!("router stopped");
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_deploy_router_config_parses() {
        let p =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/config/router.toml");
        let r: super::RouterToml = crate::role_cmd::read_toml(Some(&p)).unwrap();
        assert_eq!(r.listen, vec!["tcp/0.0.0.0:7447".to_string()]);
    }

    #[test]
    fn keys_are_sorted_by_kind() {
        assert_eq!(super::kind("vms/job-1/rollout/worker-2"), "rollout");
        assert_eq!(super::kind("vms/job-1/policy"), "policy");
        assert_eq!(super::kind("vms/x"), "other");
    }
}
