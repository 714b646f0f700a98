//! Trust through the binary: the shipped zoo is signed by the committed publisher key; keys are
//! made, opened (encrypted, with the password from the environment) and used to sign; `--trust`
//! and a zoo's `trusted_keys/` decide what loads; HTTPS pulls trust `SSL_CERT_FILE` or
//! `--ca-cert` and nothing else.

#![allow(clippy::unwrap_used)]

mod common;
#[path = "../crates/infoasym-zoo/tests/common/tls.rs"]
mod tls;

use common::infoasym;
use infoasym::zoo::signing::VerifyingKey;
use infoasym::zoo::{LocalZoo, Reference};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn publisher_id() -> String {
    VerifyingKey::read(Path::new(&format!("{ROOT}/zoo/trusted_keys/infoasym-publisher.pub"))).unwrap().id.to_string()
}

fn copy_zoo(to: &Path) {
    let ok = Command::new("cp").args(["-r", &format!("{ROOT}/zoo"), to.to_str().unwrap()]).status().unwrap();
    assert!(ok.success());
}

/// `infoasym ARGS` with extra environment variables.
fn infoasym_env(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_infoasym"))
        .args(args)
        .envs(env.iter().copied())
        .current_dir(ROOT)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn the_shipped_zoo_is_signed_by_the_committed_publisher_key() {
    let releases = LocalZoo::open(format!("{ROOT}/zoo")).index().unwrap().releases.len();
    let (code, out, err) = infoasym(&["zoo", "verify", "--all"]);
    assert_eq!(code, 0, "{out}{err}");
    let trusted = format!("signed by {} (trusted: zoo/trusted_keys/infoasym-publisher.pub)", publisher_id());
    assert_eq!(out.lines().filter(|l| l.contains(&trusted)).count(), releases, "{out}");
    assert!(!err.contains("warning"), "{err}");
    // A copy with one signature stripped from the index: that release is refused (the zoo has a
    // trust list), the others still verify; --allow-unsigned loads it with a warning.
    let tmp = tempfile::tempdir().unwrap();
    let zoo = tmp.path().join("zoo");
    copy_zoo(&zoo);
    let index = std::fs::read_to_string(zoo.join("index.toml")).unwrap();
    let mut parsed = infoasym::zoo::ZooIndex::parse(&index, "index.toml").unwrap();
    parsed.releases[0].signature = None;
    std::fs::write(zoo.join("index.toml"), toml::to_string(&parsed).unwrap()).unwrap();
    let first = format!("{}@{}", parsed.releases[0].name, parsed.releases[0].version);
    let z = zoo.to_str().unwrap();
    let (code, out, _) = infoasym(&["zoo", "verify", "--all", "--registry", z]);
    assert_eq!(code, 1, "{out}");
    let line = out.lines().find(|l| l.starts_with(&first)).unwrap();
    assert!(line.contains("FAILED") && line.contains("unsigned") && line.contains("--allow-unsigned"), "{line}");
    let trusted_here = format!("signed by {} (trusted: {z}/trusted_keys/infoasym-publisher.pub)", publisher_id());
    assert_eq!(out.lines().filter(|l| l.contains(&trusted_here)).count(), releases - 1, "{out}");
    let (code, out, err) = infoasym(&["zoo", "verify", &first, "--registry", z, "--allow-unsigned"]);
    assert_eq!(code, 1, "the folder's .minisig no longer matches the index: {out}");
    assert!(
        out.contains("SIGNATURE FILE MISMATCH") && err.contains("warning") && err.contains("unsigned"),
        "{out}{err}"
    );
}

#[test]
fn keys_are_made_and_opened_with_a_password_and_trust_decides_what_loads() {
    let tmp = tempfile::tempdir().unwrap();
    let keys = tmp.path().join("keys");
    let (k, zoo) = (keys.to_str().unwrap(), tmp.path().join("zoo"));
    let z = zoo.to_str().unwrap();
    // An unsigned zoo of one release, as a user's own publishes are.
    let shipped = LocalZoo::open(format!("{ROOT}/zoo")).load(&Reference::parse("ball-gtt-proprio@2").unwrap()).unwrap();
    let own = LocalZoo::open(&zoo);
    own.publish(&shipped.manifest, &shipped.weights).unwrap();
    let card = LocalZoo::open(format!("{ROOT}/zoo")).card(&shipped.release).unwrap().unwrap();
    own.write_card(&own.index().unwrap().releases[0], &card).unwrap();
    let pw = [("INFOASYM_SIGNING_PASSWORD", "correct horse")];
    let (code, out, err) = infoasym_env(&["zoo", "keygen", "--out", k, "--name", "me"], &pw);
    assert_eq!(code, 0, "{out}{err}");
    assert!(std::fs::read_to_string(keys.join("me.key")).unwrap().contains("secret key"));
    let me = VerifyingKey::read(&keys.join("me.pub")).unwrap().id.to_string();
    // The wrong password opens nothing and changes nothing.
    let before = std::fs::read(zoo.join("index.toml")).unwrap();
    let sign = ["zoo", "sign", "--all", "--key", &format!("{k}/me.key"), "--to", z];
    let (code, _, err) = infoasym_env(&sign, &[("INFOASYM_SIGNING_PASSWORD", "wrong")]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot open the secret key") && err.contains("INFOASYM_SIGNING_PASSWORD"), "{err}");
    assert_eq!(std::fs::read(zoo.join("index.toml")).unwrap(), before);
    // The right one signs.
    let (code, out, err) = infoasym_env(&sign, &pw);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains(&format!("ball-gtt-proprio@2.0.0: signed by {me}")), "{out}");
    assert!(err.contains("not in"), "the zoo has no trust folder yet: {err}");
    // No trust list: it verifies, saying who signed it, with a warning.
    let (code, out, err) = infoasym(&["zoo", "verify", "--all", "--registry", z]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains(&format!("signed by {me} (not a trusted key)")) && err.contains("warning"), "{out}{err}");
    // --trust it: trusted.
    let (code, out, err) = infoasym(&["zoo", "verify", "--all", "--registry", z, "--trust", &format!("{k}/me.pub")]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains(&format!("signed by {me} (trusted: {k}/me.pub)")), "{out}");
    // A trust list without it (the project's key only): refused, naming both keys.
    let project = format!("{ROOT}/zoo/trusted_keys/infoasym-publisher.pub");
    let (code, out, _) = infoasym(&["zoo", "verify", "--all", "--registry", z, "--trust", &project]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("FAILED") && out.contains(&me) && out.contains(&publisher_id()), "{out}");
    // The same through the environment variable.
    let (code, out, _) =
        infoasym_env(&["zoo", "verify", "--all", "--registry", z], &[("INFOASYM_TRUSTED_KEYS", &project)]);
    assert_eq!(code, 1, "{out}");
}

struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Python's http.server wrapped in TLS (the test's certificate), serving `dir`.
fn https_server(dir: &Path, cert: &Path, key: &Path) -> (Server, String) {
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let script = "import functools, http.server, ssl, sys\n\
        d, port, cert, key = sys.argv[1:]\n\
        h = functools.partial(http.server.SimpleHTTPRequestHandler, directory=d)\n\
        s = http.server.ThreadingHTTPServer(('127.0.0.1', int(port)), h)\n\
        c = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)\n\
        c.load_cert_chain(cert, key)\n\
        s.socket = c.wrap_socket(s.socket, server_side=True)\n\
        s.serve_forever()\n";
    let child = Command::new("python3")
        .args(["-c", script])
        .arg(dir)
        .arg(port.to_string())
        .arg(cert)
        .arg(key)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("python3 is needed for the pull tests");
    let t0 = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(t0.elapsed() < Duration::from_secs(15), "the TLS server did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    (Server(child), format!("https://127.0.0.1:{port}/zoo"))
}

#[test]
fn an_https_pull_trusts_ssl_cert_file_or_ca_cert_and_checks_the_signature() {
    let tmp = tempfile::tempdir().unwrap();
    let pki = tls::make(tmp.path());
    std::fs::create_dir_all(tmp.path().join("www")).unwrap();
    copy_zoo(&tmp.path().join("www/zoo"));
    let (_srv, url) = https_server(&tmp.path().join("www"), &pki.cert, &pki.key);
    let cache = tmp.path().join("cache");
    let pull = ["zoo", "pull", "quadruped-gtt-proprio@2", "--registry", &url, "--cache", cache.to_str().unwrap()];
    let ca = pki.ca.to_str().unwrap();
    // The system's roots: the test's CA is not among them.
    let (code, _, err) = infoasym(&pull);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown issuer") && err.contains("SSL_CERT_FILE") && err.contains("--ca-cert"), "{err}");
    // SSL_CERT_FILE: pulled; no trust list on this side, so the signature is named and warned.
    let (code, out, err) = infoasym_env(&pull, &[("SSL_CERT_FILE", ca)]);
    assert_eq!(code, 0, "{err}");
    let id = publisher_id();
    assert!(out.contains(&format!("signed by {id} (not a trusted key)")) && err.contains("warning"), "{out}{err}");
    // --ca-cert, trusting the project's key: pulled (from the verified cache) and trusted. A
    // remote registry's own trusted_keys/ never counts: only this side's list does.
    let project = format!("{ROOT}/zoo/trusted_keys/infoasym-publisher.pub");
    let mut args = pull.to_vec();
    args.extend(["--ca-cert", ca, "--trust", &project]);
    let (code, out, err) = infoasym(&args);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains(&format!("signed by {id} (trusted: {project})")) && !err.contains("warning"), "{out}{err}");
    // The wrong CA: refused.
    let (code, _, err) = infoasym(&[&pull[..], &["--ca-cert", pki.other_ca.to_str().unwrap()]].concat());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown issuer"), "{err}");
}
