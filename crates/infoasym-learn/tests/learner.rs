//! Learner behaviour on small, seeded budgets: distillation (eq. 4), learning, NaN handling,
//! exact resume, frozen defaults and layout checks, the KL held to a target, periodic
//! evaluation and a fine-tuned default held frozen for a while.

#![allow(clippy::unwrap_used)]

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use infoasym_learn::config::{AgentConfig, DefaultMode, Regularization, RunConfig};
use infoasym_learn::distributions::kl;
use infoasym_learn::networks::{GaussianPolicy, seeded_init, with_stable_ids};
use infoasym_learn::run::metrics::{MetricsLog, MetricsRow};
use infoasym_learn::testing::PointGoal;
use infoasym_learn::trainer::train;
use infoasym_learn::{LearnError, LoadedDefault};
use infoasym_spec::{InfoSet, PolicyArchitecture};
use rand::{Rng, SeedableRng};

mod common;
use common::{request, small_agent, small_run};

#[test]
fn distilling_a_hidden_variable_gives_the_average_policy() {
    // π(a | s, h) = N(0.5·h, 0.1) with h = ±1 hidden from π0, which sees only s. The minimiser of
    // E_h KL[π ‖ π0] over Gaussians (eq. 4 within the family) matches moments: mean 0,
    // σ² = 0.1² + 0.5² = 0.26.
    let dev = Device::flex().autodiff();
    let spec = PointGoal::default();
    let layout =
        InfoSet::parse("proprio").unwrap().resolve(infoasym_spec::Env::observation_spec(&spec)).unwrap().layout();
    let arch = PolicyArchitecture {
        layout,
        action_dim: 1,
        hidden: vec![16],
        task_encoder: 0,
        sigma_min: 0.1,
        sigma_max: 1.0,
        image_encoder: None,
    };
    let mut net = seeded_init(&dev, 1, || with_stable_ids(GaussianPolicy::new(&arch, &dev), 1));
    let mut opt = AdamConfig::new().init();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let n = 256;
    for _ in 0..600 {
        let s: Vec<f32> = (0..n * 2).map(|_| rng.random_range(-1.0..1.0)).collect();
        let h: Vec<f32> = (0..n).map(|_| if rng.random::<bool>() { 0.5 } else { -0.5 }).collect();
        let x = Tensor::<2>::from_data(TensorData::new(s, [n, 2]), &dev);
        let mu = Tensor::<2>::from_data(TensorData::new(h, [n, 1]), &dev);
        let sd = Tensor::<2>::ones([n, 1], &dev) * 0.1;
        let (m0, s0) = net.forward(x);
        let loss = kl(mu, sd, m0, s0).mean();
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = opt.step(3e-3, net, grads);
    }
    let probe = Tensor::<2>::from_data(TensorData::new(vec![0.3f32, -0.1, -0.7, 0.5], [2, 2]), &dev);
    let (m, s) = net.valid().forward(probe.inner());
    let m: Vec<f32> = m.into_data().try_to_vec().unwrap();
    let s: Vec<f32> = s.into_data().try_to_vec().unwrap();
    for (mi, si) in m.iter().zip(&s) {
        assert!(mi.abs() < 0.05, "default mean {mi} should average the hidden goals to 0");
        assert!((si - 0.26f32.sqrt()).abs() < 0.05, "default std {si} should be sqrt(0.26) = 0.51");
    }
}

#[test]
fn a_vision_policy_learns_what_only_its_camera_shows_and_a_blind_one_cannot() {
    // The goal's side is only in the image. The policy reads proprio + the image through a small
    // IMPALA ResNet; the default reads proprio only (the paper's "no vision" asymmetry). A
    // policy that reads proprio only, trained the same way, can only hedge between the goals.
    let vision_agent = AgentConfig {
        policy_info: InfoSet::parse("proprio+egocentric_camera").unwrap(),
        default_info: InfoSet::parse("proprio").unwrap(),
        encoders: [(
            infoasym_spec::ObsGroup::EgocentricCamera,
            infoasym_spec::ImageEncoderArch { channels: vec![4, 8], blocks: 1, features: 16 },
        )]
        .into(),
        // At 1e-3 (the vector tests' rate) the ResNet's features grow until the policy's head
        // saturates (σ at σ_max, means at ±1) and it never recovers; IMPALA trains at 6e-4.
        lr_actor: 3e-4,
        lr_critic: 3e-4,
        ..small_agent()
    };
    let blind_agent = AgentConfig { policy_info: InfoSet::parse("proprio").unwrap(), ..vision_agent.clone() };
    let late_return = |agent: AgentConfig| {
        let dir = tempfile::tempdir().unwrap();
        train(request(agent, small_run(6000), dir.path(), vec![PointGoal::seen()])).unwrap();
        let rows = MetricsLog::read(dir.path()).unwrap();
        let early: f32 = rows[..20].iter().map(|r| r.episode_return).sum::<f32>() / 20.0;
        let late: f32 = rows[rows.len() - 30..].iter().map(|r| r.episode_return).sum::<f32>() / 30.0;
        // The replay kept the images as bytes: a checkpoint reads back with them.
        let blob = std::fs::read(dir.path().join("checkpoint.bin")).unwrap();
        assert!(blob.windows(8).any(|w| w == infoasym_learn::replay::PIXELS), "images stored as bytes");
        (early, late)
    };
    let (early, seen) = late_return(vision_agent.clone());
    let (_, blind) = late_return(blind_agent);
    assert!(seen > early + 4.0, "the vision policy improves clearly: early {early}, late {seen}");
    assert!(seen > blind + 3.0, "seeing the goal beats hedging: vision {seen}, blind {blind}");
    // Killed and resumed (the images in the checkpoint's replay), it is the uninterrupted run.
    killed_and_resumed_equals_uninterrupted_on(&vision_agent, &small_run(600), PointGoal::seen());
}

