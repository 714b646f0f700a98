//! The information-bottleneck view (§4.1): E[KL[π‖π0]] ≥ I(x^G; a | x^D).
//!
//! Under the normalised discounted occupancy ρ(s) = (1−γ) d(s), with states s = (x^D, x^G), the
//! conditional mutual information is E_ρ[KL[π(·|s) ‖ π̄(·|x^D)]] with π̄ the ρ-average of π over the
//! states sharing x^D — exactly the eq. 4 default. For any other π0 the gap is
//! E_ρ(x^D)[KL[π̄ ‖ π0]] ≥ 0.

use crate::TabularMdp;
use crate::default_policy::optimal_default;
use crate::soft_vi::kl_per_state;

/// Occupancy-weighted mean of KL[π(·|s) ‖ π0(·|s)], normalised per step.
pub fn expected_kl(mdp: &TabularMdp, pi: &[f64], pi0: &[f64], occupancy: &[f64]) -> f64 {
    let total: f64 = occupancy.iter().sum();
    let kl = kl_per_state(mdp, pi, pi0);
    occupancy.iter().zip(&kl).filter(|(d, _)| **d > 0.0).map(|(d, k)| d * k).sum::<f64>() / total
}

/// I(x^G; a | x^D) under the normalised occupancy of π (nats per step).
pub fn conditional_mutual_information(mdp: &TabularMdp, pi: &[f64], occupancy: &[f64]) -> f64 {
    let pbar = mdp.expand_default(&optimal_default(mdp, pi, occupancy));
    expected_kl(mdp, pi, &pbar, occupancy)
}
