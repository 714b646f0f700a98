//! Small tensor helpers the update (`learning.rs`) and its no-gradient target passes
//! (`targets.rs`) share: plain buffers in and out, the t < K / t ≥ 1 views of a pass over all
//! K + 1 steps, a batch's shapes. Their own module, so neither of the two imports the other for
//! them.

use crate::batch::Batch;
use burn::tensor::{Device, Tensor, TensorData};

pub(crate) fn tensor(data: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data, [rows, cols]), device)
}

pub(crate) fn to_vec(t: Tensor<2>) -> Vec<f32> {
    t.into_data().try_to_vec().unwrap_or_default()
}

pub(crate) fn scalar(t: Tensor<1>) -> f32 {
    t.into_scalar()
}

/// The rows at t < K of a `[B(K+1), D]` tensor laid out sequence by sequence, `[BK, D]`.
pub(crate) fn at_now(t: Tensor<2>, b: usize, k: usize) -> Tensor<2> {
    time_window(t, b, k, 0)
}

/// The rows at t ≥ 1 (the next states) of a `[B(K+1), D]` tensor, `[BK, D]`.
pub(crate) fn at_next(t: Tensor<2>, b: usize, k: usize) -> Tensor<2> {
    time_window(t, b, k, 1)
}

fn time_window(t: Tensor<2>, b: usize, k: usize, start: usize) -> Tensor<2> {
    let d = t.dims()[1];
    t.reshape([b, k + 1, d]).narrow(1, start, k).reshape([b * k, d])
}

/// A plain-device tensor as a constant on the autodiff device (no graph behind it).
pub(crate) fn on_device(t: Tensor<2>, device: &Device) -> Tensor<2> {
    Tensor::from_data(t.into_data(), device)
}

/// Sizes of one batch: B sequences of K transitions, A actions, N = BK, N_all = B(K + 1).
pub(crate) struct Shapes {
    pub b: usize,
    pub k: usize,
    pub a: usize,
    pub n: usize,
    pub n_all: usize,
    /// Real (unpadded) transitions.
    pub count: f32,
}

impl Shapes {
    pub(crate) fn of(batch: &Batch) -> Self {
        let (b, k) = (batch.batch, batch.len);
        Shapes { b, k, a: batch.action_dim, n: b * k, n_all: b * (k + 1), count: batch.count() }
    }
}

/// Test helpers: a `[rows, len / rows]` tensor on the plain device, and its values.
#[cfg(test)]
pub(crate) mod test_support {
    use burn::tensor::{Device, Tensor, TensorData};

    pub(crate) fn t(rows: usize, v: Vec<f32>) -> Tensor<2> {
        let cols = v.len() / rows;
        Tensor::from_data(TensorData::new(v, [rows, cols]), &Device::flex())
    }

    pub(crate) fn vals(x: Tensor<2>) -> Vec<f32> {
        x.into_data().try_to_vec::<f32>().expect("f32")
    }
}
