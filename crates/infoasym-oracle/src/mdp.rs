//! Tabular MDPs: a multi-goal gridworld (the goal is the hidden, goal-directed information x^G)
//! and small random MDPs. Policies are row-major `[state][action]` probability tables.

use crate::OracleError;
use rand::{Rng, SeedableRng};

/// A finite discounted MDP plus the information structure of the default policy.
#[derive(Debug, Clone)]
pub struct TabularMdp {
    /// Number of states.
    pub n_states: usize,
    /// Number of actions.
    pub n_actions: usize,
    /// `P(s'|s,a)` at `[(s * n_actions + a) * n_states + s']`.
    pub transitions: Vec<f64>,
    /// `r(s,a)` at `[s * n_actions + a]`.
    pub rewards: Vec<f64>,
    /// Initial state distribution.
    pub initial: Vec<f64>,
    /// Discount γ ∈ [0, 1).
    pub gamma: f64,
    /// The default policy's information class x^D of each state.
    pub classes: Vec<usize>,
    /// Number of classes.
    pub n_classes: usize,
    /// Human-readable state labels.
    pub labels: Vec<String>,
    /// Action names.
    pub action_names: Vec<String>,
    /// Gridworld geometry, when the MDP is one: `(width, height, goals)`.
    pub grid: Option<Grid>,
}

/// Gridworld geometry, for heatmaps.
#[derive(Debug, Clone)]
pub struct Grid {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Goal cells `(x, y)`.
    pub goals: Vec<(usize, usize)>,
}

/// What the default policy sees in a gridworld.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridInfo {
    /// Cell and goal: the same information as the policy.
    Full,
    /// Cell only: the goal is hidden (x^G = goal).
    Position,
    /// Nothing: a state-independent default.
    None,
}

impl TabularMdp {
    /// Index of `(s, a)`.
    pub fn sa(&self, s: usize, a: usize) -> usize {
        s * self.n_actions + a
    }

    /// `P(·|s,a)`.
    pub fn next(&self, s: usize, a: usize) -> &[f64] {
        let i = self.sa(s, a) * self.n_states;
        &self.transitions[i..i + self.n_states]
    }

    /// Checks shapes, finiteness, γ and (optionally) that every `P(·|s,a)` and `initial` sum to 1.
    pub fn validate(&self, require_stochastic: bool) -> Result<(), OracleError> {
        let (n, m) = (self.n_states, self.n_actions);
        let bad = |msg: String| Err(OracleError::Mdp(msg));
        if n == 0 || m == 0 {
            return bad("an MDP needs at least one state and one action".into());
        }
        if self.transitions.len() != n * m * n || self.rewards.len() != n * m || self.initial.len() != n {
            return bad("array sizes do not match n_states / n_actions".into());
        }
        if self.classes.len() != n || self.classes.iter().any(|&c| c >= self.n_classes) {
            return bad("every state needs a class below n_classes".into());
        }
        if !(0.0..1.0).contains(&self.gamma) {
            return bad(format!("gamma must be in [0, 1), got {}", self.gamma));
        }
        if self.transitions.iter().chain(&self.rewards).chain(&self.initial).any(|v| !v.is_finite()) {
            return bad("non-finite entry".into());
        }
        if self.transitions.iter().chain(&self.initial).any(|&v| v < 0.0) {
            return bad("negative probability".into());
        }
        if require_stochastic {
            for s in 0..n {
                for a in 0..m {
                    let total: f64 = self.next(s, a).iter().sum();
                    if (total - 1.0).abs() > 1e-9 {
                        return bad(format!(
                            "P(.|{}, {}) sums to {total}, not 1",
                            self.labels[s], self.action_names[a]
                        ));
                    }
                }
            }
            let total: f64 = self.initial.iter().sum();
            if (total - 1.0).abs() > 1e-9 {
                return bad(format!("the initial distribution sums to {total}, not 1"));
            }
        }
        Ok(())
    }

