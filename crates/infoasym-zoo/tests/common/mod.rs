//! Test fixtures: a tiny architecture with deterministic weights and a manifest for it.

#![allow(clippy::unwrap_used)]

pub mod tls;

use infoasym_spec::{InfoSet, ObsGroup, ObservationSpec, PolicyArchitecture};
use infoasym_zoo::manifest::*;

pub fn arch() -> PolicyArchitecture {
    let spec = ObservationSpec::from_groups(vec![
        (ObsGroup::Proprio, vec![("joints_pos".into(), 3)]),
        (ObsGroup::Task, vec![("target".into(), 2)]),
    ]);
    let layout = InfoSet::parse("proprio+task").unwrap().resolve(&spec).unwrap().layout();
    PolicyArchitecture {
        layout,
        action_dim: 2,
        hidden: vec![4],
        task_encoder: 3,
        sigma_min: 0.1,
        sigma_max: 1.0,
        image_encoder: None,
    }
}

/// safetensors bytes for `arch` with values `scale * sin(i)` (written by the safetensors crate,
/// not by the loader under test).
pub fn weights(scale: f32) -> Vec<u8> {
    let shapes = arch().tensor_shapes();
    let mut k = 0.0f32;
    let data: Vec<(String, Vec<usize>, Vec<u8>)> = shapes
        .into_iter()
        .map(|(n, s)| {
            let count: usize = s.iter().product();
            let bytes = (0..count)
                .flat_map(|_| {
                    k += 1.0;
                    (scale * k.sin()).to_le_bytes()
                })
                .collect();
            (n, s, bytes)
        })
        .collect();
    let views: Vec<(String, safetensors::tensor::TensorView)> = data
        .iter()
        .map(|(n, s, b)| {
            (n.clone(), safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), b).unwrap())
        })
        .collect();
    safetensors::serialize(views, None).unwrap()
}

pub fn manifest(name: &str, version: &str, w: &[u8]) -> Manifest {
    Manifest {
        schema_version: SCHEMA_VERSION,
        name: name.into(),
        version: semver::Version::parse(version).unwrap(),
        description: "test release".into(),
        walker: Some(WalkerRecord { name: "quadruped".into(), spec_version: 1, definition_sha256: "ab".repeat(32) }),
        environment: None,
        architecture: ArchitectureRecord::new(arch()),
        normalization: Normalization::of(None),
        source_task: toml::from_str("walker = \"quadruped\"\n[task]\nkind = \"walking\"\n").unwrap(),
        provenance: Provenance {
            experiment: toml::from_str("task = \"x.toml\"\n").unwrap(),
            seed: 0,
            learner_steps: 10,
            env_steps: 100,
            git_commit: "deadbeef".into(),
            git_dirty: false,
            crate_versions: Default::default(),
            date: "2026-12-12".into(),
            distillation: None,
            experiment_source: None,
        },
        evaluation: Evaluation {
            protocol: "test".into(),
            episodes: 1,
            seed: 0,
            mean_return: 1.0,
            success_rate: 0.0,
            tolerance: 0.5,
        },
        weights: WeightsRecord::for_weights(w),
    }
}
