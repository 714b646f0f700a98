//! Oracle spec files (`tasks/oracle/*.toml`).
//!
//! ```toml
//! gamma = 0.9
//! alpha = 0.2
//! iterations = 30
//! default_info = "position"   # full | position | none (gridworld); random MDPs use their classes
//! [mdp]
//! kind = "gridworld"
//! width = 5
//! height = 5
//! start = [2, 0]
//! goals = [[0, 4], [4, 4]]
//! slip = 0.1
//! ```

use crate::mdp::GridInfo;
use crate::{OracleError, TabularMdp};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// An oracle spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OracleSpec {
    /// Discount γ ∈ [0, 1).
    pub gamma: f64,
    /// Regularisation strength α > 0.
    pub alpha: f64,
    /// Rounds of the π / π0 alternation.
    #[serde(default = "default_iterations")]
    pub iterations: usize,
    /// What the learned default sees (gridworld only).
    #[serde(default = "default_info")]
    pub default_info: String,
    /// The MDP.
    pub mdp: MdpSpec,
}

fn default_iterations() -> usize {
    30
}

fn default_info() -> String {
    "position".into()
}

/// The MDP family.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MdpSpec {
    /// Multi-goal gridworld; the goal is hidden from a `position` default.
    Gridworld {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
        /// Start cell `[x, y]`.
        start: [usize; 2],
        /// Goal cells `[[x, y], ...]`, one drawn per episode.
        goals: Vec<[usize; 2]>,
        /// Probability of a random move.
        #[serde(default)]
        slip: f64,
    },
    /// Random MDP.
    Random {
        /// States.
        states: usize,
        /// Actions.
        actions: usize,
        /// Default-policy classes (state s is in class s mod classes).
        classes: usize,
        /// Seed.
        seed: u64,
    },
}

impl OracleSpec {
    /// Reads and checks a spec file.
    pub fn load(path: &Path) -> Result<Self, OracleError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| OracleError::Read { path: path.into(), cause: source })?;
        let spec: OracleSpec =
            toml::from_str(&text).map_err(|e| OracleError::Spec { path: Some(path.into()), message: e.to_string() })?;
        spec.check().map_err(|message| OracleError::Spec { path: Some(path.into()), message })?;
        Ok(spec)
    }

    fn check(&self) -> Result<(), String> {
        if !(0.0..1.0).contains(&self.gamma) {
            return Err(format!("field `gamma` must be in [0, 1), got {}", self.gamma));
        }
        if !(self.alpha > 0.0 && self.alpha.is_finite()) {
            return Err(format!("field `alpha` must be positive, got {}", self.alpha));
        }
        if self.iterations == 0 {
            return Err("field `iterations` must be at least 1".into());
        }
        self.info()?;
        if let MdpSpec::Gridworld { slip, .. } = self.mdp
            && !(0.0..=1.0).contains(&slip)
        {
            return Err(format!("field `mdp.slip` must be in [0, 1], got {slip}"));
        }
        Ok(())
    }

    fn info(&self) -> Result<GridInfo, String> {
        match self.default_info.as_str() {
            "full" => Ok(GridInfo::Full),
            "position" => Ok(GridInfo::Position),
            "none" => Ok(GridInfo::None),
            other => Err(format!("field `default_info` must be full, position or none, got `{other}`")),
        }
    }

    /// Builds the MDP with the default policy's information set `info` (gridworld) or the
    /// spec's classes (random).
    pub fn build_with(&self, info: GridInfo) -> Result<TabularMdp, OracleError> {
        match &self.mdp {
            MdpSpec::Gridworld { width, height, start, goals, slip } => {
                let goals: Vec<(usize, usize)> = goals.iter().map(|g| (g[0], g[1])).collect();
                TabularMdp::gridworld(*width, *height, (start[0], start[1]), &goals, *slip, self.gamma, info)
            }
            MdpSpec::Random { states, actions, classes, seed } => {
                let classes = match info {
                    GridInfo::Full => *states,
                    GridInfo::None => 1,
                    GridInfo::Position => *classes,
                };
                TabularMdp::random(*states, *actions, classes, self.gamma, *seed)
            }
        }
    }

    /// Builds the MDP with the spec's own `default_info`.
    pub fn build(&self) -> Result<TabularMdp, OracleError> {
        let info = self.info().map_err(|message| OracleError::Spec { path: None, message })?;
        self.build_with(info)
    }
}
