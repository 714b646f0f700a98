//! The one binary, end to end: environments, oracle, bad input, exit codes.

#![allow(clippy::unwrap_used)]

mod common;

use common::infoasym;

#[test]
fn env_list_reports_every_walker_task_and_group() {
    let tasks = format!("{}/tasks", env!("CARGO_MANIFEST_DIR"));
    let (code, out, err) = infoasym(&["env", "list", "--json", "--tasks", &tasks]);
    assert_eq!(code, 0, "{err}");
    let list: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = list["kinds"].as_array().unwrap();
    assert_eq!(rows.len(), 24, "3 walkers × 8 tasks");
    let quad = rows.iter().find(|r| r["walker"] == "quadruped" && r["task"] == "move_box_to_k_targets").unwrap();
    let groups: Vec<&str> = quad["groups"].as_array().unwrap().iter().map(|g| g["group"].as_str().unwrap()).collect();
    assert_eq!(groups, ["proprio", "task", "box", "global"]);
    assert_eq!(list["broken"].as_array().unwrap().len(), 0);
}

#[test]
fn env_list_shows_the_vision_and_first_person_task_files() {
    let tasks = format!("{}/tasks", env!("CARGO_MANIFEST_DIR"));
    let (code, out, err) = infoasym(&["env", "list", "--json", "--tasks", &tasks]);
    assert_eq!(code, 0, "{err}");
    let list: serde_json::Value = serde_json::from_str(&out).unwrap();
    let files = list["task_files"].as_array().unwrap();
    let row = |name: &str| files.iter().find(|r| r["file"].as_str().unwrap().ends_with(name)).unwrap().clone();
    // Every task file on disk is listed (experiment and oracle specs are not task files).
    let on_disk = ["jumping_ball", "quadruped", "humanoid", "first_person"]
        .iter()
        .map(|w| std::fs::read_dir(format!("{tasks}/{w}")).unwrap().count())
        .sum::<usize>();
    assert_eq!(files.len(), on_disk);
    // A vision task: its camera is an image group with its shape.
    let corridor = row("quadruped/run_through_corridor_small.toml");
    let camera = corridor["groups"].as_array().unwrap().iter().find(|g| g["group"] == "egocentric_camera").unwrap();
    assert_eq!(camera["image"]["height"], 16);
    assert_eq!(camera["image"]["channels"], 3);
    assert_eq!(corridor["action_kind"], "continuous");
    // A first-person maze: discrete actions, the camera and the previous action and reward.
    let maze = row("first_person/explore_goal_locations_small.toml");
    assert_eq!(
        (maze["walker"].as_str(), maze["action_kind"].as_str(), maze["actions"].as_u64()),
        (Some("first_person"), Some("discrete"), Some(648))
    );
    let groups: Vec<&str> = maze["groups"].as_array().unwrap().iter().map(|g| g["group"].as_str().unwrap()).collect();
    assert_eq!(groups, ["egocentric_camera", "previous_action", "previous_reward"]);
    // The table names them too.
    let (code, table, _) = infoasym(&["env", "list", "--tasks", &tasks]);
    assert_eq!(code, 0);
    assert!(
        table.contains("first_person/explore_goal_locations_small.toml") && table.contains("egocentric_camera:16x16x3"),
        "{table}"
    );
}

