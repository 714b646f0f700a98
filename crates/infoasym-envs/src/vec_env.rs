//! N environments stepped across threads: with auto-reset ([`VecEnv::step`]), or only those given
//! an action and without it ([`VecEnv::step_some`], the trainer's rounds, where an actor that
//! finished its episode waits for the others). Both go through one stepping routine, so the env
//! bench measures the path training runs.
//!
//! Each environment's episode seeds are derived from `(seed, env index, episode number)` alone,
//! so trajectories do not depend on the number of threads or on scheduling.

use infoasym_spec::{Env, SpecError, StepResult};
use rayon::prelude::*;

/// Result of stepping every environment once.
#[derive(Debug, Clone)]
pub struct VecStep {
    /// Per-environment results; `obs` is the final observation when an episode ended.
    pub results: Vec<StepResult>,
    /// Per-environment observation to act on next (the first observation of a new episode when
    /// the previous one ended).
    pub next_obs: Vec<Vec<f32>>,
}

/// A vector of environments.
pub struct VecEnv<E: Env> {
    envs: Vec<E>,
    episodes: Vec<u64>,
    seed: u64,
    threads: Threads,
}

/// Where the environments step.
enum Threads {
    /// One after the other on the caller's thread.
    Caller,
    /// A persistent pool of our own: spawning threads per step cost more than a jumping-ball step.
    Own(rayon::ThreadPool),
    /// Whatever rayon pool the caller runs in (see [`VecEnv::sharing_pool`]).
    Shared,
}

pub use infoasym_spec::atomic::episode_seed;

impl<E: Env> VecEnv<E> {
    /// Wraps `envs`, stepping them on up to `threads` threads.
    pub fn new(envs: Vec<E>, seed: u64, threads: usize) -> Self {
        let n = envs.len();
        let pool = (threads > 1 && n > 1)
            .then(|| rayon::ThreadPoolBuilder::new().num_threads(threads.min(n)).build().ok())
            .flatten();
        VecEnv { envs, episodes: vec![0; n], seed, threads: pool.map_or(Threads::Caller, Threads::Own) }
    }

    /// Wraps `envs`, stepping them as tasks of the rayon pool the caller runs in (the global one
    /// outside any pool). For a caller that runs other rayon work at the same time — the
    /// trainer's learner while its actors act — this keeps one set of threads, one per core,
    /// that picks up whichever work is waiting, instead of two sets that preempt each other.
    pub fn sharing_pool(envs: Vec<E>, seed: u64) -> Self {
        let n = envs.len();
        VecEnv { envs, episodes: vec![0; n], seed, threads: Threads::Shared }
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// True when there are no environments.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments.
    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    /// Resets every environment and returns their first observations.
    pub fn reset(&mut self) -> Vec<Vec<f32>> {
        let seed = self.seed;
        self.episodes.iter_mut().for_each(|e| *e = 0);
        self.envs.iter_mut().enumerate().map(|(i, env)| env.reset(episode_seed(seed, i, 0))).collect()
    }

    /// Resets every environment to episode `episode` of its seed sequence: loops that start all
    /// their environments together (the trainer's round r is episode r of every actor).
    pub fn reset_to_episode(&mut self, episode: u64) -> Vec<Vec<f32>> {
        let seed = self.seed;
        self.episodes.iter_mut().for_each(|e| *e = episode);
        self.envs.iter_mut().enumerate().map(|(i, env)| env.reset(episode_seed(seed, i, episode))).collect()
    }

    /// Steps every environment with its action; ended episodes are reset automatically.
    ///
    /// All actions are validated before any environment moves, so a bad action loses nothing.
    pub fn step(&mut self, actions: &[Vec<f32>]) -> Result<VecStep, SpecError> {
        let some: Vec<Option<&[f32]>> = actions.iter().map(|a| Some(a.as_slice())).collect();
        let outputs = self.step_jobs(&some, true)?;
        let mut results = Vec::with_capacity(outputs.len());
        let mut next_obs = Vec::with_capacity(outputs.len());
        for (r, n) in outputs.into_iter().flatten() {
            results.push(r);
            next_obs.push(n);
        }
        Ok(VecStep { results, next_obs })
    }

    /// Steps only the environments given an action (`None` leaves one as it is), without
    /// auto-reset: an episode that ended stays ended until the next reset. Results come back in
    /// environment order, `None` where no action was given.
    ///
    /// All actions are validated before any environment moves, so a bad action loses nothing.
    pub fn step_some(&mut self, actions: &[Option<&[f32]>]) -> Result<Vec<Option<StepResult>>, SpecError> {
        Ok(self.step_jobs(actions, false)?.into_iter().map(|o| o.map(|(r, _)| r)).collect())
    }

    /// The one stepping routine: validates every given action, then steps those environments on
    /// the pool; with `auto_reset`, an ended episode is followed by the next one's first
    /// observation (else the step's own observation is repeated).
    #[allow(clippy::type_complexity)]
    fn step_jobs(
        &mut self,
        actions: &[Option<&[f32]>],
        auto_reset: bool,
    ) -> Result<Vec<Option<(StepResult, Vec<f32>)>>, SpecError> {
        if actions.len() != self.envs.len() {
            return Err(SpecError::ActionLength {
                got: actions.len(),
                expected: self.envs.len(),
                names: "one action per environment".into(),
            });
        }
        for (env, a) in self.envs.iter().zip(actions) {
            if let Some(a) = a {
                env.action_spec().validate(a)?;
            }
        }
        let seed = self.seed;
        let step_one = |(index, ((env, ep), a)): (usize, ((&mut E, &mut u64), &Option<&[f32]>))| {
            a.map(|a| {
                env.step(a).map(|r| {
                    let next = if auto_reset && r.end.is_end() {
                        *ep += 1;
                        env.reset(episode_seed(seed, index, *ep))
                    } else {
                        r.obs.clone()
                    };
                    (r, next)
                })
            })
            .transpose()
        };
        let jobs = self.envs.iter_mut().zip(self.episodes.iter_mut()).zip(actions.iter());
        let outputs: Vec<Result<Option<(StepResult, Vec<f32>)>, SpecError>> = match &self.threads {
            Threads::Own(pool) => {
                pool.install(|| jobs.enumerate().collect::<Vec<_>>().into_par_iter().map(step_one).collect())
            }
            Threads::Shared => jobs.enumerate().collect::<Vec<_>>().into_par_iter().map(step_one).collect(),
            Threads::Caller => jobs.enumerate().map(step_one).collect(),
        };
        outputs.into_iter().collect()
    }
}
