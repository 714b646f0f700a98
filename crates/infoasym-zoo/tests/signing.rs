//! Signed releases and the trust policy, against an attacker who controls the registry: it can
//! rewrite weights, manifests, every hash and the index, and sign with keys of its own — but
//! not with a key the loader trusts.

#![allow(clippy::unwrap_used)]

mod common;

use common::{manifest, weights};
use infoasym_zoo::signing::{SIGNATURE, SigningKey, VerifyingKey, keygen, sign_manifest};
use infoasym_zoo::store::{PublishOutcome, ZooIndex};
use infoasym_zoo::trust::{Signer, TRUST_DIR, TrustPolicy};
use infoasym_zoo::{LocalZoo, Reference, ZooError, sha256_hex};
use std::path::Path;
use std::process::Command;

fn key(dir: &Path, name: &str) -> SigningKey {
    let made = keygen(dir, name, None).unwrap();
    SigningKey::read(&made.secret).unwrap()
}

/// A zoo whose `trusted_keys/` holds `trusted`'s public key.
fn trusting_zoo(root: &Path, trusted: &SigningKey) -> LocalZoo {
    std::fs::create_dir_all(root.join(TRUST_DIR)).unwrap();
    let text = trusted.public.to_file_text("publisher").unwrap();
    std::fs::write(root.join(TRUST_DIR).join("publisher.pub"), text).unwrap();
    LocalZoo::open(root).with_trust(TrustPolicy::default())
}

fn r(s: &str) -> Reference {
    Reference::parse(s).unwrap()
}

fn read_index(root: &Path) -> ZooIndex {
    ZooIndex::parse(&std::fs::read_to_string(root.join("index.toml")).unwrap(), "index.toml").unwrap()
}

fn write_index(root: &Path, index: &ZooIndex) {
    std::fs::write(root.join("index.toml"), toml::to_string(index).unwrap()).unwrap();
}

/// What a hostile registry does: new weights under the same name and version, a manifest that
/// records them, and an index whose hashes agree; the signature entry is set by `resign`.
fn substitute(root: &Path, name: &str, version: &str, resign: impl FnOnce(&[u8]) -> Option<String>) {
    let w = weights(9.0);
    let text = manifest(name, version, &w).to_toml().unwrap();
    let dir = root.join(name).join(version);
    std::fs::write(dir.join("weights.safetensors"), &w).unwrap();
    std::fs::write(dir.join("manifest.toml"), &text).unwrap();
    let mut index = read_index(root);
    let e = index.releases.iter_mut().find(|e| e.name == name && e.version == version).unwrap();
    e.sha256 = sha256_hex(&w);
    e.manifest_sha256 = sha256_hex(text.as_bytes());
    e.signature = resign(text.as_bytes());
    if let Some(sig) = &e.signature {
        std::fs::write(dir.join(SIGNATURE), sig).unwrap();
    }
    write_index(root, &index);
}

#[test]
fn a_signed_release_loads_as_trusted_and_the_stock_minisign_tool_verifies_it() {
    let tmp = tempfile::tempdir().unwrap();
    let publisher = key(&tmp.path().join("keys"), "publisher");
    let zoo = trusting_zoo(&tmp.path().join("zoo"), &publisher);
    let w = weights(1.0);
    let m = manifest("gtt-proprio", "1.0.0", &w);
    assert_eq!(zoo.publish_signed(&m, &w, Some(&publisher)).unwrap(), PublishOutcome::Published);
    let rel = zoo.load(&r("gtt-proprio@1.0.0")).unwrap();
    match &rel.signer {
        Signer::Trusted { key_id, source } => {
            assert_eq!(key_id, &publisher.public.id.to_string());
            assert!(source.ends_with("publisher.pub"), "{source}");
        }
        other => panic!("{other:?}"),
    }
    assert!(rel.signer.warning("x").is_none());
    // The folder's .minisig is the index's signature, and minisign itself accepts it.
    let dir = tmp.path().join("zoo/gtt-proprio/1.0.0");
    let file = std::fs::read_to_string(dir.join(SIGNATURE)).unwrap();
    assert_eq!(Some(file), rel.release.signature);
    let out = Command::new("minisign")
        .arg("-Vm")
        .arg(dir.join("manifest.toml"))
        .arg("-p")
        .arg(tmp.path().join("keys/publisher.pub"))
        .output()
        .expect("minisign is needed for this test: `apt-get install minisign` (.ci/run does this)");
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{said} {}", String::from_utf8_lossy(&out.stderr));
    assert!(said.contains("infoasym release gtt-proprio@1.0.0 manifest_sha256:"), "{said}");
}

