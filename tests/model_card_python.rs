//! Every shipped release's model card prints a Python forward pass (numpy + safetensors) for
//! users who will not install our binary. A snippet that drifts from the manifest's `forward`
//! text would hand them wrong actions with nothing to tell them so; here each shipped card's
//! own snippet runs on its release's files and must give what `zoo infer` gives.
//!
//! The Python comes from `INFOASYM_CARD_PYTHON` (`.ci/run` makes a venv with numpy and
//! safetensors and sets it), else `python3` where it imports both. Without either, the test
//! says it is skipped — except under CI, where that is a failure.

#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("INFOASYM_CARD_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let ok =
        Command::new("python3").args(["-c", "import numpy, safetensors"]).output().is_ok_and(|o| o.status.success());
    ok.then(|| PathBuf::from("python3"))
}

/// The card's ```python block.
fn snippet(card: &str) -> Option<&str> {
    let start = card.find("```python\n")? + "```python\n".len();
    let len = card[start..].find("```")?;
    Some(&card[start..start + len])
}

/// A fixed input of `dim` values spread over a few units (negative and positive, so every ELU
/// branch and the encoder run).
fn probe(dim: usize) -> Vec<f32> {
    (0..dim).map(|i| 2.0 * (1.7 * i as f32 + 0.3).sin()).collect()
}

fn json_of(out: &std::process::Output, what: &str) -> serde_json::Value {
    assert!(out.status.success(), "{what} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{what}: {e}: {}", String::from_utf8_lossy(&out.stdout)))
}

fn floats(v: &serde_json::Value, key: &str) -> Vec<f64> {
    v[key].as_array().unwrap_or_else(|| panic!("no {key} in {v}")).iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn every_shipped_cards_python_snippet_gives_what_zoo_infer_gives() {
    let Some(py) = python() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "no Python with numpy + safetensors under CI: .ci/run makes one and sets INFOASYM_CARD_PYTHON"
        );
        eprintln!("SKIPPED: no Python with numpy + safetensors (set INFOASYM_CARD_PYTHON)");
        return;
    };
    let zoo = Path::new(ROOT).join("zoo");
    let index: toml::Table = toml::from_str(&std::fs::read_to_string(zoo.join("index.toml")).unwrap()).unwrap();
    let releases = index["release"].as_array().unwrap();
    let mut checked = 0;
    for rel in releases {
        let (name, version) = (rel["name"].as_str().unwrap(), rel["version"].as_str().unwrap());
        let dir = zoo.join(name).join(version);
        let manifest: toml::Table =
            toml::from_str(&std::fs::read_to_string(dir.join("manifest.toml")).unwrap()).unwrap();
        let arch = &manifest["architecture"];
        if arch["kind"].as_str() != Some("gaussian_mlp") {
            continue;
        }
        let card = std::fs::read_to_string(dir.join("README.md")).unwrap();
        let code = snippet(&card).unwrap_or_else(|| panic!("{name}@{version}: the card has no ```python block"));
        let dim: usize = arch["policy"]
            .get("layout")
            .and_then(|l| l.get("groups"))
            .and_then(|g| g.as_array())
            .map_or(0, |groups| groups.iter().map(|g| g["dim"].as_integer().unwrap() as usize).sum());
        let x = probe(dim);
        let obs = serde_json::to_string(&x).unwrap();
        // The snippet opens manifest.toml and weights.safetensors from its working folder.
        let work = tempfile::tempdir().unwrap();
        for file in ["manifest.toml", "weights.safetensors"] {
            std::fs::copy(dir.join(file), work.path().join(file)).unwrap();
        }
        let script = format!(
            "{code}\nimport json, sys\nmean, std = infer(json.loads(sys.argv[1]))\n\
             print(json.dumps({{\"mean\": [float(v) for v in mean], \"std\": [float(v) for v in std]}}))\n"
        );
        std::fs::write(work.path().join("card.py"), script).unwrap();
        let from_card = json_of(
            &Command::new(&py).arg("card.py").arg(&obs).current_dir(work.path()).output().unwrap(),
            &format!("{name}@{version}'s card snippet"),
        );
        let from_binary = json_of(
            &Command::new(env!("CARGO_BIN_EXE_infoasym"))
                .args(["zoo", "infer", &format!("{name}@{version}"), "--obs", &obs, "--registry"])
                .arg(&zoo)
                .output()
                .unwrap(),
            &format!("zoo infer {name}@{version}"),
        );
        for key in ["mean", "std"] {
            let (a, b) = (floats(&from_card, key), floats(&from_binary, key));
            assert_eq!(a.len(), b.len(), "{name}@{version} {key}");
            let worst = a.iter().zip(&b).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
            assert!(worst < 1e-5, "{name}@{version}: the card's {key} is {worst} from zoo infer's ({a:?} vs {b:?})");
        }
        checked += 1;
    }
    assert!(checked >= 6, "only {checked} releases checked");
}

