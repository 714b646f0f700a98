//! α, the weight of KL[π ‖ π0]: one controller for both learners (SVG(0) and V-trace), so an
//! arm of either is set the same three ways — a constant, a linear schedule over learner steps,
//! or a target KL held by a dual step on log α ([`crate::alpha_dual`]). The paper tunes a
//! constant α per task and arm; a target in nats per step says the same thing for defaults of
//! any width and rewards of any scale, which is why both learners need it.

use crate::alpha_dual::{AlphaDual, DEFAULT_ALPHA_LR};
use crate::config::AlphaSchedule;

/// How α is set, and the state it needs (the dual variable is checkpointed with the learner).
#[derive(Debug, Clone, PartialEq)]
pub enum Alpha {
    /// α fixed.
    Constant(f32),
    /// α moving linearly from `start` to `final_alpha` over `steps` learner steps, then held.
    Linear {
        /// α at step 0.
        start: f32,
        /// α from `steps` on.
        final_alpha: f32,
        /// Learner steps of the move.
        steps: u64,
    },
    /// α held at a target KL by a dual step.
    TargetKl(AlphaDual),
}

impl Alpha {
    /// From an experiment's settings: `alpha` (the constant, the schedule's start or the dual's
    /// starting point), its schedule, and `target_kl` with the dual's step size (default
    /// SPiRL's 3e-4). The settings were validated where they were read (a target KL with a
    /// schedule is refused there).
    pub fn from_settings(alpha: f32, schedule: AlphaSchedule, target_kl: Option<f32>, lr: Option<f64>) -> Self {
        match (target_kl, schedule) {
            (Some(t), _) => Alpha::TargetKl(AlphaDual::new(alpha, t, lr.unwrap_or(DEFAULT_ALPHA_LR))),
            (None, AlphaSchedule::Constant) => Alpha::Constant(alpha),
            (None, AlphaSchedule::Linear { final_alpha, steps }) => Alpha::Linear { start: alpha, final_alpha, steps },
        }
    }

    /// α at learner step `step`.
    pub fn at(&self, step: u64) -> f32 {
        match self {
            Alpha::Constant(a) => *a,
            Alpha::Linear { start, final_alpha, steps } => {
                let f = (step as f32 / (*steps).max(1) as f32).min(1.0);
                start + (final_alpha - start) * f
            }
            Alpha::TargetKl(dual) => dual.alpha(),
        }
    }

    /// After an update: the dual step from that batch's mean KL[π‖π0] (nothing for a constant
    /// or a schedule).
    pub fn observe_kl(&mut self, mean_kl: f32) {
        if let Alpha::TargetKl(dual) = self {
            dual.update(mean_kl);
        }
    }

    /// The dual variable, when α has one (for checkpoints).
    pub fn dual(&self) -> Option<&AlphaDual> {
        match self {
            Alpha::TargetKl(dual) => Some(dual),
            _ => None,
        }
    }

    /// Restores the dual variable from a checkpoint (an error when α has none to restore).
    pub fn restore_dual(&mut self, restored: AlphaDual) -> Result<(), String> {
        match self {
            Alpha::TargetKl(dual) => {
                *dual = restored;
                Ok(())
            }
            _ => Err("the checkpoint has a dual variable for α but this run's α has none".into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Alpha;
    use crate::config::AlphaSchedule;

    #[test]
    fn each_rule_gives_its_alpha() {
        assert_eq!(Alpha::from_settings(0.01, AlphaSchedule::Constant, None, None).at(1_000_000), 0.01);
        let linear = Alpha::from_settings(0.1, AlphaSchedule::Linear { final_alpha: 0.0, steps: 100 }, None, None);
        assert_eq!((linear.at(0), linear.at(50), linear.at(100), linear.at(10_000)), (0.1, 0.05, 0.0, 0.0));
        let mut dual = Alpha::from_settings(0.01, AlphaSchedule::Constant, Some(2.0), Some(1e-2));
        assert!((dual.at(0) - 0.01).abs() < 1e-9);
        for _ in 0..100 {
            dual.observe_kl(5.0);
        }
        assert!(dual.at(0) > 0.02, "a KL above the target raises α: {}", dual.at(0));
        let mut constant = Alpha::Constant(0.5);
        constant.observe_kl(100.0);
        assert_eq!(constant.at(7), 0.5);
        assert!(constant.restore_dual(dual.dual().unwrap().clone()).is_err());
    }
}
