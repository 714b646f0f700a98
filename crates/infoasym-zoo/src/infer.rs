//! The default policy's forward pass from manifest + weights alone (no burn): what another
//! implementation would write, used by `zoo infer` and cross-checked against the learner.

use crate::ZooError;
use crate::manifest::Manifest;
use crate::strict::Tensor;
use std::collections::BTreeMap;

/// Mean and standard deviation for a *selected* raw observation (the manifest's input layout;
/// the manifest's normalisation is applied here).
pub fn infer(
    manifest: &Manifest,
    tensors: &BTreeMap<String, Tensor>,
    obs: &[f32],
) -> Result<(Vec<f32>, Vec<f32>), ZooError> {
    let arch = &manifest.architecture.policy;
    if obs.len() != arch.layout.dim() {
        let layout: Vec<String> =
            arch.layout.groups.iter().map(|g| format!("{}[{}..{}]", g.group, g.offset, g.offset + g.dim)).collect();
        return Err(ZooError::Incompatible {
            reference: format!("{}@{}", manifest.name, manifest.version),
            why: format!(
                "observation has {} values; the input layout {} needs {}",
                obs.len(),
                layout.join(", "),
                arch.layout.dim()
            ),
        });
    }
    if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
        return Err(ZooError::Invalid {
            what: "observation",
            value: obs[i].to_string(),
            why: format!("value {i} is not finite"),
        });
    }
    let empty: &[f32] = &[];
    let lookup = |name: &str| tensors.get(name).map_or(empty, |t| t.data.as_slice());
    match manifest.normalization.affine() {
        Some(norm) => {
            let mut x = obs.to_vec();
            norm.apply(&mut x);
            Ok(arch.forward(&lookup, &x))
        }
        None => Ok(arch.forward(&lookup, obs)),
    }
}
