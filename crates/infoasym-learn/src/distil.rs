//! Offline distillation of a default policy from a trained one: π0, reading only its information
//! set, is trained on states the policy visited to minimise KL[π ‖ π0] — the paper's default
//! loss (`losses/distillation.rs`), here over a fixed set of the policy's own states instead of
//! the replay of a run in progress. What it is for: a default that carries a policy's behaviour
//! when learning π0 alongside π is not possible at the budget (a fine-tuned or learned π0 pulls
//! the policy off what it learned, see `docs/transfer-effect.md`, stage D).

use crate::LearnError;
use crate::losses::distillation::distillation_loss;
use crate::networks::{GaussianPolicy, seeded_init, with_stable_ids};
use crate::tensors::{scalar, tensor};
use crate::weights::module_bytes;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor};
use infoasym_spec::{InfoSet, ObservationSpec, PolicyArchitecture};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Parameter ids of the distilled network (as the learner's, stable across runs).
const STUDENT_IDS: u64 = 3_000_000;

/// How a default is distilled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DistilConfig {
    /// The groups π0 reads.
    pub info: InfoSet,
    /// Hidden layer widths.
    pub hidden: Vec<usize>,
    /// σ_min of π0's head.
    pub sigma_min: f32,
    /// σ_max of π0's head.
    pub sigma_max: f32,
    /// States per update.
    pub batch_size: usize,
    /// Adam updates.
    pub updates: usize,
    /// Adam step size.
    pub lr: f64,
    /// Seed of π0's initialisation and of the batch order.
    pub seed: u64,
}

/// States a policy visited, each with the policy's action distribution there.
#[derive(Debug, Clone, Default)]
pub struct Demonstrations {
    /// Full observations, one per state.
    pub obs: Vec<Vec<f32>>,
    /// π's mean at each state.
    pub mean: Vec<Vec<f32>>,
    /// π's standard deviation at each state.
    pub std: Vec<Vec<f32>>,
}

/// A distilled default and how its loss went.
#[derive(Debug, Clone)]
pub struct Distilled {
    /// π0's architecture (its layout is the information set's).
    pub arch: PolicyArchitecture,
    /// π0's safetensors bytes.
    pub weights: Vec<u8>,
    /// `(update, mean KL[π ‖ π0] over the demonstrations)` before training and every tenth of it.
    pub curve: Vec<(usize, f32)>,
}

/// Trains π0 on `demos` (observations laid out as `obs_spec`) for `cfg.updates` Adam steps on
/// batches drawn without replacement, epoch by epoch, in a seeded order.
pub fn distil(
    demos: &Demonstrations,
    obs_spec: &ObservationSpec,
    action_dim: usize,
    cfg: &DistilConfig,
) -> Result<Distilled, LearnError> {
    let n = demos.obs.len();
    if n == 0 || demos.mean.len() != n || demos.std.len() != n {
        return Err(LearnError::Config(format!(
            "distil: {n} states with {} means and {} standard deviations; need at least one of each, as many",
            demos.mean.len(),
            demos.std.len()
        )));
    }
    if cfg.batch_size == 0 || cfg.updates == 0 {
        return Err(LearnError::Config("distil: batch_size and updates must be at least 1".into()));
    }
    let sel = cfg.info.resolve(obs_spec)?;
    let layout = sel.layout();
    let arch = PolicyArchitecture {
        image_encoder: layout.images().first().map(|_| infoasym_spec::ImageEncoderArch::default()),
        layout,
        action_dim,
        hidden: cfg.hidden.clone(),
        task_encoder: 0,
        sigma_min: cfg.sigma_min,
        sigma_max: cfg.sigma_max,
    };
    arch.validate().map_err(|e| LearnError::Config(format!("distil: {e}")))?;
    let inputs: Vec<Vec<f32>> = demos.obs.iter().map(|o| sel.select(o)).collect::<Result<_, _>>()?;
    let dim = sel.dim().max(1);
    let row = |i: usize| -> &[f32] { if sel.dim() == 0 { &[1.0] } else { &inputs[i] } };
    let device = Device::flex().autodiff();
    let mut net = seeded_init(&device, cfg.seed, || with_stable_ids(GaussianPolicy::new(&arch, &device), STUDENT_IDS));
    let mut opt = AdamConfig::new().with_epsilon(1e-8).init();
    let gather = |idx: &[usize], device: &Device| {
        let m = idx.len();
        let x = tensor(idx.iter().flat_map(|&i| row(i).to_vec()).collect(), m, dim, device);
        let mean = tensor(idx.iter().flat_map(|&i| demos.mean[i].clone()).collect(), m, action_dim, device);
        let std = tensor(idx.iter().flat_map(|&i| demos.std[i].clone()).collect(), m, action_dim, device);
        (x, mean, std, tensor(vec![1.0; m], m, 1, device))
    };
    let everything: Vec<usize> = (0..n).collect();
    let mean_kl = |net: &GaussianPolicy| -> f32 {
        let plain = Device::flex();
        let (x, m, s, mask) = gather(&everything, &plain);
        let (m0, s0) = net.valid().forward(x);
        scalar(distillation_loss((m, s), (m0, s0), false, mask, n as f32))
    };
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0xD157);
    let mut order = everything.clone();
    let mut cursor = order.len();
    let every = (cfg.updates / 10).max(1);
    let mut curve = vec![(0, mean_kl(&net))];
    for update in 1..=cfg.updates {
        let mut batch = Vec::with_capacity(cfg.batch_size);
        while batch.len() < cfg.batch_size.min(n) {
            if cursor == order.len() {
                order.shuffle(&mut rng);
                cursor = 0;
            }
            batch.push(order[cursor]);
            cursor += 1;
        }
        let (x, m, s, mask) = gather(&batch, &device);
        let (m0, s0): (Tensor<2>, Tensor<2>) = net.forward(x);
        let loss = distillation_loss((m, s), (m0, s0), false, mask, batch.len() as f32);
        let value = scalar(loss.clone().inner());
        if !value.is_finite() {
            return Err(LearnError::NonFinite { loss: "distilled default", value, step: update as u64 });
        }
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = opt.step(cfg.lr, net, grads);
        if update % every == 0 || update == cfg.updates {
            curve.push((update, mean_kl(&net)));
        }
    }
    let weights = module_bytes(&net.valid())?;
    Ok(Distilled { arch, weights, curve })
}

