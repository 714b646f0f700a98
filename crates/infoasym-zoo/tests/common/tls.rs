//! Test certificates made in the test (rcgen): a CA, a server certificate it signs for
//! 127.0.0.1 / localhost, one that expired, and a second CA the server does not use. Shared by
//! the zoo's HTTPS tests and the facade's `rediss://` tests (`#[path]`-included there).

#![allow(clippy::unwrap_used, dead_code)]

use rcgen::{
    BasicConstraints, CertificateParams, CertifiedIssuer, DnType, IsCa, KeyPair, KeyUsagePurpose, date_time_ymd,
};
use std::path::{Path, PathBuf};

/// PEM files written under one folder.
pub struct TestPki {
    /// The CA that signs the server's certificates.
    pub ca: PathBuf,
    /// Another CA (signs nothing the server uses).
    pub other_ca: PathBuf,
    /// Server certificate (valid now) and its key.
    pub cert: PathBuf,
    /// Its key.
    pub key: PathBuf,
    /// A server certificate by the same CA that expired in 2021, and its key.
    pub expired_cert: PathBuf,
    /// Its key.
    pub expired_key: PathBuf,
}

fn ca(name: &str) -> CertifiedIssuer<'static, KeyPair> {
    let mut p = CertificateParams::new(Vec::<String>::new()).unwrap();
    p.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    p.distinguished_name.push(DnType::CommonName, name);
    p.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
    CertifiedIssuer::self_signed(p, KeyPair::generate().unwrap()).unwrap()
}

fn server(issuer: &CertifiedIssuer<'static, KeyPair>, expired: bool) -> (String, String) {
    let mut p = CertificateParams::new(vec!["127.0.0.1".to_string(), "localhost".to_string()]).unwrap();
    p.distinguished_name.push(DnType::CommonName, "localhost");
    if expired {
        p.not_before = date_time_ymd(2020, 1, 1);
        p.not_after = date_time_ymd(2021, 1, 1);
    }
    let key = KeyPair::generate().unwrap();
    let cert = p.signed_by(&key, issuer).unwrap();
    (cert.pem(), key.serialize_pem())
}

/// Makes the certificates under `dir`.
pub fn make(dir: &Path) -> TestPki {
    let issuer = ca("infoasym test CA");
    let other = ca("some other CA");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let (cert, key) = server(&issuer, false);
    let (old_cert, old_key) = server(&issuer, true);
    TestPki {
        ca: write("ca.pem", &issuer.pem()),
        other_ca: write("other-ca.pem", &other.pem()),
        cert: write("server.pem", &cert),
        key: write("server.key", &key),
        expired_cert: write("expired.pem", &old_cert),
        expired_key: write("expired.key", &old_key),
    }
}
