//! The V-trace actor-critic learns, with small seeded budgets: a recurrent agent solves a task
//! that needs the frame and memory; a vector default learns the marginal of the agent's
//! actions; a seed gives the same run twice; bad configurations are refused by name.

use infoasym_learn::LearnError;
use infoasym_learn::impala::config::{DefaultConfig, DefaultKind, ImpalaConfig};
use infoasym_learn::impala::trainer::{ImpalaRun, ImpalaSummary, train};
use infoasym_learn::testing::CueMemory;
use infoasym_spec::{ImageEncoderArch, ObsGroup};

fn config(kind: DefaultKind, info: Vec<ObsGroup>) -> ImpalaConfig {
    ImpalaConfig {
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
        ..ImpalaConfig::default()
    }
}

fn run(cfg: ImpalaConfig, steps: u64, seed: u64) -> (ImpalaSummary, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("tempdir");
    let make = || Ok::<_, LearnError>(CueMemory::new(4, 3));
    let spec = ImpalaRun { config: cfg, seed, env_steps: steps, eval_every: steps / 4, eval_episodes: 8 };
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
    let probs = std::fs::read_to_string(dir.path().join("probs.csv")).expect("probs");
    let last: Vec<f32> = probs
        .lines()
        .rfind(|l| l.contains(",default,"))
        .expect("default rows")
        .rsplit(',')
        .next()
        .expect("probs")
        .split(' ')
        .map(|v| v.parse().expect("number"))
        .collect();
    // The agent stops waiting (action 2 pays nothing and only at the last step matters, so
    // it drifts) — what is asserted is that π0 moved off uniform towards 0 and 1, which the
    // agent needs at the last step, and still sums to 1.
    assert!((last.iter().sum::<f32>() - 1.0).abs() < 1e-4);
    assert!(last[0] + last[1] > 0.7, "the vector default did not follow the agent: {last:?}");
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
        let metrics = std::fs::read_to_string(dir.path().join("metrics.csv")).expect("metrics");
        let kl: Vec<f32> =
            metrics.lines().skip(1).map(|l| l.split(',').nth(6).expect("kl").parse().expect("f32")).collect();
        assert!(kl.iter().all(|k| k.is_finite() && *k >= -1e-5), "{kind:?}: {kl:?}");
        assert!(s.updates > 0);
    }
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
    // A group the environment does not have is refused when the run starts.
    let dir = tempfile::tempdir().expect("tempdir");
    let make = || Ok::<_, LearnError>(CueMemory::new(4, 3));
    let spec = ImpalaRun {
        config: config(DefaultKind::FeedForward, vec![ObsGroup::Proprio]),
        seed: 0,
        env_steps: 100,
        eval_every: 100,
        eval_episodes: 2,
    };
    let err = train(&make, &spec, dir.path(), &mut |_| {}).expect_err("refused").to_string();
    assert!(err.contains("proprio"), "{err}");
}