/// Mean episode return of the first and of the last 20 rounds.
fn early_and_late_return(rows: &[MetricsRow]) -> (f32, f32) {
    let mean = |r: &[MetricsRow]| r.iter().map(|r| r.episode_return).sum::<f32>() / r.len() as f32;
    (mean(&rows[..20]), mean(&rows[rows.len() - 20..]))
}

#[test]
fn learns_to_reach_the_goal_on_the_fake_env() {
    let dir = tempfile::tempdir().unwrap();
    let info = train(request(small_agent(), small_run(6000), dir.path(), vec![PointGoal::default()])).unwrap();
    let rows = MetricsLog::read(dir.path()).unwrap();
    let (early, late) = early_and_late_return(&rows);
    assert!(late > early + 4.0, "return should improve clearly: early {early}, late {late}");
    assert!(info.learner_steps > 2000);
    assert!(rows.last().unwrap().mean_kl.is_finite());
}

/// The head penalty keeps the policy's squashing responsive where the critic gives no gradient
/// (docs/vision.md); where the reward is informative it must not stop the baseline learning.
#[test]
fn an_entropy_baseline_with_the_head_penalty_still_learns_the_fake_env() {
    let dir = tempfile::tempdir().unwrap();
    let agent = AgentConfig {
        regularization: Regularization::EntropyBonus,
        entropy_bonus: 1e-2,
        head_penalty: Some(1e-3),
        ..small_agent()
    };
    let info = train(request(agent, small_run(6000), dir.path(), vec![PointGoal::default()])).unwrap();
    let rows = MetricsLog::read(dir.path()).unwrap();
    let (early, late) = early_and_late_return(&rows);
    assert!(late > early + 4.0, "return should improve clearly: early {early}, late {late}");
    assert!(info.learner_steps > 2000);
    // One action dimension: H = ½ ln(2πe σ²), σ_max = 1.
    let sigma_max_entropy = 0.5 * (2.0 * std::f32::consts::PI * std::f32::consts::E).ln();
    assert!(
        rows.last().unwrap().policy_entropy < sigma_max_entropy - 0.05,
        "σ is off its ceiling: entropy {} vs {sigma_max_entropy}",
        rows.last().unwrap().policy_entropy
    );
}

#[test]
fn with_a_layer_norm_critic_and_a_random_warm_up_it_still_learns_and_resumes_exactly() {
    let agent = AgentConfig { critic_layer_norm: true, ..small_agent() };
    let run = RunConfig { warmup_env_steps: 500, ..small_run(6000) };
    let dir = tempfile::tempdir().unwrap();
    train(request(agent.clone(), run.clone(), dir.path(), vec![PointGoal::default()])).unwrap();
    let rows = MetricsLog::read(dir.path()).unwrap();
    let (early, late) = early_and_late_return(&rows);
    assert!(late > early + 4.0, "return should improve clearly: early {early}, late {late}");

    let short = RunConfig { total_env_steps: 600, warmup_env_steps: 200, ..run };
    killed_and_resumed_equals_uninterrupted(&agent, &short);
}

/// Trains `agent` / `run` once uninterrupted and once "killed" after 13 rounds and resumed;
/// asserts equal metrics (timings aside) and equal policy and default weights. Returns both run
/// folders (uninterrupted, resumed).
fn killed_and_resumed_equals_uninterrupted(
    agent: &AgentConfig,
    run: &RunConfig,
) -> (tempfile::TempDir, tempfile::TempDir) {
    killed_and_resumed_equals_uninterrupted_on(agent, run, PointGoal::default())
}

