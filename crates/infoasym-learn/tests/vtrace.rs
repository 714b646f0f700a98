//! The V-trace actor-critic learns, with small seeded budgets: a recurrent agent solves a task
//! that needs the frame and memory; a vector default learns the marginal of the agent's
//! actions; a seed gives the same run twice; bad configurations are refused by name.

use infoasym_learn::LearnError;
use infoasym_learn::run::budget::RunBudget;
use infoasym_learn::run::log::LogTable;
use infoasym_learn::testing::{CueMemory, PointGoal};
use infoasym_learn::vtrace::actor::{Actors, AgentPolicy, Continuous, Discrete, FinishedEpisode};
use infoasym_learn::vtrace::builder::{Built, build};
use infoasym_learn::vtrace::config::{DefaultConfig, DefaultKind, VtraceConfig};
use infoasym_learn::vtrace::trainer::{
    ProbsRow, TrainControl, VtraceMetricsRow, VtraceRun, VtraceSummary, train, train_with,
};
use infoasym_spec::{ImageEncoderArch, ObsGroup};

fn config(kind: DefaultKind, info: Vec<ObsGroup>) -> VtraceConfig {
    VtraceConfig {
        unroll: 8,
        batch: 8,
        discount: 0.9,
        alpha: 0.01,
        lr: 2e-3,
        lr_default: 2e-3,
        policy_info: vec![ObsGroup::EgocentricCamera, ObsGroup::PreviousAction],
        encoder: ImageEncoderArch { channels: vec![4], blocks: 0, features: 16 },
        lstm_hidden: 32,
        default: DefaultConfig { kind, info, hidden: 16 },
        ..VtraceConfig::default()
    }
}

fn run(cfg: VtraceConfig, steps: u64, seed: u64) -> (VtraceSummary, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("tempdir");
    let make = || Ok::<_, LearnError>(Discrete(CueMemory::new(4, 3)));
    let spec = VtraceRun {
        config: cfg,
        seed,
        budget: RunBudget { env_steps: steps, eval_every: steps / 4, eval_episodes: 8, checkpoint_every: 0 },
        loaded_default: None,
    };
    let summary = train(&make, &spec, dir.path(), &mut |_| {}).expect("train");
    (summary, dir)
}

#[test]
fn a_recurrent_agent_learns_to_remember_the_cue() {
    let (summary, _dir) = run(config(DefaultKind::Uniform, vec![]), 12_000, 1);
    let first = summary.evals.first().expect("evals").mean_return;
    let last = summary.evals.last().expect("evals").mean_return;
    eprintln!("evals: {:?}", summary.evals.iter().map(|e| e.mean_return).collect::<Vec<_>>());
    // A random agent scores (1/3 − 1/3) = 0 on average; remembering the cue scores 1.
    assert!(first < 0.4, "the untrained agent already scores {first}");
    assert!(last > 0.8, "the agent did not learn to remember the cue: {last}");
}

#[test]
fn a_vector_default_learns_the_agents_marginal_and_a_seed_repeats() {
    let (a, dir) = run(config(DefaultKind::Vector, vec![]), 6_000, 3);
    let probs: Vec<ProbsRow> = LogTable::read(&dir.path().join("probs.csv"), "probs").expect("probs");
    let last: Vec<f32> = probs.iter().rfind(|r| r.network == "default").expect("default rows").values();
    // The agent stops waiting (action 2 pays nothing and only the last step matters, so it
    // drifts away from it): π0 must follow, moving off uniform. Measured (seed 3, 6k env steps):
    // P(wait) 1/3 → 0.251; asserted: down by more than 0.05, a sum to 1 kept.
    eprintln!("vector default's last probabilities: {last:?}");
    assert!((last.iter().sum::<f32>() - 1.0).abs() < 1e-4);
    assert!(last[2] < 1.0 / 3.0 - 0.05, "the vector default did not follow the agent off waiting: {last:?}");
    let (b, _) = run(config(DefaultKind::Vector, vec![]), 6_000, 3);
    assert_eq!(a.evals, b.evals, "same seed, same run");
    assert_eq!(a.final_train_return.map(f32::to_bits), b.final_train_return.map(f32::to_bits));
}

