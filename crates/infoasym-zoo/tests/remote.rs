//! Remote registries against real HTTP servers this project does not write: Python's
//! `http.server` for pulls, nginx's WebDAV module for publishing and nginx with TLS (a CA made
//! in the test) for HTTPS (`.ci/run` installs nginx).
//! Faults the real servers cannot produce on demand (500, short bodies, stalls) come from a
//! scripted TCP responder.

#![allow(clippy::unwrap_used)]

mod common;

use common::{manifest, weights};
use infoasym_zoo::remote::RemoteZoo;
use infoasym_zoo::store::PublishOutcome;
use infoasym_zoo::{LocalZoo, Reference, ZooError};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A server the test started; dropped, it is stopped with every process it started.
struct Server(Child);

impl Server {
    /// Stops the server's whole process group where the child leads one (nginx: its
    /// master forks a worker that SIGKILL on the master alone would leave re-parented, holding
    /// its listening socket) and says whether every process of the group is gone within 5 s.
    fn stop(&mut self) -> bool {
        let group = format!("-{}", self.0.id());
        let signal = |sig: &str| {
            Command::new("kill").args([sig, "--", &group]).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
        };
        if !signal("-TERM") {
            // Not a group leader (the python servers), or already stopped: the child alone.
            let _ = self.0.kill();
            let _ = self.0.wait();
            return true;
        }
        let _ = self.0.wait();
        let t0 = Instant::now();
        while signal("-0") {
            if t0.elapsed() > Duration::from_secs(5) {
                signal("-KILL");
                return false;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        true
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop();
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn wait_for(port: u16) {
    let t0 = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(t0.elapsed() < Duration::from_secs(15), "server on port {port} did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn python_server(dir: &std::path::Path) -> (Server, String) {
    let port = free_port();
    let child = Command::new("python3")
        .args(["-m", "http.server", &port.to_string(), "--bind", "127.0.0.1", "--directory"])
        .arg(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("python3 is needed for the pull tests");
    wait_for(port);
    (Server(child), format!("http://127.0.0.1:{port}"))
}

fn client(url: &str, cache: &std::path::Path) -> RemoteZoo {
    let mut z = RemoteZoo::new(url, cache.to_path_buf(), Duration::from_secs(2), None).unwrap();
    z.backoff = Duration::from_millis(20);
    z
}

fn published_zoo() -> (tempfile::TempDir, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let zoo = LocalZoo::open(dir.path());
    let w = weights(1.5);
    zoo.publish(&manifest("gtt-proprio", "1.0.0", &w), &w).unwrap();
    (dir, w)
}

#[test]
fn pull_verifies_caches_and_rechecks_cache_hits() {
    let (zoo_dir, w) = published_zoo();
    let (_srv, url) = python_server(zoo_dir.path());
    let cache = tempfile::tempdir().unwrap();
    let remote = client(&url, cache.path());
    assert_eq!(remote.index().unwrap().releases.len(), 1);
    let rel = remote.pull(&Reference::parse("gtt-proprio@^1").unwrap()).unwrap();
    assert_eq!(rel.weights, w);
    // Second pull is a cache hit — still verified: corrupt the cached weights and it is refused.
    let cached: Vec<_> = walk(cache.path()).into_iter().filter(|p| p.ends_with("weights.safetensors")).collect();
    assert_eq!(cached.len(), 1);
    assert_eq!(remote.pull(&Reference::parse("gtt-proprio").unwrap()).unwrap().weights, w);
    let mut bad = std::fs::read(&cached[0]).unwrap();
    let n = bad.len() - 2;
    bad[n] ^= 1;
    std::fs::write(&cached[0], &bad).unwrap();
    let err = remote.pull(&Reference::parse("gtt-proprio").unwrap()).unwrap_err().to_string();
    assert!(err.contains("cached") && err.contains("expected") && err.contains("got"), "{err}");
}

#[test]
fn missing_releases_and_blobs_name_the_url_status_and_remedy() {
    let (zoo_dir, _) = published_zoo();
    let (_srv, url) = python_server(zoo_dir.path());
    let cache = tempfile::tempdir().unwrap();
    let remote = client(&url, cache.path());
    let err = remote.pull(&Reference::parse("nope").unwrap()).unwrap_err();
    assert!(matches!(err, ZooError::NotFound { .. }), "{err}");
    std::fs::remove_file(zoo_dir.path().join("gtt-proprio/1.0.0/weights.safetensors")).unwrap();
    let err = remote.pull(&Reference::parse("gtt-proprio").unwrap()).unwrap_err().to_string();
    assert!(
        err.contains("HTTP 404") && err.contains("/gtt-proprio/1.0.0/weights.safetensors") && err.contains("zoo list"),
        "{err}"
    );
    assert!(walk(cache.path()).iter().all(|p| !p.ends_with("weights.safetensors")), "nothing half-cached");
}

#[test]
fn a_registry_that_is_down_is_a_clear_error() {
    let port = free_port(); // nothing listens here
    let cache = tempfile::tempdir().unwrap();
    let err = client(&format!("http://127.0.0.1:{port}"), cache.path()).index().unwrap_err().to_string();
    assert!(
        err.contains("connection refused") && err.contains("after 3 attempts") && err.contains("down or unreachable"),
        "{err}"
    );
}

/// Serves one canned response to every connection, recording how many arrived.
fn scripted(response: &'static [u8], stall: bool) -> (String, std::sync::Arc<std::sync::atomic::AtomicUsize>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let hits = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let h = hits.clone();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut s) = stream else { continue };
            h.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let mut buf = [0u8; 4096];
            let _ = s.read(&mut buf);
            if stall {
                std::thread::sleep(Duration::from_secs(5));
            } else {
                let _ = s.write_all(response);
            }
        }
    });
    (format!("http://127.0.0.1:{port}"), hits)
}

#[test]
fn server_errors_are_retried_then_reported() {
    let (url, hits) =
        scripted(b"HTTP/1.1 500 Internal Server Error\r\nContent-Length: 0\r\nConnection: close\r\n\r\n", false);
    let cache = tempfile::tempdir().unwrap();
    let err = client(&url, cache.path()).index().unwrap_err().to_string();
    assert!(err.contains("HTTP 500") && err.contains("index.toml"), "{err}");
    assert_eq!(hits.load(std::sync::atomic::Ordering::SeqCst), 3, "retried with back-off");
}

#[test]
fn a_body_shorter_than_declared_is_refused() {
    let (url, _) =
        scripted(b"HTTP/1.1 200 OK\r\nContent-Length: 100\r\nConnection: close\r\n\r\nschema_version = 1\n", false);
    let cache = tempfile::tempdir().unwrap();
    let err = client(&url, cache.path()).index().unwrap_err().to_string();
    assert!(err.contains("body") && err.contains("index.toml"), "{err}");
}

#[test]
fn a_stalled_server_times_out() {
    let (url, _) = scripted(b"", true);
    let cache = tempfile::tempdir().unwrap();
    let mut remote = RemoteZoo::new(&url, cache.path().to_path_buf(), Duration::from_millis(300), None).unwrap();
    remote.attempts = 2;
    remote.backoff = Duration::from_millis(10);
    let t0 = Instant::now();
    let err = remote.index().unwrap_err().to_string();
    assert!(err.contains("timed out"), "{err}");
    assert!(t0.elapsed() < Duration::from_secs(4));
}

fn nginx_dav(root: &std::path::Path) -> (Server, String) {
    nginx(root, None)
}

/// nginx serving `<root>/www` (WebDAV PUT allowed), over TLS with `tls` = (certificate, key).
fn nginx(root: &std::path::Path, tls: Option<(&std::path::Path, &std::path::Path)>) -> (Server, String) {
    let nginx = ["/usr/sbin/nginx", "/usr/bin/nginx"]
        .into_iter()
        .find(|p| std::path::Path::new(p).exists())
        .expect("nginx is needed for the WebDAV publish test: `apt-get install nginx-light` (.ci/run does this)");
    let port = free_port();
    let www = root.join("www");
    std::fs::create_dir_all(www.join("zoo")).unwrap();
    let conf = root.join("nginx.conf");
    std::fs::write(
        &conf,
        format!(
            "daemon off; worker_processes 1; pid {r}/nginx.pid; error_log {r}/error.log; user root;\n\
             events {{}}\n\
             http {{ access_log off; client_body_temp_path {r}/body; proxy_temp_path {r}/proxy; fastcgi_temp_path {r}/fcgi; uwsgi_temp_path {r}/uwsgi; scgi_temp_path {r}/scgi;\n\
               server {{ listen 127.0.0.1:{port}{ssl}; root {w};\n\
                 location / {{ dav_methods PUT DELETE MKCOL; create_full_put_path on; dav_access user:rw group:r all:r; }} }} }}\n",
            r = root.display(),
            w = www.display(),
            ssl = tls.map_or(String::new(), |(c, k)| format!(" ssl; ssl_certificate {}; ssl_certificate_key {}", c.display(), k.display())),
        ),
    )
    .unwrap();
    let child = Command::new(nginx)
        .arg("-c")
        .arg(&conf)
        .arg("-p")
        .arg(root)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    wait_for(port);
    let scheme = if tls.is_some() { "https" } else { "http" };
    (Server(child), format!("{scheme}://127.0.0.1:{port}/zoo"))
}

#[test]
fn publish_by_webdav_put_then_pull_back() {
    let tmp = tempfile::tempdir().unwrap();
    let (mut srv, url) = nginx_dav(tmp.path());
    let cache = tempfile::tempdir().unwrap();
    let remote = client(&url, cache.path());
    let w = weights(0.7);
    assert_eq!(remote.publish(&manifest("mb-box", "1.0.0", &w), &w).unwrap(), PublishOutcome::Published);
    assert_eq!(remote.publish(&manifest("mb-box", "1.0.0", &w), &w).unwrap(), PublishOutcome::AlreadyPresent);
    let other = weights(0.9);
    assert!(matches!(
        remote.publish(&manifest("mb-box", "1.0.0", &other), &other).unwrap_err(),
        ZooError::Immutable { .. }
    ));
    let w2 = weights(0.8);
    remote.publish(&manifest("mb-box", "1.1.0", &w2), &w2).unwrap();
    let rel = remote.pull(&Reference::parse("mb-box@^1").unwrap()).unwrap();
    assert_eq!((rel.release.version.as_str(), rel.weights), ("1.1.0", w2));
    // The served tree is a plain local zoo.
    let served = LocalZoo::open(tmp.path().join("www/zoo"));
    assert_eq!(served.index().unwrap().releases.len(), 2);
    served.load(&Reference::parse("mb-box@1.0.0").unwrap()).unwrap();
    // A signed publish by PUT: the signature is served beside the manifest and in the index, and
    // a pull that trusts the key says so.
    let keys = tempfile::tempdir().unwrap();
    let made = infoasym_zoo::signing::keygen(keys.path(), "k", None).unwrap();
    let key = infoasym_zoo::signing::SigningKey::read(&made.secret).unwrap();
    let w3 = weights(0.6);
    remote.publish_signed(&manifest("mb-box", "1.2.0", &w3), &w3, Some(&key)).unwrap();
    assert!(tmp.path().join("www/zoo/mb-box/1.2.0/manifest.toml.minisig").exists());
    let trust = infoasym_zoo::trust::TrustPolicy::from_args(&[made.public.display().to_string()], false).unwrap();
    let trusting = client(&url, cache.path()).with_trust(trust);
    let rel = trusting.pull(&Reference::parse("mb-box@1.2.0").unwrap()).unwrap();
    assert!(matches!(rel.signer, infoasym_zoo::trust::Signer::Trusted { .. }), "{:?}", rel.signer);
    // Under that trust list the unsigned 1.1.0 is refused.
    assert!(matches!(
        trusting.pull(&Reference::parse("mb-box@1.1.0").unwrap()).unwrap_err(),
        ZooError::Untrusted { .. }
    ));
    // Nothing the test started outlives it (nginx's worker included).
    assert!(srv.stop(), "a process of the nginx the test started outlived it");
    assert!(TcpStream::connect(url.trim_start_matches("http://").trim_end_matches("/zoo")).is_err(), "still listening");
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn a_url_that_serves_an_html_page_is_named_as_not_a_zoo() {
    let (url, _) = scripted(
        b"HTTP/1.1 200 OK\r\nContent-Type: text/html\r\nContent-Length: 44\r\nConnection: close\r\n\r\n<!DOCTYPE html><html><body>Login</body></html>",
        false,
    );
    let cache = tempfile::tempdir().unwrap();
    let err = client(&url, cache.path()).index().unwrap_err().to_string();
    assert!(err.contains("index.toml") && err.contains("HTML") && err.contains("not a zoo index"), "{err}");
    assert!(err.contains("root URL"), "says what to check: {err}");
}

#[test]
fn an_oversized_index_is_refused_without_reading_it_whole() {
    // Declares 200 MiB; the client must refuse on the header, before the body.
    let (url, hits) =
        scripted(b"HTTP/1.1 200 OK\r\nContent-Length: 209715200\r\nConnection: close\r\n\r\nschema", false);
    let cache = tempfile::tempdir().unwrap();
    let err = client(&url, cache.path()).index().unwrap_err().to_string();
    assert!(err.contains("209715200") && err.contains("index.toml"), "{err}");
    assert_eq!(hits.load(std::sync::atomic::Ordering::SeqCst), 1, "a too-large body is not retried");
}

#[test]
fn an_endless_body_without_a_length_stops_at_the_limit() {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        if let Some(Ok(mut s)) = listener.incoming().next() {
            let mut buf = [0u8; 4096];
            let _ = s.read(&mut buf);
            let _ = s.write_all(b"HTTP/1.1 200 OK\r\nConnection: close\r\n\r\n");
            let chunk = vec![b'#'; 1 << 16];
            // 6 MiB of comments, past the 4 MiB index limit; stops when the client hangs up.
            for _ in 0..96 {
                if s.write_all(&chunk).is_err() {
                    break;
                }
            }
        }
    });
    let cache = tempfile::tempdir().unwrap();
    let err = client(&format!("http://127.0.0.1:{port}"), cache.path()).index().unwrap_err().to_string();
    assert!(err.contains("runs past") && err.contains(&infoasym_zoo::remote::MAX_INDEX_BYTES.to_string()), "{err}");
}

/// An nginx over TLS serving a zoo with one release, with the test's certificates.
fn https_zoo(expired: bool) -> (tempfile::TempDir, common::tls::TestPki, Server, String, Vec<u8>) {
    let tmp = tempfile::tempdir().unwrap();
    let pki = common::tls::make(tmp.path());
    let (cert, key) = if expired { (&pki.expired_cert, &pki.expired_key) } else { (&pki.cert, &pki.key) };
    let (srv, url) = nginx(tmp.path(), Some((cert.as_path(), key.as_path())));
    let w = weights(0.3);
    LocalZoo::open(tmp.path().join("www/zoo")).publish(&manifest("gtt-proprio", "1.0.0", &w), &w).unwrap();
    (tmp, pki, srv, url, w)
}

fn tls_client(url: &str, cache: &std::path::Path, ca: Option<&std::path::Path>) -> RemoteZoo {
    let mut z = RemoteZoo::new(url, cache.to_path_buf(), Duration::from_secs(5), ca).unwrap();
    z.backoff = Duration::from_millis(20);
    z
}

#[test]
fn https_pulls_from_a_private_ca_given_as_ca_cert() {
    let (_tmp, pki, _srv, url, w) = https_zoo(false);
    let cache = tempfile::tempdir().unwrap();
    let rel = tls_client(&url, cache.path(), Some(&pki.ca)).pull(&Reference::parse("gtt-proprio@1").unwrap()).unwrap();
    assert_eq!(rel.weights, w);
    // Publishing over HTTPS (WebDAV PUT) works the same way.
    let w2 = weights(0.4);
    let remote = tls_client(&url, cache.path(), Some(&pki.ca));
    assert_eq!(remote.publish(&manifest("gtt-proprio", "1.1.0", &w2), &w2).unwrap(), PublishOutcome::Published);
}

#[test]
fn https_refuses_a_certificate_from_an_untrusted_ca_and_names_the_problem() {
    let (_tmp, pki, _srv, url, _w) = https_zoo(false);
    let cache = tempfile::tempdir().unwrap();
    // The system's roots alone, then the wrong private CA: both an unknown issuer.
    for ca in [None, Some(pki.other_ca.as_path())] {
        let t0 = Instant::now();
        let err = tls_client(&url, cache.path(), ca).index().unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, ZooError::Tls { .. }), "{text}");
        assert!(
            text.contains("not signed by a CA this client trusts (unknown issuer)") && text.contains("--ca-cert"),
            "{text}"
        );
        assert!(text.contains(&url), "{text}");
        // Not retried: a certificate does not get better by asking again.
        assert!(t0.elapsed() < Duration::from_millis(500), "{:?}", t0.elapsed());
    }
    assert!(walk(cache.path()).is_empty(), "a refused pull wrote a file");
}

#[test]
fn https_refuses_an_expired_certificate_and_says_when_it_expired() {
    let (_tmp, pki, _srv, url, _w) = https_zoo(true);
    let cache = tempfile::tempdir().unwrap();
    let err =
        tls_client(&url, cache.path(), Some(&pki.ca)).pull(&Reference::parse("gtt-proprio").unwrap()).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("certificate has expired") && text.contains("valid until 2021-01-01"), "{text}");
}

#[test]
fn a_ca_cert_that_is_not_a_certificate_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("ca.pem");
    std::fs::write(&bad, "not a certificate\n").unwrap();
    let err = RemoteZoo::new("https://127.0.0.1:1/zoo", tmp.path().join("cache"), Duration::from_secs(1), Some(&bad))
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(err.contains("ca.pem") && err.contains("BEGIN CERTIFICATE"), "{err}");
}
