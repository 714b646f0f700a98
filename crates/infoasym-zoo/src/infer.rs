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
    let arch = manifest.gaussian()?;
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

/// A categorical default's action probabilities after an episode's inputs `steps` (each the
/// manifest's selected layout; a recurrent default reads them in order from a zero state, the
/// others only the last), from manifest and weights alone.
pub fn infer_categorical(
    manifest: &Manifest,
    tensors: &BTreeMap<String, Tensor>,
    steps: &[Vec<f32>],
) -> Result<Vec<f32>, ZooError> {
    let reference = format!("{}@{}", manifest.name, manifest.version);
    let arch = manifest.architecture.categorical.as_ref().ok_or_else(|| ZooError::Incompatible {
        reference: reference.clone(),
        why: "it is a gaussian_mlp default: infer it with an observation (--obs), not a step sequence".into(),
    })?;
    if steps.is_empty() {
        return Err(ZooError::Invalid { what: "input", value: "[]".into(), why: "at least one step".into() });
    }
    for (t, x) in steps.iter().enumerate() {
        if x.len() != arch.layout.dim() {
            return Err(ZooError::Incompatible {
                reference: reference.clone(),
                why: format!("step {t} has {} values; the input layout needs {}", x.len(), arch.layout.dim()),
            });
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(ZooError::Invalid {
                what: "input",
                value: x[i].to_string(),
                why: format!("step {t}, value {i} is not finite"),
            });
        }
    }
    let empty: &[f32] = &[];
    let lookup = |name: &str| tensors.get(name).map_or(empty, |t| t.data.as_slice());
    let logits = arch.forward_sequence(&lookup, steps);
    let last = logits.last().cloned().unwrap_or_default();
    let max = last.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let z: f32 = last.iter().map(|l| (l - max).exp()).sum();
    Ok(last.iter().map(|l| (l - max).exp() / z).collect())
}
