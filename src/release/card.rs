//! Model cards: the `README.md` of every zoo release, written from its manifest and a measurement
//! of what the default does acting alone, in the style users know from Hugging Face model cards
//! and rl-baselines3-zoo's per-model READMEs — YAML front matter (name, version, licence, tags,
//! metrics, and the manifest's sha256, which ties the card to the release), then what the default
//! is for, how it was made and reproduced, how it was evaluated, which tasks it fits, how to load
//! it (CLI, Rust, Python) and its known limitations.

use super::gaussian::{default_actor, source_task};
use crate::defaults::check_walker_definition;
use crate::evaluation::{EvalReport, evaluate, evaluate_random};
use infoasym_envs::PhysicsEnv;
use infoasym_zoo::manifest::Manifest;
use infoasym_zoo::store::{LoadedRelease, card_manifest_sha256};
use std::fmt::Write as _;

/// Episodes and seed of a card's behaviour measurement (those of `zoo behaviour`'s defaults).
pub const BEHAVIOUR_EPISODES: usize = 10;
/// Base seed of a card's behaviour episodes.
pub const BEHAVIOUR_SEED: u64 = 2000;

/// What the default does acting alone on its source task (mean actions), beside random actions.
#[derive(Debug, Clone)]
pub struct Behaviour {
    /// The default alone.
    pub alone: EvalReport,
    /// Uniformly random actions.
    pub random: EvalReport,
    /// Whether this build's walker definition is the one the release was trained on (else the
    /// behaviour was measured on a changed walker, and the card says so).
    pub same_walker: bool,
}

/// Measures [`Behaviour`] on the release's source task (`BEHAVIOUR_EPISODES` from `BEHAVIOUR_SEED`).
pub fn measure_behaviour(rel: &LoadedRelease) -> anyhow::Result<Behaviour> {
    let task = source_task(&rel.manifest)?;
    let same_walker = check_walker_definition(rel, PhysicsEnv::new(&task)?.walker_def()).is_ok();
    let actor = default_actor(rel, &task)?;
    let alone = evaluate(&task, &actor, None, BEHAVIOUR_EPISODES, BEHAVIOUR_SEED, None)?;
    let random = evaluate_random(&task, rel.manifest.gaussian()?.action_dim, BEHAVIOUR_EPISODES, BEHAVIOUR_SEED)?;
    Ok(Behaviour { alone, random, same_walker })
}

/// Checks that `card` describes `rel`: it names the manifest sha256 the index records.
pub fn check_card(card: &str, rel: &LoadedRelease) -> Result<(), String> {
    match card_manifest_sha256(card) {
        Some(sha) if sha == rel.release.manifest_sha256 => Ok(()),
        Some(sha) => {
            Err(format!("the card describes manifest {sha}, this release's is {}", rel.release.manifest_sha256))
        }
        None => Err("the card has no manifest_sha256 in its front matter".into()),
    }
}

fn task_kind(m: &Manifest) -> String {
    m.source_task.get("task").and_then(|t| t.get("kind")).and_then(|k| k.as_str()).unwrap_or("unknown").to_string()
}

/// The reproduction command: from the recorded experiment file, from a distillation record, or
/// from the description of releases made before either was recorded.
fn reproduce(m: &Manifest) -> String {
    let p = &m.provenance;
    let commit = &p.git_commit;
    let train = match &p.experiment_source {
        Some(src) => {
            format!("git checkout {commit}\ncargo run --release --bin infoasym -- train {src} --seed {}", p.seed)
        }
        None => match m.description.split_once("Reproduce: ") {
            Some((_, cmd)) => format!("git checkout {commit}\n{}", cmd.trim()),
            None => format!(
                "git checkout {commit}\n# save [provenance.experiment] of manifest.toml as exp.toml, then\ninfoasym train exp.toml --seed {}",
                p.seed
            ),
        },
    };
    match p.distillation.as_ref().and_then(|d| d.get("command")).and_then(|c| c.as_str()) {
        Some(distil) => format!("{train}\n{distil}"),
        None => train,
    }
}

