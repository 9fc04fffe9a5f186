//! Test-time PKI (rcgen): a CA and a certificate signed by it, written as PEM files.

use std::path::Path;

use rcgen::{BasicConstraints, CertificateParams, CertifiedIssuer, DnType, IsCa, KeyPair};

use crate::TlsPaths;

/// A CA named `name`, and one certificate for `hosts` (names or IP addresses) that it signed;
/// files `<name>-ca.pem`, `<name>-cert.pem`, `<name>-key.pem` in `dir`.
pub fn make(dir: &Path, name: &str, hosts: &[&str]) -> TlsPaths {
    let mut ca = CertificateParams::new(Vec::<String>::new()).expect("CA params");
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.distinguished_name
        .push(DnType::CommonName, format!("{name} test CA"));
    let ca = CertifiedIssuer::self_signed(ca, KeyPair::generate().expect("CA key")).expect("CA");
    let key = KeyPair::generate().expect("key");
    let mut params =
        CertificateParams::new(hosts.iter().map(|h| h.to_string()).collect::<Vec<_>>())
            .expect("certificate params");
    params
        .distinguished_name
        .push(DnType::CommonName, format!("{name} vms"));
    let cert = params.signed_by(&key, &ca).expect("certificate");
    let paths = TlsPaths {
        ca: dir.join(format!("{name}-ca.pem")),
        cert: dir.join(format!("{name}-cert.pem")),
        key: dir.join(format!("{name}-key.pem")),
    };
    std::fs::write(&paths.ca, ca.pem()).expect("write CA");
    std::fs::write(&paths.cert, cert.pem()).expect("write cert");
    std::fs::write(&paths.key, key.serialize_pem()).expect("write key");
    paths
}
