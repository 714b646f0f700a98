//! Categorical policies on tensors: log-probabilities, the taken action's log-probability,
//! entropy and the analytic KL[π ‖ π0] = Σ_a π(a)·(log π(a) − log π0(a)). Against the uniform
//! default KL[π ‖ U] = ln|A| − H(π): IMPALA's entropy bonus is that default up to a constant.

use burn::tensor::Tensor;
use burn::tensor::activation::log_softmax;

/// `[N, A]` logits → `[N, A]` log-probabilities.
pub fn log_probs(logits: Tensor<2>) -> Tensor<2> {
    log_softmax(logits, 1)
}

/// log π(a_t) of the taken actions, `[N, 1]`, given their one-hot rows `[N, A]`.
pub fn taken(log_probs: Tensor<2>, one_hot: Tensor<2>) -> Tensor<2> {
    (log_probs * one_hot).sum_dim(1)
}

/// H(π), `[N, 1]`.
pub fn entropy(log_probs: Tensor<2>) -> Tensor<2> {
    (log_probs.clone().exp() * log_probs).sum_dim(1).neg()
}

/// KL[π ‖ π0], `[N, 1]`, from both log-probabilities `[N, A]` (π0's may be one row broadcast,
/// `[1, A]`, for a vector default).
pub fn kl(log_pi: Tensor<2>, log_pi0: Tensor<2>) -> Tensor<2> {
    (log_pi.clone().exp() * (log_pi - log_pi0)).sum_dim(1)
}

/// Plain-slice log-softmax of one row (actors and `zoo infer`, no tensors).
pub fn log_softmax_row(logits: &[f32]) -> Vec<f32> {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let z = logits.iter().map(|l| (l - max).exp()).sum::<f32>().ln() + max;
    logits.iter().map(|l| l - z).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::tensors::test_support::{t, vals};

    #[test]
    fn kl_to_uniform_is_log_a_minus_entropy() {
        let logits = t(2, vec![1.0, -0.5, 2.0, 0.0, 0.3, 0.3, 0.3, -4.0]);
        let lp = log_probs(logits);
        let uniform = t(1, vec![(0.25f32).ln(); 4]);
        let k = vals(kl(lp.clone(), uniform));
        let h = vals(entropy(lp));
        for (k, h) in k.iter().zip(&h) {
            assert!((k - ((4.0f32).ln() - h)).abs() < 1e-6, "{k} {h}");
        }
    }

    #[test]
    fn taken_and_row_softmax_agree_by_hand() {
        let logits = vec![0.0, (3.0f32).ln()];
        let lp = log_softmax_row(&logits);
        assert!((lp[1] - 0.75f32.ln()).abs() < 1e-6 && (lp[0] - 0.25f32.ln()).abs() < 1e-6);
        let got = vals(taken(log_probs(t(1, logits)), t(1, vec![0.0, 1.0])));
        assert!((got[0] - 0.75f32.ln()).abs() < 1e-6);
        // KL of a distribution to itself is zero.
        let same = log_probs(t(1, vec![0.2, -1.0, 0.7]));
        assert!(vals(kl(same.clone(), same))[0].abs() < 1e-7);
    }
}
