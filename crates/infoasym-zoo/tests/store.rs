//! The local zoo: publish, resolve, verify, immutability, atomicity, aliases, hostile input.

#![allow(clippy::unwrap_used)]

mod common;

use common as fixtures;
use common::{manifest, weights};
use infoasym_zoo::store::PublishOutcome;
use infoasym_zoo::{LocalZoo, Reference, ZooError};

fn zoo_with(versions: &[&str]) -> (tempfile::TempDir, LocalZoo) {
    let dir = tempfile::tempdir().unwrap();
    let zoo = LocalZoo::open(dir.path());
    for (i, v) in versions.iter().enumerate() {
        let w = weights(1.0 + i as f32);
        assert_eq!(zoo.publish(&manifest("mb-box", v, &w), &w).unwrap(), PublishOutcome::Published);
    }
    (dir, zoo)
}

#[test]
fn publish_then_resolve_by_semver_and_load_verified() {
    let (_d, zoo) = zoo_with(&["1.0.0", "1.2.0", "2.0.0"]);
    let v = |r: &str| zoo.resolve(&Reference::parse(r).unwrap()).unwrap().version;
    assert_eq!(v("mb-box"), "2.0.0");
    assert_eq!(v("mb-box@^1"), "1.2.0");
    assert_eq!(v("mb-box@1.0.0"), "1.0.0");
    assert_eq!(v("mb-box@latest"), "2.0.0");
    let err = zoo.resolve(&Reference::parse("mb-box@^3").unwrap()).unwrap_err().to_string();
    assert!(err.contains("1.0.0, 1.2.0, 2.0.0"), "{err}");
    let rel = zoo.load(&Reference::parse("mb-box@1.2.0").unwrap()).unwrap();
    assert_eq!(rel.weights, weights(2.0));
    assert_eq!(rel.tensors.len(), fixtures::arch().tensor_shapes().len());
}

#[test]
fn same_weights_same_bytes_same_sha() {
    assert_eq!(weights(1.0), weights(1.0));
    assert_eq!(infoasym_zoo::sha256_hex(&weights(1.0)), infoasym_zoo::sha256_hex(&weights(1.0)));
}

#[test]
fn releases_are_immutable() {
    let (_d, zoo) = zoo_with(&["1.0.0"]);
    let same = weights(1.0);
    assert_eq!(zoo.publish(&manifest("mb-box", "1.0.0", &same), &same).unwrap(), PublishOutcome::AlreadyPresent);
    let other = weights(5.0);
    let err = zoo.publish(&manifest("mb-box", "1.0.0", &other), &other).unwrap_err();
    assert!(matches!(err, ZooError::Immutable { .. }), "{err}");
    assert_eq!(zoo.load(&Reference::parse("mb-box@1.0.0").unwrap()).unwrap().weights, same, "nothing changed");
}

#[test]
fn tampered_bytes_and_manifests_are_refused_with_names_and_hashes() {
    let (d, zoo) = zoo_with(&["1.0.0"]);
    let wpath = d.path().join("mb-box/1.0.0/weights.safetensors");
    let mut bytes = std::fs::read(&wpath).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x40;
    std::fs::write(&wpath, &bytes).unwrap();
    let err = zoo.load(&Reference::parse("mb-box").unwrap()).unwrap_err().to_string();
    assert!(err.contains("weights.safetensors") && err.contains("expected") && err.contains("got"), "{err}");
    let (d, zoo) = zoo_with(&["1.0.0"]);
    let mpath = d.path().join("mb-box/1.0.0/manifest.toml");
    let text = std::fs::read_to_string(&mpath).unwrap().replace("test release", "evil release");
    std::fs::write(&mpath, text).unwrap();
    assert!(zoo.load(&Reference::parse("mb-box").unwrap()).unwrap_err().to_string().contains("manifest.toml"));
}

#[test]
fn unknown_schema_versions_are_refused() {
    let w = weights(1.0);
    let text = manifest("a", "1.0.0", &w).to_toml().unwrap().replace("schema_version = 1", "schema_version = 7");
    let err = infoasym_zoo::Manifest::parse(&text, "m.toml").unwrap_err().to_string();
    assert!(err.contains("schema_version 7 is not supported"), "{err}");
}

