//! The critic's loss: ½ (Q^ret − Q_O(x_t, a_t))², a masked mean over real transitions.

use burn::tensor::Tensor;

/// ½ Σ mask·(target − q)² / count, for `[N, 1]` critic outputs, targets and mask. `count` is the
/// number of real transitions (padding has mask 0 and adds nothing).
pub fn critic_loss(q: Tensor<2>, targets: Tensor<2>, mask: Tensor<2>, count: f32) -> Tensor<1> {
    ((targets - q).powi_scalar(2) * mask).sum() * (0.5 / count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    fn column(v: &[f32], device: &Device) -> Tensor<2> {
        Tensor::from_data(TensorData::new(v.to_vec(), [v.len(), 1]), device)
    }

    #[test]
    fn masked_half_squared_error_and_its_gradient() {
        let dev = Device::flex().autodiff();
        let q = column(&[1.0, 2.0, 5.0], &dev).require_grad();
        let loss = critic_loss(q.clone(), column(&[2.0, 0.0, -100.0], &dev), column(&[1.0, 1.0, 0.0], &dev), 2.0);
        // ½ (1² + 2²) / 2; the padded third row counts for nothing.
        assert!((loss.clone().into_scalar::<f32>() - 1.25).abs() < 1e-6);
        let grad = q.grad(&loss.backward()).expect("gradient").into_data().try_to_vec::<f32>().expect("f32");
        assert_eq!(grad, vec![-0.5, 1.0, 0.0], "d/dq = mask·(q − target)/count");
    }
}
