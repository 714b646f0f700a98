//! Task files: `tasks/<walker>/<task>.toml`, parsed with serde.
//!
//! Every default lives here, next to the paper's appendix B numbers it comes from. A task file
//! only needs `walker` and `[task] kind`; everything else falls back to these defaults. Unknown
//! fields are errors (a typo must not silently fall back to a default).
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
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The walker kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WalkerKind {
    /// dm_control's jumping ball (3 actuators).
    JumpingBall,
    /// The ant-like quadruped (8 actuators).
    Quadruped,
    /// The suite-like humanoid (21 actuators).
    Humanoid,
}

impl WalkerKind {
    /// All kinds.
    pub const ALL: [WalkerKind; 3] = [WalkerKind::JumpingBall, WalkerKind::Quadruped, WalkerKind::Humanoid];

    /// Name as written in task files.
    pub fn name(self) -> &'static str {
        match self {
            WalkerKind::JumpingBall => "jumping_ball",
            WalkerKind::Quadruped => "quadruped",
            WalkerKind::Humanoid => "humanoid",
        }
    }
}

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
}

impl TryFrom<RawTaskSpec> for TaskSpec {
    type Error = String;
    fn try_from(raw: RawTaskSpec) -> Result<Self, String> {
        Ok(TaskSpec {
            walker: raw.walker,
            task: TaskConfig::from_table(raw.task)?,
            timing: raw.timing,
            physics: raw.physics,
        })
    }
}

fn task_params<T: serde::de::DeserializeOwned>(table: toml::Table) -> Result<T, String> {
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let path = e.path().to_string();
        if path == "." { format!("task: {}", e.inner()) } else { format!("task.{path}: {}", e.inner()) }
    })
}

impl TaskConfig {
    /// Parses a `[task]` table: `kind` selects the variant, the other keys are its parameters.
    pub fn from_table(mut table: toml::Table) -> Result<Self, String> {
        let kind = match table.remove("kind") {
            Some(toml::Value::String(k)) => k,
            Some(other) => return Err(format!("task.kind: expected a string, got {other}")),
            None => return Err("task.kind: missing (e.g. kind = \"go_to_k_targets\")".into()),
        };
        Ok(match kind.as_str() {
            "go_to_k_targets" => TaskConfig::GoToKTargets(task_params(table)?),
            "go_to_moving_target" => TaskConfig::GoToMovingTarget(task_params(table)?),
            "move_box_to_k_targets" => TaskConfig::MoveBoxToKTargets(task_params(table)?),
            "move_box_and_go_to_another" => TaskConfig::MoveBoxAndGoToAnother(task_params(table)?),
            "walking" => TaskConfig::Walking(task_params(table)?),
            "go_to_target_shaped" => TaskConfig::GoToTargetShaped(task_params(table)?),
            other => {
                return Err(format!(
                    "task.kind: unknown task `{other}` (known: go_to_k_targets, go_to_moving_target, \
                     move_box_to_k_targets, move_box_and_go_to_another, walking, go_to_target_shaped)"
                ));
            }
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

/// The task, tagged by `kind` (parsed by [`TaskConfig::from_table`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TaskConfig {
    /// Go to the commanded one of K targets: r = 60 on reaching it, episode ends (20 s).
    GoToKTargets(GoToKTargets),
    /// One target; r = 1 per step on it; respawns after 10 rewarded steps (25 s).
    GoToMovingTarget(GoToMovingTarget),
    /// Walled room, one box, K targets; r = 60 when the box is on the commanded target, ends (30 s).
    MoveBoxToKTargets(MoveBoxToKTargets),
    /// As above, then go to another target: 10 per sub-task, +50 when both hold (30 s).
    MoveBoxAndGoToAnother(MoveBoxAndGoToAnother),
    /// Dense: move in the commanded one of 4 directions at 3 m/s, resampled half-way (10 s).
    Walking(Walking),
    /// Dense go-to-target: r = exp(−d / length_scale) every step (20 s).
    GoToTargetShaped(GoToTargetShaped),
}

/// Parameters of `go_to_k_targets`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoToKTargets {
    /// K (paper: 1–3).
    pub num_targets: usize,
    /// Side of the square area holding walker and targets, metres (paper: 8).
    pub area_size: f32,
    /// xy distance counted as "on the target", metres (dm_control GoToTarget: 1.0).
    pub reach_radius: f32,
    /// Reward on reaching the commanded target (paper: 60).
    pub reward: f32,
}

impl Default for GoToKTargets {
    fn default() -> Self {
        GoToKTargets { num_targets: 3, area_size: 8.0, reach_radius: 1.0, reward: 60.0 }
    }
}

/// Parameters of `go_to_moving_target`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoToMovingTarget {
    /// Side of the square area, metres (paper: 8).
    pub area_size: f32,
    /// xy distance counted as "on the target", metres.
    pub reach_radius: f32,
    /// Reward per step on the target (paper: 1).
    pub reward: f32,
    /// Rewarded steps before the target respawns (paper: 10).
    pub steps_to_respawn: usize,
}

impl Default for GoToMovingTarget {
    fn default() -> Self {
        GoToMovingTarget { area_size: 8.0, reach_radius: 1.0, reward: 1.0, steps_to_respawn: 10 }
    }
}

/// Parameters of `move_box_to_k_targets`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MoveBoxToKTargets {
    /// K (paper: 1–3).
    pub num_targets: usize,
    /// Interior side of the walled room, metres: the paper's 3 × 3 cells at box_arrangement's
    /// 2 m per cell.
    pub room_size: f32,
    /// Half side of the box, metres.
    pub box_half: f32,
    /// Box mass, kg (box_arrangement: 1.5).
    pub box_mass: f32,
    /// xy distance of the box centre from the target counted as "on the target", metres
    /// (box_arrangement's detector: a 1 m cube, i.e. 0.5).
    pub on_target_radius: f32,
    /// Reward when the box is on the commanded target (paper: 60).
    pub reward: f32,
    /// A dense, laptop-scale *pretraining* variant (not the paper's task): when set, every step
    /// pays exp(−d(box, target) / ℓ) + 0.5·exp(−d(walker, box) / ℓ) with ℓ this length in
    /// metres, and reaching the target counts as a success without ending the episode (the
    /// sparse `reward` is not paid). Unset: the paper's sparse reward.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shaped_length_scale: Option<f32>,
}

