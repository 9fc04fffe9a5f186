//! How a worker reaches the coordinator and the zenoh network, and opening both.

use tokio_util::sync::CancellationToken;
use vms_proto::net::{Client, ClientError, TlsError, TlsFiles, ZenohMode};

/// A worker's connections, as its flags and config file give them.
#[derive(Debug, Clone)]
pub struct Connection {
    /// The coordinator's URL (`http://HOST:PORT`, or `https://` with `tls.ca`).
    pub coordinator: String,
    /// The bearer token sent on every call.
    pub token: Option<String>,
    /// zenoh endpoints this worker listens on (a learner without a router).
    pub zenoh_listen: Vec<String>,
    /// zenoh endpoints it connects to (the learner's, or a router's).
    pub zenoh_connect: Vec<String>,
    /// The host name it registers with.
    pub host: String,
    /// TLS files for the coordinator (https) and zenoh (`tls/` endpoints).
    pub tls: TlsFiles,
}

/// Why a worker could not connect.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    #[error(transparent)]
    Tls(#[from] TlsError),
    #[error(transparent)]
    Client(#[from] ClientError),
    #[error("zenoh: {0}")]
    Zenoh(String),
}

impl Connection {
    /// True when it names at least one zenoh endpoint (a worker meets no one without).
    pub fn has_zenoh(&self) -> bool {
        !self.zenoh_listen.is_empty() || !self.zenoh_connect.is_empty()
    }

    /// Opens the zenoh session (a member: peer when it listens, client when it only connects;
    /// retried until it answers) and the coordinator client; None when `shutdown` came first.
    pub async fn open(
        &self,
        shutdown: &CancellationToken,
    ) -> Result<Option<(zenoh::Session, Client)>, ConnectError> {
        let config = vms_proto::net::zenoh_config(
            ZenohMode::Member,
            &self.zenoh_listen,
            &self.zenoh_connect,
            &self.tls,
        )?;
        let client = vms_proto::net::client(&self.coordinator, self.token.clone(), &self.tls)?;
        let session = crate::session::open_session(config, shutdown)
            .await
            .map_err(|e| ConnectError::Zenoh(e.to_string()))?;
        Ok(session.map(|s| (s, client)))
    }
}