#[test]
fn feed_forward_and_lstm_defaults_train_on_their_information_sets() {
    for (kind, info) in [
        (DefaultKind::FeedForward, vec![ObsGroup::EgocentricCamera, ObsGroup::PreviousAction]),
        (DefaultKind::Lstm, vec![ObsGroup::PreviousAction]),
    ] {
        let (s, dir) = run(config(kind, info), 2_000, 5);
        let kl = metric(&dir, |r| r.mean_kl);
        eprintln!("{kind:?}: KL {kl:?}");
        assert!(kl.iter().all(|k| k.is_finite() && *k >= -1e-5), "{kind:?}: {kl:?}");
        assert!(s.updates > 0);
        // π0 is distilled towards the agent: KL[π ‖ π0] falls. Measured (seed 5, 2k env steps):
        // feed-forward 0.0068 → 0.00038, LSTM 0.0070 → 0.0018; asserted: to under a third.
        let (first, last) = (kl[0], kl[kl.len() - 1]);
        assert!(last < first / 3.0, "{kind:?}: the default did not learn to follow the agent: KL {first} → {last}");
    }
}

/// A column of a run's `metrics.csv`.
fn metric(dir: &tempfile::TempDir, column: fn(&VtraceMetricsRow) -> f32) -> Vec<f32> {
    let rows: Vec<VtraceMetricsRow> = LogTable::read(&dir.path().join("metrics.csv"), "metrics").expect("metrics");
    rows.iter().map(column).collect()
}

#[test]
fn replayed_batches_engage_the_off_policy_correction_and_the_agent_still_learns() {
    // Each batch is learned from three times (the later updates on a batch an older policy
    // acted): its importance weights leave 1 on both sides and ρ̄ = 1 clips the upper side.
    let replayed = VtraceConfig { updates_per_batch: 3, ..config(DefaultKind::Uniform, vec![]) };
    let (summary, dir) = run(replayed, 12_000, 1);
    let (clipped, below) = (metric(&dir, |r| r.clipped_rho), metric(&dir, |r| r.rho_below_one));
    let most = |v: &[f32]| v.iter().copied().fold(0.0f32, f32::max);
    eprintln!("clipped ρ up to {}, ρ < 1 up to {}", most(&clipped), most(&below));
    assert!(clipped.iter().filter(|&&c| c > 0.0).count() > clipped.len() / 4, "ρ̄ rarely clipped: {clipped:?}");
    assert!(below.iter().filter(|&&c| c > 0.0).count() > below.len() / 4, "ρ rarely below 1: {below:?}");
    // On-policy, the weights stay at 1 (actor and learner compute the same log-probabilities).
    let (_, on_policy) = run(config(DefaultKind::Uniform, vec![]), 2_000, 1);
    assert!(metric(&on_policy, |r| r.clipped_rho).iter().all(|&c| c == 0.0));
    assert!(metric(&on_policy, |r| r.rho_below_one).iter().all(|&c| c == 0.0));
    let last = summary.evals.last().expect("evals").mean_return;
    assert!(last > 0.8, "with replayed batches the agent did not learn to remember the cue: {last}");
}

#[test]
fn bad_configurations_are_refused_by_name() {
    let mut c = config(DefaultKind::Vector, vec![ObsGroup::PreviousAction]);
    let err = c.validate().unwrap_err();
    assert!(err.contains("agent.default.info"), "{err}");
    c = config(DefaultKind::Lstm, vec![]);
    assert!(c.validate().unwrap_err().contains("agent.default.info"));
    c = config(DefaultKind::Uniform, vec![]);
    c.unroll = 0;
    assert!(c.validate().unwrap_err().contains("agent.unroll"));
    c = VtraceConfig { target_kl: Some(-1.0), ..config(DefaultKind::Uniform, vec![]) };
    assert!(c.validate().unwrap_err().contains("agent.target_kl"));
    c = VtraceConfig { target_kl: Some(0.1), alpha: 0.0, ..config(DefaultKind::Uniform, vec![]) };
    assert!(c.validate().unwrap_err().contains("agent.alpha"));
    // A group the environment does not have is refused when the run starts.
    let dir = tempfile::tempdir().expect("tempdir");
    let make = || Ok::<_, LearnError>(Discrete(CueMemory::new(4, 3)));
    let spec = VtraceRun {
        config: config(DefaultKind::FeedForward, vec![ObsGroup::Proprio]),
        seed: 0,
        budget: RunBudget { env_steps: 100, eval_every: 100, eval_episodes: 2, checkpoint_every: 0 },
        loaded_default: None,
    };
    let err = train(&make, &spec, dir.path(), &mut |_| {}).expect_err("refused").to_string();
    assert!(err.contains("proprio"), "{err}");
}

