//! The regulariser terms of each scheme, on burn tensors (`[N, A]` Gaussian parameters → `[N, 1]`).
//!
//! - KL[π‖π0] (the method) and its flipped direction KL[π0‖π];
//! - the entropy H\[π\] for the entropy schemes (analytic: acme's sample-based entropy evaluates
//!   log π at stop-gradient samples, whose expected gradient is zero — see the notes).
//!
//! [`regularizer`] returns the per-state penalty that is *subtracted* from values and added to
//! the actor loss (scaled by α), so every scheme is "value − α·penalty".

use crate::config::Regularization;
use crate::distributions::{entropy, kl};
use burn::tensor::Tensor;

/// Per-state penalty of `scheme` given π = N(m, s) and π0 = N(m0, s0) (π0 unused by the entropy
/// schemes, which penalise −H\[π\]).
pub fn regularizer(
    scheme: Regularization,
    m: Tensor<2>,
    s: Tensor<2>,
    prior: Option<(Tensor<2>, Tensor<2>)>,
) -> Option<Tensor<2>> {
    match (scheme, prior) {
        (Regularization::EntropyBonus | Regularization::EntropyRegularized, _) => Some(-entropy(s)),
        (Regularization::KlFlippedBonus | Regularization::KlFlippedRegularized, Some((m0, s0))) => {
            Some(kl(m0, s0, m, s))
        }
        (_, Some((m0, s0))) => Some(kl(m, s, m0, s0)),
        (_, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    fn rows(v: &[f32], device: &Device) -> Tensor<2> {
        Tensor::from_data(TensorData::new(v.to_vec(), [2, v.len() / 2]), device)
    }

    fn values(t: Tensor<2>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().expect("f32")
    }

    // Two states, two action dimensions.
    const M: [f32; 4] = [0.3, -0.5, 0.0, 0.8];
    const S: [f32; 4] = [0.4, 0.9, 0.3, 0.5];
    const M0: [f32; 4] = [0.1, -0.2, 0.4, 0.8];
    const S0: [f32; 4] = [0.6, 0.7, 0.3, 1.1];

    fn state(v: &[f32; 4], i: usize) -> &[f32] {
        &v[2 * i..2 * i + 2]
    }

    #[test]
    fn each_scheme_penalises_what_its_name_says_per_state() {
        let dev = Device::flex();
        let penalty = |scheme, prior: bool| {
            let p = prior.then(|| (rows(&M0, &dev), rows(&S0, &dev)));
            regularizer(scheme, rows(&M, &dev), rows(&S, &dev), p).map(values)
        };
        let forward: Vec<f32> = (0..2)
            .map(|i| crate::distributions::kl_slice(state(&M, i), state(&S, i), state(&M0, i), state(&S0, i)))
            .collect();
        let flipped: Vec<f32> = (0..2)
            .map(|i| crate::distributions::kl_slice(state(&M0, i), state(&S0, i), state(&M, i), state(&S, i)))
            .collect();
        // −H[π] = −Σ (ln σ + ½ ln 2πe), with or without a default.
        let neg_entropy: Vec<f32> = (0..2)
            .map(|i| {
                -state(&S, i).iter().map(|s| s.ln() + 0.5 * (1.0 + (2.0 * std::f32::consts::PI).ln())).sum::<f32>()
            })
            .collect();
        let close = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
        for scheme in [Regularization::KlBonus, Regularization::KlRegularized, Regularization::KlOldPolicy] {
            let got = penalty(scheme, true).expect("a KL scheme with a default has a penalty");
            assert!(close(&got, &forward), "{scheme:?}: {got:?} vs KL[π‖π0] {forward:?}");
            assert_eq!(penalty(scheme, false), None, "{scheme:?} without a default has no penalty");
        }
        for scheme in [Regularization::KlFlippedBonus, Regularization::KlFlippedRegularized] {
            let got = penalty(scheme, true).expect("penalty");
            assert!(close(&got, &flipped), "{scheme:?}: {got:?} vs KL[π0‖π] {flipped:?}");
        }
        for scheme in [Regularization::EntropyBonus, Regularization::EntropyRegularized] {
            for prior in [false, true] {
                let got = penalty(scheme, prior).expect("penalty");
                assert!(close(&got, &neg_entropy), "{scheme:?}: {got:?} vs −H[π] {neg_entropy:?}");
            }
        }
        // The two directions differ here (σ ≠ σ0), and the KL of a state against itself is 0.
        assert!(!close(&forward, &flipped));
        let same = regularizer(
            Regularization::KlRegularized,
            rows(&M, &dev),
            rows(&S, &dev),
            Some((rows(&M, &dev), rows(&S, &dev))),
        );
        assert!(values(same.expect("penalty")).iter().all(|v| v.abs() < 1e-6));
    }

    #[test]
    fn the_kl_gradient_pulls_the_policy_towards_the_default() {
        // ∂KL[π‖π0]/∂μ = (μ − μ0)/σ0², ∂/∂σ = −1/σ + σ/σ0²; π0's parameters enter as given.
        let dev = Device::flex().autodiff();
        let (m, s) = (rows(&M, &dev).require_grad(), rows(&S, &dev).require_grad());
        let penalty =
            regularizer(Regularization::KlRegularized, m.clone(), s.clone(), Some((rows(&M0, &dev), rows(&S0, &dev))))
                .expect("penalty");
        let grads = penalty.sum().backward();
        let dm = values(m.grad(&grads).expect("gradient"));
        let ds = values(s.grad(&grads).expect("gradient"));
        for j in 0..4 {
            let want_m = (M[j] - M0[j]) / (S0[j] * S0[j]);
            let want_s = -1.0 / S[j] + S[j] / (S0[j] * S0[j]);
            assert!((dm[j] - want_m).abs() < 1e-4, "dμ[{j}] {} vs {want_m}", dm[j]);
            assert!((ds[j] - want_s).abs() < 1e-4, "dσ[{j}] {} vs {want_s}", ds[j]);
        }
    }
}