#[test]
fn a_registry_that_rewrites_weights_and_every_hash_is_refused_for_a_signed_release() {
    let tmp = tempfile::tempdir().unwrap();
    let publisher = key(tmp.path(), "publisher");
    let root = tmp.path().join("zoo");
    let zoo = trusting_zoo(&root, &publisher);
    let w = weights(1.0);
    zoo.publish_signed(&manifest("gtt-proprio", "1.0.0", &w), &w, Some(&publisher)).unwrap();
    // Keeping the publisher's signature: it does not cover the new manifest.
    let kept = read_index(&root).releases[0].signature.clone();
    substitute(&root, "gtt-proprio", "1.0.0", |_| kept);
    let err = zoo.load(&r("gtt-proprio@1.0.0")).unwrap_err();
    assert!(matches!(err, ZooError::BadSignature { .. }), "{err}");
    assert!(err.to_string().contains("altered"), "{err}");
    // Dropping the signature: unsigned, and the zoo has a trust list.
    substitute(&root, "gtt-proprio", "1.0.0", |_| None);
    let err = zoo.load(&r("gtt-proprio@1.0.0")).unwrap_err();
    assert!(matches!(err, ZooError::Untrusted { .. }) && err.to_string().contains("unsigned"), "{err}");
}

#[test]
fn a_release_re_signed_with_an_untrusted_key_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let publisher = key(tmp.path(), "publisher");
    let attacker = key(tmp.path(), "attacker");
    let root = tmp.path().join("zoo");
    let zoo = trusting_zoo(&root, &publisher);
    let w = weights(1.0);
    zoo.publish_signed(&manifest("gtt-proprio", "1.0.0", &w), &w, Some(&publisher)).unwrap();
    substitute(&root, "gtt-proprio", "1.0.0", |m| Some(sign_manifest(&attacker, "gtt-proprio", "1.0.0", m).unwrap()));
    let err = zoo.load(&r("gtt-proprio@1.0.0")).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ZooError::Untrusted { .. }), "{text}");
    assert!(
        text.contains(&attacker.public.id.to_string()) && text.contains(&publisher.public.id.to_string()),
        "{text}"
    );
    // --allow-unsigned loads it, and says who signed it.
    let lenient = LocalZoo::open(&root).with_trust(TrustPolicy { keys: vec![], allow_unsigned: true });
    let rel = lenient.load(&r("gtt-proprio@1.0.0")).unwrap();
    assert_eq!(rel.signer, Signer::Untrusted { key_id: attacker.public.id.to_string() });
    assert!(rel.signer.warning("gtt-proprio@1.0.0").unwrap().contains("not a trusted key"));
}

#[test]
fn a_signature_from_another_release_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let publisher = key(tmp.path(), "publisher");
    let root = tmp.path().join("zoo");
    let zoo = trusting_zoo(&root, &publisher);
    for (name, s) in [("gtt-proprio", 1.0), ("mb-box", 2.0)] {
        let w = weights(s);
        zoo.publish_signed(&manifest(name, "1.0.0", &w), &w, Some(&publisher)).unwrap();
    }
    // The second release's bytes are the publisher's, but the signature is the first's.
    let mut index = read_index(&root);
    let first = index.releases.iter().find(|e| e.name == "gtt-proprio").unwrap().signature.clone();
    index.releases.iter_mut().find(|e| e.name == "mb-box").unwrap().signature = first;
    write_index(&root, &index);
    let err = zoo.load(&r("mb-box@1.0.0")).unwrap_err();
    assert!(matches!(err, ZooError::BadSignature { .. }), "{err}");
    assert!(err.to_string().contains("claims to be for gtt-proprio@1.0.0"), "{err}");
    zoo.load(&r("gtt-proprio@1.0.0")).unwrap();
}

