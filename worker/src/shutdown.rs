//! The shutdown of a process: one token, cancelled by Ctrl-C or SIGTERM.

use tokio_util::sync::CancellationToken;

/// A token cancelled on Ctrl-C or SIGTERM (the `ctrlc` crate's handler thread, so it works
/// inside a tokio runtime or without one: `vms train` checks it between iterations, the roles
/// select on it). A process installs the handler once; where it cannot be installed the
/// reason is logged and the token is cancelled only by hand.
pub fn on_signals() -> CancellationToken {
    let token = CancellationToken::new();
    let t = token.clone();
    if let Err(e) = ctrlc::set_handler(move || {
        if !t.is_cancelled() {
            tracing::info!("stopping (signal)");
        }
        t.cancel();
    }) {
        tracing::warn!("cannot install the Ctrl-C/SIGTERM handler: {e}");
    }
    token
}
