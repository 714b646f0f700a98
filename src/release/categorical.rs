//! The categorical family: publishing a V-trace run's learned default (vector, feed-forward or LSTM) to the zoo, and
//! evaluating a categorical release the way `zoo verify --eval` replays it: the default acting
//! alone on its source maze in the V-trace actors' one evaluation loop (the trainer's held-out
//! evaluation plays its agent there), actions sampled from π0 computed from the manifest and
//! weights alone (the reference forward pass of `infoasym_spec::categorical`, not burn's), so
//! what is verified is what a third party would compute.

use super::{EVALUATION_SEED, EvaluationReplay, evaluation_tolerance};
use crate::provenance::CRATE_VERSIONS;
use anyhow::{Context, bail};
use infoasym_envs::first_person::{FirstPersonMaze, MazeTaskSpec};
use infoasym_learn::LearnError;
use infoasym_learn::vtrace::actor::{ActingPolicy, Actors, Discrete, VtraceEnv};
use infoasym_learn::vtrace::losses::policy_head::PolicyHead;
use infoasym_learn::vtrace::trainer::VtraceSummary;
use infoasym_spec::{CategoricalArchitecture, CategoricalKind, DiscreteEnv, InfoSet, Selector};
use infoasym_zoo::manifest::{
    ArchitectureRecord, EnvironmentRecord, Evaluation, Manifest, Normalization, Provenance, SCHEMA_VERSION,
    WeightsRecord, json_to_toml,
};
use infoasym_zoo::store::LoadedRelease;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// What acting alone gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CategoricalEval {
    /// Episodes.
    pub episodes: usize,
    /// Mean return.
    pub mean_return: f32,
    /// Fraction of episodes with a success (a goal reached, all apples eaten).
    pub success_rate: f32,
}

/// Plays `episodes` episodes of `task`, one in each of `episodes` mazes stepped in lockstep by
/// the V-trace actors' one evaluation loop (`Actors::play_first_episodes`, the loop the
/// trainer's held-out evaluation plays its agent in; mazes and sampling seeded by `seed`), with
/// actions sampled from the categorical default `arch` with weights `tensors` through the
/// reference forward pass; a recurrent default's state is reset at every episode start.
pub fn evaluate_categorical(
    task: &MazeTaskSpec,
    arch: &CategoricalArchitecture,
    tensors: &BTreeMap<String, Vec<f32>>,
    episodes: usize,
    seed: u64,
) -> anyhow::Result<CategoricalEval> {
    let envs = (0..episodes.max(1))
        .map(|_| FirstPersonMaze::new(task.clone()).map(Discrete))
        .collect::<Result<Vec<_>, _>>()?;
    if envs[0].0.num_actions() != arch.actions {
        bail!("the default has {} actions; this maze task has {}", arch.actions, envs[0].0.num_actions());
    }
    let selector = arch.layout.check_against(envs[0].observation_spec())?;
    let head = PolicyHead::Categorical { actions: arch.actions };
    let mut actors = Actors::new(envs, head, seed, 1, None, selector.clone(), selector.clone());
    let mut policy = ReleasedDefault { arch, tensors, selector, states: Vec::new() };
    let done = actors.play_first_episodes(&mut policy, 5_000_000)?;
    let n = done.len().max(1) as f32;
    Ok(CategoricalEval {
        episodes: done.len(),
        mean_return: done.iter().map(|e| e.episode_return).sum::<f32>() / n,
        success_rate: done.iter().filter(|e| e.successes > 0).count() as f32 / n,
    })
}

/// A released categorical default acting through its manifest's reference forward pass, one
/// recurrent state per environment (reset where an episode starts).
struct ReleasedDefault<'a> {
    arch: &'a CategoricalArchitecture,
    tensors: &'a BTreeMap<String, Vec<f32>>,
    selector: Selector,
    states: Vec<(Vec<f32>, Vec<f32>)>,
}