#[test]
fn bad_names_and_versions_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let zoo = LocalZoo::open(dir.path());
    let w = weights(1.0);
    for name in ["../escape", "a/b", "ctl\u{1b}", "Caps"] {
        let mut m = manifest("ok", "1.0.0", &w);
        m.name = name.into();
        assert!(zoo.publish(&m, &w).is_err(), "{name:?}");
    }
    assert!(infoasym_zoo::reference::parse_version("1.0").is_err(), "a release version must be full semver");
    assert!(Reference::parse("ok@=>1").is_err());
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(left.is_empty(), "nothing written, found {left:?}");
}

#[test]
fn weights_not_matching_the_architecture_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let zoo = LocalZoo::open(dir.path());
    let w = weights(1.0);
    let mut m = manifest("ok", "1.0.0", &w);
    m.architecture.policy.as_mut().unwrap().hidden = vec![5];
    let err = zoo.publish(&m, &w).unwrap_err().to_string();
    assert!(err.contains("shape"), "{err}");
}

#[test]
fn a_publish_killed_before_the_index_write_is_invisible_and_recoverable() {
    let (d, zoo) = zoo_with(&["1.0.0"]);
    // Simulate a kill after the release folder was renamed in but before the index was written.
    let w = weights(9.0);
    std::fs::create_dir_all(d.path().join("mb-box/1.1.0")).unwrap();
    std::fs::write(d.path().join("mb-box/1.1.0/weights.safetensors"), &w[..10]).unwrap();
    assert_eq!(
        zoo.resolve(&Reference::parse("mb-box").unwrap()).unwrap().version,
        "1.0.0",
        "readers only trust the index"
    );
    assert_eq!(zoo.publish(&manifest("mb-box", "1.1.0", &w), &w).unwrap(), PublishOutcome::Published);
    assert_eq!(zoo.load(&Reference::parse("mb-box@1.1.0").unwrap()).unwrap().weights, w);
    // And leftovers of temp files never show up as releases.
    assert!(
        std::fs::read_dir(d.path().join("mb-box")).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(".tmp"))
    );
}

#[test]
fn aliases_move_with_history_and_versions_never_move() {
    let (d, zoo) = zoo_with(&["1.0.0", "1.1.0"]);
    zoo.set_alias("mb-box", "paper", "1.0.0", "t1").unwrap();
    assert_eq!(zoo.resolve(&Reference::parse("mb-box@paper").unwrap()).unwrap().version, "1.0.0");
    zoo.set_alias("mb-box", "paper", "1.1.0", "t2").unwrap();
    assert_eq!(zoo.resolve(&Reference::parse("mb-box@paper").unwrap()).unwrap().version, "1.1.0");
    assert_eq!(zoo.aliases().unwrap().entries.len(), 2, "append-only history");
    assert!(zoo.set_alias("mb-box", "paper", "9.9.9", "t3").is_err(), "aliases point at existing versions only");
    let text = std::fs::read_to_string(d.path().join("aliases.toml")).unwrap();
    assert!(text.contains("t1") && text.contains("t2"));
}

#[test]
fn an_unwritable_zoo_is_a_clear_error_and_is_left_as_it_was() {
    // (Permission bits do not stop root, which CI runs as; a zoo whose folder cannot be created
    // exercises the same error path on every machine.)
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("not-a-dir"), b"x").unwrap();
    let zoo = LocalZoo::open(dir.path().join("not-a-dir").join("zoo"));
    let w = weights(3.0);
    let err = zoo.publish(&manifest("other", "1.0.0", &w), &w).unwrap_err();
    assert!(matches!(err, ZooError::Io { .. }), "{err}");
    assert!(err.to_string().contains("not-a-dir"), "{err}");
    assert_eq!(std::fs::read(dir.path().join("not-a-dir")).unwrap(), b"x");
}

#[test]
fn infer_matches_a_hand_computed_forward_pass() {
    let w = weights(0.3);
    let m = manifest("inf", "1.0.0", &w);
    let t = infoasym_zoo::strict::load(&w, &m.architecture.tensor_shapes(), "w").unwrap();
    let obs = [0.1f32, -0.2, 0.3, 1.0, -1.0];
    let (mean, std) = infoasym_zoo::infer::infer(&m, &t, &obs).unwrap();
    // Hand-rolled: encoder on obs[3..5], then the hidden layer, then the head.
    let get = |n: &str| &t[n].data;
    let dense = |x: &[f32], w: &[f32], b: &[f32]| -> Vec<f32> {
        (0..b.len()).map(|j| b[j] + x.iter().enumerate().map(|(i, xi)| xi * w[i * b.len() + j]).sum::<f32>()).collect()
    };
    let elu = |v: Vec<f32>| v.into_iter().map(|x| if x > 0.0 { x } else { x.exp() - 1.0 }).collect::<Vec<_>>();
    let enc = elu(dense(&obs[3..5], get("encoder.task.weight"), get("encoder.task.bias")));
    let x: Vec<f32> = obs[..3].iter().copied().chain(enc).collect();
    let h = elu(dense(&x, get("mlp.layers.0.weight"), get("mlp.layers.0.bias")));
    let o = dense(&h, get("head.weight"), get("head.bias"));
    assert!((mean[0] - o[0].tanh()).abs() < 1e-6);
    assert!((std[1] - (0.1 + 0.9 / (1.0 + (-o[3]).exp()))).abs() < 1e-6);
    assert!(infoasym_zoo::infer::infer(&m, &t, &obs[..4]).unwrap_err().to_string().contains("needs 5"));
}

