//! KL strength by a target divergence (`agent.target_kl`): α = exp(log α), with log α learned by
//! a dual step on the loss α·stopgrad(δ − D̄), D̄ the batch's mean KL[π‖π0] and δ the target (as
//! SPiRL holds its policy near its skill prior). The loss's log α gradient is α(δ − D̄), so a
//! descent step raises α while the policy strays further than δ from the default and lowers it
//! while it stays closer.
//!
//! Why a dual step: the pull of the KL on the policy's mean scales as α/σ0², so one constant α
//! means very different things for defaults of different widths and tasks of different reward
//! scales; a target in nats per step is the same statement for all of them. The step is Adam on
//! the one scalar (SPiRL's optimiser and step size 3e-4 by default), so α moves by at most about
//! the step size in log space per update, whatever the KL's scale.

use serde::{Deserialize, Serialize};

/// SPiRL's step size for log α.
pub const DEFAULT_ALPHA_LR: f64 = 3e-4;

/// The dual variable log α and its Adam moments (checkpointed with the learner).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlphaDual {
    /// Target KL[π‖π0] δ, nats per step.
    pub target: f32,
    /// Adam step size.
    pub lr: f64,
    /// log α.
    pub log_alpha: f64,
    m: f64,
    v: f64,
    t: u64,
}

impl AlphaDual {
    /// Starts at α = `alpha` (> 0) with target δ = `target`.
    pub fn new(alpha: f32, target: f32, lr: f64) -> Self {
        AlphaDual { target, lr, log_alpha: f64::from(alpha).ln(), m: 0.0, v: 0.0, t: 0 }
    }

    /// The current α.
    pub fn alpha(&self) -> f32 {
        self.log_alpha.exp() as f32
    }

    /// One Adam step on log α given the batch's mean KL (a non-finite KL leaves α unchanged:
    /// the learner reports the loss that caused it).
    pub fn update(&mut self, mean_kl: f32) {
        if !mean_kl.is_finite() {
            return;
        }
        const B1: f64 = 0.9;
        const B2: f64 = 0.999;
        const EPS: f64 = 1e-8;
        let grad = self.log_alpha.exp() * (f64::from(self.target) - f64::from(mean_kl));
        self.t += 1;
        self.m = B1 * self.m + (1.0 - B1) * grad;
        self.v = B2 * self.v + (1.0 - B2) * grad * grad;
        let t = self.t.min(i32::MAX as u64) as i32;
        let m_hat = self.m / (1.0 - B1.powi(t));
        let v_hat = self.v / (1.0 - B2.powi(t));
        self.log_alpha -= self.lr * m_hat / (v_hat.sqrt() + EPS);
    }
}

#[cfg(test)]
mod tests {
    use super::AlphaDual;

    #[test]
    fn alpha_rises_while_the_kl_is_above_the_target_and_falls_below_it() {
        let mut dual = AlphaDual::new(0.01, 2.0, 1e-2);
        for _ in 0..100 {
            dual.update(5.0);
        }
        let high = dual.alpha();
        assert!(high > 0.01 * 2.0, "α after 100 steps with KL 5 > target 2: {high}");
        for _ in 0..300 {
            dual.update(0.5);
        }
        assert!(dual.alpha() < high / 2.0, "α after KL 0.5 < target 2: {} (was {high})", dual.alpha());
    }

    #[test]
    fn alpha_stays_put_at_the_target_and_on_a_non_finite_kl() {
        let mut dual = AlphaDual::new(0.05, 3.0, 1e-2);
        dual.update(3.0);
        dual.update(f32::NAN);
        assert!((dual.alpha() - 0.05).abs() < 1e-7, "{}", dual.alpha());
    }

    #[test]
    fn a_step_moves_log_alpha_by_about_the_step_size() {
        let mut dual = AlphaDual::new(1.0, 1.0, 1e-3);
        dual.update(100.0);
        assert!((dual.log_alpha - 1e-3).abs() < 1e-6, "{}", dual.log_alpha);
    }
}
