//! The learner bench's sizes and random batches (those of `../shared/anchors/learner_sizes.sh`),
//! shared by `benches/learner.rs` and `benches/learner_allocations.rs`.

use infoasym::learn::adder::Sequence;
use infoasym::learn::config::AgentConfig;
use infoasym::spec::{ObsGroup, ObservationSpec};
use rand::{Rng, SeedableRng};

pub const K: usize = 10;
pub const TASK: usize = 3;
pub const ACT: usize = 8;

/// One of the anchor's sizes.
pub struct Size {
    pub name: &'static str,
    pub batch: usize,
    pub proprio: usize,
    pub actor: [usize; 2],
    pub critic: [usize; 2],
    pub default: [usize; 2],
    pub task_encoder: usize,
    /// Updates per timed repetition.
    pub updates: usize,
}

pub const SIZES: [Size; 3] = [
    Size {
        name: "small",
        batch: 32,
        proprio: 41,
        actor: [64, 64],
        critic: [128, 128],
        default: [64, 64],
        task_encoder: 16,
        updates: 200,
    },
    Size {
        name: "medium",
        batch: 32,
        proprio: 41,
        actor: [256, 256],
        critic: [256, 256],
        default: [256, 256],
        task_encoder: 16,
        updates: 100,
    },
    Size {
        name: "paper",
        batch: 512,
        proprio: 153,
        actor: [300, 200],
        critic: [400, 300],
        default: [300, 200],
        task_encoder: 50,
        updates: 5,
    },
];

pub fn spec(size: &Size) -> ObservationSpec {
    ObservationSpec::from_groups(vec![
        (ObsGroup::Proprio, vec![("proprio".into(), size.proprio)]),
        (ObsGroup::Task, vec![("task".into(), TASK)]),
    ])
}

pub fn sequences(size: &Size) -> Vec<Sequence> {
    let obs = size.proprio + TASK;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    (0..size.batch)
        .map(|_| Sequence {
            obs: (0..(K + 1) * obs).map(|_| rng.random_range(-1.0..1.0)).collect(),
            pixels: Vec::new(),
            actions: (0..K * ACT).map(|_| rng.random_range(-1.0..1.0)).collect(),
            rewards: (0..K).map(|_| rng.random::<f32>()).collect(),
            bootstrap: vec![1.0; K],
            log_mu: vec![-5.0; K],
            mask: vec![1.0; K],
        })
        .collect()
}

pub fn agent(size: &Size, value_samples: usize) -> AgentConfig {
    AgentConfig {
        value_samples,
        actor_sizes: size.actor.to_vec(),
        critic_sizes: size.critic.to_vec(),
        default_sizes: size.default.to_vec(),
        task_encoder: size.task_encoder,
        batch_size: size.batch,
        ..AgentConfig::default()
    }
}