/// [`killed_and_resumed_equals_uninterrupted`] on `env` (e.g. the vision variant).
fn killed_and_resumed_equals_uninterrupted_on(
    agent: &AgentConfig,
    run: &RunConfig,
    env: PointGoal,
) -> (tempfile::TempDir, tempfile::TempDir) {
    let whole = tempfile::tempdir().unwrap();
    train(request(agent.clone(), run.clone(), whole.path(), vec![env.clone()])).unwrap();
    let split = tempfile::tempdir().unwrap();
    let mut first = request(agent.clone(), run.clone(), split.path(), vec![env.clone()]);
    first.stop_after_rounds = Some(13);
    assert!(matches!(train(first), Err(LearnError::Stopped { rounds: 13 })));
    let mut second = request(agent.clone(), run.clone(), split.path(), vec![env]);
    second.resume = true;
    train(second).unwrap();
    // Compared as printed (f32's shortest round-trip form, so value for value), where a NaN
    // column (no default: the KL) equals itself.
    assert_eq!(
        format!("{:?}", deterministic(&MetricsLog::read(split.path()).unwrap())),
        format!("{:?}", deterministic(&MetricsLog::read(whole.path()).unwrap()))
    );
    // (An entropy-bonus run has no default to write.)
    for file in ["policy.safetensors", "default.safetensors"] {
        let read = |dir: &tempfile::TempDir| std::fs::read(dir.path().join(file)).ok();
        assert_eq!(read(&whole), read(&split), "{file}");
    }
    assert!(whole.path().join("policy.safetensors").exists());
    (whole, split)
}

#[test]
fn with_running_observation_normalization_it_learns_resumes_exactly_and_records_its_statistics() {
    let agent = AgentConfig { normalize_observations: true, ..small_agent() };
    let dir = tempfile::tempdir().unwrap();
    let info = train(request(agent.clone(), small_run(6000), dir.path(), vec![PointGoal::default()])).unwrap();
    let rows = MetricsLog::read(dir.path()).unwrap();
    let (early, late) = early_and_late_return(&rows);
    assert!(late > early + 4.0, "return should improve clearly: early {early}, late {late}");
    // The run records the statistics each network read, cut to its own layout.
    let pn = info.policy_normalization.clone().expect("policy normalisation recorded");
    let dn = info.default_normalization.clone().expect("default normalisation recorded");
    assert_eq!(pn.dim(), info.policy_arch.layout.dim());
    assert_eq!(dn.dim(), info.default_arch.as_ref().unwrap().layout.dim());
    pn.validate(pn.dim()).unwrap();
    assert!(pn.scale.iter().any(|&s| (s - 1.0).abs() > 0.05), "statistics moved off the identity: {pn:?}");
    let reread = infoasym_learn::run::folder::read_run_info(dir.path()).unwrap();
    assert_eq!(reread.default_normalization, Some(dn));
    // Evaluation loads the policy with them.
    let spec = infoasym_spec::Env::observation_spec(&PointGoal::default()).clone();
    let (_, actor, default) = infoasym_learn::run::folder::load_run(dir.path(), &spec).unwrap();
    assert_eq!(actor.input().normalization, Some(pn));
    assert!(default.unwrap().input().normalization.is_some());

    // Without the option nothing is recorded (old runs read the same).
    let plain = tempfile::tempdir().unwrap();
    let info = train(request(small_agent(), small_run(300), plain.path(), vec![PointGoal::default()])).unwrap();
    assert!(info.policy_normalization.is_none() && info.default_normalization.is_none());

    let (whole, split) = killed_and_resumed_equals_uninterrupted(&agent, &small_run(600));
    assert_eq!(
        infoasym_learn::run::folder::read_run_info(whole.path()).unwrap().policy_normalization,
        infoasym_learn::run::folder::read_run_info(split.path()).unwrap().policy_normalization,
        "the resumed run ends with the same statistics"
    );
}

fn deterministic(rows: &[MetricsRow]) -> Vec<MetricsRow> {
    rows.iter().map(|r| MetricsRow { env_steps_per_second: 0.0, updates_per_second: 0.0, ..r.clone() }).collect()
}

#[test]
fn resume_after_kill_equals_the_uninterrupted_run() {
    let whole = tempfile::tempdir().unwrap();
    train(request(small_agent(), small_run(600), whole.path(), vec![PointGoal::default()])).unwrap();
    let reference = deterministic(&MetricsLog::read(whole.path()).unwrap());

    let split = tempfile::tempdir().unwrap();
    let mut first = request(small_agent(), small_run(600), split.path(), vec![PointGoal::default()]);
    first.stop_after_rounds = Some(13); // "killed" three rounds after the checkpoint at round 10
    assert!(matches!(train(first), Err(LearnError::Stopped { rounds: 13 })));
    assert_eq!(MetricsLog::read(split.path()).unwrap().len(), 13);
    let mut second = request(small_agent(), small_run(600), split.path(), vec![PointGoal::default()]);
    second.resume = true;
    train(second).unwrap();
    let resumed = deterministic(&MetricsLog::read(split.path()).unwrap());
    assert_eq!(resumed.len(), reference.len());
    assert_eq!(resumed, reference, "a killed and resumed run must reproduce the uninterrupted curve");
    let csv = std::fs::read_to_string(split.path().join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), reference.len() + 1, "CSV continues the same curve");
    assert_eq!(
        std::fs::read(whole.path().join("policy.safetensors")).unwrap(),
        std::fs::read(split.path().join("policy.safetensors")).unwrap(),
        "identical final weights, byte for byte"
    );
}

