//! Opening a role's zenoh session (its config from `vms_proto::net::zenoh_config`).

use std::time::Duration;

use tokio_util::sync::CancellationToken;

/// Opens a zenoh session; a client (a session that only connects) tries its endpoints for a
/// second at a time until one answers or `token` is cancelled. None: cancelled.
pub async fn open_session(
    config: zenoh::Config,
    token: &CancellationToken,
) -> zenoh::Result<Option<zenoh::Session>> {
    let mut wait = Duration::from_millis(100);
    loop {
        match zenoh::open(config.clone()).await {
            Ok(s) => return Ok(Some(s)),
            Err(e) => {
                if !format!("{e}").contains("Unable to connect") {
                    return Err(e);
                }
                tracing::warn!("zenoh: {e} (retrying)");
            }
        }
        if !crate::retry::sleep_or_cancelled(token, wait).await {
            return Ok(None);
        }
        wait = (wait * 2).min(Duration::from_secs(1));
    }
}