impl Default for MoveBoxToKTargets {
    fn default() -> Self {
        MoveBoxToKTargets {
            num_targets: 3,
            room_size: 6.0,
            box_half: 0.25,
            box_mass: 1.5,
            on_target_radius: 0.5,
            reward: 60.0,
            shaped_length_scale: None,
        }
    }
}

/// Parameters of `move_box_and_go_to_another`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MoveBoxAndGoToAnother {
    /// K ≥ 2 (paper: 2).
    pub num_targets: usize,
    /// Interior side of the walled room, metres.
    pub room_size: f32,
    /// Half side of the box, metres.
    pub box_half: f32,
    /// Box mass, kg.
    pub box_mass: f32,
    /// Box-on-target radius, metres.
    pub on_target_radius: f32,
    /// Walker-on-target radius, metres.
    pub reach_radius: f32,
    /// Reward the first time each sub-task holds (paper: 10).
    pub reward_task: f32,
    /// Bonus when both hold at once; the episode then ends (paper: 50).
    pub reward_end: f32,
}

impl Default for MoveBoxAndGoToAnother {
    fn default() -> Self {
        MoveBoxAndGoToAnother {
            num_targets: 2,
            room_size: 6.0,
            box_half: 0.25,
            box_mass: 1.5,
            on_target_radius: 0.5,
            reach_radius: 0.5,
            reward_task: 10.0,
            reward_end: 50.0,
        }
    }
}

/// Parameters of `walking`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Walking {
    /// Target speed v_t, m/s (paper: 3).
    pub target_speed: f32,
    /// Fraction of the episode after which the direction is resampled (paper: half-way).
    pub resample_fraction: f32,
}

impl Default for Walking {
    fn default() -> Self {
        Walking { target_speed: 3.0, resample_fraction: 0.5 }
    }
}

/// Parameters of `go_to_target_shaped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoToTargetShaped {
    /// Side of the square area, metres.
    pub area_size: f32,
    /// Distance scale of the dense reward exp(−d / length_scale), metres.
    pub length_scale: f32,
}

impl Default for GoToTargetShaped {
    fn default() -> Self {
        GoToTargetShaped { area_size: 8.0, length_scale: 2.0 }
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

impl TaskConfig {
    /// The task's name as written in files.
    pub fn kind(&self) -> &'static str {
        match self {
            TaskConfig::GoToKTargets(_) => "go_to_k_targets",
            TaskConfig::GoToMovingTarget(_) => "go_to_moving_target",
            TaskConfig::MoveBoxToKTargets(_) => "move_box_to_k_targets",
            TaskConfig::MoveBoxAndGoToAnother(_) => "move_box_and_go_to_another",
            TaskConfig::Walking(_) => "walking",
            TaskConfig::GoToTargetShaped(_) => "go_to_target_shaped",
        }
    }

    /// Default episode length, s (appendix B).
    pub fn default_time_limit(&self) -> f32 {
        match self {
            TaskConfig::GoToKTargets(_) | TaskConfig::GoToTargetShaped(_) => 20.0,
            TaskConfig::GoToMovingTarget(_) => 25.0,
            TaskConfig::MoveBoxToKTargets(_) | TaskConfig::MoveBoxAndGoToAnother(_) => 30.0,
            TaskConfig::Walking(_) => 10.0,
        }
    }
}

impl TaskSpec {
    /// A spec with all defaults for `walker` and `task`.
    pub fn new(walker: WalkerKind, task: TaskConfig) -> Self {
        TaskSpec { walker, task, timing: Timing::default(), physics: PhysicsConfig::default() }
    }

