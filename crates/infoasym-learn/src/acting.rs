//! Acting: sample from the policy snapshot and record the behaviour log-probability log μ(a|x),
//! which Retrace needs later (acme's `acting.py`).

use crate::distributions::log_prob_slice;
use crate::inference::PolicyKernel;
use crate::networks::GaussianPolicy;
use crate::normalization::NetworkInput;
use infoasym_spec::{Affine, Selector, SpecError};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// A policy snapshot for actors: its weights as plain vectors ([`PolicyKernel`]: burn's forward
/// arithmetic bit for bit, without burn's per-op cost at batch 1).
#[derive(Debug, Clone)]
pub struct Actor {
    kernel: PolicyKernel,
    input: NetworkInput,
}

/// One action with its behaviour log-probability.
#[derive(Debug, Clone, PartialEq)]
pub struct Acted {
    /// The sampled (unclipped) action, or the mean in deterministic mode.
    pub action: Vec<f32>,
    /// log μ(action | x).
    pub log_mu: f32,
    /// Policy mean.
    pub mean: Vec<f32>,
    /// Policy standard deviation.
    pub std: Vec<f32>,
}

/// Per-row means and standard deviations.
pub type GaussianBatch = (Vec<Vec<f32>>, Vec<Vec<f32>>);

impl Actor {
    /// An actor from saved policy weights (a run's `policy.safetensors`, a release's weights, a
    /// remote learner's published parameters): loaded strictly for `arch`, reading `selector`'s
    /// groups, normalised by `normalization` when the network was trained with it. The one way
    /// weights become an actor.
    pub fn from_weights(
        arch: &infoasym_spec::PolicyArchitecture,
        weights: &[u8],
        selector: Selector,
        normalization: Option<Affine>,
    ) -> Result<Self, crate::LearnError> {
        let net = crate::weights::load_policy(arch, weights, &crate::networks::plain_device())?;
        Ok(Actor::new(&net, selector).with_normalization(normalization))
    }

    /// A snapshot of `policy` (on any device) reading `selector`'s groups raw.
    pub fn new(policy: &GaussianPolicy, selector: Selector) -> Self {
        Actor { kernel: PolicyKernel::of(policy), input: NetworkInput::raw(selector) }
    }

    /// The same snapshot, normalising its input with `normalization` (a run's or a manifest's
    /// frozen statistics, over the selected groups).
    pub fn with_normalization(mut self, normalization: Option<Affine>) -> Self {
        self.input.normalization = normalization;
        self
    }

    /// What the snapshot reads.
    pub fn input(&self) -> &NetworkInput {
        &self.input
    }

    /// Means and standard deviations for a batch of full observations.
    pub fn distribution(&self, obs: &[&[f32]]) -> Result<GaussianBatch, SpecError> {
        let mut x = Vec::with_capacity(obs.len() * self.input.dim());
        for o in obs {
            self.input.write(o, &mut x)?;
        }
        let (mean, std) = self.kernel.forward(&x);
        let a = (mean.len() / obs.len().max(1)).max(1);
        let split = |v: Vec<f32>| -> Vec<Vec<f32>> { v.chunks(a).map(<[f32]>::to_vec).collect() };
        Ok((split(mean), split(std)))
    }

    /// Acts on a batch: samples a ~ N(mean, std) with `rng` (or takes the mean).
    pub fn act(&self, obs: &[&[f32]], rng: &mut impl Rng, deterministic: bool) -> Result<Vec<Acted>, SpecError> {
        let (means, stds) = self.distribution(obs)?;
        Ok(means
            .into_iter()
            .zip(stds)
            .map(|(mean, std)| {
                let action: Vec<f32> = if deterministic {
                    mean.clone()
                } else {
                    mean.iter()
                        .zip(&std)
                        .map(|(m, s)| {
                            let e: f32 = StandardNormal.sample(rng);
                            m + s * e
                        })
                        .collect()
                };
                let log_mu = log_prob_slice(&mean, &std, &action);
                Acted { action, log_mu, mean, std }
            })
            .collect())
    }
}
