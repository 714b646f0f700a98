//! `infoasym zoo ...` and the `--default` resolution used by `train`.

use crate::flags::DefaultArgs;
use crate::experiment::ExperimentSpec;
use infoasym_learn::LoadedDefault;
use std::path::PathBuf;

/// Resolves `--default` (or the experiment's `default`) to verified weights and a lock line.
pub fn resolve_default(
    args: &DefaultArgs,
    exp: &mut ExperimentSpec,
    _registry: &str,
    _cache: &Option<PathBuf>,
) -> anyhow::Result<Option<(LoadedDefault, String)>> {
    if let Some(mode) = args.mode {
        exp.agent.default_mode = match mode {
            crate::flags::DefaultModeArg::Frozen => infoasym_learn::DefaultMode::Frozen,
            crate::flags::DefaultModeArg::Finetune => infoasym_learn::DefaultMode::Finetune,
        };
    }
    let reference = args.reference.clone().or_else(|| exp.default.clone());
    match reference {
        None => Ok(None),
        Some(r) => anyhow::bail!("loading {r}: the zoo is not wired yet"),
    }
}