#[test]
fn infer_applies_the_manifests_normalization_before_the_network() {
    let w = weights(0.3);
    let mut m = manifest("inf", "1.0.0", &w);
    let t = infoasym_zoo::strict::load(&w, &m.architecture.tensor_shapes(), "w").unwrap();
    let raw = [1.1f32, -0.2, 0.3, 1.0, 40.0];
    let shift = [1.0f32, 0.0, -0.3, 0.5, 0.0];
    let scale = [2.0f32, 1.0, 0.5, 4.0, 1.0];
    m.normalization = infoasym_zoo::manifest::Normalization {
        kind: "affine".into(),
        shift: shift.to_vec(),
        scale: scale.to_vec(),
        clip: Some(5.0),
    };
    m.validate().unwrap();
    let by_hand: Vec<f32> =
        raw.iter().zip(shift.iter().zip(&scale)).map(|(x, (s, k))| ((x - s) * k).clamp(-5.0, 5.0)).collect();
    assert_eq!(by_hand[4], 5.0, "the last input is clipped");
    let normalised = infoasym_zoo::infer::infer(&m, &t, &raw).unwrap();
    m.normalization = infoasym_zoo::manifest::Normalization::of(None);
    assert_eq!(normalised, infoasym_zoo::infer::infer(&m, &t, &by_hand).unwrap());
    assert_ne!(normalised, infoasym_zoo::infer::infer(&m, &t, &raw).unwrap());
}

/// Writes `m` as the manifest of the (valid) release `mb-box@1.0.0` in place, re-indexing its
/// sha so that only the semantic checks can catch it; returns the load error.
fn load_with_manifest(edit: impl Fn(&mut infoasym_zoo::Manifest)) -> String {
    let (d, zoo) = zoo_with(&["1.0.0"]);
    let w = weights(1.0);
    let mut m = manifest("mb-box", "1.0.0", &w);
    edit(&mut m);
    let text = toml::to_string(&m).unwrap();
    std::fs::write(d.path().join("mb-box/1.0.0/manifest.toml"), &text).unwrap();
    let index = std::fs::read_to_string(d.path().join("index.toml")).unwrap();
    let old = zoo.resolve(&Reference::parse("mb-box@1.0.0").unwrap()).unwrap().manifest_sha256;
    let index = index.replace(&old, &infoasym_zoo::sha256_hex(text.as_bytes()));
    std::fs::write(d.path().join("index.toml"), index).unwrap();
    zoo.load(&Reference::parse("mb-box@1.0.0").unwrap()).unwrap_err().to_string()
}

