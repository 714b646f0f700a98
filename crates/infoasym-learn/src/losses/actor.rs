//! The actor's SVG(0) loss: −Q_T(x, μ_O + σ_O·ε) + weight · penalty, a masked mean.
//!
//! The action is reparameterised, so the gradient reaches the actor through the (target) critic's
//! input; the critic itself takes no gradient (the caller passes a `no_grad` critic). The penalty
//! is the scheme's regulariser (`kl::regularizer`): KL[π ‖ π0] for the method, −H\[π\] for the
//! entropy schemes. An optional penalty on the head's pre-activations (`head_penalty`) keeps
//! the squashing of the mean and σ where it still passes a gradient.

use burn::tensor::Tensor;

/// −Σ mask·q_π / count + weight · Σ mask·penalty / count, for `[N, 1]` inputs.
pub fn actor_loss(q_pi: Tensor<2>, penalty: Option<Tensor<2>>, weight: f32, mask: Tensor<2>, count: f32) -> Tensor<1> {
    let loss = -(q_pi * mask.clone()).sum() / count;
    match penalty {
        Some(pen) => loss + (pen * mask).sum() * (weight / count),
        None => loss,
    }
}

/// Σ mask·Σⱼ oⱼ² / count for the head's pre-activations `logits` `[N, 2A]` and `mask` `[N, 1]`
/// (`head_penalty`: weighted by the caller, added to [`actor_loss`]).
pub fn head_logit_penalty(logits: Tensor<2>, mask: Tensor<2>, count: f32) -> Tensor<1> {
    ((logits.clone() * logits).sum_dim(1) * mask).sum() / count
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    fn column(v: &[f32], device: &Device) -> Tensor<2> {
        Tensor::from_data(TensorData::new(v.to_vec(), [v.len(), 1]), device)
    }

    #[test]
    fn maximises_q_and_pays_the_weighted_penalty_on_real_transitions_only() {
        let dev = Device::flex().autodiff();
        let q = column(&[3.0, 1.0, 50.0], &dev).require_grad();
        let pen = column(&[2.0, 4.0, 50.0], &dev).require_grad();
        let mask = column(&[1.0, 1.0, 0.0], &dev);
        let loss = actor_loss(q.clone(), Some(pen.clone()), 0.5, mask.clone(), 2.0);
        // −(3 + 1)/2 + 0.5·(2 + 4)/2
        assert!((loss.clone().into_scalar::<f32>() - (-2.0 + 1.5)).abs() < 1e-6);
        let grads = loss.backward();
        let dq = q.grad(&grads).expect("gradient").into_data().try_to_vec::<f32>().expect("f32");
        let dpen = pen.grad(&grads).expect("gradient").into_data().try_to_vec::<f32>().expect("f32");
        assert_eq!(dq, vec![-0.5, -0.5, 0.0]);
        assert_eq!(dpen, vec![0.25, 0.25, 0.0]);
        let plain = actor_loss(column(&[3.0, 1.0, 50.0], &dev), None, 0.5, mask, 2.0);
        assert!((plain.into_scalar::<f32>() + 2.0).abs() < 1e-6);
    }

    #[test]
    fn the_head_penalty_sums_squared_logits_over_real_transitions_and_pulls_them_to_zero() {
        let dev = Device::flex().autodiff();
        let logits = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, -2.0, 3.0, 0.5, 9.0, 9.0], [3, 2]), &dev)
            .require_grad();
        let mask = column(&[1.0, 1.0, 0.0], &dev);
        let pen = head_logit_penalty(logits.clone(), mask, 2.0);
        // (1 + 4 + 9 + 0.25) / 2; the padded row's 81 + 81 does not count
        assert!((pen.clone().into_scalar::<f32>() - 7.125).abs() < 1e-6);
        let grads = pen.backward();
        let d = logits.grad(&grads).expect("gradient").into_data().try_to_vec::<f32>().expect("f32");
        // 2·o/count, of the logit's sign (towards zero under descent), none on the padded row
        assert_eq!(d, vec![1.0, -2.0, 3.0, 0.5, 0.0, 0.0]);
    }
}
