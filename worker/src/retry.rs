//! Waiting that a shutdown interrupts: backoff retries of coordinator calls and sleeps.

use std::time::Duration;

use tokio_util::sync::CancellationToken;

/// Sleeps `d`; false when `token` was cancelled first (or already).
pub async fn sleep_or_cancelled(token: &CancellationToken, d: Duration) -> bool {
    tokio::select! {
        _ = token.cancelled() => false,
        _ = tokio::time::sleep(d) => !token.is_cancelled(),
    }
}

/// Retries `f` with exponential backoff (100 ms → 2 s) until it succeeds, or returns None once
/// `token` is cancelled.
pub async fn retry<T, F, Fut>(what: &str, token: &CancellationToken, mut f: F) -> Option<T>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Result<T, tonic::Status>>,
{
    let mut wait = Duration::from_millis(100);
    loop {
        if token.is_cancelled() {
            return None;
        }
        let r = tokio::select! {
            _ = token.cancelled() => return None,
            r = f() => r,
        };
        match r {
            Ok(v) => return Some(v),
            Err(e) => {
                tracing::warn!("{what}: {} (retrying in {:?})", e.message(), wait);
                if !sleep_or_cancelled(token, wait).await {
                    return None;
                }
                wait = (wait * 2).min(Duration::from_secs(2));
            }
        }
    }
}
