//! Cost of one K-step sequence on the remote-actor path: encoding and decoding the wire format
//! (quadruped sizes: K = 10, 44 observations, 8 actions), and — when `redis-server` is on the
//! PATH — the transport: what an actor sends per sequence (its back-pressure `HMGET`, then the
//! `MULTI; XADD; HINCRBY; HINCRBY; EXEC` transaction — the actor's own functions) plus the
//! learner's `XREAD` of it, over loopback (TCP_NODELAY, as the actors and learner connect) to a
//! server this bench starts (persistence off).

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infoasym::learn::adder::Sequence;
use infoasym::remote::actor::{add_sequence, backlog};
use infoasym::remote::keys::RunKeys;
use infoasym::remote::wire::{EpisodeSummary, RunDescription, SequenceMessage, WIRE_VERSION};
use infoasym::spec::{InfoLayout, PolicyArchitecture};
use redis::Commands;
use std::collections::HashMap;
use std::hint::black_box;
use std::time::Duration;

const K: usize = 10;
const OBS: usize = 44;
const ACT: usize = 8;

fn run() -> RunDescription {
    RunDescription {
        wire_version: WIRE_VERSION,
        run: "bench".into(),
        fingerprint: RunDescription::fingerprint_of("bench", "{}", "{}", "walker"),
        task_spec: serde_json::json!({}),
        walker_sha256: "walker".into(),
        policy_arch: PolicyArchitecture {
            layout: InfoLayout { groups: vec![] },
            action_dim: ACT,
            hidden: vec![64],
            task_encoder: 0,
            sigma_min: 0.3,
            sigma_max: 1.0,
            image_encoder: None,
        },
        unroll: K,
        obs_dim: OBS,
        action_dim: ACT,
        seed: 0,
        refresh_env_steps: 100,
        max_backlog: 100,
    }
}

fn message(run: &RunDescription) -> SequenceMessage {
    SequenceMessage {
        actor: "a0".into(),
        episode: 3,
        index: 7,
        params_version: 1000,
        fingerprint: run.fingerprint.clone(),
        end: Some(EpisodeSummary { episode_return: 12.5, success: false }),
        sequence: Sequence {
            obs: (0..(K + 1) * OBS).map(|i| (i as f32 * 0.01).sin()).collect(),
            pixels: Vec::new(),
            actions: (0..K * ACT).map(|i| (i as f32 * 0.1).cos()).collect(),
            rewards: vec![0.5; K],
            bootstrap: vec![1.0; K],
            log_mu: vec![-3.0; K],
            mask: vec![1.0; K],
        },
    }
}

fn bench(c: &mut Criterion) {
    let desc = run();
    let m = message(&desc);
    let fields: HashMap<String, Vec<u8>> = m.encode().into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    let bytes: usize = fields.values().map(Vec::len).sum();
    println!("one sequence on the wire: {bytes} bytes of field values (K {K}, obs {OBS}, actions {ACT})");
    let mut group = c.benchmark_group("remote_sequence");
    group.throughput(Throughput::Elements(1));
    group.bench_function("encode", |b| b.iter(|| black_box(m.encode())));
    group
        .bench_function("decode_and_check", |b| b.iter(|| black_box(SequenceMessage::decode(&fields, &desc).unwrap())));

    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let server = std::process::Command::new("redis-server")
        .args(["--port", &port.to_string(), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no"])
        .stdout(std::process::Stdio::null())
        .spawn();
    let Ok(mut server) = server else {
        println!("redis-server is not on the PATH: transport not measured");
        return;
    };
    let url = format!("redis://127.0.0.1:{port}/");
    std::thread::sleep(Duration::from_millis(300));
    let mut con = infoasym::remote::connect(&infoasym::remote::RedisEndpoint::new(url.clone())).unwrap();
    let encoded = m.encode();
    let keys = RunKeys::new("bench");
    group.bench_function("actor_send_and_learner_xread_loopback", |b| {
        let mut last = "0-0".to_string();
        b.iter(|| {
            black_box(backlog(&mut con, &keys).unwrap());
            add_sequence(&mut con, &keys, &encoded, "a0").unwrap();
            let reply: redis::streams::StreamReadReply = con.xread(&[&keys.sequences], &[&last]).unwrap();
            last = reply.keys[0].ids.last().map(|e| e.id.clone()).unwrap_or(last.clone());
            let _: () = con.xtrim(&keys.sequences, redis::streams::StreamMaxlen::Approx(1000)).unwrap();
            black_box(reply)
        })
    });
    group.finish();
    let _ = server.kill();
    let _ = server.wait();
}

criterion_group!(benches, bench);
criterion_main!(benches);
