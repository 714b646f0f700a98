//! Remote actors against a real `redis-server` (started here on a free loopback port; `.ci/run`
//! installs Debian's package): one learner and three actor processes; an actor is killed and
//! comes back under the same id; the learner is killed and `--resume`d while the actors keep
//! going; a re-sent sequence and a sequence from another run are injected. Asserted: the run
//! finishes; the duplicate is dropped and the foreign sequence refused (both counted); and
//! nothing is lost or duplicated — every sequence the actors sent up to the learner's final
//! stream position is accounted for exactly once: sent + injected = accepted + duplicates +
//! refused + unread.

#![allow(clippy::unwrap_used)]

mod common;

use common::ball_experiment;

use redis::Commands;
use std::collections::HashMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Server {
    child: Child,
    url: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn redis_server() -> Server {
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let child = Command::new("redis-server")
        .args(["--port", &port.to_string(), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no"])
        .stdout(Stdio::null())
        .spawn()
        .expect("redis-server must be installed for this test (Debian: apt-get install redis-server; .ci/run does)");
    let url = format!("redis://127.0.0.1:{port}/");
    let started = Instant::now();
    while redis::Client::open(url.as_str()).unwrap().get_connection().is_err() {
        assert!(started.elapsed() < Duration::from_secs(10), "redis-server did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    Server { child, url }
}

fn spawn(args: &[&str], log: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_infoasym"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::fs::File::create(log).unwrap())
        .stderr(std::fs::File::create(log.with_extension("err")).unwrap())
        .spawn()
        .unwrap()
}

fn metric_rows(out: &Path) -> usize {
    std::fs::read_to_string(out.join("metrics.csv")).map_or(0, |t| t.lines().count().saturating_sub(1))
}

fn wait_until(what: &str, timeout: Duration, mut cond: impl FnMut() -> bool) {
    let started = Instant::now();
    while !cond() {
        assert!(started.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn actors_and_a_learner_survive_kills_without_losing_or_duplicating_a_sequence() {
    let server = redis_server();
    let tmp = tempfile::tempdir().unwrap();
    let exp = ball_experiment(tmp.path(), 6000);
    let out = tmp.path().join("run");
    let (exp_s, out_s, url) = (exp.to_str().unwrap(), out.to_str().unwrap(), server.url.as_str());
    let learner_args =
        ["train", exp_s, "--out", out_s, "--redis", url, "--run", "t", "--max-backlog", "40", "--publish-every", "20"];
    let mut learner = spawn(&learner_args, &tmp.path().join("learner.log"));
    let actor = |id: &str| {
        spawn(
            &["actor", "--redis", url, "--run", "t", "--id", id, "--wait", "60"],
            &tmp.path().join(format!("{id}.log")),
        )
    };
    let mut actors: Vec<Child> = ["a0", "a1", "a2"].iter().map(|id| actor(id)).collect();

    // Kill an actor mid-run.
    wait_until("the first metrics rows", Duration::from_secs(120), || metric_rows(&out) >= 2);
    actors[0].kill().unwrap();
    actors[0].wait().unwrap();

    // Inject a re-sent copy of a real sequence and a sequence from another run.
    let mut con = redis::Client::open(url).unwrap().get_connection().unwrap();
    let stream = "infoasym:t:sequences";
    let last: redis::streams::StreamRangeReply = con.xrevrange_count(stream, "+", "-", 1).unwrap();
    let fields: HashMap<String, Vec<u8>> = last.ids[0]
        .map
        .iter()
        .map(|(k, v)| (k.clone(), redis::from_redis_value::<Vec<u8>>(v.clone()).unwrap()))
        .collect();
    let add = |con: &mut redis::Connection, f: &HashMap<String, Vec<u8>>| {
        let mut cmd = redis::cmd("XADD");
        cmd.arg(stream).arg("*");
        for (k, v) in f {
            cmd.arg(k).arg(v.as_slice());
        }
        cmd.query::<String>(con).unwrap();
    };
    add(&mut con, &fields);
    let mut foreign = fields.clone();
    foreign.insert("fp".into(), b"0".repeat(64));
    add(&mut con, &foreign);

    // Kill the learner after a checkpoint, while the actors keep going; bring the actor back.
    let rows_now = metric_rows(&out);
    wait_until("a checkpoint after the kill", Duration::from_secs(120), || {
        metric_rows(&out) >= rows_now + 3 && out.join("checkpoint.bin").exists()
    });
    assert!(learner.try_wait().unwrap().is_none(), "the learner is still running when it is killed");
    learner.kill().unwrap();
    learner.wait().unwrap();
    actors[0] = actor("a0");
    std::thread::sleep(Duration::from_millis(500));
    let mut resume_args = learner_args.to_vec();
    resume_args.push("--resume");
    let mut learner = spawn(&resume_args, &tmp.path().join("learner2.log"));
    let status = learner.wait().unwrap();
    let err = std::fs::read_to_string(tmp.path().join("learner2.err")).unwrap_or_default();
    assert!(status.success(), "resumed learner failed: {err}");
    for a in &mut actors {
        let started = Instant::now();
        while a.try_wait().unwrap().is_none() {
            assert!(started.elapsed() < Duration::from_secs(60), "an actor did not stop when the run finished");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    let info = infoasym::learn::run::folder::read_run_info(&out).unwrap();
    assert!(info.finished && info.env_steps >= 6000, "{info:?}");
    assert!(info.env_steps < 6000 + 5, "the budget is met to one sequence (K = 5): {}", info.env_steps);
    let counts: infoasym::remote::learner::StreamCounts =
        serde_json::from_slice(&std::fs::read(out.join("remote.json")).unwrap()).unwrap();
    assert_eq!(counts.refused, 1, "the foreign sequence is refused, and nothing else: {counts:?}");
    assert!(counts.duplicates >= 1, "the re-sent sequence is dropped: {counts:?}");
    let first_err = std::fs::read_to_string(tmp.path().join("learner.err")).unwrap_or_default();
    assert!((first_err + &err).contains("another run"), "the refusal is reported on stderr");
    let stats: HashMap<String, u64> = con.hgetall("infoasym:t:stats").unwrap();
    let sent: u64 = stats.iter().filter(|(k, _)| k.starts_with("sent:")).map(|(_, v)| v).sum();
    let unread: redis::streams::StreamRangeReply = con.xrange(stream, format!("({}", counts.last_id), "+").unwrap();
    assert_eq!(
        sent + 2,
        counts.accepted + counts.duplicates + counts.refused + unread.ids.len() as u64,
        "every sequence sent is accepted, dropped as a duplicate, refused or still unread: {counts:?}, sent {sent}, unread {}",
        unread.ids.len()
    );
    assert!(stats.contains_key("sent:a0") && stats.contains_key("sent:a2"), "{stats:?}");
}

#[test]
fn a_learner_without_actors_gives_up_after_its_idle_timeout_and_resumes_when_they_come() {
    let server = redis_server();
    let tmp = tempfile::tempdir().unwrap();
    let exp = ball_experiment(tmp.path(), 1000);
    let out = tmp.path().join("run");
    let (exp_s, out_s, url) = (exp.to_str().unwrap(), out.to_str().unwrap(), server.url.as_str());
    let args = ["train", exp_s, "--out", out_s, "--redis", url, "--run", "idle"];
    let mut waiting = args.to_vec();
    waiting.extend(["--idle-timeout", "2"]);
    let started = Instant::now();
    let status = spawn(&waiting, &tmp.path().join("learner.log")).wait().unwrap();
    assert!(!status.success(), "no actors: the learner must give up");
    assert!(started.elapsed() < Duration::from_secs(60));
    let err = std::fs::read_to_string(tmp.path().join("learner.err")).unwrap();
    assert!(err.contains("no sequence from any actor of run `idle`") && err.contains("--resume"), "{err}");
    assert!(out.join("checkpoint.bin").exists(), "its state is checkpointed before it gives up");

    let bad = spawn(&[&args[..], &["--idle-timeout", "0"]].concat(), &tmp.path().join("bad.log")).wait().unwrap();
    assert!(!bad.success());
    assert!(std::fs::read_to_string(tmp.path().join("bad.err")).unwrap().contains("--idle-timeout must be a positive"));

    let mut actor =
        spawn(&["actor", "--redis", url, "--run", "idle", "--id", "a0", "--wait", "60"], &tmp.path().join("a0.log"));
    let mut resumed = args.to_vec();
    resumed.extend(["--resume", "--idle-timeout", "60"]);
    let status = spawn(&resumed, &tmp.path().join("learner2.log")).wait().unwrap();
    let err = std::fs::read_to_string(tmp.path().join("learner2.err")).unwrap_or_default();
    assert!(status.success(), "resumed learner failed: {err}");
    assert!(infoasym::learn::run::folder::read_run_info(&out).unwrap().finished);
    let _ = actor.kill();
    let _ = actor.wait();
}

#[test]
fn an_actor_for_a_run_nobody_publishes_says_what_it_waits_for_and_gives_up_at_its_timeout() {
    let server = redis_server();
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("actor.log");
    let started = Instant::now();
    let args = ["actor", "--redis", &server.url, "--run", "nosuchrun", "--id", "a1", "--wait-timeout", "5"];
    let status = spawn(&args, &log).wait().unwrap();
    let waited = started.elapsed();
    let err = std::fs::read_to_string(log.with_extension("err")).unwrap();
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(waited >= Duration::from_secs(5) && waited < Duration::from_secs(30), "{waited:?}");
    assert!(err.contains("waiting for a learner to publish run `nosuchrun`") && err.contains(&server.url), "{err}");
    assert!(err.contains("no learner has published run `nosuchrun`"), "{err}");
    // A run name that could leave its folder is refused at once.
    let status = spawn(&["actor", "--redis", &server.url, "--run", "../x", "--id", "a1"], &log).wait().unwrap();
    let err = std::fs::read_to_string(log.with_extension("err")).unwrap();
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("run `../x`"), "{err}");
}
