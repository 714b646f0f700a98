//! Task files: `tasks/<walker>/<task>.toml`, parsed with serde.
//!
//! This file holds what every task file shares (walker, `[timing]`, `[physics]`, parsing, range
//! checks); each task's own parameters, defaults (appendix B), validation, reward and
//! observation layout live in its file under `tasks/`, registered once in `tasks/mod.rs`. A task
//! file only needs `walker` and `[task] kind`; everything else falls back to the defaults.
//! Unknown fields are errors (a typo must not silently fall back to a default).
//!
//! ```toml
//! walker = "quadruped"
//! [task]
//! kind = "go_to_k_targets"
//! num_targets = 3
//! [timing]            # optional
//! control_dt = 0.05
//! physics_dt = 0.005
//! time_limit = 20.0
//! [physics]           # optional
//! solver_iterations = 4
//! ```

use crate::EnvError;
pub use crate::camera::CameraConfig;
pub use crate::checks::Checks;
pub use crate::tasks::TaskConfig;
pub use crate::tasks::forage_in_maze::ForageInMaze;
pub use crate::tasks::go_to_k_targets::GoToKTargets;
pub use crate::tasks::go_to_target_shaped::GoToTargetShaped;
pub use crate::tasks::move_box::{MoveBoxToKTargets, ProgressReward};
pub use crate::tasks::move_box_then_go::MoveBoxAndGoToAnother;
pub use crate::tasks::moving_target::GoToMovingTarget;
pub use crate::tasks::run_through_corridor::{CorridorReward, RunThroughCorridor};
pub use crate::tasks::walking::Walking;
pub use crate::walkers::WalkerKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A task file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawTaskSpec")]
pub struct TaskSpec {
    /// Which walker.
    pub walker: WalkerKind,
    /// Which task, with its parameters.
    pub task: TaskConfig,
    /// Timesteps and time limit.
    #[serde(default)]
    pub timing: Timing,
    /// Solver settings.
    #[serde(default)]
    pub physics: PhysicsConfig,
    /// The egocentric camera, when the task file has a `[camera]` table: the observation then
    /// has an `egocentric_camera` image group.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraConfig>,
}

/// The file as written: the `[task]` table is kept raw so that errors inside it can name the
/// field (`task.num_targets: invalid type ...`), which serde cannot do behind an internal tag.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTaskSpec {
    walker: WalkerKind,
    task: toml::Table,
    #[serde(default)]
    timing: Timing,
    #[serde(default)]
    physics: PhysicsConfig,
    #[serde(default)]
    camera: Option<CameraConfig>,
}

impl TryFrom<RawTaskSpec> for TaskSpec {
    type Error = String;
    fn try_from(raw: RawTaskSpec) -> Result<Self, String> {
        Ok(TaskSpec {
            walker: raw.walker,
            task: TaskConfig::from_table(raw.task)?,
            timing: raw.timing,
            physics: raw.physics,
            camera: raw.camera,
        })
    }
}

/// Timesteps and episode length; unset fields take per-walker/per-task defaults.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Timing {
    /// Control timestep in seconds (default: 0.05 quadruped target/box tasks, 0.025 otherwise).
    pub control_dt: Option<f32>,
    /// Physics timestep in seconds (default 0.005, as dm_control).
    pub physics_dt: Option<f32>,
    /// Episode length in seconds; reaching it is a truncation (default: per task, appendix B).
    pub time_limit: Option<f32>,
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// rapier TGS sub-steps per physics step. Default: 1 for the quadruped, 2 for the ball and
    /// the humanoid (rapier: 4). The cost is linear in it (the multibody mass matrix is rebuilt
    /// per sub-step: half of a quadruped step, measured with perf); at these settings the walkers
    /// stand, fall and keep their joint limits (see the behaviour tests).
    pub solver_iterations: Option<usize>,
    /// Projected Gauss–Seidel iterations inside each sub-step (default 4; rapier: 1), which are
    /// far cheaper than sub-steps.
    pub pgs_iterations: Option<usize>,
}

impl PhysicsConfig {
    /// `(sub-steps, PGS iterations)` with the walker's defaults filled in.
    pub fn resolve(&self, walker: WalkerKind) -> (usize, usize) {
        let substeps = match walker {
            WalkerKind::Quadruped => 1,
            WalkerKind::JumpingBall | WalkerKind::Humanoid => 2,
        };
        (self.solver_iterations.unwrap_or(substeps), self.pgs_iterations.unwrap_or(4))
    }
}

/// A task spec with every default filled in and validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedTiming {
    /// Control timestep, s.
    pub control_dt: f32,
    /// Physics timestep, s.
    pub physics_dt: f32,
    /// Physics steps per control step.
    pub substeps: usize,
    /// Control steps per episode.
    pub max_steps: usize,
}

impl TaskSpec {
    /// A spec with all defaults for `walker` and `task`.
    pub fn new(walker: WalkerKind, task: TaskConfig) -> Self {
        TaskSpec { walker, task, timing: Timing::default(), physics: PhysicsConfig::default(), camera: None }
    }

