//! `infoasym distil`: a default distilled offline from a finished run's policy. The policy acts
//! (sampled actions, as it did in training) on the run's own task for a fixed list of episodes;
//! each state and the policy's distribution there is a demonstration; π0, reading only the
//! requested information set, is trained on them to minimise KL[π ‖ π0]
//! (`infoasym_learn::distil`). The result is a run folder `zoo publish` takes as it is: the
//! teacher's `run.json` with π0's architecture and a `distillation` record in its provenance,
//! the teacher's `policy.safetensors`, π0's `default.safetensors` and `distil.csv` (the KL curve).

use crate::evaluation::{run_episodes, run_task_spec};
use anyhow::Context;
use infoasym_envs::PhysicsEnv;
use infoasym_learn::distil::{Demonstrations, DistilConfig, distil};
use infoasym_learn::run::checkpoint::atomic_write;
use infoasym_spec::{Env, InfoSet};
use std::path::Path;

/// What `distil` does.
#[derive(Debug, Clone)]
pub struct DistilRequest {
    /// The groups π0 reads.
    pub info: InfoSet,
    /// Episodes the teacher plays for demonstrations.
    pub episodes: usize,
    /// Base seed of those episodes (kept apart from training and evaluation seeds).
    pub episode_seed: u64,
    /// Adam updates.
    pub updates: usize,
    /// States per update.
    pub batch_size: usize,
    /// Adam step size.
    pub lr: f64,
    /// Seed of π0's initialisation and batch order.
    pub seed: u64,
}

/// What came out: demonstrations used and the KL curve `(update, mean KL)`.
#[derive(Debug, Clone)]
pub struct DistilReport {
    /// States distilled on.
    pub states: usize,
    /// `(update, mean KL[π ‖ π0])`, before training first.
    pub curve: Vec<(usize, f32)>,
}

/// Distils a default from the policy of the run in `teacher` into the run folder `out`.
pub fn distil_run(teacher: &Path, out: &Path, req: &DistilRequest) -> anyhow::Result<DistilReport> {
    // Named by the flag a user sets, before the teacher is read: with no episodes there are no
    // states to distil on, and with no updates nothing is learned.
    if req.episodes == 0 {
        anyhow::bail!(
            "--episodes must be at least 1: the teacher plays those episodes to give the states to distil on"
        );
    }
    if req.updates == 0 || req.batch_size == 0 {
        anyhow::bail!("--updates and --batch-size must be at least 1 (got {} and {})", req.updates, req.batch_size);
    }
    let task = run_task_spec(&infoasym_learn::run::folder::read_run_info(teacher)?)?;
    let env = PhysicsEnv::new(&task)?;
    let (mut info, policy, _) = infoasym_learn::run::folder::load_run(teacher, env.observation_spec())?;
    let action_dim = env.action_spec().dim();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(req.episode_seed ^ 0xD157);
    let mut demos = Demonstrations::default();
    let act = |obs: &[f32]| -> anyhow::Result<(Vec<f32>, f32)> {
        let acted = policy.act(&[obs], &mut rng, false)?.remove(0);
        demos.obs.push(obs.to_vec());
        demos.mean.push(acted.mean);
        demos.std.push(acted.std);
        Ok((acted.action, f32::NAN))
    };
    let played = run_episodes(&task, req.episodes, req.episode_seed, act, None)?;
    let config = DistilConfig {
        info: req.info.clone(),
        hidden: info.agent.default_sizes.clone(),
        sigma_min: info.agent.sigma_min,
        sigma_max: info.agent.sigma_max,
        batch_size: req.batch_size,
        updates: req.updates,
        lr: req.lr,
        seed: req.seed,
    };
    let distilled = distil(&demos, env.observation_spec(), action_dim, &config)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let record = serde_json::json!({
        "teacher": teacher.display().to_string(),
        "episodes": req.episodes,
        "episode_seed": req.episode_seed,
        "actions": "sampled",
        "states": demos.obs.len(),
        "teacher_mean_return": played.mean_return,
        "teacher_success_rate": played.success_rate,
        "config": config,
        "final_kl": distilled.curve.last().map(|c| c.1),
        "command": format!(
            "infoasym distil {} --info {} --episodes {} --episode-seed {} --updates {} --batch-size {} --lr {} --seed {} --out {}",
            teacher.display(), req.info, req.episodes, req.episode_seed, req.updates, req.batch_size, req.lr, req.seed, out.display()
        ),
    });
    if let serde_json::Value::Object(p) = &mut info.provenance {
        p.insert("distillation".into(), record);
    } else {
        anyhow::bail!("{}/run.json: provenance is not an object", teacher.display());
    }
    info.default_arch = Some(distilled.arch.clone());
    info.default_normalization = None;
    atomic_write(&out.join("default.safetensors"), &distilled.weights)?;
    atomic_write(&out.join("policy.safetensors"), &std::fs::read(teacher.join("policy.safetensors"))?)?;
    let mut csv = String::from("update,mean_kl\n");
    for (u, kl) in &distilled.curve {
        csv.push_str(&format!("{u},{kl}\n"));
    }
    atomic_write(&out.join("distil.csv"), csv.as_bytes())?;
    atomic_write(&out.join("run.json"), &serde_json::to_vec_pretty(&info)?)?;
    Ok(DistilReport { states: demos.obs.len(), curve: distilled.curve })
}
