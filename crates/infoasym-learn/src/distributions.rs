//! Diagonal Gaussians: log-probabilities, entropies and the analytic KL, for burn tensors (the
//! learner) and for plain slices (actors, tests).
//!
//! Policies are plain (untransformed) Gaussians with a tanh on the mean only, as acme's
//! `MultivariateNormalDiagHead(tanh_mean=True)`; the environment clips samples to [-1, 1].

use burn::tensor::Tensor;

const LOG_2PI: f32 = 1.837_877_1;

/// KL[N(μ1, σ1) ‖ N(μ2, σ2)] summed over the last dimension. Shapes `[N, A]` → `[N, 1]`.
pub fn kl(mu1: Tensor<2>, s1: Tensor<2>, mu2: Tensor<2>, s2: Tensor<2>) -> Tensor<2> {
    let var1 = s1.clone().powi_scalar(2);
    let var2 = s2.clone().powi_scalar(2);
    let diff = (mu1 - mu2).powi_scalar(2);
    (s2.log() - s1.log() + (var1 + diff) / (var2 * 2.0) - 0.5).sum_dim(1)
}

/// Log-density of `a` under N(μ, σ), summed over the last dimension: `[N, A]` → `[N, 1]`.
pub fn log_prob(mu: Tensor<2>, sigma: Tensor<2>, a: Tensor<2>) -> Tensor<2> {
    let z = (a - mu) / sigma.clone();
    (z.powi_scalar(2) + sigma.log() * 2.0 + LOG_2PI).sum_dim(1) * (-0.5)
}

/// Differential entropy of N(μ, σ): `[N, A]` → `[N, 1]`.
pub fn entropy(sigma: Tensor<2>) -> Tensor<2> {
    (sigma.log() + 0.5 * (1.0 + LOG_2PI)).sum_dim(1)
}

/// Scalar KL[N(μ1, σ1) ‖ N(μ2, σ2)] for one state.
pub fn kl_slice(mu1: &[f32], s1: &[f32], mu2: &[f32], s2: &[f32]) -> f32 {
    (0..mu1.len())
        .map(|i| (s2[i] / s1[i]).ln() + (s1[i].powi(2) + (mu1[i] - mu2[i]).powi(2)) / (2.0 * s2[i].powi(2)) - 0.5)
        .sum()
}

/// Scalar log-density of `a` under N(μ, σ).
pub fn log_prob_slice(mu: &[f32], sigma: &[f32], a: &[f32]) -> f32 {
    -0.5 * (0..mu.len()).map(|i| ((a[i] - mu[i]) / sigma[i]).powi(2) + 2.0 * sigma[i].ln() + LOG_2PI).sum::<f32>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn analytic_kl_matches_monte_carlo() {
        let (mu1, s1) = ([0.3f32, -0.5, 0.1], [0.4f32, 0.9, 0.2]);
        let (mu2, s2) = ([0.0f32, 0.2, -0.3], [0.6f32, 0.5, 0.35]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let n = 200_000;
        let mut acc = 0.0f64;
        for _ in 0..n {
            let a: Vec<f32> = (0..3)
                .map(|i| {
                    let e: f32 = StandardNormal.sample(&mut rng);
                    mu1[i] + s1[i] * e
                })
                .collect();
            acc += (log_prob_slice(&mu1, &s1, &a) - log_prob_slice(&mu2, &s2, &a)) as f64;
        }
        let mc = (acc / n as f64) as f32;
        let exact = kl_slice(&mu1, &s1, &mu2, &s2);
        assert!((mc - exact).abs() < 0.02 * exact.max(0.1), "MC {mc} vs analytic {exact}");
        // The tensor version agrees with the slice version.
        let dev = burn::tensor::Device::flex();
        let t = |v: &[f32]| Tensor::<2>::from_data(burn::tensor::TensorData::new(v.to_vec(), [1, 3]), &dev);
        let k: f32 = kl(t(&mu1), t(&s1), t(&mu2), t(&s2)).into_scalar();
        assert!((k - exact).abs() < 1e-5);
        let lp: f32 = log_prob(t(&mu1), t(&s1), t(&mu2)).into_scalar();
        assert!((lp - log_prob_slice(&mu1, &s1, &mu2)).abs() < 1e-4);
        assert!(kl_slice(&mu1, &s1, &mu1, &s1).abs() < 1e-7);
    }
}
