//! The lifecycle of a VMS worker (an actor or a learner), written once: [`lifecycle::run`]
//! registers the worker with the coordinator, leases units, renews each lease by heartbeat
//! ([`lease::Lease`]), registers again when a restarted coordinator forgot the worker, and
//! completes each unit as its closure says. Every role stops on one
//! [`CancellationToken`] passed in, as mini-redis passes its shutdown (`shutdown::on_signals`
//! makes one for Ctrl-C and SIGTERM); a lease's own token is a child of it, cancelled too when
//! the lease is lost. [`retry`] and [`session`] wait on the same token.

pub mod checkpoint;
pub mod connection;
pub mod lease;
pub mod lifecycle;
pub mod retry;
pub mod router;
pub mod session;
pub mod shutdown;
pub mod supervisor;

pub use checkpoint::{fetch_checkpoint, FetchError};
pub use connection::{ConnectError, Connection};
pub use lease::{Lease, LeaseEnd};
pub use lifecycle::{run, Outcome, Role};
pub use retry::{retry, sleep_or_cancelled};
pub use session::open_session;
pub use shutdown::on_signals;
pub use tokio_util::sync::CancellationToken;
