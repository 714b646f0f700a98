//! The V-trace commands end to end: a small comparison trains its arms in child processes,
//! writes its report, figures and kept results, and resumes without retraining; bad
//! experiment files are refused naming the file and the field; maze rollouts draw frames.

#![allow(clippy::unwrap_used)]

mod common;

use common::infoasym;

fn experiment(dir: &std::path::Path, extra: &str) -> std::path::PathBuf {
    let task = format!("{}/tasks/first_person/collect_apples_trail_small.toml", env!("CARGO_MANIFEST_DIR"));
    let text = format!(
        "task = \"{task}\"\nseeds = [0, 1]\nenv_steps = 640\neval_every = 320\neval_episodes = 2\n\
         [agent]\nunroll = 8\nbatch = 4\nlstm_hidden = 16\nencoder = {{ channels = [4], blocks = 0, features = 8 }}\n{extra}\n\
         [arms.uniform]\ndefault = {{ kind = \"uniform\" }}\n[arms.vector]\ndefault = {{ kind = \"vector\" }}\n"
    );
    let path = dir.join("tiny.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_small_vtrace_comparison_reports_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let exp = experiment(dir.path(), "");
    let (runs, results) = (dir.path().join("runs"), dir.path().join("results"));
    let args = [
        "vtrace",
        "compare",
        exp.to_str().unwrap(),
        "--jobs",
        "2",
        "--out",
        runs.to_str().unwrap(),
        "--results",
        results.to_str().unwrap(),
    ];
    let (code, out, err) = infoasym(&args);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("4 of 4 runs to train"), "{out}");
    let report = std::fs::read_to_string(results.join("report.md")).unwrap();
    assert!(report.contains("| uniform | 2 |") && report.contains("| vector | 2 |"), "{report}");
    for f in [
        "tiny-returns.png",
        "tiny-vector-default.png",
        "vector-seed1/eval.csv",
        "uniform-seed0/summary.json",
        // Which commit made the run travels with its tables.
        "uniform-seed0/provenance.json",
    ] {
        assert!(results.join(f).exists(), "{f} missing");
    }
    // The vector run keeps its default's weights and description; the uniform run has none.
    assert!(runs.join("vector-seed0/default.safetensors").exists());
    assert!(runs.join("vector-seed0/default_architecture.json").exists());
    assert!(!runs.join("uniform-seed0/default.safetensors").exists());
    // Each run says which learner made it, and from which build.
    let provenance: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(runs.join("vector-seed0/provenance.json")).unwrap()).unwrap();
    assert_eq!(provenance["learner"], "vtrace");
    assert!(provenance["git_commit"].is_string() && provenance["task_spec"].is_object(), "{provenance}");
    let (code, out, _) = infoasym(&args);
    assert_eq!(code, 0);
    assert!(out.contains("0 of 4 runs to train"), "a finished comparison resumes with nothing to do: {out}");
    // `compare` takes a V-trace experiment too, and reports the same runs the same way.
    let via_compare = dir.path().join("results-compare");
    let (code, out, err) = infoasym(&[
        "compare",
        exp.to_str().unwrap(),
        "--out",
        runs.to_str().unwrap(),
        "--results",
        via_compare.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("0 of 4 runs to train"), "{out}");
    assert_eq!(std::fs::read_to_string(via_compare.join("report.md")).unwrap(), report);
    let (code, _, err) =
        infoasym(&["compare", exp.to_str().unwrap(), "--steps", "10", "--out", runs.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("--steps") && err.contains("env_steps"), "{err}");
    // The report reads metrics.csv by its header's names: with every run's columns in reverse
    // order it draws the same figures; without a column it names the file and the column.
    let figures = ["tiny-returns.png", "tiny-vector-default.png"].map(|f| std::fs::read(results.join(f)).unwrap());
    let reverse = |path: &std::path::Path, drop: Option<&str>| {
        let text = std::fs::read_to_string(path).unwrap();
        let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
        let keep: Vec<usize> = (0..rows[0].len()).rev().filter(|&i| Some(rows[0][i]) != drop).collect();
        let out: Vec<String> = rows.iter().map(|r| keep.iter().map(|&i| r[i]).collect::<Vec<_>>().join(",")).collect();
        std::fs::write(path, out.join("\n") + "\n").unwrap();
    };
    for run in ["uniform-seed0", "uniform-seed1", "vector-seed0", "vector-seed1"] {
        reverse(&runs.join(run).join("metrics.csv"), None);
    }
    let shuffled = dir.path().join("results-shuffled");
    let mut again = args.to_vec();
    again[8] = shuffled.to_str().unwrap();
    again.push("--report-only");
    let (code, out, err) = infoasym(&again);
    assert_eq!(code, 0, "{out}\n{err}");
    for (f, before) in ["tiny-returns.png", "tiny-vector-default.png"].iter().zip(&figures) {
        assert!(std::fs::read(shuffled.join(f)).unwrap() == *before, "{f} changed with the column order");
    }
    reverse(&runs.join("vector-seed1/metrics.csv"), Some("default_entropy"));
    let (code, _, err) = infoasym(&again);
    assert_eq!(code, 2);
    assert!(err.contains("vector-seed1") && err.contains("default_entropy"), "{err}");
    // A fresh checkout has the kept results but no run folders: the finished runs come back
    // from them, nothing is trained again, and the report is the same.
    std::fs::remove_dir_all(&runs).unwrap();
    let (code, out, err) = infoasym(&args);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("restored 4 finished run(s)") && out.contains("0 of 4 runs to train"), "{out}");
    assert_eq!(std::fs::read_to_string(results.join("report.md")).unwrap(), report);
}