#[test]
fn nan_loss_stops_training_and_keeps_the_last_good_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let env = PointGoal::with_nan_after(400);
    let mut run = small_run(2000);
    run.checkpoint_every = 1;
    let err = train(request(small_agent(), run.clone(), dir.path(), vec![env])).unwrap_err();
    assert!(matches!(err, LearnError::NonFinite { .. }), "{err}");
    assert!(err.to_string().contains("last good checkpoint"));
    let ck = infoasym_learn::run::checkpoint::read(&dir.path().join("checkpoint.bin"))
        .expect("last good checkpoint is intact");
    let state: serde_json::Value = serde_json::from_slice(&ck["state"]).unwrap();
    assert!(state["env_steps"].as_u64().unwrap() <= 420);
    // It resumes cleanly (and fails again only when the NaN comes back).
    let mut again = request(small_agent(), run, dir.path(), vec![PointGoal::default()]);
    again.resume = true;
    train(again).unwrap();
}

#[test]
fn frozen_default_is_loaded_checked_and_never_updated() {
    // Pretrain a default with the method, then load it frozen into a new run.
    let pre = tempfile::tempdir().unwrap();
    let info = train(request(small_agent(), small_run(400), pre.path(), vec![PointGoal::default()])).unwrap();
    let weights = std::fs::read(pre.path().join("default.safetensors")).unwrap();
    let loaded = LoadedDefault {
        arch: info.default_arch.clone().unwrap(),
        weights: weights.clone(),
        normalization: None,
        source: "test@0.1.0".into(),
    };

    let dir = tempfile::tempdir().unwrap();
    let agent = AgentConfig { default_mode: DefaultMode::Frozen, ..small_agent() };
    let mut req = request(agent.clone(), small_run(400), dir.path(), vec![PointGoal::default()]);
    req.loaded_default = Some(loaded.clone());
    train(req).unwrap();
    assert_eq!(std::fs::read(dir.path().join("default.safetensors")).unwrap(), weights, "frozen means frozen");

    let dir2 = tempfile::tempdir().unwrap();
    let agent = AgentConfig { default_mode: DefaultMode::Finetune, ..small_agent() };
    let mut req = request(agent, small_run(400), dir2.path(), vec![PointGoal::default()]);
    req.loaded_default = Some(loaded.clone());
    train(req).unwrap();
    assert_ne!(std::fs::read(dir2.path().join("default.safetensors")).unwrap(), weights, "finetune trains it");

    // A default that needs a group the task lacks is refused with the difference spelled out.
    let mut bad = loaded;
    bad.arch.layout.groups[0].dim = 5;
    let dir3 = tempfile::tempdir().unwrap();
    let agent = AgentConfig { default_mode: DefaultMode::Frozen, ..small_agent() };
    let mut req = request(agent, small_run(400), dir3.path(), vec![PointGoal::default()]);
    req.loaded_default = Some(bad);
    let err = train(req).unwrap_err().to_string();
    assert!(err.contains("proprio differs"), "{err}");
}

#[test]
fn every_regularisation_scheme_trains() {
    for scheme in [
        Regularization::EntropyBonus,
        Regularization::EntropyRegularized,
        Regularization::KlBonus,
        Regularization::KlRegularized,
        Regularization::KlOldPolicy,
        Regularization::KlFlippedBonus,
        Regularization::KlFlippedRegularized,
    ] {
        let dir = tempfile::tempdir().unwrap();
        let agent = AgentConfig { regularization: scheme, ..small_agent() };
        let info = train(request(agent, small_run(300), dir.path(), vec![PointGoal::default()])).unwrap();
        assert!(info.learner_steps > 50, "{scheme:?}");
        let last = info.last_metrics.unwrap();
        assert!(last.critic_loss.is_finite() && last.policy_loss.is_finite(), "{scheme:?}");
        assert_eq!(
            scheme.uses_default() || scheme == Regularization::KlOldPolicy,
            last.mean_kl.is_finite(),
            "{scheme:?}"
        );
        // Metrics without a value (NaN) survive the JSON round trip.
        let rows = MetricsLog::read(dir.path()).unwrap();
        assert_eq!(rows.last().unwrap().mean_kl.is_nan(), last.mean_kl.is_nan());
        infoasym_learn::run::folder::read_run_info(dir.path()).unwrap();
    }
}