#[cfg(test)]
mod tests {
    use super::*;
    use infoasym_spec::{GroupLayout, ObsGroup};

    fn spec() -> ObservationSpec {
        let group = |group, offset, name: &str| GroupLayout {
            group,
            offset,
            dim: 2,
            fields: vec![(name.into(), 2)],
            image: None,
        };
        ObservationSpec { groups: vec![group(ObsGroup::Proprio, 0, "joints"), group(ObsGroup::Task, 2, "goal")] }
    }

    /// A teacher whose mean depends on the proprio half only (which π0 reads) and whose std is fixed.
    fn demos(n: usize) -> Demonstrations {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut d = Demonstrations::default();
        for _ in 0..n {
            let o: Vec<f32> = (0..4).map(|_| rand::Rng::random_range(&mut rng, -1.0f32..=1.0)).collect();
            d.mean.push(vec![(0.8 * o[0]).tanh(), (o[0] - o[1]).tanh() * 0.5]);
            d.std.push(vec![0.3, 0.4]);
            d.obs.push(o);
        }
        d
    }

    fn config(updates: usize) -> DistilConfig {
        DistilConfig {
            info: InfoSet::parse("proprio").unwrap(),
            hidden: vec![32, 32],
            sigma_min: 0.1,
            sigma_max: 1.0,
            batch_size: 64,
            updates,
            lr: 3e-3,
            seed: 1,
        }
    }

    #[test]
    fn distillation_drives_the_kl_to_the_teacher_down_and_is_deterministic() {
        let d = demos(512);
        let out = distil(&d, &spec(), 2, &config(1500)).unwrap();
        let (first, last) = (out.curve[0].1, out.curve.last().unwrap().1);
        assert!(last < 0.1 * first && last < 0.05, "KL {first} -> {last}");
        assert_eq!(out.arch.layout.groups.len(), 1, "π0 reads proprio only");
        let again = distil(&d, &spec(), 2, &config(1500)).unwrap();
        assert_eq!(again.weights, out.weights, "same seed, same weights");
    }

    #[test]
    fn bad_demonstrations_are_refused() {
        let mut d = demos(4);
        d.std.pop();
        let err = distil(&d, &spec(), 2, &config(10)).unwrap_err().to_string();
        assert!(err.contains("3 standard deviations"), "{err}");
        let err = distil(&Demonstrations::default(), &spec(), 2, &config(10)).unwrap_err().to_string();
        assert!(err.contains("at least one"), "{err}");
    }
}