#[test]
fn bad_vtrace_experiments_name_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let exp = experiment(dir.path(), "learning_rate = 0.1");
    let (code, _, err) = infoasym(&["vtrace", "train", exp.to_str().unwrap(), "--arm", "uniform"]);
    assert_eq!(code, 2);
    assert!(err.contains("tiny.toml") && err.contains("learning_rate"), "{err}");
    let exp = experiment(dir.path(), "");
    let text = std::fs::read_to_string(&exp)
        .unwrap()
        .replace("kind = \"vector\" }", "kind = \"vector\", info = [\"previous_action\"] }");
    std::fs::write(&exp, text).unwrap();
    let (code, _, err) = infoasym(&["vtrace", "train", exp.to_str().unwrap(), "--arm", "uniform"]);
    assert_eq!(code, 2);
    assert!(err.contains("arm `vector`") && err.contains("agent.default.info"), "{err}");
    let exp = experiment(dir.path(), "");
    let (code, _, err) = infoasym(&["vtrace", "train", exp.to_str().unwrap(), "--arm", "lstm"]);
    assert_eq!(code, 2);
    assert!(err.contains("no arm `lstm`") && err.contains("uniform, vector"), "{err}");
    // A budget of 0 env steps is refused, as `train` refuses it, and leaves no run folder.
    let out = dir.path().join("zero");
    let (code, _, err) = infoasym(&[
        "vtrace",
        "train",
        exp.to_str().unwrap(),
        "--arm",
        "uniform",
        "--steps",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("at least 1") && err.contains("--steps"), "{err}");
    assert!(!out.exists(), "a refused run writes nothing");
}