/// The Gaussian head: the same learner on a continuous task (the point mass that must reach the
/// goal the `task` group names), with an entropy bonus (the "uniform" default of a Gaussian
/// head) and with a learned vector default (a Gaussian that reads nothing).
#[test]
fn the_gaussian_head_learns_a_continuous_task() {
    for kind in [DefaultKind::Uniform, DefaultKind::Vector] {
        let cfg = VtraceConfig {
            unroll: 10,
            batch: 8,
            discount: 0.95,
            alpha: 0.01,
            lr: 1e-3,
            lr_default: 1e-3,
            reward_clip: infoasym_learn::vtrace::config::RewardClip::None,
            policy_info: vec![ObsGroup::Proprio, ObsGroup::Task],
            lstm_hidden: 32,
            default: DefaultConfig { kind, info: vec![], hidden: 16 },
            sigma_min: 0.1,
            sigma_max: 1.0,
            ..VtraceConfig::default()
        };
        let dir = tempfile::tempdir().expect("tempdir");
        let make = || Ok::<_, LearnError>(Continuous(PointGoal::default()));
        let spec = VtraceRun {
            config: cfg,
            seed: 2,
            budget: RunBudget { env_steps: 24_000, eval_every: 6_000, eval_episodes: 8, checkpoint_every: 0 },
            loaded_default: None,
        };
        let s = train(&make, &spec, dir.path(), &mut |_| {}).expect("train");
        let evals: Vec<f32> = s.evals.iter().map(|e| e.mean_return).collect();
        eprintln!("{kind:?}: {evals:?}");
        let (first, last) = (evals[0], *evals.last().expect("evals"));
        assert!(last > first + 3.0, "{kind:?}: no improvement on the continuous task: {evals:?}");
    }
}

/// The α controller SVG(0) has, shared: with `target_kl` the dual step holds the agent's KL to
/// its default near the target. On the cue task the agent grows sure of its answer, so with a
/// constant α its KL to the uniform default climbs far above a small target; held at the target,
/// α rises to pull it back. With no target the logged α is the constant, row for row.
#[test]
fn a_target_kl_holds_the_vtrace_agents_kl_near_it() {
    let target = 0.1;
    let held = VtraceConfig { target_kl: Some(target), alpha_lr: Some(5e-2), ..config(DefaultKind::Uniform, vec![]) };
    let (_, held_dir) = run(held, 12_000, 1);
    let (_, free_dir) = run(config(DefaultKind::Uniform, vec![]), 12_000, 1);
    let late = |v: Vec<f32>| {
        let tail = &v[v.len() * 3 / 4..];
        tail.iter().sum::<f32>() / tail.len() as f32
    };
    let (kl_held, kl_free) = (late(metric(&held_dir, |r| r.mean_kl)), late(metric(&free_dir, |r| r.mean_kl)));
    let alpha_held = metric(&held_dir, |r| r.alpha);
    eprintln!(
        "late KL: held {kl_held}, constant α {kl_free}; α from {} to {}",
        alpha_held[0],
        alpha_held[alpha_held.len() - 1]
    );
    assert!(metric(&free_dir, |r| r.alpha).iter().all(|&a| a == 0.01), "a constant α is logged as itself");
    assert!(kl_free > 4.0 * target, "the constant-α agent's KL stays near the target anyway: {kl_free}");
    // Measured: held 0.120, constant α 0.785 (α rising from 0.01 to 0.70).
    assert!((kl_held - target).abs() < 0.5 * target, "held at {kl_held}, target {target}");
    assert!((kl_held - target).abs() < 0.5 * (kl_free - target), "held {kl_held} vs constant {kl_free}");
    assert!(alpha_held.iter().copied().fold(0.0f32, f32::max) > 0.02, "α never rose above its start: {alpha_held:?}");
}

/// Killed mid-run and resumed, a V-trace run is the uninterrupted one, byte for byte: logs,
/// weights and evaluations. An LSTM default (its recurrent state carried by the actors), replayed
/// batches (the replay and its RNG) and episodes cut mid-way by the kill (the environments
/// brought back by replaying their episode's actions) are all in the checkpoint.
#[test]
fn a_killed_vtrace_run_resumes_to_the_uninterrupted_run() {
    let cfg =
        VtraceConfig { updates_per_batch: 2, replay: 2, ..config(DefaultKind::Lstm, vec![ObsGroup::PreviousAction]) };
    let spec = VtraceRun {
        config: cfg,
        seed: 4,
        budget: RunBudget { env_steps: 3_000, eval_every: 1_000, eval_episodes: 4, checkpoint_every: 10 },
        loaded_default: None,
    };
    let make = || Ok::<_, LearnError>(Discrete(CueMemory::new(4, 3)));
    let whole = tempfile::tempdir().expect("tempdir");
    let a = train(&make, &spec, whole.path(), &mut |_| {}).expect("train");
    assert!(!whole.path().join("checkpoint.bin").exists(), "a finished run keeps no checkpoint");
    let split = tempfile::tempdir().expect("tempdir");
    let kill = TrainControl { resume: false, stop_after_batches: Some(25) };
    let err = train_with(&make, &spec, split.path(), kill, &mut |_| {}).expect_err("stopped");
    assert!(matches!(err, LearnError::Stopped { rounds: 25 }), "{err}");
    assert!(split.path().join("checkpoint.bin").exists());
    assert!(!split.path().join("summary.json").exists(), "a killed run is not finished");
    let resume = TrainControl { resume: true, stop_after_batches: None };
    let b = train_with(&make, &spec, split.path(), resume, &mut |_| {}).expect("resumed");
    assert_eq!((a.updates, &a.evals), (b.updates, &b.evals));
    for f in ["metrics.csv", "eval.csv", "probs.csv", "agent.safetensors", "default.safetensors"] {
        let read = |d: &tempfile::TempDir| std::fs::read(d.path().join(f)).expect(f);
        assert!(read(&whole) == read(&split), "{f} differs after the kill and resume");
    }
    // A checkpoint of another run is refused, not half-loaded.
    let other = tempfile::tempdir().expect("tempdir");
    train_with(&make, &spec, other.path(), kill, &mut |_| {}).expect_err("stopped");
    let changed = VtraceRun { seed: 5, ..spec };
    let err = train_with(&make, &changed, other.path(), resume, &mut |_| {}).expect_err("refused");
    assert!(matches!(err, LearnError::ResumeMismatch { .. }), "{err}");
}

