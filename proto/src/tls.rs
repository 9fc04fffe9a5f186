//! TLS for every link that leaves a host: gRPC (tonic over rustls) and zenoh (its `tls/`
//! transport), from the same three PEM files each role takes (`--tls-cert`, `--tls-key`,
//! `--tls-ca`).
//!
//! - A **server** (the coordinator; a zenoh listener: the learner, a router) presents
//!   `cert` + `key`. Given `ca` as well, it requires clients to present a certificate that the
//!   CA signed (mutual TLS).
//! - A **client** (every role that calls the coordinator or connects to a zenoh `tls/`
//!   endpoint) trusts only `ca` for the server's certificate, checks the server's name against
//!   it, and presents `cert` + `key` when it has them.
//!
//! The bearer token (`--token-file`) is checked on every gRPC call on top of this.

use std::path::{Path, PathBuf};

use tonic::transport::{Certificate, ClientTlsConfig, Identity, ServerTlsConfig};

/// A TLS file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TlsError {
    #[error("{what} {path}: {source}")]
    Read {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{0}")]
    Incomplete(String),
    #[error("zenoh TLS config: {0}")]
    Zenoh(String),
}

/// The PEM files of one role.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TlsFiles {
    /// This role's certificate chain (`--tls-cert`).
    pub cert: Option<PathBuf>,
    /// Its private key (`--tls-key`).
    pub key: Option<PathBuf>,
    /// The CA that signs every certificate of the deployment (`--tls-ca`).
    pub ca: Option<PathBuf>,
}

fn read(what: &'static str, path: &Path) -> Result<Vec<u8>, TlsError> {
    std::fs::read(path).map_err(|source| TlsError::Read {
        what,
        path: path.to_path_buf(),
        source,
    })
}

impl TlsFiles {
    /// Whether any file is given.
    pub fn is_set(&self) -> bool {
        self.cert.is_some() || self.key.is_some() || self.ca.is_some()
    }

    /// Checks that the given files make sense together and can be read.
    pub fn validate(&self) -> Result<(), TlsError> {
        if self.cert.is_some() != self.key.is_some() {
            return Err(TlsError::Incomplete(
                "--tls-cert and --tls-key go together (a certificate and its private key)".into(),
            ));
        }
        for (what, p) in [
            ("--tls-cert", &self.cert),
            ("--tls-key", &self.key),
            ("--tls-ca", &self.ca),
        ] {
            if let Some(p) = p {
                read(what, p)?;
            }
        }
        Ok(())
    }

    fn identity(&self) -> Result<Option<Identity>, TlsError> {
        match (&self.cert, &self.key) {
            (Some(c), Some(k)) => Ok(Some(Identity::from_pem(
                read("--tls-cert", c)?,
                read("--tls-key", k)?,
            ))),
            (None, None) => Ok(None),
            _ => Err(TlsError::Incomplete(
                "--tls-cert and --tls-key go together".into(),
            )),
        }
    }

    /// The gRPC server side: None without a certificate (plain HTTP/2).
    pub fn server(&self) -> Result<Option<ServerTlsConfig>, TlsError> {
        let Some(id) = self.identity()? else {
            if self.ca.is_some() {
                return Err(TlsError::Incomplete(
                    "a server with --tls-ca needs --tls-cert and --tls-key too".into(),
                ));
            }
            return Ok(None);
        };
        let mut c = ServerTlsConfig::new().identity(id);
        if let Some(ca) = &self.ca {
            c = c.client_ca_root(Certificate::from_pem(read("--tls-ca", ca)?));
        }
        Ok(Some(c))
    }

    /// The gRPC client side for a server named `domain`: None without a CA (plain HTTP/2).
    pub fn client(&self, domain: &str) -> Result<Option<ClientTlsConfig>, TlsError> {
        let Some(ca) = &self.ca else {
            return Ok(None);
        };
        let mut c = ClientTlsConfig::new()
            .ca_certificate(Certificate::from_pem(read("--tls-ca", ca)?))
            .domain_name(domain.to_string());
        if let Some(id) = self.identity()? {
            c = c.identity(id);
        }
        Ok(Some(c))
    }

    /// Sets zenoh's TLS transport (`transport/link/tls`) from the files: the certificate and key
    /// for listening and connecting, the CA as the root, mutual TLS when all three are given.
    pub fn apply_zenoh(&self, c: &mut zenoh::Config) -> Result<(), TlsError> {
        self.validate()?;
        let path = |p: &Path| {
            serde_json_string(&std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()))
        };
        let mut set = |k: &str, v: String| {
            c.insert_json5(&format!("transport/link/tls/{k}"), &v)
                .map_err(|e| TlsError::Zenoh(format!("{k}: {e}")))
        };
        if let Some(ca) = &self.ca {
            set("root_ca_certificate", path(ca))?;
        }
        if let (Some(cert), Some(key)) = (&self.cert, &self.key) {
            set("listen_certificate", path(cert))?;
            set("listen_private_key", path(key))?;
            set("connect_certificate", path(cert))?;
            set("connect_private_key", path(key))?;
        }
        let mtls = self.cert.is_some() && self.ca.is_some();
        set("enable_mtls", mtls.to_string())?;
        Ok(())
    }
}

/// A path as a JSON5 string literal.
fn serde_json_string(p: &Path) -> String {
    let s = p.to_string_lossy();
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cert_without_key_is_refused() {
        let t = TlsFiles {
            cert: Some("c.pem".into()),
            ..Default::default()
        };
        let e = t.validate().unwrap_err().to_string();
        assert!(e.contains("--tls-key"), "{e}");
    }

    #[test]
    fn a_missing_file_is_named() {
        let t = TlsFiles {
            ca: Some("/nonexistent/ca.pem".into()),
            ..Default::default()
        };
        let e = t.validate().unwrap_err().to_string();
        assert!(e.contains("--tls-ca /nonexistent/ca.pem"), "{e}");
    }

    #[test]
    fn no_files_means_plain() {
        let t = TlsFiles::default();
        assert!(t.server().unwrap().is_none());
        assert!(t.client("x").unwrap().is_none());
        assert!(!t.is_set());
    }

    #[test]
    fn paths_are_quoted_for_json5() {
        assert_eq!(serde_json_string(Path::new("/a \"b\"")), "\"/a \\\"b\\\"\"");
    }
}