#[test]
fn maze_rollouts_report_and_draw_frames() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("frames.png");
    let (code, out, err) = infoasym(&[
        "env",
        "rollout",
        "tasks/first_person/explore_goal_locations_small.toml",
        "--episodes",
        "2",
        "--json",
        "--frames",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let rep: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(rep["lengths"], serde_json::json!([300, 300]));
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

#[test]
fn vector_and_lstm_defaults_publish_verify_and_infer() {
    let dir = tempfile::tempdir().unwrap();
    let exp = experiment(dir.path(), "");
    let text = std::fs::read_to_string(&exp).unwrap()
        + "[arms.lstm]\ndefault = { kind = \"lstm\", info = [\"previous_action\"], hidden = 8 }\n";
    std::fs::write(&exp, text).unwrap();
    let zoo = dir.path().join("zoo");
    for arm in ["vector", "lstm"] {
        let run = dir.path().join(arm);
        let (code, _, err) =
            infoasym(&["vtrace", "train", exp.to_str().unwrap(), "--arm", arm, "--out", run.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        let name = format!("maze-{arm}");
        let (code, out, err) = infoasym(&[
            "zoo",
            "publish",
            run.to_str().unwrap(),
            "--name",
            &name,
            "--version",
            "1.0.0",
            "--to",
            zoo.to_str().unwrap(),
            "--eval-episodes",
            "2",
        ]);
        assert_eq!(code, 0, "{out}\n{err}");
        let reference = format!("{name}@1.0.0");
        let (code, out, err) = infoasym(&["zoo", "verify", &reference, "--eval", "--registry", zoo.to_str().unwrap()]);
        assert_eq!(code, 0, "{out}\n{err}");
        let manifest = std::fs::read_to_string(zoo.join(&name).join("1.0.0/manifest.toml")).unwrap();
        assert!(
            manifest.contains("kind = \"categorical\"") && manifest.contains("action_set = \"lab648\""),
            "{manifest}"
        );
        assert!(!manifest.contains("[walker]"));
        // The schema's checks hold for categorical manifests too, naming the field.
        let parse = |t: &str| infoasym::zoo::manifest::Manifest::parse(t, "m").map(|_| ()).unwrap_err().to_string();
        let err = parse(&manifest.replacen("actions = 648", "actions = 9", 1));
        assert!(err.contains("environment.actions"), "{err}");
        let walker = "[walker]\nname = \"quadruped\"\nspec_version = 1\ndefinition_sha256 = \"".to_string()
            + &"ab".repeat(32)
            + "\"\n\n[environment]";
        let err = parse(&manifest.replacen("[environment]", &walker, 1));
        assert!(err.contains("exactly one of"), "{err}");
        let card = std::fs::read_to_string(zoo.join(&name).join("1.0.0/README.md")).unwrap();
        assert!(card.contains("zoo infer"), "{card}");
        // π0 after three actions: 648 probabilities summing to 1, with Lab's axis marginals.
        let (code, out, err) = infoasym(&[
            "zoo",
            "infer",
            &reference,
            "--previous-actions",
            "5,400,12",
            "--registry",
            zoo.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let probs: Vec<f64> = v["probs"].as_array().unwrap().iter().map(|p| p.as_f64().unwrap()).collect();
        assert_eq!(probs.len(), 648);
        assert!((probs.iter().sum::<f64>() - 1.0).abs() < 1e-4);
        let forward: f64 =
            v["marginals"]["move_back_forward"].as_array().unwrap().iter().map(|p| p.as_f64().unwrap()).sum();
        assert!((forward - 1.0).abs() < 1e-4);
        // An action past the set is refused by name.
        let (code, _, err) =
            infoasym(&["zoo", "infer", &reference, "--previous-actions", "648", "--registry", zoo.to_str().unwrap()]);
        assert_eq!(code, 2);
        assert!(err.contains("out of range"), "{err}");
    }
    // The published vector default as the regulariser of new runs: frozen it stays bit for bit
    // what the zoo holds; fine-tuned it moves.
    let logits = |path: &std::path::Path| -> Vec<u8> {
        let bytes = std::fs::read(path).unwrap();
        let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
        st.tensor("Vector.logits").unwrap().data().to_vec()
    };
    let published = logits(&zoo.join("maze-vector/1.0.0/weights.safetensors"));
    let base = std::fs::read_to_string(&exp).unwrap();
    let with_arms = format!(
        "registry = \"{}\"\n{base}[arms.frozen]\ndefault = {{ kind = \"vector\" }}\nfrom = \"maze-vector@1.0.0\"\nmode = \"frozen\"\n\
         [arms.tuned]\ndefault = {{ kind = \"vector\" }}\nfrom = \"maze-vector@1.0.0\"\nmode = \"finetune\"\n",
        zoo.display()
    );
    std::fs::write(&exp, with_arms).unwrap();
    for (arm, same) in [("frozen", true), ("tuned", false)] {
        let run = dir.path().join(arm);
        let (code, _, err) =
            infoasym(&["vtrace", "train", exp.to_str().unwrap(), "--arm", arm, "--out", run.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        assert_eq!(logits(&run.join("default.safetensors")) == published, same, "{arm}");
    }
    // A release that is not the arm's network is refused, naming both.
    let text = std::fs::read_to_string(&exp).unwrap()
        + "[arms.mismatch]\ndefault = { kind = \"vector\" }\nfrom = \"maze-lstm@1.0.0\"\n";
    std::fs::write(&exp, text).unwrap();
    let (code, _, err) = infoasym(&["vtrace", "train", exp.to_str().unwrap(), "--arm", "mismatch"]);
    assert_eq!(code, 2);
    assert!(err.contains("maze-lstm@1.0.0") && err.contains("not the release's architecture"), "{err}");
    let (code, out, err) = infoasym(&["zoo", "list", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("maze-lstm") && out.contains("first_person_maze/lab648") && out.contains("collect_apples"),
        "{out}"
    );
    // A categorical default is not a walker's default: the walker commands refuse it by name.
    let (code, _, err) = infoasym(&["zoo", "behaviour", "maze-vector@1.0.0", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("categorical default"), "{err}");
}
