//! The catalogue of walkers and tasks (`infoasym env list`).

use crate::task_spec::*;
use crate::{EnvError, PhysicsEnv};
use infoasym_spec::Env;
use serde::Serialize;

/// Every task kind with its default parameters.
pub fn all_tasks() -> Vec<TaskConfig> {
    TaskConfig::all_defaults()
}

/// One walker × task combination, as `env list` reports it.
#[derive(Debug, Clone, Serialize)]
pub struct EnvDescription {
    /// Walker name.
    pub walker: String,
    /// Task kind.
    pub task: String,
    /// Actuator names.
    pub actions: Vec<String>,
    /// `(group, offset, dim, fields)`.
    pub groups: Vec<infoasym_spec::GroupLayout>,
    /// Control timestep, s.
    pub control_dt: f32,
    /// Episode length in control steps.
    pub max_steps: usize,
}

/// Describes every walker × task combination with default parameters.
pub fn describe_all() -> Result<Vec<EnvDescription>, EnvError> {
    let mut out = Vec::new();
    for walker in WalkerKind::ALL {
        for task in all_tasks() {
            let spec = TaskSpec::new(walker, task);
            let env = PhysicsEnv::new(&spec)?;
            out.push(EnvDescription {
                walker: walker.name().into(),
                task: spec.task.kind().into(),
                actions: env.action_spec().names.clone(),
                groups: env.observation_spec().groups.clone(),
                control_dt: env.control_dt(),
                max_steps: env.max_steps(),
            });
        }
    }
    Ok(out)
}