#[test]
fn two_actors_are_deterministic_too() {
    let run = |dir: &std::path::Path| {
        let mut r = small_run(400);
        r.actors = 2;
        train(request(small_agent(), r, dir, vec![PointGoal::default(), PointGoal::default()])).unwrap();
        deterministic(&MetricsLog::read(dir).unwrap())
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    assert_eq!(run(a.path()), run(b.path()));
}

#[test]
fn learners_built_on_several_threads_at_once_get_the_weights_of_their_seed() {
    //! Regression: burn's CPU backend has one process-wide RNG. Learners seeded and built on
    //! parallel threads (the test harness, two runs in one process) once interleaved their draws,
    //! so the same seed gave different weights whenever another learner was being built.
    use infoasym_learn::learning::{Learner, LearnerSetup};
    use infoasym_spec::Env;
    let spec = PointGoal::default().observation_spec().clone();
    let build = |seed: u64| {
        let l =
            Learner::new(small_agent(), LearnerSetup { obs_spec: &spec, action_dim: 1, loaded_default: None, seed })
                .unwrap();
        l.network_bytes().unwrap()
    };
    let alone = build(3);
    let concurrent: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4u64)
            .map(|t| {
                scope.spawn(move || (0..6u64).map(|i| (3 + (t + i) % 2, build(3 + (t + i) % 2))).collect::<Vec<_>>())
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let other = build(4);
    assert_ne!(alone, other, "two seeds, two sets of weights");
    for (seed, nets) in concurrent {
        assert_eq!(nets, if seed == 3 { alone.clone() } else { other.clone() }, "seed {seed} built beside others");
    }
}

#[test]
fn with_alpha_zero_the_default_policy_path_leaves_the_actor_untouched() {
    //! Regression: a learned default must influence the actor only through α. With α = 0 (and
    //! λ = 0) the KL-regularised learner and the entropy baseline must produce bit-identical
    //! actors and critics from the same data.
    use infoasym_learn::adder::SequenceAdder;
    use infoasym_learn::batch::Batch;
    use infoasym_learn::learning::{Learner, LearnerSetup};
    use infoasym_learn::replay::Replay;
    use infoasym_spec::Env;
    let mut env = PointGoal::default();
    let spec = env.observation_spec().clone();
    let mut replay = Replay::new(10_000);
    let mut adder = SequenceAdder::new(5, 4, 1);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for ep in 0..20 {
        let mut obs = env.reset(ep);
        loop {
            let a = vec![rng.random_range(-1.0..1.0)];
            let r = env.step(&a).unwrap();
            if let Some(s) = adder.add(&obs, &a, -0.5, r.reward, &r.obs, r.end) {
                replay.insert(s);
            }
            obs = r.obs;
            if r.end.is_end() {
                break;
            }
        }
    }
    let run = |scheme: Regularization| {
        let agent = AgentConfig { regularization: scheme, alpha: 0.0, entropy_bonus: 0.0, ..small_agent() };
        let mut l = Learner::new(agent, LearnerSetup { obs_spec: &spec, action_dim: 1, loaded_default: None, seed: 9 })
            .unwrap();
        let mut sample_rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..30 {
            let seqs = replay.sample(16, &mut sample_rng);
            let (pi, d) = (l.policy_input().unwrap(), l.default_input().unwrap());
            let b = Batch::build(&seqs, 4, 1, 0.9, &pi, &d).unwrap();
            l.update(&b).unwrap();
        }
        let nets = l.network_bytes().unwrap();
        (nets[0].1.clone(), nets[2].1.clone())
    };
    let baseline = run(Regularization::EntropyBonus);
    assert_eq!(run(Regularization::KlRegularized), baseline, "kl_regularized with α = 0 must equal the baseline");
    assert_eq!(run(Regularization::KlBonus), baseline, "kl_bonus with α = 0 must equal the baseline");
}

#[test]
fn acting_concurrently_with_learning_learns_ignores_the_load_and_resumes_exactly() {
    // Snapshots refreshed every 50 env steps while the learner updates on its own thread; running
    // statistics on, so the observations deferred to each segment's end are covered too.
    let agent = AgentConfig { normalize_observations: true, ..small_agent() };
    let run = RunConfig { snapshot_every_env_steps: 50, ..small_run(6000) };
    let dir = tempfile::tempdir().unwrap();
    let info = train(request(agent.clone(), run.clone(), dir.path(), vec![PointGoal::default()])).unwrap();
    let rows = MetricsLog::read(dir.path()).unwrap();
    let (early, late) = early_and_late_return(&rows);
    assert!(late > early + 4.0, "return should improve clearly: early {early}, late {late}");
    assert!(info.learner_steps > 2000);

    // Two actors, once on a quiet machine and once with every core kept busy by spinning threads:
    // the same curve and the same weights, because each side waits for the other at a segment's
    // end rather than taking whatever the other has done by then.
    let two = RunConfig { actors: 2, total_env_steps: 1500, ..run.clone() };
    let train_two = |dir: &std::path::Path| {
        train(request(agent.clone(), two.clone(), dir, vec![PointGoal::default(), PointGoal::default()])).unwrap();
        (deterministic(&MetricsLog::read(dir).unwrap()), std::fs::read(dir.join("policy.safetensors")).unwrap())
    };
    let quiet = tempfile::tempdir().unwrap();
    let quiet_run = train_two(quiet.path());
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let spinners: Vec<_> = (0..std::thread::available_parallelism().map_or(2, |n| n.get()))
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let busy = tempfile::tempdir().unwrap();
    let busy_run = train_two(busy.path());
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    spinners.into_iter().for_each(|s| s.join().unwrap());
    assert_eq!(busy_run, quiet_run, "a concurrent run must not depend on the machine's load");

    // It really acts with older parameters: the alternating mode's curve differs.
    let alternating = tempfile::tempdir().unwrap();
    let alt = RunConfig { snapshot_every_env_steps: 0, ..two };
    train(request(agent.clone(), alt, alternating.path(), vec![PointGoal::default(), PointGoal::default()])).unwrap();
    assert_ne!(deterministic(&MetricsLog::read(alternating.path()).unwrap()), quiet_run.0);

    killed_and_resumed_equals_uninterrupted(&agent, &RunConfig { total_env_steps: 600, ..run });
}

/// A default pretrained with the method on the fake env (400 env steps), as a loaded release.
fn pretrained_default() -> LoadedDefault {
    let pre = tempfile::tempdir().unwrap();
    let info = train(request(small_agent(), small_run(400), pre.path(), vec![PointGoal::default()])).unwrap();
    LoadedDefault {
        arch: info.default_arch.clone().unwrap(),
        weights: std::fs::read(pre.path().join("default.safetensors")).unwrap(),
        normalization: None,
        source: "test@0.1.0".into(),
    }
}

fn late_mean(rows: &[MetricsRow], f: fn(&MetricsRow) -> f32) -> f32 {
    let tail = &rows[rows.len() - 30..];
    tail.iter().map(f).sum::<f32>() / tail.len() as f32
}

#[test]
fn a_target_kl_moves_alpha_until_the_measured_kl_sits_near_it_and_resumes_exactly() {
    let loaded = pretrained_default();
    let frozen = AgentConfig { default_mode: DefaultMode::Frozen, alpha: 1e-3, ..small_agent() };
    let train_with = |agent: &AgentConfig| {
        let dir = tempfile::tempdir().unwrap();
        let mut req = request(agent.clone(), small_run(4000), dir.path(), vec![PointGoal::default()]);
        req.loaded_default = Some(loaded.clone());
        train(req).unwrap();
        (MetricsLog::read(dir.path()).unwrap(), dir)
    };
    // A weak constant α lets the policy stray from the frozen default as it learns the task ...
    let (constant, _) = train_with(&frozen);
    let target = 0.3f32;
    let free_kl = late_mean(&constant, |r| r.mean_kl);
    assert!(free_kl > 3.0 * target, "the weak-α run should stray well past the target: KL {free_kl}");
    // ... the dual step raises α until the KL is held near the target.
    let held = AgentConfig { target_kl: Some(target), alpha_lr: Some(1e-2), ..frozen.clone() };
    let (rows, _) = train_with(&held);
    let held_kl = late_mean(&rows, |r| r.mean_kl);
    let alpha = late_mean(&rows, |r| r.alpha);
    eprintln!("late KL: constant α {free_kl:.3}, target {target} -> {held_kl:.3} at α {alpha:.4}");
    assert!(alpha > 10.0 * frozen.alpha, "α should have risen from {}: {alpha}", frozen.alpha);
    assert!(
        (held_kl - target).abs() < 0.5 * target,
        "KL {held_kl} should sit near the target {target} (constant α: {free_kl})"
    );
    // A target the policy never reaches lowers α instead.
    let loose = AgentConfig { target_kl: Some(50.0), alpha_lr: Some(1e-2), ..frozen.clone() };
    let (rows, _) = train_with(&loose);
    assert!(late_mean(&rows, |r| r.alpha) < frozen.alpha / 10.0, "α should fall below its start");
    // Without the option the α column is the constant.
    assert!(constant.iter().filter(|r| r.learner_steps > 0).all(|r| (r.alpha - frozen.alpha).abs() < 1e-9));
    // The dual variable is checkpointed with the learner: killed and resumed equals uninterrupted.
    let short = RunConfig { total_env_steps: 600, ..small_run(600) };
    let whole = tempfile::tempdir().unwrap();
    let mut req = request(held.clone(), short.clone(), whole.path(), vec![PointGoal::default()]);
    req.loaded_default = Some(loaded.clone());
    train(req).unwrap();
    let split = tempfile::tempdir().unwrap();
    let mut first = request(held.clone(), short.clone(), split.path(), vec![PointGoal::default()]);
    first.loaded_default = Some(loaded.clone());
    first.stop_after_rounds = Some(13);
    assert!(matches!(train(first), Err(LearnError::Stopped { rounds: 13 })));
    let mut second = request(held, short, split.path(), vec![PointGoal::default()]);
    second.loaded_default = Some(loaded);
    second.resume = true;
    train(second).unwrap();
    assert_eq!(
        deterministic(&MetricsLog::read(split.path()).unwrap()),
        deterministic(&MetricsLog::read(whole.path()).unwrap())
    );
}

#[test]
fn a_target_entropy_moves_the_bonus_until_the_policy_entropy_sits_near_it_and_resumes_exactly() {
    let with_bonus = |lambda: f32| AgentConfig {
        regularization: Regularization::EntropyBonus,
        entropy_bonus: lambda,
        ..small_agent()
    };
    let train_with = |agent: &AgentConfig| {
        let dir = tempfile::tempdir().unwrap();
        train(request(agent.clone(), small_run(4000), dir.path(), vec![PointGoal::default()])).unwrap();
        MetricsLog::read(dir.path()).unwrap()
    };
    // The entropy of a diagonal Gaussian policy with σ in every action dimension.
    let dims = infoasym_spec::Env::action_spec(&PointGoal::default()).dim() as f32;
    let h = |sigma: f32| dims * (0.5 * (2.0 * std::f32::consts::PI * std::f32::consts::E).ln() + sigma.ln());
    let target = h(0.45);
    let late = |rows: &[MetricsRow]| (late_mean(rows, |r| r.policy_entropy), late_mean(rows, |r| r.alpha));
    // A small fixed bonus lets σ collapse towards σ_min, a large one pins it at σ_max; from either
    // side the dual step moves λ until the entropy sits at the target.
    for (lambda, side) in [(1e-2f32, "below"), (1.0, "above")] {
        let fixed = with_bonus(lambda);
        let (free, _) = late(&train_with(&fixed));
        let held = AgentConfig { target_entropy: Some(target), alpha_lr: Some(3e-2), ..fixed.clone() };
        let (held_h, held_lambda) = late(&train_with(&held));
        eprintln!("λ {lambda}: fixed → entropy {free:.3}; target {target:.3} → {held_h:.3} at λ {held_lambda:.4}");
        if side == "below" {
            assert!(free < target - 0.5 * dims, "λ {lambda} should leave the entropy well below {target}: {free}");
            assert!(held_lambda > 3.0 * lambda, "λ should have risen from {lambda}: {held_lambda}");
        } else {
            assert!(free > target + 0.5 * dims, "λ {lambda} should leave the entropy well above {target}: {free}");
            assert!(held_lambda < lambda / 3.0, "λ should have fallen from {lambda}: {held_lambda}");
        }
        // Held within 0.3 nats of the target per action dimension (σ within ±35 % of 0.45), where
        // the fixed bonuses leave it 1.5 and 0.8 nats away (measured: 0.607 and 0.378 against
        // 0.620).
        assert!((held_h - target).abs() < 0.3 * dims, "entropy {held_h} should sit near the target {target}");
    }
    // Without the option the α column is untouched (the constant α, not λ).
    let constant = train_with(&with_bonus(1e-2));
    assert!(constant.iter().filter(|r| r.learner_steps > 0).all(|r| (r.alpha - small_agent().alpha).abs() < 1e-9));
    // The dual variable is checkpointed with the learner.
    let held = AgentConfig { target_entropy: Some(target), alpha_lr: Some(3e-2), ..with_bonus(1e-2) };
    killed_and_resumed_equals_uninterrupted(&held, &small_run(600));
}

/// Mean-action evaluation on the fake env's episodes `seed + i` (what the CLI's evaluator does
/// on physics tasks), counting its calls.
struct FakeEvaluator {
    episodes: usize,
    calls: std::sync::Arc<std::sync::atomic::AtomicUsize>,
}

impl infoasym_learn::run::evaluation::Evaluate for FakeEvaluator {
    fn evaluate(
        &mut self,
        policy: &infoasym_learn::acting::Actor,
        default: Option<&infoasym_learn::acting::Actor>,
    ) -> Result<infoasym_learn::run::evaluation::EvalOutcome, String> {
        use infoasym_spec::Env;
        self.calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let (mut ret, mut successes, mut kl_sum, mut steps) = (0.0f32, 0usize, 0.0f32, 0usize);
        for ep in 0..self.episodes {
            let mut env = PointGoal::default();
            let mut obs = env.reset(7000 + ep as u64);
            let mut success = false;
            loop {
                let acted = policy.act(&[&obs], &mut rng, true).map_err(|e| e.to_string())?.remove(0);
                if let Some(d) = default {
                    let (m0, s0) = d.distribution(&[&obs]).map_err(|e| e.to_string())?;
                    kl_sum += infoasym_learn::distributions::kl_slice(&acted.mean, &acted.std, &m0[0], &s0[0]);
                }
                let r = env.step(&acted.action).map_err(|e| e.to_string())?;
                ret += r.reward;
                success |= r.success;
                steps += 1;
                obs = r.obs;
                if r.end.is_end() {
                    break;
                }
            }
            successes += usize::from(success);
        }
        let n = self.episodes as f32;
        Ok(infoasym_learn::run::evaluation::EvalOutcome {
            episodes: self.episodes,
            mean_return: ret / n,
            success_rate: successes as f32 / n,
            mean_distance: 0.0,
            mean_box_displacement: f32::NAN,
            mean_kl: if default.is_some() { kl_sum / steps as f32 } else { f32::NAN },
        })
    }
}

#[test]
fn periodic_evaluation_is_scheduled_changes_nothing_shows_learning_and_resumes_exactly() {
    use infoasym_learn::run::evaluation::EvalLog;
    let counter = || std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let with_eval = |run: &RunConfig, out: &std::path::Path| {
        let calls = counter();
        let mut req = request(small_agent(), run.clone(), out, vec![PointGoal::default()]);
        req.evaluator = Some(Box::new(FakeEvaluator { episodes: 4, calls: calls.clone() }));
        (req, calls)
    };
    let run = RunConfig { eval_every_env_steps: 1000, ..small_run(6000) };
    let dir = tempfile::tempdir().unwrap();
    let (req, calls) = with_eval(&run, dir.path());
    train(req).unwrap();
    let evals = EvalLog::read(dir.path()).unwrap();
    // Before training, once past each multiple of 1000, and at the end (6000 is a multiple).
    assert_eq!(evals.len(), 7, "{evals:?}");
    assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 7);
    assert_eq!(evals[0].env_steps, 0);
    for (k, row) in evals.iter().enumerate().skip(1) {
        assert!(row.env_steps >= 1000 * k as u64 && row.env_steps < 1000 * k as u64 + 20, "{row:?}");
        assert!(row.outcome.mean_kl.is_finite());
    }
    assert!(
        evals[6].outcome.mean_return > evals[0].outcome.mean_return + 4.0,
        "the evaluation shows the learning: {:?} -> {:?}",
        evals[0].outcome,
        evals[6].outcome
    );
    // Evaluating reads the networks only: the same weights as a run without it.
    let plain = tempfile::tempdir().unwrap();
    train(request(small_agent(), small_run(6000), plain.path(), vec![PointGoal::default()])).unwrap();
    assert_eq!(
        std::fs::read(plain.path().join("policy.safetensors")).unwrap(),
        std::fs::read(dir.path().join("policy.safetensors")).unwrap()
    );
    // Killed after round 13 (checkpoint at 10) and resumed: the same table, evaluated again only
    // where the checkpoint did not cover it.
    let short = RunConfig { eval_every_env_steps: 100, ..small_run(600) };
    let whole = tempfile::tempdir().unwrap();
    train(with_eval(&short, whole.path()).0).unwrap();
    let split = tempfile::tempdir().unwrap();
    let (mut first, _) = with_eval(&short, split.path());
    first.stop_after_rounds = Some(13);
    assert!(matches!(train(first), Err(LearnError::Stopped { rounds: 13 })));
    let (mut second, _) = with_eval(&short, split.path());
    second.resume = true;
    train(second).unwrap();
    assert_eq!(
        std::fs::read_to_string(whole.path().join("eval.csv")).unwrap(),
        std::fs::read_to_string(split.path().join("eval.csv")).unwrap()
    );
    // Asking for evaluations without an evaluator is an error, not a silent skip.
    let none = tempfile::tempdir().unwrap();
    let err = train(request(small_agent(), short, none.path(), vec![PointGoal::default()])).unwrap_err();
    assert!(err.to_string().contains("evaluator"), "{err}");
}

#[test]
fn a_fine_tuned_default_held_frozen_is_not_trained_until_its_freeze_ends() {
    let loaded = pretrained_default();
    let finetune = AgentConfig { default_mode: DefaultMode::Finetune, ..small_agent() };
    let run_with = |freeze: u64| {
        let dir = tempfile::tempdir().unwrap();
        let agent = AgentConfig { default_freeze_env_steps: freeze, ..finetune.clone() };
        let mut req = request(agent, small_run(800), dir.path(), vec![PointGoal::default()]);
        req.loaded_default = Some(loaded.clone());
        train(req).unwrap();
        let rows = MetricsLog::read(dir.path()).unwrap();
        (std::fs::read(dir.path().join("default.safetensors")).unwrap(), rows)
    };
    let (held, rows) = run_with(800);
    assert_eq!(held, loaded.weights, "held for the whole run: the default is the loaded one");
    assert!(rows.iter().all(|r| r.default_loss == 0.0));
    let (released, rows) = run_with(400);
    assert_ne!(released, loaded.weights, "released half way: trained after that");
    assert!(rows.iter().filter(|r| r.env_steps <= 380).all(|r| r.default_loss == 0.0));
    assert!(rows.iter().any(|r| r.env_steps > 420 && r.default_loss > 0.0));
    // Without the option, fine-tuning trains from the first update.
    let (from_start, rows) = run_with(0);
    assert_ne!(from_start, released);
    assert!(rows.iter().any(|r| r.env_steps <= 380 && r.default_loss > 0.0));
}
