//! `PhysicsEnv`: a walker, an arena and a task composed into an [`Env`].

use crate::EnvError;
use crate::camera::EgocentricCamera;
use crate::task_spec::{ResolvedTiming, TaskSpec};
use crate::tasks::{ObsField, StepContext, Task, observation};
use crate::walkers::{self, Walker, WalkerDef, articulated::proprio_group};
use crate::world::{PhysicsSettings, World};
use infoasym_spec::{ActionSpec, Env, EpisodeEnd, ObsGroup, ObservationSpec, SpecError, StepResult};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

/// A rapier environment built from a [`TaskSpec`].
pub struct PhysicsEnv {
    spec: TaskSpec,
    timing: ResolvedTiming,
    def: WalkerDef,
    task: Box<dyn Task>,
    /// The walker's camera, when the task file has a `[camera]` table.
    camera: Option<EgocentricCamera>,
    world: World,
    walker: Walker,
    obs_spec: ObservationSpec,
    action_spec: ActionSpec,
    rng: ChaCha8Rng,
    spawn: [f32; 3],
    steps: usize,
    last_obs: Vec<f32>,
    over: bool,
    /// The walker's and the world's observation groups, built once (they borrow nothing).
    proprio: Vec<ObsField<'static>>,
    global: Vec<ObsField<'static>>,
}

impl PhysicsEnv {
    /// Builds the environment (validating the spec); call [`Env::reset`] before stepping.
    pub fn new(spec: &TaskSpec) -> Result<Self, EnvError> {
        spec.validate(None)?;
        let timing = spec.timing();
        let def = walkers::definition(spec.walker);
        let task = spec.task.build();
        let camera = spec.camera.as_ref().map(|c| EgocentricCamera::new(c, spec.walker));
        let (proprio, global) = (proprio_group(&def, timing.control_dt), global_group());
        let mut groups = vec![
            (ObsGroup::Proprio, observation::layout(&proprio)),
            (ObsGroup::Task, observation::layout(&task.task_group())),
            (ObsGroup::Global, observation::layout(&global)),
        ];
        if let Some(fields) = task.box_group() {
            groups.push((ObsGroup::Box, observation::layout(&fields)));
        }
        if let Some(camera) = &camera {
            groups.push((ObsGroup::EgocentricCamera, vec![("pixels".to_string(), camera.config().shape().len())]));
        }
        let mut obs_spec = ObservationSpec::from_groups(groups);
        if let Some(camera) = &camera {
            obs_spec = obs_spec.with_image(ObsGroup::EgocentricCamera, camera.config().shape());
        }
        let action_spec = ActionSpec { names: def.actuators.iter().map(|a| a.name.to_string()).collect() };
        let (solver_iterations, pgs_iterations) = spec.physics.resolve(spec.walker);
        let settings = PhysicsSettings { dt: timing.physics_dt, solver_iterations, pgs_iterations };
        let mut world = World::new(settings);
        let walker = Walker::build(&def, &mut world, Pose::IDENTITY);
        let mut env = PhysicsEnv {
            spec: spec.clone(),
            timing,
            def,
            task,
            camera,
            world,
            walker,
            obs_spec,
            action_spec,
            rng: ChaCha8Rng::seed_from_u64(0),
            spawn: [0.0; 3],
            steps: 0,
            last_obs: Vec::new(),
            over: true,
            proprio,
            global,
        };
        env.reset(0);
        Ok(env)
    }

    /// The spec this environment was built from.
    pub fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    /// The walker definition (its fingerprint goes into zoo manifests).
    pub fn walker_def(&self) -> &WalkerDef {
        &self.def
    }

    /// The walker instance.
    pub fn walker(&self) -> &Walker {
        &self.walker
    }

    /// The walker's camera, when the task has one.
    pub fn camera(&self) -> Option<&EgocentricCamera> {
        self.camera.as_ref()
    }

    /// The physics world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Mutable access to the physics world (tests inject blow-ups through it).
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// Target positions of the current episode.
    pub fn targets(&self) -> Vec<Vector> {
        self.task.targets()
    }

    /// World position of the box `[x, y, z]`, for tasks with a box (box displacement in tests).
    pub fn box_position(&self) -> Option<[f32; 3]> {
        self.task.box_position(&self.world).map(|p| [p.x, p.y, p.z])
    }

    /// Control steps per episode.
    pub fn max_steps(&self) -> usize {
        self.timing.max_steps
    }

    /// Rebuilds the world with the walker at rest at `(x, y)` (same episode, same targets).
    /// A helper for tests and scripted checks: "teleport the walker, expect the reward".
    pub fn place_walker(&mut self, x: f32, y: f32) -> Vec<f32> {
        self.spawn[0] = x;
        self.spawn[1] = y;
        self.rebuild()
    }

    /// Rebuilds the world with the box at rest at `(x, y)` (box tasks; no-op otherwise).
    pub fn place_box(&mut self, x: f32, y: f32) -> Vec<f32> {
        self.task.set_box_spawn(x, y);
        self.rebuild()
    }

