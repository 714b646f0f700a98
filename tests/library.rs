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
    assert!(format!("{no_mode:#}").contains("needs `default_mode"), "{no_mode:#}");
    // A loading mode without a reference is no longer refused on load: the base experiment's
    // `default` may supply it (checked when the plan resolves the variant).
    assert!(comparison("[[variant]]\nname = \"a\"\ndefault_mode = \"frozen\"\n").is_ok());
    let bad_mode = comparison("[[variant]]\nname = \"a\"\ndefault_mode = \"thawed\"\n").unwrap_err();
    assert!(format!("{bad_mode:#}").contains("thawed"), "{bad_mode:#}");
    // The ordering under test names variants, at least two of them (`ordering` is a top-level
    // key, so it goes before the first [[variant]] table).
    let stray =
        comparison("ordering = [\"a\", \"c\"]\n[[variant]]\nname = \"a\"\n[[variant]]\nname = \"b\"\n").unwrap_err();
    assert!(format!("{stray:#}").contains("ordering names \"c\""), "{stray:#}");
    let lonely = comparison("ordering = [\"a\"]\n[[variant]]\nname = \"a\"\n").unwrap_err();
    assert!(format!("{lonely:#}").contains("at least two"), "{lonely:#}");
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
    let info = infoasym::learn::run::folder::read_run_info(out.path()).unwrap();
    let build = infoasym::provenance::BUILD_COMMIT;
    assert_eq!(info.provenance["git_commit"], build);
    let head = std::process::Command::new("git").args(["rev-parse", "HEAD"]).current_dir(ROOT).output().unwrap();
    if head.status.success() {
        // This test binary was built from this checkout, so both name the same commit.
        assert_eq!(String::from_utf8_lossy(&head.stdout).trim(), build);
        assert_eq!(info.provenance["checkout_commit"], build);
    }
}

/// Every `.toml` under `dir`, in every subfolder, sorted.
fn toml_files_under(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(toml_files_under(&path));
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
    out.sort();
    out
}