#[test]
fn the_evaluation_loop_plays_each_environments_first_episode_as_training_unrolls_would() {
    // `play_first_episodes` (held-out evaluation, and a release's evaluation) samples as
    // `unroll` (training) does: from the same seed, the first episode of every environment is
    // the same, return, length and successes.
    let cfg = config(DefaultKind::Uniform, vec![]);
    let envs = |n: usize| (0..n).map(|_| Discrete(CueMemory::new(4, 3))).collect::<Vec<_>>();
    let Built { learner, head, policy_selector, default_selector, .. } = build(&cfg, envs(1), 5, None).expect("build");
    let agent = learner.agent();
    let actors =
        || Actors::new(envs(6), head, 77, agent.hidden(), None, policy_selector.clone(), default_selector.clone());
    let mut training = actors();
    let mut firsts: Vec<Option<FinishedEpisode>> = vec![None; 6];
    while firsts.iter().any(Option::is_none) {
        let (_, done) = training.unroll(&agent, None, 7).expect("unroll");
        for e in done {
            firsts[e.env].get_or_insert(e);
        }
    }
    let firsts: Vec<FinishedEpisode> = firsts.into_iter().flatten().collect();
    let mut policy = AgentPolicy::new(&agent, policy_selector.clone(), 6);
    let played = actors().play_first_episodes(&mut policy, 100_000).expect("play");
    assert_eq!(played, firsts);
    assert!(played.iter().all(|e| e.length > 0));
    // Too few steps to finish: only the episodes that ended are returned.
    let mut policy = AgentPolicy::new(&agent, policy_selector.clone(), 6);
    assert!(actors().play_first_episodes(&mut policy, 1).expect("play").len() < 6);
}

#[test]
fn tables_and_summaries_kept_before_later_columns_still_read() {
    // The first committed V-trace tables predate `rho_below_one` and `alpha`: they read as NaN,
    // every other column must be there.
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("metrics.csv");
    std::fs::write(
        &path,
        "env_steps,updates,train_return,train_episodes,pg_loss,value_loss,mean_kl,policy_entropy,default_entropy,clipped_rho,mean_target\n320,10,NaN,0,0.1,0.2,0.0,2.1,2.2,0.0,0.5\n",
    )
    .expect("write");
    let rows: Vec<VtraceMetricsRow> = LogTable::read(&path, "metrics").expect("an old table reads");
    assert_eq!((rows[0].env_steps, rows[0].default_entropy), (320, 2.2));
    assert!(rows[0].rho_below_one.is_nan() && rows[0].alpha.is_nan() && rows[0].train_return.is_nan());
    // A run's budget is flattened: a summary written before `RunBudget` existed reads back.
    let mut run = serde_json::to_value(VtraceRun {
        config: config(DefaultKind::Vector, vec![]),
        seed: 3,
        budget: RunBudget { env_steps: 640, eval_every: 320, eval_episodes: 4, checkpoint_every: 7 },
        loaded_default: None,
    })
    .expect("json");
    assert_eq!(run["env_steps"], 640, "the budget's keys stay at the top level: {run}");
    run.as_object_mut().expect("object").remove("checkpoint_every");
    let back: VtraceRun = serde_json::from_value(run).expect("reads");
    assert_eq!(back.budget, RunBudget { env_steps: 640, eval_every: 320, eval_episodes: 4, checkpoint_every: 100 });
}