    /// Reads and validates a task file; errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self, EnvError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| EnvError::Read { path: path.to_path_buf(), cause: source })?;
        Self::parse(&text, Some(path))
    }

    /// Parses and validates task-file text (`path` only labels errors).
    pub fn parse(text: &str, path: Option<&Path>) -> Result<Self, EnvError> {
        let label = path.map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("<inline>"));
        let spec: TaskSpec =
            toml::from_str(text).map_err(|e| EnvError::Parse { path: label.clone(), message: e.to_string() })?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// Timesteps with defaults filled in (the control timestep and episode length are the task's,
    /// appendix B).
    pub fn timing(&self) -> ResolvedTiming {
        let control_dt = self.timing.control_dt.unwrap_or_else(|| self.task.default_control_dt(self.walker));
        let physics_dt = self.timing.physics_dt.unwrap_or(0.005);
        let time_limit = self.timing.time_limit.unwrap_or_else(|| self.task.default_time_limit());
        let substeps = ((control_dt / physics_dt).round() as usize).max(1);
        let max_steps = ((time_limit / control_dt).round() as usize).max(1);
        ResolvedTiming { control_dt, physics_dt, substeps, max_steps }
    }

    /// Checks ranges (timing, physics, then the task's own parameters); the error names the field.
    pub fn validate(&self, path: Option<&Path>) -> Result<(), EnvError> {
        let check = Checks::for_file(path);
        let t = self.timing;
        for (field, v) in [
            ("timing.control_dt", t.control_dt),
            ("timing.physics_dt", t.physics_dt),
            ("timing.time_limit", t.time_limit),
        ] {
            if let Some(v) = v {
                check.positive(field, v)?;
            }
        }
        let r = self.timing();
        let ratio = r.control_dt / r.physics_dt;
        if (ratio - ratio.round()).abs() > 1e-3 || ratio < 0.999 {
            return Err(check.invalid(
                "timing.control_dt",
                format!("({}) must be a whole multiple of timing.physics_dt ({})", r.control_dt, r.physics_dt),
            ));
        }
        let (sub, pgs) = self.physics.resolve(self.walker);
        if pgs == 0 || pgs > 64 {
            return Err(check.invalid("physics.pgs_iterations", format!("must be in 1..=64, got {pgs}")));
        }
        if sub == 0 || sub > 64 {
            return Err(check.invalid("physics.solver_iterations", format!("must be in 1..=64, got {sub}")));
        }
        if let Some(camera) = &self.camera {
            camera.validate(&check)?;
        }
        self.task.validate(&check)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walker_names_are_the_ones_manifests_may_name() {
        let names: Vec<&str> = WalkerKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(names, infoasym_spec::WALKER_NAMES);
    }

    #[test]
    fn serialised_spec_parses_back() {
        let s = TaskSpec::new(WalkerKind::Quadruped, TaskConfig::MoveBoxToKTargets(MoveBoxToKTargets::default()));
        let text = toml::to_string(&s).unwrap();
        assert_eq!(TaskSpec::parse(&text, None).unwrap(), s);
    }

    #[test]
    fn minimal_file_takes_documented_defaults() {
        let s = TaskSpec::parse("walker = \"quadruped\"\n[task]\nkind = \"go_to_k_targets\"\n", None).unwrap();
        assert_eq!(s.task, TaskConfig::GoToKTargets(GoToKTargets::default()));
        let t = s.timing();
        assert_eq!((t.substeps, t.max_steps), (10, 400));
        let b = TaskSpec::parse("walker = \"jumping_ball\"\n[task]\nkind = \"go_to_moving_target\"\n", None).unwrap();
        assert_eq!((b.timing().substeps, b.timing().max_steps), (5, 1000));
    }

    #[test]
    fn malformed_files_name_file_and_field() {
        let p = Path::new("tasks/x.toml");
        let typo = "walker = \"quadruped\"\n[task]\nkind = \"go_to_k_targets\"\nnum_target = 3\n";
        let e = TaskSpec::parse(typo, Some(p)).unwrap_err().to_string();
        assert!(e.contains("tasks/x.toml") && e.contains("num_target"), "{e}");
        let wrong_type = "walker = \"quadruped\"\n[task]\nkind = \"go_to_k_targets\"\nnum_targets = \"three\"\n";
        let e = TaskSpec::parse(wrong_type, Some(p)).unwrap_err().to_string();
        assert!(e.contains("task.num_targets"), "{e}");
        let unknown = "walker = \"quadruped\"\n[task]\nkind = \"dance\"\n";
        assert!(TaskSpec::parse(unknown, Some(p)).unwrap_err().to_string().contains("task.kind: unknown task `dance`"));
        let bad_walker = "walker = \"dog\"\n[task]\nkind = \"walking\"\n";
        assert!(TaskSpec::parse(bad_walker, Some(p)).unwrap_err().to_string().contains("dog"));
        let neg = "walker = \"quadruped\"\n[task]\nkind = \"walking\"\n[timing]\ncontrol_dt = -1.0\n";
        let e = TaskSpec::parse(neg, Some(p)).unwrap_err().to_string();
        assert!(e.contains("timing.control_dt") && e.contains("tasks/x.toml"), "{e}");
        let frac = "walker = \"quadruped\"\n[task]\nkind = \"walking\"\n[timing]\ncontrol_dt = 0.007\n";
        assert!(TaskSpec::parse(frac, Some(p)).unwrap_err().to_string().contains("whole multiple"));
        let k = "walker = \"quadruped\"\n[task]\nkind = \"move_box_and_go_to_another\"\nnum_targets = 1\n";
        assert!(TaskSpec::parse(k, Some(p)).unwrap_err().to_string().contains("task.num_targets"));
        let missing = TaskSpec::load(Path::new("/nonexistent/task.toml")).unwrap_err().to_string();
        assert!(missing.contains("/nonexistent/task.toml"), "{missing}");
    }
}
