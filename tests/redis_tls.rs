//! Remote actors through a Redis that wants a password and speaks TLS only (Debian's
//! redis-server, started here with `requirepass` and a TLS port, certificates from a CA made in
//! the test): a learner and an actor finish a run over `rediss://` with `--ca-cert`; a wrong
//! password, a missing one, a plain-TCP client and an untrusted certificate each fail at once
//! with a message naming the cause, never printing the password, with no run folder written.

#![allow(clippy::unwrap_used)]

mod common;
#[path = "../crates/infoasym-zoo/tests/common/tls.rs"]
mod tls;

use common::ball_experiment;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const PASSWORD: &str = "s3cret-pass";

struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// redis-server on a free loopback port: TLS only (no plain port), with a password.
fn tls_redis(pki: &tls::TestPki) -> (Server, u16) {
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let child = Command::new("redis-server")
        .args(["--port", "0", "--tls-port", &port.to_string(), "--bind", "127.0.0.1"])
        .arg("--tls-cert-file")
        .arg(&pki.cert)
        .arg("--tls-key-file")
        .arg(&pki.key)
        .arg("--tls-ca-cert-file")
        .arg(&pki.ca)
        .args(["--tls-auth-clients", "no", "--requirepass", PASSWORD, "--save", "", "--appendonly", "no"])
        .stdout(Stdio::null())
        .spawn()
        .expect("redis-server (built with TLS, as Debian's is) must be installed for this test; .ci/run installs it");
    let t0 = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(t0.elapsed() < Duration::from_secs(10), "redis-server did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    (Server(child), port)
}

fn infoasym(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_infoasym")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

#[test]
fn a_remote_run_over_rediss_with_a_password_finishes() {
    let tmp = tempfile::tempdir().unwrap();
    let pki = tls::make(tmp.path());
    let (_server, port) = tls_redis(&pki);
    let url = format!("rediss://:{PASSWORD}@127.0.0.1:{port}/");
    let (exp, out) = (ball_experiment(tmp.path(), 1500).display().to_string(), tmp.path().join("run"));
    let ca = pki.ca.to_str().unwrap();
    let learner = Command::new(env!("CARGO_BIN_EXE_infoasym"))
        .args(["train", &exp, "--out", out.to_str().unwrap(), "--redis", &url, "--run", "t", "--ca-cert", ca])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let actor = Command::new(env!("CARGO_BIN_EXE_infoasym"))
        .args(["actor", "--redis", &url, "--run", "t", "--id", "a0", "--wait", "60", "--ca-cert", ca])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let learned = learner.wait_with_output().unwrap();
    let acted = actor.wait_with_output().unwrap();
    let text = |o: &std::process::Output| {
        format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
    };
    assert!(learned.status.success(), "{}", text(&learned));
    assert!(acted.status.success(), "{}", text(&acted));
    assert!(out.join("run.json").exists());
    for o in [&learned, &acted] {
        assert!(!text(o).contains(PASSWORD), "a log line shows the password: {}", text(o));
        assert!(text(o).contains("rediss://:***@127.0.0.1"), "{}", text(o));
    }
}

#[test]
fn wrong_credentials_plain_tcp_and_untrusted_certificates_fail_clearly_with_nothing_written() {
    let tmp = tempfile::tempdir().unwrap();
    let pki = tls::make(tmp.path());
    let (_server, port) = tls_redis(&pki);
    let exp = ball_experiment(tmp.path(), 1500).display().to_string();
    let ca = pki.ca.to_str().unwrap();
    let cases: [(&str, String, Option<&str>, &str); 5] = [
        (
            "wrong password",
            format!("rediss://:wrong-{PASSWORD}@127.0.0.1:{port}/"),
            Some(ca),
            "refused the credentials",
        ),
        ("no password", format!("rediss://127.0.0.1:{port}/"), Some(ca), "requires a password"),
        ("plain TCP", format!("redis://:{PASSWORD}@127.0.0.1:{port}/"), None, "connect with rediss://"),
        ("system roots", format!("rediss://:{PASSWORD}@127.0.0.1:{port}/"), None, "unknown issuer"),
        (
            "another CA",
            format!("rediss://:{PASSWORD}@127.0.0.1:{port}/"),
            Some(pki.other_ca.to_str().unwrap()),
            "unknown issuer",
        ),
    ];
    for (i, (what, url, ca, says)) in cases.iter().enumerate() {
        let out = tmp.path().join(format!("run{i}"));
        let mut args = vec!["train", &exp, "--out", out.to_str().unwrap(), "--redis", url, "--run", "t"];
        if let Some(ca) = ca {
            args.extend(["--ca-cert", ca]);
        }
        let t0 = Instant::now();
        let o = infoasym(&args);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(says), "{what}: {err}");
        assert!(!err.contains(PASSWORD), "{what}: the message shows the password: {err}");
        assert!(!out.exists(), "{what}: the failed learner wrote {}", out.display());
        assert!(t0.elapsed() < Duration::from_secs(20), "{what}: took {:?}", t0.elapsed());
    }
    // An actor with the wrong password says so too.
    let o = infoasym(&[
        "actor",
        "--redis",
        &format!("rediss://:nope@127.0.0.1:{port}/"),
        "--run",
        "t",
        "--id",
        "a0",
        "--ca-cert",
        ca,
    ]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("refused the credentials") && !err.contains("nope"), "{err}");
}
