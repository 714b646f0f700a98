//! The default policy's loss: distil π into π0 by Σ mask·KL / count, with π's parameters as
//! constants (only π0 learns from it). The KL's direction follows the scheme: KL[π ‖ π0] for the
//! method (the paper's eq. 2), KL[π0 ‖ π] for the flipped schemes.

use crate::distributions::kl;
use burn::tensor::Tensor;

/// Σ mask·KL / count between π = N(m, s) (constants) and π0 = N(m0, s0), `[N, A]` parameters and
/// a `[N, 1]` mask; `flipped` selects KL[π0 ‖ π].
pub fn distillation_loss(
    policy: (Tensor<2>, Tensor<2>),
    default: (Tensor<2>, Tensor<2>),
    flipped: bool,
    mask: Tensor<2>,
    count: f32,
) -> Tensor<1> {
    let ((m, s), (m0, s0)) = (policy, default);
    let kl_t = if flipped { kl(m0, s0, m, s) } else { kl(m, s, m0, s0) };
    (kl_t * mask).sum() / count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distributions::kl_slice;
    use burn::tensor::{Device, TensorData};

    fn rows(v: &[f32], n: usize, device: &Device) -> Tensor<2> {
        Tensor::from_data(TensorData::new(v.to_vec(), [n, v.len() / n]), device)
    }

    #[test]
    fn zero_at_the_policy_in_either_direction_and_the_masked_kl_elsewhere() {
        let dev = Device::flex().autodiff();
        let (m, s) = (rows(&[0.2, -0.4, 0.0, 0.3], 2, &dev), rows(&[0.5, 0.7, 0.4, 0.9], 2, &dev));
        let mask = rows(&[1.0, 0.0], 2, &dev);
        for flipped in [false, true] {
            let same = distillation_loss((m.clone(), s.clone()), (m.clone(), s.clone()), flipped, mask.clone(), 1.0);
            assert!(same.into_scalar::<f32>().abs() < 1e-7);
        }
        let (m0, s0) = (rows(&[0.0, 0.0, 9.0, 9.0], 2, &dev), rows(&[1.0, 1.0, 9.0, 9.0], 2, &dev));
        let forward = distillation_loss((m.clone(), s.clone()), (m0.clone(), s0.clone()), false, mask.clone(), 1.0);
        let flipped = distillation_loss((m, s), (m0, s0), true, mask, 1.0);
        // Only row 0 is real: KL[N(m, s) ‖ N(0, 1)] and its reverse.
        let want = kl_slice(&[0.2, -0.4], &[0.5, 0.7], &[0.0, 0.0], &[1.0, 1.0]);
        let want_flipped = kl_slice(&[0.0, 0.0], &[1.0, 1.0], &[0.2, -0.4], &[0.5, 0.7]);
        assert!((forward.into_scalar::<f32>() - want).abs() < 1e-5);
        assert!((flipped.into_scalar::<f32>() - want_flipped).abs() < 1e-5);
    }
}
