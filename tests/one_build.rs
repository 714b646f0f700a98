//! One build for tests, binary, examples and benches: the workspace's test build (every member,
//! dev-dependencies included) and the binary's build (`cargo build` / `cargo run` of the root
//! package) must resolve every shared crate with the same features. Where they differ, cargo
//! compiles that crate and everything above it twice — for burn, 24 crates and minutes — and
//! the README's quick start after `.ci/run` rebuilds them. The workspace-hack lines in the root
//! `Cargo.toml` hold the two together; this test names any crate that drifts.

#![allow(clippy::unwrap_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// `package -> enabled features` as `cargo tree` resolves them for `args`.
fn resolved_features(args: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["tree", "--offline", "--prefix", "none", "--edges", "features", "--format", "{p} [{f}]"])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "cargo tree {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    let mut map: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let (Some(open), Some(close)) = (line.find(" ["), line.rfind(']')) else { continue };
        let features = line[open + 2..close].split(',').filter(|f| !f.is_empty()).map(String::from);
        map.entry(line[..open].trim().to_string()).or_default().extend(features);
    }
    map
}

#[test]
fn tests_and_the_binary_resolve_every_shared_crate_with_the_same_features() {
    let workspace = resolved_features(&["--workspace", "--edges", "normal,build,dev"]);
    let binary = resolved_features(&["--package", "infoasym", "--edges", "normal,build"]);
    assert!(binary.keys().any(|p| p.starts_with("burn-core ")), "the binary's tree has burn: {:?}", binary.keys());
    let drift: Vec<String> = binary
        .iter()
        .filter_map(|(package, features)| {
            let other = workspace.get(package)?;
            (other != features).then(|| {
                let only_tests: Vec<_> = other.difference(features).collect();
                let only_binary: Vec<_> = features.difference(other).collect();
                format!("{package}: tests add {only_tests:?}, the binary adds {only_binary:?}")
            })
        })
        .collect();
    assert!(
        drift.is_empty(),
        "these crates build twice (add them to the workspace-hack lines of Cargo.toml):\n{}",
        drift.join("\n")
    );
}