impl ActingPolicy for ReleasedDefault<'_> {
    fn outputs(&mut self, obs: &[Vec<f32>], starts: &[f32]) -> Result<Vec<f32>, LearnError> {
        self.states.resize_with(obs.len(), || self.arch.initial_state());
        let empty: &[f32] = &[];
        let lookup = |name: &str| self.tensors.get(name).map_or(empty, Vec::as_slice);
        let mut out = Vec::with_capacity(obs.len() * self.arch.actions);
        for ((o, &start), state) in obs.iter().zip(starts).zip(&mut self.states) {
            if start > 0.5 {
                *state = self.arch.initial_state();
            }
            out.extend(self.arch.step(&lookup, state, &self.selector.select(o)?));
        }
        Ok(out)
    }
}

/// f32 tensors by name from a default's weights, through the zoo's strict loader (names,
/// shapes, finiteness checked against `arch`).
fn tensors_of(bytes: &[u8], arch: &CategoricalArchitecture) -> anyhow::Result<BTreeMap<String, Vec<f32>>> {
    let tensors = infoasym_zoo::strict::load(bytes, &arch.tensor_shapes(), "default.safetensors")?;
    Ok(tensors.into_iter().map(|(k, t)| (k, t.data)).collect())
}

/// The manifest (and weights) of a finished V-trace run's learned default, its evaluation run.
pub fn manifest_for_vtrace_run(
    run_dir: &Path,
    request: &super::gaussian::ReleaseRequest<'_>,
) -> anyhow::Result<(Manifest, Vec<u8>)> {
    let read = |f: &str| std::fs::read(run_dir.join(f)).with_context(|| format!("reading {}/{f}", run_dir.display()));
    let summary: VtraceSummary = serde_json::from_slice(&read("summary.json")?)
        .with_context(|| format!("{} is not a finished V-trace run (summary.json)", run_dir.display()))?;
    let arch: CategoricalArchitecture = serde_json::from_slice(
        &read("default_architecture.json").context("this run has no learned default (the uniform arm trains none)")?,
    )
    .context("default_architecture.json")?;
    let weights = read("default.safetensors")?;
    let provenance: serde_json::Value = serde_json::from_slice(&read("provenance.json")?).context("provenance.json")?;
    let task: MazeTaskSpec =
        serde_json::from_value(provenance["task_spec"].clone()).context("provenance.json: task_spec")?;
    let tensors = tensors_of(&weights, &arch)?;
    let eval = evaluate_categorical(&task, &arch, &tensors, request.evaluation_episodes, EVALUATION_SEED)?;
    let table = |v: &serde_json::Value| match json_to_toml(v) {
        Some(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    let get_str = |k: &str| provenance[k].as_str().unwrap_or("unknown").to_string();
    let action_set = serde_json::to_value(task.action_set)?.as_str().unwrap_or("lab648").to_string();
    let manifest = Manifest {
        schema_version: SCHEMA_VERSION,
        name: request.name.into(),
        version: infoasym_zoo::reference::parse_version(request.version)?,
        description: request.description.into(),
        walker: None,
        environment: Some(EnvironmentRecord { kind: "first_person_maze".into(), action_set, actions: arch.actions }),
        architecture: ArchitectureRecord::categorical(arch),
        normalization: Normalization::of(None),
        source_task: table(&provenance["task_spec"]),
        provenance: Provenance {
            experiment: table(&provenance["experiment"]),
            seed: summary.run.seed,
            learner_steps: summary.updates,
            env_steps: summary.run.budget.env_steps,
            git_commit: get_str("git_commit"),
            git_dirty: provenance["git_dirty"].as_bool().unwrap_or(true),
            crate_versions: CRATE_VERSIONS.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(),
            date: get_str("commit_date"),
            distillation: None,
            experiment_source: provenance["experiment_source"].as_str().map(str::to_string),
        },
        evaluation: Evaluation {
            protocol:
                "default policy acting alone on the source maze, actions sampled from pi0 (ChaCha8, seed per episode); \
                       episode seeds from `seed`"
                    .into(),
            episodes: eval.episodes,
            seed: EVALUATION_SEED,
            mean_return: eval.mean_return,
            success_rate: eval.success_rate,
            tolerance: evaluation_tolerance(eval.mean_return),
        },
        weights: WeightsRecord::for_weights(&weights),
    };
    manifest.validate().map_err(|e| anyhow::anyhow!("the manifest built from {}: {e}", run_dir.display()))?;
    Ok((manifest, weights))
}

/// The source maze of a categorical release.
pub fn source_maze(m: &Manifest) -> anyhow::Result<MazeTaskSpec> {
    let text = toml::to_string(&m.source_task)?;
    MazeTaskSpec::parse(&text).map_err(|e| anyhow::anyhow!("{}@{}: source_task: {e}", m.name, m.version))
}

/// Re-runs a categorical release's recorded evaluation.
pub fn replay_categorical(rel: &LoadedRelease) -> anyhow::Result<EvaluationReplay> {
    let m = &rel.manifest;
    let arch = m.architecture.categorical.as_ref().context("not a categorical release")?;
    let tensors: BTreeMap<String, Vec<f32>> = rel.tensors.iter().map(|(k, t)| (k.clone(), t.data.clone())).collect();
    let eval = evaluate_categorical(&source_maze(m)?, arch, &tensors, m.evaluation.episodes, m.evaluation.seed)?;
    Ok(EvaluationReplay::Replayed {
        replayed: eval.mean_return,
        recorded: m.evaluation.mean_return,
        tolerance: m.evaluation.tolerance,
    })
}

/// The inputs `zoo infer` builds for a categorical default from previous actions, the rewards
/// that followed them (for a default that reads `previous_reward`) and an image (for one that
/// reads the frame): one row per step of the episode so far, the first with no previous action
/// and a previous reward of 0. A default that reads the reward is refused without the rewards
/// once an action was taken, rather than fed zeros it never saw.
pub fn inputs_for(
    arch: &CategoricalArchitecture,
    previous_actions: &[usize],
    previous_rewards: Option<&[f32]>,
    image: Option<&[f32]>,
) -> anyhow::Result<Vec<Vec<f32>>> {
    use infoasym_spec::ObsGroup;
    if let Some(&a) = previous_actions.iter().find(|&&a| a >= arch.actions) {
        bail!("previous action {a} is out of range: the action set has {} actions", arch.actions);
    }
    let reads_reward = arch.layout.groups.iter().any(|g| g.group == ObsGroup::PreviousReward);
    let rewards: Vec<f32> = match previous_rewards {
        Some(r) if r.len() != previous_actions.len() => bail!(
            "--previous-rewards has {} values for {} previous actions: give the reward after each action",
            r.len(),
            previous_actions.len()
        ),
        Some(r) => r.to_vec(),
        None if reads_reward && !previous_actions.is_empty() => {
            bail!("this default reads previous_reward: pass --previous-rewards, the reward after each previous action")
        }
        None => vec![0.0; previous_actions.len()],
    };
    let history: Vec<Option<(usize, f32)>> =
        std::iter::once(None).chain(previous_actions.iter().copied().zip(rewards).map(Some)).collect();
    let rows =
        if arch.kind == CategoricalKind::Lstm { history.clone() } else { vec![*history.last().unwrap_or(&None)] };
    let mut out = Vec::new();
    for prev in rows {
        let mut x = Vec::with_capacity(arch.layout.dim());
        for g in &arch.layout.groups {
            match g.group {
                ObsGroup::PreviousAction => {
                    let mut one_hot = vec![0.0; g.dim];
                    if let Some((a, _)) = prev {
                        one_hot[a] = 1.0;
                    }
                    x.extend(one_hot);
                }
                ObsGroup::EgocentricCamera => match image {
                    Some(px) if px.len() == g.dim => x.extend_from_slice(px),
                    Some(px) => bail!("the image has {} values; the default reads {}", px.len(), g.dim),
                    None => bail!("this default reads the camera: pass --image frame.png"),
                },
                // Clipped as the maze clips what it hands the agent.
                ObsGroup::PreviousReward => x.push(prev.map_or(0.0, |(_, r)| r.clamp(-1.0, 1.0))),
                other => bail!("a categorical default reading `{other}` is not supported by zoo infer"),
            }
        }
        out.push(x);
    }
    Ok(out)
}

/// The model card of a categorical release.
pub fn render_categorical_card(rel: &LoadedRelease) -> Option<String> {
    let m = &rel.manifest;
    let r = &rel.release;
    let arch = m.architecture.categorical.as_ref()?;
    let env = m.environment.as_ref()?;
    let info = InfoSet::new(arch.layout.groups.iter().map(|g| g.group)).map(|s| s.to_string()).unwrap_or_default();
    let e = &m.evaluation;
    let kind = serde_json::to_value(arch.kind).ok()?.as_str()?.to_string();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "---\nname: {}\nversion: {}\nlicense: MIT OR Apache-2.0\nlibrary_name: infoasym",
        r.name, r.version
    );
    let _ = writeln!(
        s,
        "tags: [reinforcement-learning, default-policy, kl-regularized-rl, v-trace, \"environment:{}\", \"actions:{}\", \"default:{kind}\"]",
        env.kind, env.action_set
    );
    let _ = writeln!(s, "manifest_sha256: {}\nweights_sha256: {}", r.manifest_sha256, r.sha256);
    let _ = writeln!(
        s,
        "metrics:\n  - name: evaluation mean return (acting alone, sampled actions, {} episodes)\n    value: {}",
        e.episodes, e.mean_return
    );
    let _ = writeln!(s, "---\n\n# {}@{}\n\n{}\n", r.name, r.version, m.description);
    let _ = writeln!(
        s,
        "## What it is\n\nA learned *default policy* π0 over the first-person maze's {} actions (`{}`): a {kind} default \
         reading `{}`, trained alongside a V-trace agent as the regulariser KL[π ‖ π0] (Galashov et al. 2019, the DMLab \
         experiment). It is behaviour without the task: loaded as the regulariser of a new maze task it carries which \
         actions are worth taking.\n",
        env.actions,
        env.action_set,
        if info.is_empty() { "nothing".to_string() } else { info }
    );
    let _ = writeln!(
        s,
        "## How it was made\n\nSeed {}, {} env steps, {} learner updates, code at commit `{}`; the experiment is \
         `[provenance.experiment]` and the maze `[source_task]` in the manifest.\n",
        m.provenance.seed, m.provenance.env_steps, m.provenance.learner_steps, m.provenance.git_commit
    );
    let _ = writeln!(
        s,
        "## Evaluation\n\nProtocol: {} ({} episodes from seed {}). Mean return {:.3}, success rate {:.2}; `zoo verify \
         --eval` replays them from the manifest and weights alone and accepts a mean return within {}.\n",
        e.protocol, e.episodes, e.seed, e.mean_return, e.success_rate, e.tolerance
    );
    if arch.kind == CategoricalKind::Vector
        && let Some(t) = rel.tensors.get("Vector.logits")
    {
        let max = t.data.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let z: f32 = t.data.iter().map(|l| (l - max).exp()).sum();
        let p: Vec<f32> = t.data.iter().map(|l| (l - max).exp() / z).collect();
        if let Ok(set) =
            serde_json::from_value::<infoasym_envs::first_person::ActionSet>(serde_json::json!(env.action_set))
        {
            let m = set.marginals(&p);
            let _ = writeln!(
                s,
                "Marginals of π0 over Lab's axes: move back / none / forward {:.3} / {:.3} / {:.3}; strafe {:.3} / {:.3} / {:.3}; \
                 look left / none / right {:.3} / {:.3} / {:.3} (uniform: 0.333 each).\n",
                m[3][0], m[3][1], m[3][2], m[2][0], m[2][1], m[2][2], m[0][0], m[0][1], m[0][2]
            );
        }
    }
    let reference = format!("{}@{}", r.name, r.version);
    let _ = writeln!(
        s,
        "## How to load it\n\n```sh\ninfoasym zoo infer {reference} --previous-actions 12,12,40   # pi0 after those actions{}\n```\n\n\
         `architecture.forward` in the manifest describes the forward pass for a re-implementation (the LSTM included).\n",
        if arch.image_encoder.is_some() { " (and --image frame.png)" } else { "" }
    );
    Some(s)
}

/// `zoo infer` for a categorical default: π0 after the episode's actions (and rewards) so far,
/// with its marginals over Lab's seven axes where the release's action set has them.
pub fn infer(
    rel: &LoadedRelease,
    arch: &CategoricalArchitecture,
    input: &super::InferInput,
) -> anyhow::Result<serde_json::Value> {
    let who = format!("{}@{}", rel.release.name, rel.release.version);
    let actions: Vec<usize> = match input.previous_actions.as_deref().map(str::trim) {
        None | Some("") => vec![],
        Some(text) => text
            .split(',')
            .map(|a| a.trim().parse::<usize>())
            .collect::<Result<_, _>>()
            .context("--previous-actions must be comma-separated action indices")?,
    };
    let pixels = match (&input.image, arch.layout.images().first()) {
        (Some(png), Some(&(_, shape))) => Some(crate::frames::read_image(png, shape)?),
        (Some(_), None) => bail!("--image: {who} reads no image group"),
        (None, _) => None,
    };
    let rewards: Option<Vec<f32>> = input
        .previous_rewards
        .as_deref()
        .map(|text| {
            text.split(',')
                .filter(|r| !r.trim().is_empty())
                .map(|r| r.trim().parse::<f32>())
                .collect::<Result<_, _>>()
                .context("--previous-rewards must be comma-separated numbers")
        })
        .transpose()?;
    let inputs = inputs_for(arch, &actions, rewards.as_deref(), pixels.as_deref())?;
    let probs = infoasym_zoo::infer::infer_categorical(&rel.manifest, &rel.tensors, &inputs)?;
    let set = rel.manifest.environment.as_ref().map(|e| e.action_set.clone()).unwrap_or_default();
    let marginals =
        serde_json::from_value::<infoasym_envs::first_person::ActionSet>(serde_json::json!(set)).ok().map(|s| {
            let m = s.marginals(&probs);
            infoasym_envs::first_person::actions::AXES
                .iter()
                .zip(m)
                .map(|(axis, v)| ((*axis).to_string(), serde_json::json!(v)))
                .collect::<serde_json::Map<_, _>>()
        });
    Ok(serde_json::json!({ "probs": probs, "marginals": marginals }))
}

#[cfg(test)]
mod tests {
    use super::inputs_for;
    use infoasym_spec::CategoricalArchitecture;

    /// A feed-forward default over 3 actions reading the previous action and reward.
    fn reads_reward() -> CategoricalArchitecture {
        toml::from_str(
            "kind = \"feed_forward\"\nactions = 3\nhidden = 4\n\
             [[layout.groups]]\ngroup = \"previous_action\"\noffset = 0\ndim = 3\nfields = [[\"previous_action\", 3]]\n\
             [[layout.groups]]\ngroup = \"previous_reward\"\noffset = 3\ndim = 1\nfields = [[\"previous_reward\", 1]]\n",
        )
        .expect("architecture")
    }

    #[test]
    fn a_default_that_reads_the_reward_takes_it_or_refuses_instead_of_feeding_zero() {
        let arch = reads_reward();
        // The first step has no previous action and a previous reward of 0: nothing to give.
        assert_eq!(inputs_for(&arch, &[], None, None).unwrap(), vec![vec![0.0, 0.0, 0.0, 0.0]]);
        // After an action the reward that followed it is an input; without it, a refusal.
        let err = inputs_for(&arch, &[2], None, None).unwrap_err().to_string();
        assert!(err.contains("previous_reward") && err.contains("--previous-rewards"), "{err}");
        assert_eq!(inputs_for(&arch, &[0, 2], Some(&[0.0, 0.5]), None).unwrap(), vec![vec![0.0, 0.0, 1.0, 0.5]]);
        // Clipped to [−1, 1] as the maze clips it; one reward per action.
        assert_eq!(inputs_for(&arch, &[1], Some(&[10.0]), None).unwrap(), vec![vec![0.0, 1.0, 0.0, 1.0]]);
        assert!(inputs_for(&arch, &[1, 1], Some(&[1.0]), None).unwrap_err().to_string().contains("2 previous actions"));
    }
}