    /// Reads and validates a task file; errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self, EnvError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| EnvError::Read { path: path.to_path_buf(), source })?;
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

    /// Default control timestep for this walker and task (appendix B).
    fn default_control_dt(&self) -> f32 {
        match (self.walker, &self.task) {
            (WalkerKind::Quadruped, TaskConfig::Walking(_)) => 0.025,
            (WalkerKind::Quadruped, _) => 0.05,
            _ => 0.025,
        }
    }

    /// Timesteps with defaults filled in.
    pub fn timing(&self) -> ResolvedTiming {
        let control_dt = self.timing.control_dt.unwrap_or_else(|| self.default_control_dt());
        let physics_dt = self.timing.physics_dt.unwrap_or(0.005);
        let time_limit = self.timing.time_limit.unwrap_or_else(|| self.task.default_time_limit());
        let substeps = ((control_dt / physics_dt).round() as usize).max(1);
        let max_steps = ((time_limit / control_dt).round() as usize).max(1);
        ResolvedTiming { control_dt, physics_dt, substeps, max_steps }
    }

    /// Checks ranges; the error names the field.
    pub fn validate(&self, path: Option<&Path>) -> Result<(), EnvError> {
        let bad = |field: &str, message: String| EnvError::Invalid {
            path: path.map(Path::to_path_buf),
            field: field.to_string(),
            message,
        };
        let positive = |field: &str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("must be a positive number, got {v}")))
            }
        };
        let t = self.timing;
        if let Some(v) = t.control_dt {
            positive("timing.control_dt", v)?;
        }
        if let Some(v) = t.physics_dt {
            positive("timing.physics_dt", v)?;
        }
        if let Some(v) = t.time_limit {
            positive("timing.time_limit", v)?;
        }
        let r = self.timing();
        let ratio = r.control_dt / r.physics_dt;
        if (ratio - ratio.round()).abs() > 1e-3 || ratio < 0.999 {
            return Err(bad(
                "timing.control_dt",
                format!("({}) must be a whole multiple of timing.physics_dt ({})", r.control_dt, r.physics_dt),
            ));
        }
        let (sub, pgs) = self.physics.resolve(self.walker);
        if pgs == 0 || pgs > 64 {
            return Err(bad("physics.pgs_iterations", format!("must be in 1..=64, got {pgs}")));
        }
        if sub == 0 || sub > 64 {
            return Err(bad("physics.solver_iterations", format!("must be in 1..=64, got {sub}")));
        }
        let k_at_least = |field: &str, k: usize, min: usize| {
            if (min..=16).contains(&k) { Ok(()) } else { Err(bad(field, format!("must be in {min}..=16, got {k}"))) }
        };
        match &self.task {
            TaskConfig::GoToKTargets(c) => {
                k_at_least("task.num_targets", c.num_targets, 1)?;
                positive("task.area_size", c.area_size)?;
                positive("task.reach_radius", c.reach_radius)?;
            }
            TaskConfig::GoToMovingTarget(c) => {
                positive("task.area_size", c.area_size)?;
                positive("task.reach_radius", c.reach_radius)?;
                if c.steps_to_respawn == 0 {
                    return Err(bad("task.steps_to_respawn", "must be at least 1".into()));
                }
            }
            TaskConfig::MoveBoxToKTargets(c) => {
                k_at_least("task.num_targets", c.num_targets, 1)?;
                positive("task.room_size", c.room_size)?;
                positive("task.box_half", c.box_half)?;
                positive("task.box_mass", c.box_mass)?;
                positive("task.on_target_radius", c.on_target_radius)?;
                if let Some(l) = c.shaped_length_scale {
                    positive("task.shaped_length_scale", l)?;
                }
            }
            TaskConfig::MoveBoxAndGoToAnother(c) => {
                k_at_least("task.num_targets", c.num_targets, 2)?;
                positive("task.room_size", c.room_size)?;
                positive("task.box_half", c.box_half)?;
                positive("task.box_mass", c.box_mass)?;
                positive("task.on_target_radius", c.on_target_radius)?;
                positive("task.reach_radius", c.reach_radius)?;
            }
            TaskConfig::Walking(c) => {
                positive("task.target_speed", c.target_speed)?;
                if !(0.0..=1.0).contains(&c.resample_fraction) {
                    return Err(bad(
                        "task.resample_fraction",
                        format!("must be in [0, 1], got {}", c.resample_fraction),
                    ));
                }
            }
            TaskConfig::GoToTargetShaped(c) => {
                positive("task.area_size", c.area_size)?;
                positive("task.length_scale", c.length_scale)?;
            }
        }
        Ok(())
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
