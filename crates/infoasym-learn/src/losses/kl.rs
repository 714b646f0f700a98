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