#[test]
fn every_committed_experiment_and_comparison_prepares() {
    // What a user runs from `tasks/experiments/` (every subfolder: the transfer protocol, vision,
    // V-trace) must load, validate and resolve its defaults against the shipped zoo with the
    // parser of the learner it is for (a renamed release or a stale field would otherwise surface
    // only after minutes of someone else's training).
    let root = std::path::Path::new(ROOT).join("tasks/experiments");
    let (mut experiments, mut comparisons, mut vtrace) = (0, 0, 0);
    let mut folders = std::collections::BTreeSet::new();
    for path in toml_files_under(&root) {
        let text = std::fs::read_to_string(&path).unwrap();
        let table: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if table.contains_key("experiment") {
            let spec = ComparisonSpec::load(&path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            let out = tempfile::tempdir().unwrap();
            let jobs = spec
                .plan(out.path(), Some(100), &format!("{ROOT}/zoo"))
                .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            assert_eq!(jobs.len(), spec.variants.len() * spec.seeds.len(), "{}", path.display());
            for job in jobs.iter().step_by(spec.seeds.len()) {
                job.prepare().unwrap_or_else(|e| panic!("{}: {:?}: {e:#}", path.display(), job.out));
            }
            comparisons += 1;
        } else if table.contains_key("arms") {
            // The V-trace learner's experiments: every arm resolves (its zoo default included).
            let exp = infoasym::vtrace_experiment::LoadedExperiment::load(&path)
                .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            for arm in exp.spec.arms.keys() {
                exp.run(arm, exp.spec.seeds[0]).unwrap_or_else(|e| panic!("{}: arm {arm}: {e:#}", path.display()));
            }
            vtrace += 1;
        } else {
            let job = TrainJob { registry: format!("{ROOT}/zoo"), ..TrainJob::new(path.clone()) };
            job.prepare().unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
            experiments += 1;
        }
        folders.insert(path.parent().unwrap().strip_prefix(&root).unwrap().to_path_buf());
    }
    assert!(experiments >= 10 && comparisons >= 4 && vtrace >= 2, "{experiments} / {comparisons} / {vtrace}");
    for sub in ["", "transfer", "vision", "vtrace"] {
        assert!(folders.contains(std::path::Path::new(sub)), "nothing loaded from tasks/experiments/{sub}");
    }
}

#[test]
fn a_comparison_carries_its_experiments_top_level_default_into_every_variant_that_loads_one() {
    // The spec shape of tasks/experiments/quadruped_box_teacher_progress.toml: `default = …` at
    // the experiment's top level, `default_mode = "frozen"` in its [agent]; the variants set
    // neither, or only the mode, or are a baseline that loads nothing.
    let dir = tempfile::tempdir().unwrap();
    // That file, with its task path made absolute and α constant (a baseline variant cannot
    // carry its target KL, which needs a default).
    let base = std::fs::read_to_string(format!("{ROOT}/tasks/experiments/quadruped_box_teacher_progress.toml"))
        .unwrap()
        .replace("task = \"../", &format!("task = \"{ROOT}/tasks/experiments/../"))
        .replace("target_kl = 0.25\n", "")
        .replace("alpha_lr = 1e-3\n", "");
    assert!(base.contains("\ndefault = \"quadruped-gtt-proprio@2.0.0\"") && base.contains("default_mode = \"frozen\""));
    std::fs::write(dir.path().join("teacher.toml"), base).unwrap();
    let cmp = dir.path().join("carry.toml");
    std::fs::write(
        &cmp,
        "experiment = \"teacher.toml\"\nseeds = [0]\nthreshold = 1.0\n\
         [[variant]]\nname = \"as-is\"\n\
         [[variant]]\nname = \"mode-only\"\ndefault_mode = \"frozen\"\nagent = { target_kl = 0.5 }\n\
         [[variant]]\nname = \"baseline\"\nregularization = \"entropy_bonus\"\n",
    )
    .unwrap();
    let spec = ComparisonSpec::load(&cmp).unwrap();
    let out = dir.path().join("out");
    let jobs = spec.plan(&out, Some(100), &format!("{ROOT}/zoo")).unwrap();
    spec.check(&jobs).unwrap();
    let written = |name: &str| -> toml::Table {
        toml::from_str(&std::fs::read_to_string(out.join(format!("{name}.toml"))).unwrap()).unwrap()
    };
    for name in ["as-is", "mode-only"] {
        assert_eq!(
            written(name).get("default").and_then(|v| v.as_str()),
            Some("quadruped-gtt-proprio@2.0.0"),
            "variant {name} must regularise towards the experiment's default"
        );
    }
    assert!(written("baseline").get("default").is_none(), "the entropy baseline loads no default");
    // A loading mode with no default anywhere is refused before anything trains, naming the fix.
    let bare = dir.path().join("bare.toml");
    std::fs::write(
        &bare,
        format!(
            "experiment = \"{ROOT}/tasks/experiments/transfer/e_base_move_box_2.toml\"\nseeds = [0]\nthreshold = 1.0\n\
             [[variant]]\nname = \"frozen-nothing\"\ndefault_mode = \"frozen\"\n"
        ),
    )
    .unwrap();
    let err = ComparisonSpec::load(&bare).unwrap().plan(&dir.path().join("out2"), None, "zoo").unwrap_err();
    let msg = format!("{err:#}");
    assert!(msg.contains("frozen-nothing") && msg.contains("needs a pretrained default"), "{msg}");
    assert!(!dir.path().join("out2").exists(), "nothing is written for a refused comparison");
}

#[test]
fn a_widened_fine_tuned_default_reads_the_box_and_acts_as_released_until_it_is_trained() {
    use infoasym::envs::PhysicsEnv;
    use infoasym::learn::acting::Actor;
    use infoasym::spec::{Env, ObsGroup};
    use infoasym::zoo::{LocalZoo, Reference};
    let dir = tempfile::tempdir().unwrap();
    let exp = dir.path().join("widen.toml");
    let held = |freeze: u64| {
        format!(
            "task = \"{ROOT}/tasks/jumping_ball/move_box_to_k_targets.toml\"\ndefault = \"ball-gtt-proprio@^2\"\n\
             [agent]\ndefault_mode = \"finetune\"\ndefault_info = [\"proprio\", \"box\"]\nwiden_default = true\n\
             default_freeze_env_steps = {freeze}\nactor_sizes = [32]\ncritic_sizes = [32]\nbatch_size = 8\n\
             [run]\ntotal_env_steps = 600\nmin_replay = 200\n"
        )
    };
    let run = |freeze: u64, name: &str| {
        std::fs::write(&exp, held(freeze)).unwrap();
        let out = dir.path().join(name);
        let job = TrainJob { out: Some(out.clone()), registry: format!("{ROOT}/zoo"), ..TrainJob::new(exp.clone()) };
        job.prepare().unwrap().train(None).unwrap();
        out
    };
    let rel = LocalZoo::open(format!("{ROOT}/zoo")).load(&Reference::parse("ball-gtt-proprio@^2").unwrap()).unwrap();
    let (held_run, trained_run) = (run(1_000_000, "held"), run(200, "trained"));
    let spec = infoasym::envs::TaskSpec::load(format!("{ROOT}/tasks/jumping_ball/move_box_to_k_targets.toml").as_ref())
        .unwrap();
    let mut env = PhysicsEnv::new(&spec).unwrap();
    let obs_spec = env.observation_spec().clone();
    let arch = rel.manifest.architecture.policy.as_ref().unwrap();
    let released =
        Actor::from_weights(arch, &rel.weights, arch.layout.check_against(&obs_spec).unwrap(), None).unwrap();
    let (_, _, held_default) = infoasym::learn::run::folder::load_run(&held_run, &obs_spec).unwrap();
    let (info, _, trained_default) = infoasym::learn::run::folder::load_run(&trained_run, &obs_spec).unwrap();
    let groups: Vec<ObsGroup> = info.default_arch.unwrap().layout.groups.iter().map(|g| g.group).collect();
    assert_eq!(groups, [ObsGroup::Proprio, ObsGroup::Box], "the default now reads the box");
    let (held_default, trained_default) = (held_default.unwrap(), trained_default.unwrap());
    let mut moved = false;
    for seed in 0..5 {
        let obs = env.reset(seed);
        let mut shifted = obs.clone();
        let b = obs_spec.group(ObsGroup::Box).unwrap();
        shifted[b.offset..b.offset + b.dim].iter_mut().for_each(|v| *v += 1.0);
        let want = released.distribution(&[&obs]).unwrap();
        // Held for the whole run: exactly the release, whatever the box inputs say.
        assert_eq!(held_default.distribution(&[&obs]).unwrap(), want);
        assert_eq!(held_default.distribution(&[&shifted]).unwrap(), want);
        // Released after 200 env steps: the box inputs have weights now.
        moved |= trained_default.distribution(&[&shifted]).unwrap() != trained_default.distribution(&[&obs]).unwrap();
    }
    assert!(moved, "fine-tuning taught the widened default's box inputs nothing");
}
