//! The two policy heads of the V-trace learner: **categorical** (logits over a discrete action
//! set) and **diagonal Gaussian** (the paper's continuous head: mean = tanh(o[..A]),
//! σ = σ_min + (σ_max − σ_min)·sigmoid(o[A..])), each with the log-probability of a taken action,
//! the analytic KL between two policies of the head and the entropy, on tensors of raw head
//! outputs; and sampling on plain slices for the actors.
//!
//! A categorical action is stored as its index (one f32), a Gaussian one as its A values (the
//! unclipped sample; the environment clips to [−1, 1]).

use super::categorical;
use crate::distributions;
use burn::tensor::Tensor;
use burn::tensor::activation::sigmoid;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Which head, with its sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PolicyHead {
    /// Logits over `actions` actions.
    Categorical {
        /// Number of actions.
        actions: usize,
    },
    /// A diagonal Gaussian over `dim` dimensions.
    Gaussian {
        /// Action dimensions.
        dim: usize,
        /// σ_min.
        sigma_min: f32,
        /// σ_max.
        sigma_max: f32,
    },
}

impl PolicyHead {
    /// Raw outputs per row (A or 2A).
    pub fn outputs(self) -> usize {
        match self {
            PolicyHead::Categorical { actions } => actions,
            PolicyHead::Gaussian { dim, .. } => 2 * dim,
        }
    }

    /// Stored values per action (1 or A).
    pub fn action_width(self) -> usize {
        match self {
            PolicyHead::Categorical { .. } => 1,
            PolicyHead::Gaussian { dim, .. } => dim,
        }
    }

    /// True for the categorical head.
    pub fn is_categorical(self) -> bool {
        matches!(self, PolicyHead::Categorical { .. })
    }

    fn gaussian(self, out: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let PolicyHead::Gaussian { dim, sigma_min, sigma_max } = self else { unreachable!("a Gaussian head") };
        let mean = out.clone().narrow(1, 0, dim).tanh();
        let std = sigmoid(out.narrow(1, dim, dim)) * (sigma_max - sigma_min) + sigma_min;
        (mean, std)
    }

    /// log π(a | x) `[N, 1]` of stored actions `actions` (`[N, 1]` indices as f32 for the
    /// categorical head, turned into one-hot rows here; `[N, A]` values for the Gaussian).
    pub fn log_prob(self, out: Tensor<2>, actions: &[f32]) -> Tensor<2> {
        let device = out.device();
        let n = out.dims()[0];
        match self {
            PolicyHead::Categorical { actions: a } => {
                let one_hot: Vec<f32> = actions
                    .iter()
                    .flat_map(|&i| (0..a).map(move |j| if j == i as usize { 1.0 } else { 0.0 }))
                    .collect();
                let one_hot = Tensor::from_data(burn::tensor::TensorData::new(one_hot, [n, a]), &device);
                categorical::taken(categorical::log_probs(out), one_hot)
            }
            PolicyHead::Gaussian { dim, .. } => {
                let acts = Tensor::from_data(burn::tensor::TensorData::new(actions.to_vec(), [n, dim]), &device);
                let (mean, std) = self.gaussian(out);
                distributions::log_prob(mean, std, acts)
            }
        }
    }

    /// KL[p ‖ q] `[N, 1]` from raw outputs (`q` may be one row, broadcast).
    pub fn kl(self, p: Tensor<2>, q: Tensor<2>) -> Tensor<2> {
        let n = p.dims()[0];
        let q = if q.dims()[0] == 1 && n > 1 { q.repeat_dim(0, n) } else { q };
        match self {
            PolicyHead::Categorical { .. } => categorical::kl(categorical::log_probs(p), categorical::log_probs(q)),
            PolicyHead::Gaussian { .. } => {
                let (m1, s1) = self.gaussian(p);
                let (m2, s2) = self.gaussian(q);
                distributions::kl(m1, s1, m2, s2)
            }
        }
    }

    /// H(π) `[N, 1]` from raw outputs.
    pub fn entropy(self, out: Tensor<2>) -> Tensor<2> {
        match self {
            PolicyHead::Categorical { .. } => categorical::entropy(categorical::log_probs(out)),
            PolicyHead::Gaussian { .. } => distributions::entropy(self.gaussian(out).1),
        }
    }

    /// Samples an action from one row of raw outputs: (stored action values, log π(a)).
    pub fn sample(self, out: &[f32], rng: &mut impl Rng) -> (Vec<f32>, f32) {
        match self {
            PolicyHead::Categorical { .. } => {
                let lp = categorical::log_softmax_row(out);
                let u: f32 = rng.random();
                let mut acc = 0.0;
                let mut a = lp.len() - 1;
                for (i, l) in lp.iter().enumerate() {
                    acc += l.exp();
                    if u < acc {
                        a = i;
                        break;
                    }
                }
                (vec![a as f32], lp[a])
            }
            PolicyHead::Gaussian { dim, sigma_min, sigma_max } => {
                let mean: Vec<f32> = out[..dim].iter().map(|o| o.tanh()).collect();
                let std: Vec<f32> = out[dim..2 * dim]
                    .iter()
                    .map(|o| sigma_min + (sigma_max - sigma_min) / (1.0 + (-o).exp()))
                    .collect();
                let a: Vec<f32> = mean
                    .iter()
                    .zip(&std)
                    .map(|(m, s)| {
                        let z: f32 = StandardNormal.sample(rng);
                        m + s * z
                    })
                    .collect();
                let lp = distributions::log_prob_slice(&mean, &std, &a);
                (a, lp)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    use crate::tensors::test_support::{t, vals};

    #[test]
    fn sampled_log_probs_match_the_tensor_log_probs() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        for head in
            [PolicyHead::Categorical { actions: 4 }, PolicyHead::Gaussian { dim: 2, sigma_min: 0.1, sigma_max: 1.0 }]
        {
            let out = vec![0.3, -1.2, 0.8, 0.1];
            let (a, lp) = head.sample(&out, &mut rng);
            assert_eq!(a.len(), head.action_width());
            let got = vals(head.log_prob(t(1, out.clone()), &a))[0];
            assert!((got - lp).abs() < 1e-5, "{head:?}: {got} vs {lp}");
            // KL of a policy to itself is zero, to another positive.
            assert!(vals(head.kl(t(1, out.clone()), t(1, out.clone())))[0].abs() < 1e-6);
            assert!(vals(head.kl(t(1, out), t(1, vec![0.0; 4])))[0] > 0.0);
        }
    }
}