/// The card's text of a Gaussian (walker) default; `None` for another kind of release (see
/// [`super::categorical::render_categorical_card`]).
pub fn render_card(rel: &LoadedRelease, b: &Behaviour) -> Option<String> {
    let m = &rel.manifest;
    let r = &rel.release;
    let arch = m.architecture.policy.as_ref()?;
    let walker = m.walker.as_ref()?;
    let info = arch.layout.info_set().map(|s| s.to_string()).unwrap_or_else(|_| r.info_set.clone());
    let kind = task_kind(m);
    let e = &m.evaluation;
    let box_line = |rep: &EvalReport| match (rep.mean_box_displacement, rep.box_touched_rate) {
        (Some(d), Some(t)) => format!("moves the box {d:.2} m, touches it in {:.0} % of episodes", 100.0 * t),
        _ => "no box".to_string(),
    };
    let mut s = String::new();
    let _ = writeln!(s, "---");
    let _ = writeln!(s, "name: {}", r.name);
    let _ = writeln!(s, "version: {}", r.version);
    let _ = writeln!(s, "license: MIT OR Apache-2.0");
    let _ = writeln!(s, "library_name: infoasym");
    let _ = writeln!(
        s,
        "tags: [reinforcement-learning, default-policy, kl-regularized-rl, \"walker:{}\", \"info-set:{info}\", \"source-task:{kind}\"]",
        walker.name
    );
    let _ = writeln!(s, "manifest_sha256: {}", r.manifest_sha256);
    let _ = writeln!(s, "weights_sha256: {}", r.sha256);
    let _ = writeln!(s, "metrics:");
    let _ = writeln!(s, "  - name: evaluation mean return (acting alone, mean actions, {} episodes)", e.episodes);
    let _ = writeln!(s, "    value: {}", e.mean_return);
    let _ = writeln!(s, "  - name: evaluation success rate");
    let _ = writeln!(s, "    value: {}", e.success_rate);
    let _ = writeln!(
        s,
        "  - name: distance walked per episode, m (acting alone; random actions {:.2})",
        b.random.mean_distance
    );
    let _ = writeln!(s, "    value: {:.2}", b.alone.mean_distance);
    let _ = writeln!(s, "---\n");
    let _ = writeln!(s, "# {}@{}\n", r.name, r.version);
    let _ = writeln!(s, "{}\n", m.description);
    let _ = writeln!(s, "## What it is for, and what not\n");
    let _ = writeln!(
        s,
        "A *default policy* π0 for the {walker}: a Gaussian policy that reads only `{info}` and is meant to be loaded \
         as the regulariser of KL-regularised RL on a new task (KL[π ‖ π0], Galashov et al. 2019) — frozen, or \
         fine-tuned — to carry the behaviour it learned on `{kind}` (its gait, and what the groups it reads let it \
         learn) into that task. It is not a policy for the new task: it does not read the task's goal, so acting \
         alone it succeeds only by chance.\n",
        walker = walker.name
    );
    let _ = writeln!(s, "## How it was made\n");
    let _ = writeln!(
        s,
        "Walker `{}` (spec version {}, definition sha256 `{}`); source task `{kind}` (embedded in `manifest.toml` \
         as `[source_task]`); seed {}, {} env steps, {} learner updates; code at commit `{}`{}. \
         The full resolved experiment is `[provenance.experiment]` in the manifest.\n",
        walker.name,
        walker.spec_version,
        walker.definition_sha256,
        m.provenance.seed,
        m.provenance.env_steps,
        m.provenance.learner_steps,
        m.provenance.git_commit,
        if m.provenance.distillation.is_some() {
            "; π0 was then distilled offline from the run's policy (`[provenance.distillation]`)"
        } else {
            ""
        }
    );
    let _ = writeln!(s, "Reproduce:\n\n```sh\n{}\n```\n", reproduce(m));
    let _ = writeln!(s, "## Evaluation\n");
    let _ = writeln!(
        s,
        "Protocol: {} ({} episodes from seed {}). Mean return {:.3}, success rate {:.2}; `zoo verify --eval` replays \
         these episodes and accepts a mean return within {} of the recorded one.\n",
        e.protocol, e.episodes, e.seed, e.mean_return, e.success_rate, e.tolerance
    );
    let _ = writeln!(
        s,
        "Behaviour acting alone on the source task ({} episodes from seed {}, mean actions), beside uniformly random actions{}:\n",
        b.alone.episodes,
        b.alone.seed,
        if b.same_walker {
            ""
        } else {
            " — measured on this build's walker, whose definition differs from the one it was trained on"
        }
    );
    let _ = writeln!(s, "| policy | return | success | distance walked (m) | box |\n|---|---|---|---|---|");
    for (who, rep) in [("this default", &b.alone), ("random actions", &b.random)] {
        let _ = writeln!(
            s,
            "| {who} | {:.2} | {:.2} | {:.2} | {} |",
            rep.mean_return,
            rep.success_rate,
            rep.mean_distance,
            box_line(rep)
        );
    }
    let _ = writeln!(s, "\n## Compatibility\n");
    let _ = writeln!(
        s,
        "A task can use it if it runs the same walker definition (sha256 above) and its observation offers these \
         groups with exactly these fields; the network's input is their concatenation in this order:\n"
    );
    let _ = writeln!(s, "| input | group | fields |\n|---|---|---|");
    for g in &arch.layout.groups {
        let fields: Vec<String> = g.fields.iter().map(|(n, w)| format!("{n} ({w})")).collect();
        let _ = writeln!(s, "| {}..{} | `{}` | {} |", g.offset, g.offset + g.dim, g.group, fields.join(", "));
    }
    let _ = writeln!(
        s,
        "\nActions: {} dimensions in [−1, 1]. `infoasym train` checks all of this before training and refuses a \
         mismatch, naming it.\n",
        arch.action_dim
    );
    let _ = writeln!(s, "## How to load it\n");
    let reference = format!("{}@{}", r.name, r.version);
    let _ = writeln!(
        s,
        "CLI — as the frozen regulariser of a new task, or one forward pass:\n\n```sh\ninfoasym train EXPERIMENT.toml \
         --default {reference} --default-mode frozen\ninfoasym zoo infer {reference} --obs '[...{} numbers...]'\n```\n",
        arch.layout.dim()
    );
    let _ = writeln!(
        s,
        "Rust:\n\n```rust\nlet rel = infoasym::zoo::LocalZoo::open(\"zoo\").load(&infoasym::zoo::Reference::parse(\"{reference}\")?)?;\n\
         let (mean, std) = infoasym::zoo::infer::infer(&rel.manifest, &rel.tensors, &obs)?; // obs: the groups above, in order\n```\n"
    );
    match arch.image() {
        None => {
            let _ = writeln!(
                s,
                "Python (numpy + safetensors; reproduces `zoo infer`):\n\n```python\n{}```\n",
                PYTHON_INFER
            );
        }
        Some((_, shape)) => {
            let _ = writeln!(
                s,
                "This default reads a {shape} camera image through a ResNet: give the image as a PNG \
                 (`zoo infer {reference} --image frame.png --obs '[the other groups]'`). The manifest's \
                 `architecture.forward` describes the encoder for a re-implementation; the card's short numpy \
                 snippet covers vector-only defaults and is left out here.\n"
            );
        }
    }
    let _ = writeln!(s, "## Known limitations\n");
    let _ = writeln!(
        s,
        "- Laptop scale: small networks ({:?} hidden units), σ_min {} (the paper's 0.1), a small arena and short \
         episodes (`[source_task]`); `docs/transfer-effect.md` lists every deviation from the paper.\n\
         - Blind to the task's goal by design: it transfers behaviour, not solutions.\n\
         - Tied to the walker definition it was trained on; a changed definition makes `zoo verify --eval` skip the \
         replay and training refuse it.",
        arch.hidden, arch.sigma_min
    );
    Some(s)
}

