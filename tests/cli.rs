//! The one binary, end to end: environments, oracle, bad input, exit codes.

#![allow(clippy::unwrap_used)]

mod common;

use common::infoasym;

#[test]
fn env_list_reports_every_walker_task_and_group() {
    let (code, out, _) = infoasym(&["env", "list", "--json"]);
    assert_eq!(code, 0);
    let list: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = list.as_array().unwrap();
    assert_eq!(rows.len(), 18, "3 walkers × 6 tasks");
    let quad = rows.iter().find(|r| r["walker"] == "quadruped" && r["task"] == "move_box_to_k_targets").unwrap();
    let groups: Vec<&str> = quad["groups"].as_array().unwrap().iter().map(|g| g["group"].as_str().unwrap()).collect();
    assert_eq!(groups, ["proprio", "task", "box", "global"]);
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
