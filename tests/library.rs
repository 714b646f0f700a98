//! The pipeline as a library user calls it: comparison specs are checked on load, and a train
//! job applies its overrides and resolves its default before anything is written.

#![allow(clippy::unwrap_used)]

use infoasym::comparison::ComparisonSpec;
use infoasym::learn::DefaultMode;
use infoasym::pipeline::TrainJob;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn comparison(variants: &str) -> anyhow::Result<ComparisonSpec> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cmp.toml");
    let text = format!(
        "experiment = \"{ROOT}/tasks/experiments/ball_shaped_small.toml\"\nseeds = [0]\nthreshold = 1.0\n{variants}"
    );
    std::fs::write(&path, text).unwrap();
    ComparisonSpec::load(&path)
}

#[test]
fn a_comparison_spec_is_checked_on_load() {
    let ok = comparison(
        "[[variant]]\nname = \"a\"\n[[variant]]\nname = \"b\"\ndefault = \"ball-gtt-proprio@^2\"\ndefault_mode = \"frozen\"\n",
    )
    .unwrap();
    assert_eq!(ok.variants[1].default_mode, Some(DefaultMode::Frozen));

    let twice = comparison("[[variant]]\nname = \"a\"\n[[variant]]\nname = \"a\"\n").unwrap_err();
    assert!(format!("{twice:#}").contains("used twice"), "{twice:#}");
    let no_mode = comparison("[[variant]]\nname = \"a\"\ndefault = \"ball-gtt-proprio@^2\"\n").unwrap_err();
    assert!(format!("{no_mode:#}").contains("go together"), "{no_mode:#}");
    let bad_mode = comparison("[[variant]]\nname = \"a\"\ndefault_mode = \"thawed\"\n").unwrap_err();
    assert!(format!("{bad_mode:#}").contains("thawed"), "{bad_mode:#}");
}

#[test]
fn a_comparison_plan_lists_every_run_and_writes_each_variant_spec() {
    let spec = ComparisonSpec::load(format!("{ROOT}/tasks/experiments/compare_ball_transfer.toml").as_ref()).unwrap();
    let out = tempfile::tempdir().unwrap();
    let jobs = spec.plan(out.path(), Some(500), &format!("{ROOT}/zoo")).unwrap();
    assert_eq!(jobs.len(), spec.variants.len() * spec.seeds.len());
    // The variant's file carries its default and mode, so the job needs no flags.
    let frozen = jobs.iter().find(|j| j.out.as_ref().unwrap().ends_with("gtt-proprio-frozen-seed1")).unwrap();
    assert_eq!((frozen.default.as_deref(), frozen.default_mode), (None, None));
    let prepared = frozen.prepare().unwrap();
    assert_eq!(prepared.resolved.experiment.agent.default_mode, DefaultMode::Frozen);
    assert_eq!(prepared.resolved.experiment.run.seed, 1);
    assert_eq!(prepared.resolved.experiment.run.total_env_steps, 500);
    assert!(prepared.default.as_ref().unwrap().1.contains("ball-gtt-proprio@2"), "lock names the release");
}

#[test]
fn a_train_job_refuses_a_default_that_does_not_fit_before_writing_anything() {
    let out = tempfile::tempdir().unwrap();
    let run_dir = out.path().join("run");
    let job = TrainJob {
        out: Some(run_dir.clone()),
        default: Some("quadruped-mb-box@^1".into()),
        default_mode: Some(DefaultMode::Frozen),
        registry: format!("{ROOT}/zoo"),
        ..TrainJob::new(format!("{ROOT}/tasks/experiments/ball_shaped_small.toml"))
    };
    let err = job.prepare().err().expect("a quadruped default on the ball is refused");
    assert!(format!("{err:#}").contains("quadruped"), "{err:#}");
    assert!(!run_dir.exists());
}

#[test]
fn a_run_records_the_commit_its_code_was_built_from() {
    let out = tempfile::tempdir().unwrap();
    let job = TrainJob {
        out: Some(out.path().to_path_buf()),
        steps: Some(200),
        registry: format!("{ROOT}/zoo"),
        ..TrainJob::new(format!("{ROOT}/tasks/experiments/ball_shaped_small.toml"))
    };
    job.prepare().unwrap().train(None).unwrap();
    let info = infoasym::learn::run_folder::read_run_info(out.path()).unwrap();
    let build = infoasym::provenance::BUILD_COMMIT;
    assert_eq!(info.provenance["git_commit"], build);
    let head = std::process::Command::new("git").args(["rev-parse", "HEAD"]).current_dir(ROOT).output().unwrap();
    if head.status.success() {
        // This test binary was built from this checkout, so both name the same commit.
        assert_eq!(String::from_utf8_lossy(&head.stdout).trim(), build);
        assert_eq!(info.provenance["checkout_commit"], build);
    }
}

#[test]
fn every_committed_experiment_and_comparison_prepares() {
    // What a user runs from `tasks/experiments/` must load, validate and resolve its defaults
    // against the shipped zoo (a renamed release or a stale field would otherwise surface only
    // after minutes of someone else's training).
    let mut experiments = 0;
    let mut comparisons = 0;
    for entry in std::fs::read_dir(format!("{ROOT}/tasks/experiments")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let table: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if table.contains_key("experiment") {
            let spec = ComparisonSpec::load(&path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            let out = tempfile::tempdir().unwrap();
            let jobs = spec.plan(out.path(), Some(100), &format!("{ROOT}/zoo")).unwrap();
            assert_eq!(jobs.len(), spec.variants.len() * spec.seeds.len(), "{}", path.display());
            for job in jobs.iter().step_by(spec.seeds.len()) {
                job.prepare().unwrap_or_else(|e| panic!("{}: {:?}: {e:#}", path.display(), job.out));
            }
            comparisons += 1;
        } else {
            let job = TrainJob { registry: format!("{ROOT}/zoo"), ..TrainJob::new(path.clone()) };
            job.prepare().unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            experiments += 1;
        }
    }
    assert!(experiments >= 10 && comparisons >= 4, "{experiments} experiments, {comparisons} comparisons");
}
