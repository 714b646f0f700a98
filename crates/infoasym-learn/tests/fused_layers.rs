//! The fused dense layers (`fused_dense.rs`) change speed, not training: updates and a whole run
//! with them are those of the composed graph of earlier builds, metrics and weights byte for byte.
//!
//! Its own test binary, because `set_fusion` is process-wide and the other tests must not see
//! it switched off.

#![allow(clippy::unwrap_used)]

use infoasym_learn::config::AgentConfig;
use infoasym_learn::fused_dense::set_fusion;
use infoasym_learn::run::metrics::{MetricsLog, MetricsRow};
use infoasym_learn::testing::PointGoal;

mod common;
use common::{request, small_agent, small_run};
use infoasym_learn::trainer::train;

fn run(fused: bool, dir: &std::path::Path) -> Vec<MetricsRow> {
    set_fusion(fused);
    let (agent, run) = (small_agent(), small_run(800));
    let request = request(agent, run, dir, vec![PointGoal::default()]);
    let info = train(request).unwrap();
    set_fusion(true);
    assert!(info.learner_steps > 300, "{} learner steps", info.learner_steps);
    let rows = MetricsLog::read(dir).unwrap();
    rows.into_iter().map(|r| MetricsRow { env_steps_per_second: 0.0, updates_per_second: 0.0, ..r }).collect()
}

#[test]
fn a_run_with_fused_layers_is_the_composed_graphs_run_byte_for_byte() {
    updates_on_random_batches_are_the_composed_graphs_bit_for_bit();
    let (fused_dir, composed_dir) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let fused = run(true, fused_dir.path());
    let composed = run(false, composed_dir.path());
    assert!(fused.len() > 10);
    if let Some((i, (a, b))) = fused.iter().zip(&composed).enumerate().find(|(_, (a, b))| a != b) {
        panic!("metrics differ first at row {i}:\n fused    {a:?}\n composed {b:?}");
    }
    assert_eq!(fused.len(), composed.len());
    for weights in ["policy.safetensors", "default.safetensors"] {
        assert_eq!(
            std::fs::read(fused_dir.path().join(weights)).unwrap(),
            std::fs::read(composed_dir.path().join(weights)).unwrap(),
            "{weights} differs"
        );
    }
}

/// Two learners from one seed, updated on the same random batches (observations beyond the
/// normal range, actions beyond the clip), one with fused layers and one without: every network
/// equal after every update. Called from the one test above so that nothing else in this
/// binary switches fusion meanwhile.
fn updates_on_random_batches_are_the_composed_graphs_bit_for_bit() {
    use infoasym_learn::adder::Sequence;
    use infoasym_learn::batch::Batch;
    use infoasym_learn::learning::{Learner, LearnerSetup};
    use infoasym_spec::{ObsGroup, ObservationSpec};
    use rand::{Rng, SeedableRng};
    let (k, b, proprio, task, act) = (5, 16, 10, 3, 2);
    let spec = ObservationSpec::from_groups(vec![
        (ObsGroup::Proprio, vec![("proprio".into(), proprio)]),
        (ObsGroup::Task, vec![("task".into(), task)]),
    ]);
    let agent = AgentConfig { batch_size: b, unroll: k, ..small_agent() };
    let learner = || {
        let setup = LearnerSetup { obs_spec: &spec, action_dim: act, loaded_default: None, seed: 0 };
        Learner::new(agent.clone(), setup).unwrap()
    };
    let (mut fused, mut composed) = (learner(), learner());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    for step in 0..500 {
        let seqs: Vec<Sequence> = (0..b)
            .map(|_| Sequence {
                obs: (0..(k + 1) * (proprio + task)).map(|_| rng.random_range(-3.0..3.0)).collect(),
                pixels: Vec::new(),
                actions: (0..k * act).map(|_| rng.random_range(-1.5..1.5)).collect(),
                rewards: (0..k).map(|_| rng.random::<f32>()).collect(),
                bootstrap: vec![1.0; k],
                log_mu: vec![-1.0; k],
                mask: vec![1.0; k],
            })
            .collect();
        let refs: Vec<&Sequence> = seqs.iter().collect();
        let (pi, d) = (fused.policy_input().unwrap(), fused.default_input().unwrap());
        let batch = Batch::build(&refs, proprio + task, act, 0.99, &pi, &d).unwrap();
        set_fusion(true);
        let a = fused.update(&batch).unwrap();
        set_fusion(false);
        let c = composed.update(&batch).unwrap();
        set_fusion(true);
        assert_eq!(a, c, "step {step}: losses differ");
        let (na, nc) = (fused.network_bytes().unwrap(), composed.network_bytes().unwrap());
        for ((name, x), (_, y)) in na.iter().zip(&nc) {
            assert!(x == y, "step {step}: network {name} differs");
        }
    }
}