#[test]
fn manifests_that_parse_but_cannot_be_right_are_refused_naming_the_field() {
    type Edit = Box<dyn Fn(&mut infoasym_zoo::Manifest)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("architecture.policy.sigma_max", Box::new(|m| m.architecture.policy.as_mut().unwrap().sigma_min = 2.0)),
        ("architecture.policy.sigma_min", Box::new(|m| m.architecture.policy.as_mut().unwrap().sigma_min = -0.1)),
        ("architecture.policy.hidden[0]", Box::new(|m| m.architecture.policy.as_mut().unwrap().hidden = vec![0])),
        ("architecture.policy.action_dim", Box::new(|m| m.architecture.policy.as_mut().unwrap().action_dim = 0)),
        (
            "architecture.policy.layout.groups[1].offset",
            Box::new(|m| m.architecture.policy.as_mut().unwrap().layout.groups[1].offset = 7),
        ),
        (
            "architecture.policy.layout.groups[0].fields",
            Box::new(|m| m.architecture.policy.as_mut().unwrap().layout.groups[0].fields[0].1 = 9),
        ),
        ("architecture.activation", Box::new(|m| m.architecture.activation = "relu".into())),
        ("walker.name", Box::new(|m| m.walker.as_mut().unwrap().name = "dragon".into())),
        ("walker.definition_sha256", Box::new(|m| m.walker.as_mut().unwrap().definition_sha256 = "xyz".into())),
        ("weights.file", Box::new(|m| m.weights.file = "../../etc/passwd".into())),
        ("weights.sha256", Box::new(|m| m.weights.sha256 = "AB".repeat(32))),
        ("evaluation.episodes", Box::new(|m| m.evaluation.episodes = 0)),
        ("evaluation.success_rate", Box::new(|m| m.evaluation.success_rate = 1.5)),
        ("evaluation.tolerance", Box::new(|m| m.evaluation.tolerance = -1.0)),
        ("normalization.kind", Box::new(|m| m.normalization.kind = "magic".into())),
        ("normalization.clip", Box::new(|m| m.normalization.kind = "affine".into())),
        (
            "normalization: shift has 1 and scale 1 values",
            Box::new(|m| {
                m.normalization = infoasym_zoo::manifest::Normalization {
                    kind: "affine".into(),
                    shift: vec![0.0],
                    scale: vec![1.0],
                    clip: Some(10.0),
                }
            }),
        ),
        (
            "normalization: scale[",
            Box::new(|m| {
                let d = m.architecture.policy.as_ref().unwrap().layout.dim();
                m.normalization = infoasym_zoo::manifest::Normalization {
                    kind: "affine".into(),
                    shift: vec![0.0; d],
                    scale: vec![-1.0; d],
                    clip: Some(10.0),
                }
            }),
        ),
        ("name: the manifest says `other`", Box::new(|m| m.name = "other".into())),
        ("version: the manifest says `9.9.9`", Box::new(|m| m.version = semver::Version::new(9, 9, 9))),
    ];
    for (field, edit) in cases {
        let err = load_with_manifest(edit);
        assert!(err.contains(field), "expected `{field}` in: {err}");
    }
}

#[test]
fn a_registry_folder_that_does_not_exist_is_an_error_and_publish_creates_it() {
    let dir = tempfile::tempdir().unwrap();
    let zoo = LocalZoo::open(dir.path().join("no-such-zoo"));
    let err = zoo.index().unwrap_err();
    assert!(matches!(err, ZooError::NoRegistry { .. }), "{err}");
    assert!(err.to_string().contains("no-such-zoo") && err.to_string().contains("does not exist"), "{err}");
    let w = weights(1.0);
    assert_eq!(zoo.publish(&manifest("mb-box", "1.0.0", &w), &w).unwrap(), PublishOutcome::Published);
    assert_eq!(zoo.index().unwrap().releases.len(), 1);
    // An existing folder without an index is an empty zoo, not an error.
    let empty = tempfile::tempdir().unwrap();
    assert!(LocalZoo::open(empty.path()).index().unwrap().releases.is_empty());
}

#[test]
fn a_model_card_is_written_only_for_the_manifest_it_names() {
    let (dir, zoo) = zoo_with(&["1.0.0"]);
    let rel = zoo.resolve(&Reference::parse("mb-box@1.0.0").unwrap()).unwrap();
    assert_eq!(zoo.card(&rel).unwrap(), None);
    let card = |sha: &str| format!("---\nname: mb-box\nmanifest_sha256: {sha}\n---\n\n# mb-box@1.0.0\n");
    assert_eq!(infoasym_zoo::store::card_manifest_sha256(&card("abc")), Some("abc"));
    assert_eq!(infoasym_zoo::store::card_manifest_sha256("# no front matter\nmanifest_sha256: abc\n"), None);
    let err = zoo.write_card(&rel, &card(&"0".repeat(64))).unwrap_err();
    assert!(matches!(err, ZooError::HashMismatch { .. }), "{err}");
    assert_eq!(zoo.card(&rel).unwrap(), None, "a refused card is not written");
    zoo.write_card(&rel, &card(&rel.manifest_sha256)).unwrap();
    assert_eq!(zoo.card(&rel).unwrap(), Some(card(&rel.manifest_sha256)));
    // The release itself is untouched: it still loads and verifies.
    zoo.load(&Reference::parse("mb-box@1.0.0").unwrap()).unwrap();
    assert!(dir.path().join("mb-box/1.0.0/README.md").exists());
}
