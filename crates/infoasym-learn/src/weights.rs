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

pub(crate) fn load_into<M: Module + ModuleSnapshot>(
    module: &mut M,
    bytes: &[u8],
    what: &str,
) -> Result<(), LearnError> {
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

/// Every tensor of `module` by name, as f32 values (what a saved safetensors file holds).
pub fn named_tensors<M: Module + ModuleSnapshot>(module: &M) -> Vec<(String, Vec<f32>)> {
    let Ok(bytes) = module_bytes(module) else { return Vec::new() };
    let Ok(st) = safetensors::SafeTensors::deserialize(&bytes) else { return Vec::new() };
    st.tensors()
        .into_iter()
        .map(|(name, view)| {
            (name, view.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
        })
        .collect()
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

/// `loaded` grown to read `layout` (a superset of its own groups, in the task's order): the first
/// layer gains zero-weight rows for the groups it did not read, so the widened network computes
/// exactly the released function until training moves those rows. Task groups cannot be added
/// (they pass through an encoder the release does not have), nor can a release with a frozen
/// input normalisation be widened (its statistics do not cover the new inputs).
pub fn widen_default(loaded: &LoadedDefault, layout: &infoasym_spec::InfoLayout) -> Result<LoadedDefault, LearnError> {
    use infoasym_spec::ObsGroup;
    let fail = |why: String| LearnError::Config(format!("widen_default: {}: {why}", loaded.source));
    if loaded.normalization.is_some() {
        return Err(fail("its inputs are normalised by frozen statistics that do not cover new groups".into()));
    }
    let old = &loaded.arch.layout;
    for g in &old.groups {
        match layout.groups.iter().find(|n| n.group == g.group) {
            Some(n) if n.dim == g.dim && n.fields == g.fields => {}
            Some(n) => return Err(fail(format!("its {} group is {} wide, the task's {}", g.group, g.dim, n.dim))),
            None => return Err(fail(format!("default_info leaves out {}, which it reads", g.group))),
        }
    }
    if let Some(g) =
        layout.groups.iter().find(|n| n.group == ObsGroup::Task && !old.groups.iter().any(|o| o.group == n.group))
    {
        return Err(fail(format!("cannot add the {} group: it would need a task encoder", g.group)));
    }
    let first = if loaded.arch.hidden.is_empty() { "head.weight" } else { "mlp.layers.0.weight" };
    let st = safetensors::SafeTensors::deserialize(&loaded.weights).map_err(|e| fail(e.to_string()))?;
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (name, view) in st.tensors() {
        if view.dtype() != safetensors::Dtype::F32 {
            return Err(fail(format!("{name} is {:?}, not f32", view.dtype())));
        }
        let (mut shape, mut data) = (view.shape().to_vec(), view.data().to_vec());
        if name == first {
            let (rows, width) = (old.dim().max(1), shape.get(1).copied().unwrap_or(0));
            if shape.len() != 2 || shape[0] != rows || old.groups.is_empty() {
                return Err(fail(format!("{name} has shape {shape:?}, expected [{rows}, _] over a non-empty layout")));
            }
            let row_bytes = width * 4;
            let mut grown = Vec::with_capacity(layout.dim() * row_bytes);
            for n in &layout.groups {
                match old.groups.iter().find(|o| o.group == n.group) {
                    Some(o) => grown.extend_from_slice(&data[o.offset * row_bytes..(o.offset + o.dim) * row_bytes]),
                    None => grown.resize(grown.len() + n.dim * row_bytes, 0),
                }
            }
            shape[0] = layout.dim();
            data = grown;
        }
        tensors.push((name, shape, data));
    }
    let views = tensors
        .iter()
        .map(|(name, shape, data)| {
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), data)
                .map(|v| (name.clone(), v))
                .map_err(|e| fail(e.to_string()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let weights = safetensors::serialize(views, None).map_err(|e| fail(e.to_string()))?;
    let arch = infoasym_spec::PolicyArchitecture { layout: layout.clone(), ..loaded.arch.clone() };
    Ok(LoadedDefault { arch, weights, normalization: None, source: format!("{} widened", loaded.source) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::networks::seeded_init;
    use crate::tensors::{tensor, to_vec};
    use infoasym_spec::{GroupLayout, InfoLayout, ObsGroup};

    fn slice(group: ObsGroup, offset: usize, dim: usize) -> GroupLayout {
        GroupLayout { group, offset, dim, fields: vec![(format!("{group}_values"), dim)], image: None }
    }

    fn proprio_default(device: &Device) -> LoadedDefault {
        let arch = PolicyArchitecture {
            layout: InfoLayout { groups: vec![slice(ObsGroup::Proprio, 0, 3)] },
            action_dim: 2,
            hidden: vec![4],
            task_encoder: 0,
            sigma_min: 0.1,
            sigma_max: 1.0,
            image_encoder: None,
        };
        let net = seeded_init(device, 7, || GaussianPolicy::new(&arch, device));
        LoadedDefault { arch, weights: module_bytes(&net).unwrap(), normalization: None, source: "test@1".into() }
    }

    #[test]
    fn a_widened_default_ignores_its_new_inputs_until_it_learns_them() {
        let device = Device::flex();
        let loaded = proprio_default(&device);
        // The box ahead of proprioception, to check rows land at their new offsets.
        let wide = InfoLayout { groups: vec![slice(ObsGroup::Box, 0, 2), slice(ObsGroup::Proprio, 2, 3)] };
        let widened = widen_default(&loaded, &wide).unwrap();
        assert_eq!(widened.arch.layout, wide);
        let narrow = load_policy(&loaded.arch, &loaded.weights, &device).unwrap();
        let grown = load_policy(&widened.arch, &widened.weights, &device).unwrap();
        let proprio = [0.3, -1.2, 0.7];
        let (m, s) = narrow.forward(tensor(proprio.to_vec(), 1, 3, &device));
        for boxed in [[0.0, 0.0], [5.0, -3.0]] {
            let x = [boxed[0], boxed[1], proprio[0], proprio[1], proprio[2]];
            let (mw, sw) = grown.forward(tensor(x.to_vec(), 1, 5, &device));
            assert_eq!(to_vec(mw), to_vec(m.clone()));
            assert_eq!(to_vec(sw), to_vec(s.clone()));
        }
    }

    #[test]
    fn widening_refuses_to_drop_a_group_or_add_a_task_group() {
        let device = Device::flex();
        let loaded = proprio_default(&device);
        let dropped = InfoLayout { groups: vec![slice(ObsGroup::Box, 0, 2)] };
        let err = widen_default(&loaded, &dropped).unwrap_err().to_string();
        assert!(err.contains("leaves out proprio"), "{err}");
        let task = InfoLayout { groups: vec![slice(ObsGroup::Proprio, 0, 3), slice(ObsGroup::Task, 3, 4)] };
        let err = widen_default(&loaded, &task).unwrap_err().to_string();
        assert!(err.contains("task encoder"), "{err}");
    }
}