/// The Python forward pass printed in every card (the manifest's `forward` in code).
pub const PYTHON_INFER: &str = r#"import tomllib, numpy as np
from safetensors.numpy import load_file
m = tomllib.load(open("manifest.toml", "rb")); p = m["architecture"]["policy"]
w = load_file("weights.safetensors")
elu = lambda x: np.where(x > 0, x, np.expm1(x))
def infer(x):  # x: float32, the input groups of "Compatibility" in order ([] when there are none)
    x, n = np.asarray(x, np.float32), m["normalization"]
    if n["kind"] == "affine":
        x = np.clip((x - np.float32(n["shift"])) * np.float32(n["scale"]), -n["clip"], n["clip"])
    groups = p.get("layout", {}).get("groups", [])
    if not groups:  # an empty information set reads the constant input [1.0]
        x = np.ones(1, np.float32)
    task = [g for g in groups if g["group"] == "task"]
    if p.get("task_encoder", 0) > 0 and task:  # the task slice is replaced by its encoding
        o, d = task[0]["offset"], task[0]["dim"]
        enc = elu(x[o:o + d] @ w["encoder.task.weight"] + w["encoder.task.bias"])
        x = np.concatenate([x[:o], enc, x[o + d:]])
    for i in range(len(p["hidden"])):
        x = elu(x @ w[f"mlp.layers.{i}.weight"] + w[f"mlp.layers.{i}.bias"])
    o, a = x @ w["head.weight"] + w["head.bias"], p["action_dim"]
    std = p["sigma_min"] + (p["sigma_max"] - p["sigma_min"]) / (1 + np.exp(-o[a:]))
    return np.tanh(o[:a]), std
"#;