#[test]
fn env_list_names_a_task_file_that_does_not_load_and_lists_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("good.toml"), "walker = \"quadruped\"\n[task]\nkind = \"walking\"\n").unwrap();
    std::fs::write(
        dir.path().join("bad.toml"),
        "walker = \"quadruped\"\n[task]\nkind = \"go_to_k_targets\"\nnum_targets = -3\n",
    )
    .unwrap();
    let (code, out, err) = infoasym(&["env", "list", "--json", "--tasks", dir.path().to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.toml") && err.contains("num_targets"), "{err}");
    let list: serde_json::Value = serde_json::from_str(&out).unwrap();
    let files: Vec<&str> = list["task_files"].as_array().unwrap().iter().map(|r| r["file"].as_str().unwrap()).collect();
    assert_eq!(files.len(), 1);
    assert!(files[0].ends_with("good.toml"));
}

#[test]
fn every_shipped_task_file_parses_and_rolls_out() {
    for walker in ["jumping_ball", "quadruped", "humanoid"] {
        for entry in std::fs::read_dir(format!("{}/tasks/{walker}", env!("CARGO_MANIFEST_DIR"))).unwrap() {
            let path = entry.unwrap().path();
            let (code, out, err) = infoasym(&["env", "rollout", path.to_str().unwrap(), "--episodes", "1", "--json"]);
            assert_eq!(code, 0, "{}: {err}", path.display());
            let rep: serde_json::Value = serde_json::from_str(&out).unwrap();
            assert_eq!(rep["failures"], 0, "{}", path.display());
            assert!(rep["env_steps_per_second"].as_f64().unwrap() > 0.0);
        }
    }
}

#[test]
fn a_malformed_task_file_is_a_clear_error_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "walker = \"quadruped\"\n[task]\nkind = \"go_to_k_targets\"\nnum_targets = -3\n").unwrap();
    let (code, _, err) = infoasym(&["env", "rollout", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.toml") && err.contains("task.num_targets"), "{err}");
}

#[test]
fn oracle_prints_the_exact_solution_and_draws_heatmaps() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = infoasym(&["oracle", "tasks/oracle/gridworld.toml", "--out", dir.path().to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("monotone: true"), "{out}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap()).unwrap();
    assert!(report["fixed_default"]["objective_gap"].as_f64().unwrap() < 1e-6);
    for info in ["position", "full"] {
        let png = std::fs::read(dir.path().join(format!("policies_{info}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}

#[test]
fn experiment_specs_that_cannot_be_built_are_refused_naming_the_field_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let base =
        std::fs::read_to_string(format!("{}/tasks/experiments/ball_shaped_small.toml", env!("CARGO_MANIFEST_DIR")))
            .unwrap()
            .replace("../jumping_ball/", &format!("{}/tasks/jumping_ball/", env!("CARGO_MANIFEST_DIR")));
    let cases = [
        ("actor_sizes = [64, 64]", "actor_sizes = [64, 0]", "agent.actor_sizes[1]"),
        ("critic_sizes = [128, 128]", "critic_sizes = []", "agent.critic_sizes"),
        ("batch_size = 32", "batch_size = 0", "agent.batch_size"),
        ("discount = 0.99", "discount = 1.5", "agent.discount"),
        ("lr_actor = 1e-3", "lr_actor = -1.0", "agent.lr_actor"),
        ("actors = 2", "actors = 0", "run.actors"),
        ("env_steps_per_update = 2", "env_steps_per_update = 0", "run.env_steps_per_update"),
        ("replay_capacity = 200000", "replay_capacity = 100", "run.replay_capacity"),
        ("min_replay = 1000", "min_replay = 300000", "run.min_replay"),
    ];
    for (from, to, field) in cases {
        assert!(base.contains(from), "{from}");
        let spec = dir.path().join("bad.toml");
        std::fs::write(&spec, base.replace(from, to)).unwrap();
        let out = dir.path().join("run");
        let (code, _, err) = infoasym(&["train", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(code, 2, "{to}: {err}");
        assert!(err.contains(field), "expected `{field}` in: {err}");
        assert!(!out.exists(), "{to}: a run folder was written");
    }
}

#[test]
fn a_missing_registry_folder_is_an_error() {
    let (code, _, err) = infoasym(&["zoo", "list", "--registry", "/no/such/zoo"]);
    assert_eq!(code, 2);
    assert!(err.contains("/no/such/zoo") && err.contains("does not exist"), "{err}");
}

#[test]
fn a_closed_stdout_exits_quietly_with_141() {
    use std::process::{Command, Stdio};
    for args in [&["env", "list", "--json"][..], &["zoo", "list"][..], &["zoo", "show", "ball-gtt-proprio"][..]] {
        // The pipe's read end is closed before the child starts: its first write fails.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_infoasym"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(141), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// A two-variant comparison in `dir`, on the ball experiment, one seed.
fn small_comparison(dir: &std::path::Path) -> std::path::PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let spec = dir.join("cmp.toml");
    let text = format!(
        "experiment = \"{root}/tasks/experiments/ball_shaped_small.toml\"\nseeds = [0]\nthreshold = 1.0\n\
         [[variant]]\nname = \"baseline\"\nregularization = \"entropy_bonus\"\n[[variant]]\nname = \"learned\"\n"
    );
    std::fs::write(&spec, text).unwrap();
    spec
}

/// A report written before any run has finished says so for each variant instead of printing
/// the mean of nothing (which reads as −0.00).
#[test]
fn a_report_before_any_finished_run_says_so_instead_of_printing_empty_means() {
    let dir = tempfile::tempdir().unwrap();
    let spec = small_comparison(dir.path());
    let out = dir.path().join("empty");
    let (code, stdout, err) =
        infoasym(&["compare", spec.to_str().unwrap(), "--report-only", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}{err}");
    for variant in ["baseline", "learned"] {
        assert!(stdout.lines().any(|l| l.starts_with(variant) && l.ends_with("no finished runs")), "{stdout}");
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("| baseline | — (no finished runs) |"), "{md}");
    assert!(!md.contains("-0.00"), "{md}");
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert!(csv.contains("\nbaseline,,,,\n") && csv.contains("\nlearned,,,,\n"), "{csv}");
}

#[test]
fn compare_in_child_processes_reports_exactly_what_the_sequential_run_does_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let spec = small_comparison(dir.path());
    let run = |out: &str, jobs: &str| {
        let out = dir.path().join(out);
        let args =
            ["compare", spec.to_str().unwrap(), "--steps", "1600", "--jobs", jobs, "--out", out.to_str().unwrap()];
        let (code, stdout, err) = infoasym(&args);
        assert_eq!(code, 0, "{stdout}{err}");
        (std::fs::read_to_string(out.join("summary.csv")).unwrap(), out)
    };
    let (sequential, _) = run("seq", "1");
    let (parallel, out) = run("par", "2");
    assert_eq!(sequential, parallel, "the report does not depend on --jobs");
    assert!(parallel.contains("\nbaseline,") && parallel.contains("\nlearned,"), "{parallel}");
    assert!(out.join("baseline-seed0.log").exists() && out.join("learned-seed0.log").exists());
    assert_eq!(&std::fs::read(out.join("training.png")).unwrap()[1..4], b"PNG");
    assert!(!out.join("eval.png").exists(), "no evaluations, no evaluation figure");
    // Finished runs are not retrained: a second call only rewrites the report.
    let stamp = std::fs::metadata(out.join("learned-seed0/metrics.csv")).unwrap().modified().unwrap();
    let (again, _) = run("par", "2");
    assert_eq!(again, parallel);
    assert_eq!(std::fs::metadata(out.join("learned-seed0/metrics.csv")).unwrap().modified().unwrap(), stamp);
    // `eval --record` writes each step's mean action after the fixed columns, one column per
    // component, every one a tanh in [-1, 1].
    let csv = dir.path().join("steps.csv");
    let run_dir = out.join("learned-seed0");
    let (code, stdout, err) =
        infoasym(&["eval", run_dir.to_str().unwrap(), "--episodes", "1", "--record", csv.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let fixed = ["episode", "t", "x", "y", "z", "reward", "kl", "box_x", "box_y"];
    assert_eq!(&header[..fixed.len()], &fixed);
    let actions = &header[fixed.len()..];
    assert!(!actions.is_empty(), "no action columns: {header:?}");
    assert!(actions.iter().enumerate().all(|(i, name)| *name == format!("a{i}")), "{header:?}");
    let (mut steps, mut components, mut saturated) = (0, 0, 0);
    for line in lines {
        let row: Vec<&str> = line.split(',').collect();
        assert_eq!(row.len(), header.len(), "{line}");
        for v in &row[fixed.len()..] {
            let a: f32 = v.parse().unwrap();
            assert!((-1.0..=1.0).contains(&a), "{line}");
            components += 1;
            saturated += usize::from(a.abs() > 0.999);
        }
        steps += 1;
    }
    assert!(steps > 0, "no steps recorded");
    // …and says how many of them sit at the bound (what a saturated tanh mean looks like).
    let said = format!("mean action at the bound (|a| > 0.999) in {saturated} of {components} components");
    assert!(stdout.contains(&said), "{said:?} not in {stdout}");
}

#[test]
fn compare_applies_variant_overrides_evaluates_reports_statistics_and_keeps_its_results() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("cmp.toml");
    let eval = "run = { eval_every_env_steps = 400, eval_episodes = 2 }";
    std::fs::write(
        &spec,
        format!(
            "experiment = \"{root}/tasks/experiments/ball_shaped_small.toml\"\nseeds = [0, 1]\nthreshold = 1.0\n\
             baseline = \"scratch\"\nordering = [\"held\", \"scratch\"]\nchance = [\"ball-gtt-proprio@^2\"]\n\
             decision = \"the held arm wins if its AUC interval excludes 0\"\n\
             [[variant]]\nname = \"scratch\"\nregularization = \"entropy_bonus\"\nagent = {{ entropy_bonus = 1e-3 }}\n{eval}\n\
             [[variant]]\nname = \"held\"\nagent = {{ target_kl = 0.5, alpha_lr = 1e-2 }}\n{eval}\n"
        ),
    )
    .unwrap();
    let (out, results, figures) = (dir.path().join("out"), dir.path().join("results"), dir.path().join("figures"));
    let (code, stdout, err) = infoasym(&[
        "compare",
        spec.to_str().unwrap(),
        "--steps",
        "1200",
        "--out",
        out.to_str().unwrap(),
        "--results",
        results.to_str().unwrap(),
        "--figures",
        figures.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    // The overrides reached the runs' resolved specs.
    let held = std::fs::read_to_string(out.join("held.toml")).unwrap();
    assert!(held.contains("target_kl = 0.5") && held.contains("eval_every_env_steps = 400"), "{held}");
    let scratch = std::fs::read_to_string(out.join("scratch.toml")).unwrap();
    assert!(scratch.contains("entropy_bonus = 0.001"), "{scratch}");
    // Each run evaluated before training, every 400 env steps and at the end.
    for run in ["scratch-seed0", "held-seed1"] {
        let table = std::fs::read_to_string(out.join(run).join("eval.csv")).unwrap();
        assert!(table.lines().count() >= 5, "{run}: {table}");
        assert!(table.lines().nth(1).unwrap().starts_with("0,0,2,"), "{run}: {table}");
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for needle in [
        "the held arm wins if its AUC interval excludes 0",
        "AUC of eval success (IQM)",
        "## Against the baseline (scratch)",
        "| held | ",
        "| held | 1 | ",
        "## The ordering held > scratch",
        "| held > scratch | ",
        "## Chance lines",
        "| ball-gtt-proprio@2.0.0 | ",
        // The final return against the baseline, for a rule that reads it where nothing succeeds.
        "| arm | final eval return difference (bootstrap) |",
        "final eval return (last 3) (IQM)",
        // The untrained policy's evaluation, for a "baseline that learns" check.
        "eval return at 0 env steps (IQM)",
    ] {
        assert!(md.contains(needle), "summary.md lacks {needle:?}:\n{md}");
    }
    // The chance line is the default alone on the runs' own evaluation episodes (2, seed as theirs).
    let chance: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("chance.json")).unwrap()).unwrap();
    assert_eq!(chance[0]["reference"], "ball-gtt-proprio@2.0.0");
    assert_eq!(chance[0]["episodes"], 2);
    assert!(chance[0]["mean_distance"].as_f64().unwrap() > 0.0, "the walking default walks: {chance}");
    assert!(results.join("chance.json").exists(), "the chance line is kept with the results");
    assert_eq!(&std::fs::read(out.join("eval.png")).unwrap()[1..4], b"PNG");
    // What a comparison keeps: per-run tables, specs and summary; figures under their name.
    for kept in ["summary.md", "held.toml", "held-seed0/eval.csv", "held-seed0/metrics.csv", "scratch-seed1/run.json"] {
        assert!(results.join(kept).exists(), "results lacks {kept}");
    }
    assert!(!results.join("held-seed0/checkpoint.bin").exists(), "never checkpoints");
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(results.join("scratch-seed1/run.json")).unwrap()).unwrap();
    assert_eq!(run["provenance"]["learner"], "svg0", "a run says which learner made it");
    // The policy's σ over training (from H(π)): a column of the arm table and a figure.
    assert!(md.contains("final policy σ (from H(π)) (IQM)"), "{md}");
    assert_eq!(&std::fs::read(out.join("sigma.png")).unwrap()[1..4], b"PNG");
    assert!(figures.join("cmp-eval.png").exists() && figures.join("cmp-training.svg").exists());
    // A fresh checkout has the kept results but no run folders: the finished runs are restored
    // from them, not trained again, and the report is the same.
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
    let args = ["compare", spec.to_str().unwrap(), "--steps", "1200", "--out", out.to_str().unwrap()];
    let (code, stdout, err) = infoasym(&[&args[..], &["--results", results.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(stdout.contains("restored 4 finished run(s)") && !stdout.contains("== "), "{stdout}");
    assert_eq!(std::fs::read_to_string(out.join("summary.md")).unwrap(), summary);

    // A misspelt override is refused before anything trains, naming the variant and the field.
    std::fs::write(
        &spec,
        format!(
            "experiment = \"{root}/tasks/experiments/ball_shaped_small.toml\"\nseeds = [0]\nthreshold = 1.0\n\
             [[variant]]\nname = \"typo\"\nagent = {{ target_kll = 0.5 }}\n"
        ),
    )
    .unwrap();
    let bad_out = dir.path().join("bad");
    let (code, _, err) = infoasym(&["compare", spec.to_str().unwrap(), "--out", bad_out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("typo") && err.contains("target_kll"), "{err}");
    assert!(!bad_out.join("typo-seed0").exists());
}

#[test]
fn a_comparison_is_checked_whole_before_anything_trains() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("cmp.toml");
    // Two good variants first, then a default that does not exist and one for another walker.
    std::fs::write(
        &spec,
        format!(
            "experiment = \"{root}/tasks/experiments/ball_shaped_small.toml\"\nseeds = [0]\nthreshold = 1.0\n\
             [[variant]]\nname = \"baseline\"\nregularization = \"entropy_bonus\"\n\
             [[variant]]\nname = \"learned\"\n\
             [[variant]]\nname = \"nobody\"\ndefault = \"nobody@^1\"\ndefault_mode = \"frozen\"\n\
             [[variant]]\nname = \"wrong-walker\"\ndefault = \"quadruped-gtt-proprio@^2\"\ndefault_mode = \"frozen\"\n"
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let (code, stdout, err) =
        infoasym(&["compare", spec.to_str().unwrap(), "--steps", "400", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{stdout}{err}");
    assert!(err.contains("2 problem(s), nothing trained"), "{err}");
    assert!(err.contains("variant nobody:") && err.contains("nobody"), "{err}");
    assert!(err.contains("variant wrong-walker:") && err.contains("quadruped"), "{err}");
    for run in ["baseline-seed0", "learned-seed0", "nobody-seed0", "wrong-walker-seed0"] {
        assert!(!out.join(run).exists(), "{run} was created before the comparison was refused");
    }
    // Overrides are checked for every variant too, all reported at once.
    std::fs::write(
        &spec,
        format!(
            "experiment = \"{root}/tasks/experiments/ball_shaped_small.toml\"\nseeds = [0]\nthreshold = 1.0\n\
             [[variant]]\nname = \"a\"\nagent = {{ batch_size = 0 }}\n\
             [[variant]]\nname = \"b\"\nrun = {{ eval_episodes = 3 }}\n"
        ),
    )
    .unwrap();
    let (code, _, err) = infoasym(&["compare", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("variant a: agent.batch_size") && err.contains("variant b: run.eval_episodes"), "{err}");
}

#[test]
fn a_variant_name_that_would_leave_the_output_folder_is_refused() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("cmp.toml");
    std::fs::write(
        &spec,
        format!(
            "experiment = \"{root}/tasks/experiments/ball_shaped_small.toml\"\nseeds = [0]\nthreshold = 1.0\n\
             [[variant]]\nname = \"../../escape\"\n"
        ),
    )
    .unwrap();
    let out = dir.path().join("a").join("b").join("out");
    let (code, _, err) =
        infoasym(&["compare", spec.to_str().unwrap(), "--steps", "400", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("variant name `../../escape`"), "{err}");
    assert!(!dir.path().join("a").join("escape-seed0").exists() && !out.exists());
}

#[test]
fn an_io_error_names_its_cause_once() {
    // The path, then the operating system's reason, once (not "…: No such file or directory
    // (os error 2): No such file or directory (os error 2)").
    let (code, _, err) = infoasym(&["eval", "/nonexistent/run-folder"]);
    assert_ne!(code, 0);
    assert!(err.contains("/nonexistent/run-folder"), "{err}");
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("no/such/folder/replay.html");
    let (code, _, err) = infoasym(&[
        "zoo",
        "behaviour",
        "ball-gtt-proprio@2.0.0",
        "--episodes",
        "1",
        "--html",
        page.to_str().unwrap(),
        "--registry",
        &format!("{}/zoo", env!("CARGO_MANIFEST_DIR")),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("replay.html"), "{err}");
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
}

#[test]
fn distil_names_the_flag_that_leaves_nothing_to_distil() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, _, err) = infoasym(&[
        "distil",
        "/nonexistent/teacher",
        "--info",
        "proprio",
        "--out",
        out.to_str().unwrap(),
        "--episodes",
        "0",
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("--episodes must be at least 1"), "{err}");
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn zoo_verify_fails_a_release_folder_that_lost_its_card() {
    let dir = tempfile::tempdir().unwrap();
    let zoo = dir.path().join("zoo");
    let copy = std::process::Command::new("cp")
        .args(["-r", &format!("{}/zoo", env!("CARGO_MANIFEST_DIR")), zoo.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(copy.success());
    let (code, out, err) = infoasym(&["zoo", "verify", "--all", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(code, 0, "the shipped zoo verifies: {out}{err}");
    assert!(out.contains("card ok") && !out.contains("CARD"), "{out}");
    std::fs::remove_file(zoo.join("ball-gtt-proprio/2.0.0/README.md")).unwrap();
    let (code, out, err) = infoasym(&["zoo", "verify", "--all", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}{err}");
    let line = out.lines().find(|l| l.starts_with("ball-gtt-proprio@2.0.0")).unwrap();
    assert!(line.contains("CARD MISSING"), "{line}");
    assert!(err.contains("1 release(s) failed verification"), "{err}");
}
