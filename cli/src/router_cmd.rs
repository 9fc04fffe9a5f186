//! `vms router`: the zenoh router role ([`vms_worker::router`]) from its flags and config file.

use std::path::PathBuf;

use clap::Args;
use serde::Deserialize;
use vms_worker::router::{self, RouterMetrics, RouterOptions};

use crate::role_cmd::{common, pick, read_toml, runtime, with_metrics, CommonArgs, CommonToml};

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

pub fn router(a: RouterArgs) -> anyhow::Result<()> {
    let f: RouterToml = read_toml(a.config.as_deref())?;
    let (tls, metrics_addr) = common(a.common, f.common)?;
    let opts = RouterOptions {
        listen: pick(a.listen, f.listen),
        connect: pick(a.connect, f.connect),
        tls,
    };
    // Refuse a bad config before the runtime starts.
    router::config(&opts)?;
    runtime()?.block_on(async move {
        let stop = vms_worker::on_signals();
        let m = RouterMetrics::default();
        with_metrics(
            metrics_addr,
            m.registry(),
            &stop,
            router::run(&opts, &stop, &m),
        )
        .await??;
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
}