/// Runs the card's snippet on `arch` with weights made up from a formula, against the
/// reference forward pass of `infoasym_spec` (what `zoo infer` and the manifest's text follow).
fn snippet_matches_the_reference(py: &Path, arch_toml: &str) {
    use infoasym::spec::PolicyArchitecture;
    let arch: PolicyArchitecture = toml::from_str(arch_toml).unwrap();
    arch.validate().unwrap();
    let tensors: Vec<(String, Vec<usize>, Vec<f32>)> = arch
        .tensor_shapes()
        .into_iter()
        .enumerate()
        .map(|(t, (name, shape))| {
            let n: usize = shape.iter().product();
            let values = (0..n).map(|i| 0.6 * ((i * 7 + t * 13) as f32 * 0.37).sin()).collect();
            (name, shape, values)
        })
        .collect();
    let bytes: Vec<Vec<u8>> =
        tensors.iter().map(|(_, _, v)| v.iter().flat_map(|x| x.to_le_bytes()).collect()).collect();
    let views: Vec<(String, safetensors::tensor::TensorView<'_>)> = tensors
        .iter()
        .zip(&bytes)
        .map(|((name, shape, _), b)| {
            (name.clone(), safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b).unwrap())
        })
        .collect();
    let work = tempfile::tempdir().unwrap();
    std::fs::write(work.path().join("weights.safetensors"), safetensors::tensor::serialize(views, None).unwrap())
        .unwrap();
    let mut manifest = toml::Table::new();
    let mut architecture = toml::Table::new();
    architecture.insert("policy".into(), toml::Value::try_from(&arch).unwrap());
    manifest.insert("architecture".into(), toml::Value::Table(architecture));
    manifest.insert("normalization".into(), toml::Value::Table(toml::from_str("kind = \"none\"").unwrap()));
    std::fs::write(work.path().join("manifest.toml"), toml::to_string(&manifest).unwrap()).unwrap();
    let x = probe(arch.layout.dim());
    let script = format!(
        "{}\nimport json, sys\nmean, std = infer(json.loads(sys.argv[1]))\n\
         print(json.dumps({{\"mean\": [float(v) for v in mean], \"std\": [float(v) for v in std]}}))\n",
        infoasym::release::card::PYTHON_INFER
    );
    std::fs::write(work.path().join("card.py"), script).unwrap();
    let out = Command::new(py)
        .arg("card.py")
        .arg(serde_json::to_string(&x).unwrap())
        .current_dir(work.path())
        .output()
        .unwrap();
    let from_card = json_of(&out, "the card snippet");
    let lookup = |name: &str| -> &[f32] { &tensors.iter().find(|(n, _, _)| n == name).unwrap().2 };
    let (mean, std) = arch.forward(&lookup, &x);
    for (key, reference) in [("mean", mean), ("std", std)] {
        let got = floats(&from_card, key);
        assert_eq!(got.len(), reference.len(), "{key}");
        for (a, b) in got.iter().zip(&reference) {
            assert!((a - f64::from(*b)).abs() < 1e-5, "{key}: snippet {got:?} vs reference {reference:?}");
        }
    }
}

#[test]
fn the_cards_snippet_follows_the_task_encoder_and_the_empty_layout_rule() {
    // The shipped releases read proprioception (and the box) only; the snippet new cards print
    // must also do what the manifest's `forward` says for a task group (its slice replaced by
    // the encoder's output, in place) and for an empty information set (the input [1.0]).
    let Some(py) = python() else {
        assert!(std::env::var_os("CI").is_none(), "no Python with numpy + safetensors under CI");
        eprintln!("SKIPPED: no Python with numpy + safetensors (set INFOASYM_CARD_PYTHON)");
        return;
    };
    let with_task = "action_dim = 2\nhidden = [6, 4]\ntask_encoder = 5\nsigma_min = 0.3\nsigma_max = 1.0\n\
        [[layout.groups]]\ngroup = \"proprio\"\noffset = 0\ndim = 3\nfields = [[\"joints_pos\", 3]]\n\
        [[layout.groups]]\ngroup = \"task\"\noffset = 3\ndim = 4\nfields = [[\"target\", 4]]\n\
        [[layout.groups]]\ngroup = \"box\"\noffset = 7\ndim = 2\nfields = [[\"box_pos\", 2]]\n";
    snippet_matches_the_reference(&py, with_task);
    let empty =
        "action_dim = 3\nhidden = [4]\ntask_encoder = 0\nsigma_min = 0.1\nsigma_max = 1.0\n[layout]\ngroups = []\n";
    snippet_matches_the_reference(&py, empty);
}