#[test]
fn unsigned_releases_are_refused_under_a_trust_list_allowed_by_override_and_warned_without_one() {
    let tmp = tempfile::tempdir().unwrap();
    let publisher = key(tmp.path(), "publisher");
    let root = tmp.path().join("zoo");
    let w = weights(1.0);
    LocalZoo::open(&root).publish(&manifest("gtt-proprio", "1.0.0", &w), &w).unwrap();
    // No trust list: it loads, and the verdict carries the warning.
    let rel = LocalZoo::open(&root).with_trust(TrustPolicy::default()).load(&r("gtt-proprio")).unwrap();
    assert_eq!(rel.signer, Signer::Unsigned);
    assert!(rel.signer.warning("gtt-proprio@1.0.0").unwrap().contains("unsigned"));
    // A trust list given by the caller (`--trust`): refused.
    let trust = TrustPolicy::from_args(&[publisher.public.to_base64()], false).unwrap();
    let err = LocalZoo::open(&root).with_trust(trust.clone()).load(&r("gtt-proprio")).unwrap_err();
    assert!(err.to_string().contains("--allow-unsigned") && err.to_string().contains("zoo sign"), "{err}");
    // ... unless overridden.
    let allow = TrustPolicy { allow_unsigned: true, ..trust };
    assert_eq!(LocalZoo::open(&root).with_trust(allow).load(&r("gtt-proprio")).unwrap().signer, Signer::Unsigned);
    // A trust folder in the zoo: refused too.
    let zoo = trusting_zoo(&root, &publisher);
    assert!(matches!(zoo.load(&r("gtt-proprio")).unwrap_err(), ZooError::Untrusted { .. }));
    // `zoo sign` adds the signature without touching the release's bytes; signing again is a
    // no-op, and another key may not replace the signer.
    let before = read_index(&root).releases[0].clone();
    let (signed, outcome) = zoo.sign(&r("gtt-proprio@1.0.0"), &publisher).unwrap();
    assert_eq!(outcome, PublishOutcome::Published);
    assert_eq!((signed.sha256, signed.manifest_sha256), (before.sha256, before.manifest_sha256));
    assert!(matches!(zoo.load(&r("gtt-proprio")).unwrap().signer, Signer::Trusted { .. }));
    assert_eq!(zoo.sign(&r("gtt-proprio@1.0.0"), &publisher).unwrap().1, PublishOutcome::AlreadyPresent);
    let other = key(tmp.path(), "other");
    let err = zoo.sign(&r("gtt-proprio@1.0.0"), &other).unwrap_err();
    assert!(err.to_string().contains("one signer"), "{err}");
}

#[test]
fn keys_are_checked_when_read_and_never_overwritten() {
    let tmp = tempfile::tempdir().unwrap();
    let made = keygen(tmp.path(), "k", None).unwrap();
    let again = keygen(tmp.path(), "k", None).unwrap_err();
    assert!(again.to_string().contains("never overwrites"), "{again}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&made.secret).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
    }
    let public = VerifyingKey::read(&made.public).unwrap();
    assert_eq!(public.id, made.id);
    assert_eq!(VerifyingKey::parse(&public.to_base64(), "arg").unwrap().id, made.id);
    let junk = tmp.path().join("junk.pub");
    std::fs::write(&junk, "untrusted comment: x\nnot base64 at all\n").unwrap();
    assert!(VerifyingKey::read(&junk).unwrap_err().to_string().contains("junk.pub"));
    let err = TrustPolicy::from_args(&["no-such-key".into()], false).unwrap_err();
    assert!(err.to_string().contains("neither a file"), "{err}");
    // An encrypted key is written too (opening it with its password: tests/cli.rs, where the
    // password can be given to a child process in INFOASYM_SIGNING_PASSWORD).
    let enc = keygen(tmp.path(), "enc", Some("correct horse".into())).unwrap();
    assert!(std::fs::read_to_string(&enc.secret).unwrap().contains("secret key"));
}

/// The child half of the kill test: publishes signed releases in a loop until killed.
#[test]
fn signed_publish_child() {
    let Ok(dir) = std::env::var("INFOASYM_SIGNED_PUBLISH_CHILD") else { return };
    let dir = Path::new(&dir);
    let key = SigningKey::read(&dir.join("keys/publisher.key")).unwrap();
    let zoo = LocalZoo::open(dir.join("zoo"));
    for i in 0u32.. {
        let w = weights(1.0 + i as f32);
        zoo.publish_signed(&manifest("gtt-proprio", &format!("1.{i}.0"), &w), &w, Some(&key)).unwrap();
    }
}

#[test]
fn a_signed_publish_killed_at_any_point_leaves_nothing_half_written() {
    let tmp = tempfile::tempdir().unwrap();
    let publisher = key(&tmp.path().join("keys"), "publisher");
    let root = tmp.path().join("zoo");
    let zoo = trusting_zoo(&root, &publisher);
    let mut published = 0;
    for round in 0..12u64 {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args(["signed_publish_child", "--exact", "--nocapture", "--test-threads", "1"])
            .env("INFOASYM_SIGNED_PUBLISH_CHILD", tmp.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(40 + 23 * round));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        // Every release the index names is whole, signed and trusted; nothing else is a release.
        let index = zoo.index().unwrap();
        assert!(index.releases.len() >= published, "releases vanished");
        published = index.releases.len();
        for e in &index.releases {
            let rel = zoo.load(&r(&format!("{}@{}", e.name, e.version))).unwrap();
            assert!(matches!(rel.signer, Signer::Trusted { .. }), "{:?}", rel.signer);
            let file = std::fs::read_to_string(root.join(&e.name).join(&e.version).join(SIGNATURE)).unwrap();
            assert_eq!(Some(file), e.signature);
        }
    }
    assert!(published > 0, "no publish finished before a kill: the test proved nothing");
    // A publish after the kills completes (a half folder left behind does not block it).
    let w = weights(0.5);
    zoo.publish_signed(&manifest("mb-box", "1.0.0", &w), &w, Some(&publisher)).unwrap();
    zoo.load(&r("mb-box@1.0.0")).unwrap();
}