    fn rebuild(&mut self) -> Vec<f32> {
        let (solver_iterations, pgs_iterations) = self.spec.physics.resolve(self.spec.walker);
        let settings = PhysicsSettings { dt: self.timing.physics_dt, solver_iterations, pgs_iterations };
        self.world = World::new(settings);
        self.task.arena().build(&mut self.world);
        let [x, y, yaw] = self.spawn;
        let pose = Pose::new(Vector::new(x, y, self.def.spawn_height), Vector::new(0.0, 0.0, yaw));
        self.walker = Walker::build(&self.def, &mut self.world, pose);
        self.task.build_props(&mut self.world);
        if self.camera.is_some() {
            // The camera's ray casts read the broad phase, which rapier fills at the first step.
            self.world.refresh_queries();
        }
        self.over = false;
        self.last_obs = self.observe();
        self.last_obs.clone()
    }

    /// The observation in the canonical group order (proprio, task, box, global). Every group's
    /// width is checked against the layout in release builds as well: a mismatch is a bug in a
    /// walker's or task's declaration, caught when the environment is built (it observes once).
    fn observe(&mut self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.obs_spec.dim());
        let ctx = StepContext {
            world: &self.world,
            walker: &self.walker,
            time: self.steps as f32 * self.timing.control_dt,
            time_limit: self.timing.max_steps as f32 * self.timing.control_dt,
        };
        observation::write_group("proprio", &self.proprio, &ctx, &mut out);
        observation::write_group("task", &self.task.task_group(), &ctx, &mut out);
        if let Some(fields) = self.task.box_group() {
            observation::write_group("box", &fields, &ctx, &mut out);
        }
        observation::write_group("global", &self.global, &ctx, &mut out);
        if let Some(camera) = &self.camera {
            camera.render(&self.world, &ctx.frame(), &mut out);
        }
        assert_eq!(out.len(), self.obs_spec.dim(), "observation width against its layout {}", self.obs_spec.describe());
        self.walker.remember_velocity(&self.world);
        out
    }

    fn failed(&mut self) -> StepResult {
        self.over = true;
        StepResult { obs: self.last_obs.clone(), reward: 0.0, end: EpisodeEnd::Failed, success: false }
    }
}

impl Env for PhysicsEnv {
    fn observation_spec(&self) -> &ObservationSpec {
        &self.obs_spec
    }

    fn action_spec(&self) -> &ActionSpec {
        &self.action_spec
    }

    fn control_dt(&self) -> f32 {
        self.timing.control_dt
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.spawn = self.task.initialize_episode(&mut self.rng);
        self.steps = 0;
        self.rebuild()
    }

    fn step(&mut self, action: &[f32]) -> Result<StepResult, SpecError> {
        if self.over {
            return Err(SpecError::EpisodeOver);
        }
        let action = self.action_spec.validate(action)?;
        self.walker.apply_action(&mut self.world, &action);
        // A NaN that reaches rapier's multibody LU solve panics inside rapier; that, like any
        // non-finite or runaway state, ends the episode as `Failed` (reset rebuilds the world).
        let substeps = self.timing.substeps;
        let world = &mut self.world;
        let stepped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            for _ in 0..substeps {
                world.step();
            }
        }));
        self.steps += 1;
        if stepped.is_err() || self.walker.blown_up(&self.world) {
            return Ok(self.failed());
        }
        let ctx = StepContext {
            world: &self.world,
            walker: &self.walker,
            time: self.steps as f32 * self.timing.control_dt,
            time_limit: self.timing.max_steps as f32 * self.timing.control_dt,
        };
        let outcome = self.task.after_step(&ctx, &mut self.rng);
        self.task.sync_props(&mut self.world);
        let obs = self.observe();
        if obs.iter().any(|v| !v.is_finite()) {
            return Ok(self.failed());
        }
        let end = if outcome.terminal || self.walker.fallen(&self.world) {
            EpisodeEnd::Terminated
        } else if self.steps >= self.timing.max_steps {
            EpisodeEnd::Truncated
        } else {
            EpisodeEnd::Running
        };
        self.over = end.is_end();
        self.last_obs.clone_from(&obs);
        Ok(StepResult { obs, reward: outcome.reward, end, success: outcome.success })
    }

    fn position(&self) -> [f32; 3] {
        let p = self.walker.position(&self.world);
        [p.x, p.y, p.z]
    }
}

/// The `global` group: the walker frame's world position and orientation quaternion (x, y, z, w).
/// Never read by a network unless an information set names it; plots and tests use it.
fn global_group() -> Vec<ObsField<'static>> {
    vec![
        ObsField::new("position", 3, |ctx, out| {
            let t = ctx.frame().translation;
            out.extend_from_slice(&[t.x, t.y, t.z]);
        }),
        ObsField::new("orientation", 4, |ctx, out| {
            let q = ctx.frame().rotation;
            out.extend_from_slice(&[q.x, q.y, q.z, q.w]);
        }),
    ]
}
