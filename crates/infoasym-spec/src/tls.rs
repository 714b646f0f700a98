//! TLS for every network client we have (HTTPS registries, `rediss://` actors): which CAs are
//! trusted, and what a failed handshake means in words. Here, once, so the zoo and the remote
//! crates trust the same roots and explain the same failures the same way.
//!
//! rustls on `ring`: no system OpenSSL, and no cmake (aws-lc's build needs it). Roots are the
//! system's (`rustls-native-certs`, which reads `SSL_CERT_FILE` / `SSL_CERT_DIR` instead where they
//! are set), plus a private CA's PEM file given as `--ca-cert`.

use rustls::pki_types::CertificateDer;
use rustls::pki_types::pem::PemObject;
use std::path::Path;
use std::sync::Arc;

/// Why a TLS set-up failed (an unreadable CA file, no roots at all).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct TlsSetupError(pub String);

/// rustls's `ring` provider. rustls 0.23.48 marks it deprecated because it has no
/// post-quantum key exchange (aws-lc has X25519MLKEM768); we keep ring because aws-lc's build
/// needs cmake, which CI does not have. The classical X25519 / P-256 exchanges stand.
#[allow(deprecated)]
fn ring_provider() -> rustls::crypto::CryptoProvider {
    rustls::crypto::ring::default_provider()
}

/// The process-wide crypto provider (`ring`), installed once: the Redis client's rustls looks
/// for it there.
pub fn install_provider() {
    let _ = ring_provider().install_default();
}

/// The PEM certificates in `path` (a CA file), each checked to parse.
pub fn read_ca_file(path: &Path) -> Result<Vec<CertificateDer<'static>>, TlsSetupError> {
    let bytes = std::fs::read(path).map_err(|e| TlsSetupError(format!("--ca-cert {}: {e}", path.display())))?;
    parse_ca_pem(&bytes, path)
}

/// The PEM certificates in `bytes` (read from `path`, which errors name), each checked to parse.
pub fn parse_ca_pem(bytes: &[u8], path: &Path) -> Result<Vec<CertificateDer<'static>>, TlsSetupError> {
    let shown = path.display();
    let certs: Vec<_> = CertificateDer::pem_slice_iter(bytes)
        .collect::<Result<_, _>>()
        .map_err(|e| TlsSetupError(format!("--ca-cert {shown}: not a PEM certificate file ({e})")))?;
    if certs.is_empty() {
        return Err(TlsSetupError(format!("--ca-cert {shown}: no `BEGIN CERTIFICATE` block in it")));
    }
    Ok(certs)
}

/// A client configuration trusting the system's roots (or `SSL_CERT_FILE`'s) and `ca_cert`'s.
pub fn client_config(ca_cert: Option<&Path>) -> Result<rustls::ClientConfig, TlsSetupError> {
    let mut roots = rustls::RootCertStore::empty();
    let native = rustls_native_certs::load_native_certs();
    let (_added, _ignored) = roots.add_parsable_certificates(native.certs);
    if let Some(path) = ca_cert {
        for cert in read_ca_file(path)? {
            roots.add(cert).map_err(|e| TlsSetupError(format!("--ca-cert {}: {e}", path.display())))?;
        }
    }
    if roots.is_empty() {
        let why = native.errors.first().map(|e| format!(" ({e})")).unwrap_or_default();
        return Err(TlsSetupError(format!(
            "no CA certificates to trust: none found on the system or in SSL_CERT_FILE{why}; pass --ca-cert FILE"
        )));
    }
    let provider = Arc::new(ring_provider());
    Ok(rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| TlsSetupError(e.to_string()))?
        .with_root_certificates(roots)
        .with_no_client_auth())
}

/// The rustls error somewhere in `err`'s source chain (through `io::Error` wrappers, whose
/// `source()` skips the error they wrap).
fn find_rustls<'a>(err: &'a (dyn std::error::Error + 'static)) -> Option<&'a rustls::Error> {
    let mut cur: Option<&'a (dyn std::error::Error + 'static)> = Some(err);
    while let Some(e) = cur {
        if let Some(r) = e.downcast_ref::<rustls::Error>() {
            return Some(r);
        }
        if let Some(inner) = e.downcast_ref::<std::io::Error>().and_then(|io| io.get_ref())
            && let Some(r) = find_rustls(inner)
        {
            return Some(r);
        }
        cur = e.source();
    }
    None
}

/// A failed handshake in words, with what to do: `Some((problem, remedy))` where `err`'s chain
/// holds a certificate or TLS protocol error.
pub fn explain(err: &(dyn std::error::Error + 'static)) -> Option<(String, String)> {
    use rustls::CertificateError as C;
    let ca_remedy =
        "pass --ca-cert FILE (the PEM of the CA that signed the server's certificate) or set SSL_CERT_FILE to it";
    let r = find_rustls(err)?;
    Some(match r {
        rustls::Error::InvalidCertificate(c) => match c {
            C::UnknownIssuer => (
                "the server's certificate is not signed by a CA this client trusts (unknown issuer)".into(),
                ca_remedy.into(),
            ),
            C::Expired => ("the server's certificate has expired".into(), "renew the server's certificate".into()),
            C::ExpiredContext { time, not_after } => (
                format!(
                    "the server's certificate has expired: it was valid until {}, and it is now {}",
                    utc(not_after.as_secs()),
                    utc(time.as_secs())
                ),
                "renew the server's certificate (or check this machine's clock)".into(),
            ),
            C::NotValidYet | C::NotValidYetContext { .. } => (
                "the server's certificate is not valid yet".into(),
                "check the server's certificate dates and this machine's clock".into(),
            ),
            C::NotValidForName | C::NotValidForNameContext { .. } => (
                format!("the server's certificate is not for this host name ({c})"),
                "connect with the name the certificate was issued for".into(),
            ),
            other => (format!("the server's certificate was refused ({other})"), ca_remedy.into()),
        },
        other => {
            (format!("the TLS handshake failed ({other})"), "check that the server speaks TLS on this port".into())
        }
    })
}

/// [`explain`] for a client that keeps only the text of the rustls error (the Redis client
/// stringifies it): matched on rustls's own wording.
pub fn explain_message(text: &str) -> Option<(String, String)> {
    let ca_remedy =
        "pass --ca-cert FILE (the PEM of the CA that signed the server's certificate) or set SSL_CERT_FILE to it";
    if text.contains("UnknownIssuer") {
        Some((
            "the server's certificate is not signed by a CA this client trusts (unknown issuer)".into(),
            ca_remedy.into(),
        ))
    } else if text.contains("certificate expired") || text.contains("Expired") {
        Some((
            format!("the server's certificate has expired ({text})"),
            "renew the server's certificate (or check this machine's clock)".into(),
        ))
    } else if text.contains("NotValidForName") || text.contains("not valid for name") {
        Some((
            format!("the server's certificate is not for this host name ({text})"),
            "connect with the name the certificate was issued for".into(),
        ))
    } else if text.contains("invalid peer certificate") {
        Some((format!("the server's certificate was refused ({text})"), ca_remedy.into()))
    } else {
        None
    }
}

/// `YYYY-MM-DD hh:mm:ss UTC` from seconds since the epoch (civil-from-days, proleptic Gregorian).
fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC", rem / 3600, rem % 3600 / 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::utc;

    #[test]
    fn utc_dates_are_civil_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc(1_798_761_599), "2026-12-31 23:59:59 UTC");
    }
}
