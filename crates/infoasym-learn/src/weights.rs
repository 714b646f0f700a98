//! Network weights as safetensors bytes: the interface the zoo plugs into.
//!
//! Same weights ⇒ same bytes ⇒ same sha256: burn-store's default metadata is a HashMap written
//! in iteration order (5 byte images in 8 saves, measured in `../shared/notes/`), so it is
//! cleared before every save.

use crate::LearnError;
use crate::networks::{Critic, GaussianPolicy};
use burn::module::Module;
use burn::store::{ModuleSnapshot, SafetensorsStore};
use burn::tensor::Device;
use infoasym_spec::PolicyArchitecture;

/// A default policy to load into training: its architecture (with the exact input layout it
/// expects) and its safetensors bytes.
#[derive(Debug, Clone)]
pub struct LoadedDefault {
    /// Architecture, including the information-set layout.
    pub arch: PolicyArchitecture,
    /// safetensors bytes (already verified by the registry).
    pub weights: Vec<u8>,
    /// The frozen input normalisation it was trained with (its manifest's), over its layout.
    pub normalization: Option<infoasym_spec::Affine>,
    /// Where it came from (`name@version`), for logs.
    pub source: String,
}

/// Serialises any module to deterministic safetensors bytes.
pub fn module_bytes<M: Module + ModuleSnapshot>(module: &M) -> Result<Vec<u8>, LearnError> {
    let mut store = SafetensorsStore::from_bytes(None).clear_metadata();
    module.save_into(&mut store).map_err(|e| LearnError::Weights(e.to_string()))?;
    store.get_bytes().map_err(|e| LearnError::Weights(e.to_string()))
}

fn load_into<M: Module + ModuleSnapshot>(module: &mut M, bytes: &[u8], what: &str) -> Result<(), LearnError> {
    let mut store = SafetensorsStore::from_bytes(Some(bytes.to_vec()));
    let result = module.load_from(&mut store).map_err(|e| LearnError::Weights(format!("{what}: {e}")))?;
    if !result.missing.is_empty() || !result.unused.is_empty() || !result.errors.is_empty() {
        return Err(LearnError::Weights(format!(
            "{what}: missing {:?}, unexpected {:?}, errors {:?}",
            result.missing.iter().map(|m| &m.0).collect::<Vec<_>>(),
            result.unused,
            result.errors
        )));
    }
    Ok(())
}

/// A policy for `arch` with weights from `bytes`.
pub fn load_policy(arch: &PolicyArchitecture, bytes: &[u8], device: &Device) -> Result<GaussianPolicy, LearnError> {
    let mut policy = GaussianPolicy::blank(arch, device);
    load_into(&mut policy, bytes, "policy")?;
    Ok(policy)
}

/// A critic with weights from `bytes`.
pub fn load_critic(
    arch: &PolicyArchitecture,
    sizes: &[usize],
    layer_norm: bool,
    bytes: &[u8],
    device: &Device,
) -> Result<Critic, LearnError> {
    let mut critic = Critic::blank(arch, sizes, layer_norm, device);
    load_into(&mut critic, bytes, "critic")?;
    Ok(critic)
}

/// Returns the first non-finite f32 in safetensors `bytes`, if any.
pub fn check_finite(bytes: &[u8]) -> Result<(), f32> {
    let Ok(st) = safetensors::SafeTensors::deserialize(bytes) else { return Ok(()) };
    for (_, view) in st.tensors() {
        for c in view.data().chunks_exact(4) {
            let v = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
            if !v.is_finite() {
                return Err(v);
            }
        }
    }
    Ok(())
}