    /// A `width × height` gridworld with the goal drawn uniformly from `goals` at the start of
    /// each episode. States are `(cell, goal)`; actions stay/up/down/left/right; `slip` is the
    /// probability of a uniformly random move. r = 1 per step spent on the episode's goal.
    pub fn gridworld(
        width: usize,
        height: usize,
        start: (usize, usize),
        goals: &[(usize, usize)],
        slip: f64,
        gamma: f64,
        info: GridInfo,
    ) -> Result<Self, OracleError> {
        if width == 0 || height == 0 || goals.is_empty() {
            return Err(OracleError::Mdp("a gridworld needs a non-empty grid and at least one goal".into()));
        }
        if start.0 >= width || start.1 >= height || goals.iter().any(|&(x, y)| x >= width || y >= height) {
            return Err(OracleError::Mdp("start and goals must lie inside the grid".into()));
        }
        let cells = width * height;
        let (n, m) = (cells * goals.len(), 5);
        let moves: [(i64, i64); 5] = [(0, 0), (0, 1), (0, -1), (-1, 0), (1, 0)];
        let step = |cell: usize, mv: usize| {
            let (x, y) = ((cell % width) as i64, (cell / width) as i64);
            let nx = (x + moves[mv].0).clamp(0, width as i64 - 1) as usize;
            let ny = (y + moves[mv].1).clamp(0, height as i64 - 1) as usize;
            ny * width + nx
        };
        let mut transitions = vec![0.0; n * m * n];
        let mut rewards = vec![0.0; n * m];
        for g in 0..goals.len() {
            let goal_cell = goals[g].1 * width + goals[g].0;
            for cell in 0..cells {
                let s = g * cells + cell;
                for a in 0..m {
                    let base = (s * m + a) * n;
                    transitions[base + g * cells + step(cell, a)] += 1.0 - slip;
                    for mv in 0..m {
                        transitions[base + g * cells + step(cell, mv)] += slip / m as f64;
                    }
                    if cell == goal_cell {
                        rewards[s * m + a] = 1.0;
                    }
                }
            }
        }
        let mut initial = vec![0.0; n];
        for g in 0..goals.len() {
            initial[g * cells + start.1 * width + start.0] = 1.0 / goals.len() as f64;
        }
        let (classes, n_classes): (Vec<usize>, usize) = match info {
            GridInfo::Full => ((0..n).collect(), n),
            GridInfo::Position => ((0..n).map(|s| s % cells).collect(), cells),
            GridInfo::None => (vec![0; n], 1),
        };
        let labels =
            (0..n).map(|s| format!("goal{}@({},{})", s / cells, s % cells % width, s % cells / width)).collect();
        let mdp = TabularMdp {
            n_states: n,
            n_actions: m,
            transitions,
            rewards,
            initial,
            gamma,
            classes,
            n_classes,
            labels,
            action_names: ["stay", "up", "down", "left", "right"].iter().map(|s| s.to_string()).collect(),
            grid: Some(Grid { width, height, goals: goals.to_vec() }),
        };
        mdp.validate(true)?;
        Ok(mdp)
    }

    /// A random MDP: Dirichlet-like transitions, rewards in [0, 1], uniform start, state `s` in
    /// class `s % classes`.
    pub fn random(states: usize, actions: usize, classes: usize, gamma: f64, seed: u64) -> Result<Self, OracleError> {
        if states == 0 || actions == 0 || classes == 0 || classes > states {
            return Err(OracleError::Mdp("random MDP needs states ≥ classes ≥ 1 and actions ≥ 1".into()));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut transitions = Vec::with_capacity(states * actions * states);
        for _ in 0..states * actions {
            let row: Vec<f64> = (0..states).map(|_| rng.random::<f64>().powi(3)).collect();
            let total: f64 = row.iter().sum::<f64>().max(1e-12);
            transitions.extend(row.iter().map(|p| p / total));
        }
        let rewards = (0..states * actions).map(|_| rng.random::<f64>()).collect();
        let mdp = TabularMdp {
            n_states: states,
            n_actions: actions,
            transitions,
            rewards,
            initial: vec![1.0 / states as f64; states],
            gamma,
            classes: (0..states).map(|s| s % classes).collect(),
            n_classes: classes,
            labels: (0..states).map(|s| format!("s{s}")).collect(),
            action_names: (0..actions).map(|a| format!("a{a}")).collect(),
            grid: None,
        };
        mdp.validate(true)?;
        Ok(mdp)
    }

    /// The uniform policy table.
    pub fn uniform_policy(&self) -> Vec<f64> {
        vec![1.0 / self.n_actions as f64; self.n_states * self.n_actions]
    }

    /// Expands a per-class default `[class][action]` to a per-state table.
    pub fn expand_default(&self, per_class: &[f64]) -> Vec<f64> {
        let m = self.n_actions;
        let mut out = Vec::with_capacity(self.n_states * m);
        for &c in &self.classes {
            out.extend_from_slice(&per_class[c * m..(c + 1) * m]);
        }
        out
    }
}
