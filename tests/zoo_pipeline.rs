//! Registry end to end through the binary: train a default policy, publish it, verify it (hashes,
//! strict load, re-run evaluation), infer from manifest + weights without burn and compare with
//! the learner's own forward pass, then load it frozen into training on another task — and refuse
//! a default whose information set the task cannot provide.

#![allow(clippy::unwrap_used)]

use std::path::Path;
mod common;

use common::infoasym;

fn experiment(dir: &Path, name: &str, task: &str, default_info: &str, extra: &str) -> String {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = format!(
        "task = \"{root}/tasks/{task}\"\nseeds = [0]\n{extra}\n[agent]\ndefault_info = {default_info}\nactor_sizes = [16]\ncritic_sizes = [32]\ndefault_sizes = [16]\ntask_encoder = 4\nbatch_size = 8\nunroll = 5\n\n[run]\ntotal_env_steps = 600\nactors = 1\nenv_steps_per_update = 8\nmin_replay = 200\ncheckpoint_every = 100\n"
    );
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// `infoasym zoo publish RUN --name NAME --version 1.0.0 --to ZOO --eval-episodes 2`.
fn publish(run: &Path, name: &str, zoo: &Path) -> (i32, String, String) {
    let (run, zoo) = (run.to_str().unwrap(), zoo.to_str().unwrap());
    infoasym(&["zoo", "publish", run, "--name", name, "--version", "1.0.0", "--to", zoo, "--eval-episodes", "2"])
}

#[test]
fn train_publish_verify_infer_and_load_frozen() {
    let tmp = tempfile::tempdir().unwrap();
    let zoo = tmp.path().join("zoo");
    let run = tmp.path().join("pre");
    let exp = experiment(tmp.path(), "pre.toml", "jumping_ball/go_to_target_small.toml", "[\"proprio\"]", "");
    let (c, _, e) = infoasym(&["train", &exp, "--out", run.to_str().unwrap()]);
    assert_eq!(c, 0, "{e}");
    let (c, out, e) = publish(&run, "ball-test", &zoo);
    assert_eq!(c, 0, "{e}");
    assert!(out.contains("published ball-test@1.0.0"), "{out}");
    let (c, out, _) = publish(&run, "ball-test", &zoo);
    assert_eq!(c, 0);
    assert!(out.contains("nothing changed"), "re-publishing the same bytes is a no-op: {out}");
    let (c, out, e) = infoasym(&["zoo", "verify", "ball-test@^1", "--eval", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(c, 0, "{out}{e}");
    assert!(out.contains("verified") && out.contains("; card ok"), "publish wrote a card that verifies: {out}");
    let (c, out, _) = infoasym(&["zoo", "list", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(c, 0);
    assert!(out.contains("ball-test") && out.contains("proprio") && out.contains("go_to_target"), "{out}");
    // The card records the manifest it describes and the command that made it; a card that
    // describes another manifest fails verification.
    let card_path = zoo.join("ball-test/1.0.0/README.md");
    let card = std::fs::read_to_string(&card_path).unwrap();
    assert!(card.contains("manifest_sha256: ") && card.contains("infoasym train "), "{card}");
    std::fs::write(&card_path, card.replace("manifest_sha256: ", "manifest_sha256: 00")).unwrap();
    let (c, out, _) = infoasym(&["zoo", "verify", "ball-test@^1", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(c, 1, "{out}");
    assert!(out.contains("CARD MISMATCH"), "{out}");
    std::fs::write(&card_path, card).unwrap();
    let manifest = std::fs::read_to_string(zoo.join("ball-test/1.0.0/manifest.toml")).unwrap();
    for key in [
        "schema_version",
        "definition_sha256",
        "sigma_max",
        "git_commit",
        "[source_task",
        "[provenance.experiment",
        "mean_return",
        "sha256",
    ] {
        assert!(manifest.contains(key), "manifest lacks {key}");
    }

    // Infer from manifest + weights (no burn) and compare with the learner's forward pass.
    let dim: usize = 22; // jumping-ball proprio
    let obs: Vec<f32> = (0..dim).map(|i| ((i as f32) * 0.37).sin()).collect();
    let obs_json = serde_json::to_string(&obs).unwrap();
    let (c, out, e) = infoasym(&["zoo", "infer", "ball-test", "--obs", &obs_json, "--registry", zoo.to_str().unwrap()]);
    assert_eq!(c, 0, "{e}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let mean: Vec<f32> = serde_json::from_value(v["mean"].clone()).unwrap();
    let std: Vec<f32> = serde_json::from_value(v["std"].clone()).unwrap();
    let arch: infoasym::spec::PolicyArchitecture = {
        let info = infoasym::learn::run::folder::read_run_info(&run).unwrap();
        info.default_arch.unwrap()
    };
    let weights = std::fs::read(run.join("default.safetensors")).unwrap();
    let net =
        infoasym::learn::weights::load_policy(&arch, &weights, &infoasym::learn::networks::plain_device()).unwrap();
    let sel = arch
        .layout
        .info_set()
        .unwrap()
        .resolve(&infoasym::spec::ObservationSpec {
            groups: arch
                .layout
                .groups
                .iter()
                .map(|g| infoasym::spec::GroupLayout {
                    group: g.group,
                    offset: g.offset,
                    dim: g.dim,
                    fields: g.fields.clone(),
                    image: g.image,
                })
                .collect(),
        })
        .unwrap();
    let actor = infoasym::learn::acting::Actor::new(&net, sel);
    let (m2, s2) = actor.distribution(&[&obs]).unwrap();
    for (a, b) in mean.iter().zip(&m2[0]).chain(std.iter().zip(&s2[0])) {
        assert!((a - b).abs() < 1e-5, "zoo infer {a} vs burn {b}");
    }
    let (c, _, e) = infoasym(&["zoo", "infer", "ball-test", "--obs", "[1, 2]", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(c, 2);
    assert!(e.contains("needs 22"), "{e}");

    // Load it frozen into training on another ball task; the run records a lock.
    let exp2 = experiment(tmp.path(), "transfer.toml", "jumping_ball/move_box_to_k_targets.toml", "[\"proprio\"]", "");
    let out2 = tmp.path().join("transfer");
    let zoo_s = zoo.to_str().unwrap();
    let (c, _, e) = infoasym(&[
        "train",
        &exp2,
        "--out",
        out2.to_str().unwrap(),
        "--default",
        "ball-test@^1",
        "--default-mode",
        "frozen",
        "--registry",
        zoo_s,
    ]);
    assert_eq!(c, 0, "{e}");
    let lock = std::fs::read_to_string(out2.join("default.lock")).unwrap();
    assert!(lock.contains("ball-test@1.0.0") && lock.contains(&infoasym::zoo::sha256_hex(&weights)), "{lock}");
    assert_eq!(
        std::fs::read(out2.join("default.safetensors")).unwrap(),
        weights,
        "frozen default unchanged by training"
    );

    // Tampered weights are refused before training starts.
    let wpath = zoo.join("ball-test/1.0.0/weights.safetensors");
    let mut bytes = std::fs::read(&wpath).unwrap();
    let n = bytes.len() - 1;
    bytes[n] ^= 1;
    std::fs::write(&wpath, &bytes).unwrap();
    let (c, _, e) = infoasym(&[
        "train",
        &exp2,
        "--out",
        tmp.path().join("t3").to_str().unwrap(),
        "--default",
        "ball-test",
        "--default-mode",
        "frozen",
        "--registry",
        zoo_s,
    ]);
    assert_eq!(c, 2);
    assert!(e.contains("sha256 mismatch") && e.contains("weights.safetensors"), "{e}");
    let (c, out, _) = infoasym(&["zoo", "verify", "--all", "--registry", zoo_s]);
    assert_eq!(c, 1, "{out}");

    // A zoo that trusts one publisher: an unsigned publish is refused with nothing written; a
    // publish signed with that publisher's key lands signed, card and all.
    let keys = tmp.path().join("keys");
    let (c, _, e) = infoasym(&["zoo", "keygen", "--out", keys.to_str().unwrap(), "--name", "pub", "--unencrypted"]);
    assert_eq!(c, 0, "{e}");
    let signed = tmp.path().join("signed");
    std::fs::create_dir_all(signed.join("trusted_keys")).unwrap();
    std::fs::copy(keys.join("pub.pub"), signed.join("trusted_keys/pub.pub")).unwrap();
    let (c, _, e) = publish(&run, "ball-test", &signed);
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("pass --sign KEYFILE") && e.contains("nothing was published"), "{e}");
    assert!(!signed.join("ball-test").exists() && !signed.join("index.toml").exists());
    let (run_s, signed_s) = (run.to_str().unwrap(), signed.to_str().unwrap());
    let key = keys.join("pub.key");
    let (c, out, e) = infoasym(&[
        "zoo",
        "publish",
        run_s,
        "--name",
        "ball-test",
        "--version",
        "1.0.0",
        "--to",
        signed_s,
        "--eval-episodes",
        "2",
        "--sign",
        key.to_str().unwrap(),
    ]);
    assert_eq!(c, 0, "{e}");
    assert!(out.contains("published ball-test@1.0.0"), "{out}");
    let (c, out, e) = infoasym(&["zoo", "verify", "--all", "--registry", signed_s]);
    assert_eq!(c, 0, "{out}{e}");
    assert!(out.contains("(trusted: ") && out.contains("card ok"), "{out}");
}

#[test]
fn a_normalised_default_carries_its_statistics_through_publish_verify_infer_and_transfer() {
    let tmp = tempfile::tempdir().unwrap();
    let zoo = tmp.path().join("zoo");
    let zoo_s = zoo.to_str().unwrap();
    let run = tmp.path().join("pre");
    let exp = experiment(tmp.path(), "pre.toml", "jumping_ball/go_to_target_small.toml", "[\"proprio\"]", "");
    let text = std::fs::read_to_string(&exp).unwrap().replace("[agent]\n", "[agent]\nnormalize_observations = true\n");
    std::fs::write(&exp, text).unwrap();
    let (c, _, e) = infoasym(&["train", &exp, "--out", run.to_str().unwrap()]);
    assert_eq!(c, 0, "{e}");
    let (c, _, e) = infoasym(&[
        "zoo",
        "publish",
        run.to_str().unwrap(),
        "--name",
        "ball-norm",
        "--version",
        "1.0.0",
        "--to",
        zoo_s,
        "--eval-episodes",
        "2",
    ]);
    assert_eq!(c, 0, "{e}");
    let manifest = std::fs::read_to_string(zoo.join("ball-norm/1.0.0/manifest.toml")).unwrap();
    assert!(manifest.contains("kind = \"affine\"") && manifest.contains("clip = 10.0"), "{manifest}");
    let (c, out, e) = infoasym(&["zoo", "verify", "ball-norm", "--eval", "--registry", zoo_s]);
    assert_eq!(c, 0, "the evaluation re-run applies the manifest's statistics: {out}{e}");

    // A third party's forward pass (zoo infer: manifest + weights, no burn) equals the learner's
    // default, which reads through the run's frozen statistics.
    let task = infoasym::envs::TaskSpec::load(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/jumping_ball/go_to_target_small.toml").as_path(),
    )
    .unwrap();
    let env = infoasym::envs::PhysicsEnv::new(&task).unwrap();
    let spec = infoasym::spec::Env::observation_spec(&env).clone();
    let (info, _, default) = infoasym::learn::run::folder::load_run(&run, &spec).unwrap();
    let default = default.unwrap();
    let norm = info.default_normalization.clone().unwrap();
    assert!(manifest.contains(&format!("{}", norm.scale[0])), "manifest records the run's scale");
    let full: Vec<f32> = (0..spec.dim()).map(|i| ((i as f32) * 0.37).sin() * 2.0).collect();
    let selected = default.input().selector.select(&full).unwrap();
    let (c, out, e) = infoasym(&[
        "zoo",
        "infer",
        "ball-norm",
        "--obs",
        &serde_json::to_string(&selected).unwrap(),
        "--registry",
        zoo_s,
    ]);
    assert_eq!(c, 0, "{e}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let mean: Vec<f32> = serde_json::from_value(v["mean"].clone()).unwrap();
    let (m2, _) = default.distribution(&[&full]).unwrap();
    for (a, b) in mean.iter().zip(&m2[0]) {
        assert!((a - b).abs() < 1e-5, "zoo infer {a} vs learner {b}");
    }

    // Loaded frozen into a run that does not normalise, it keeps its own statistics.
    let exp2 = experiment(tmp.path(), "transfer.toml", "jumping_ball/move_box_to_k_targets.toml", "[\"proprio\"]", "");
    let out2 = tmp.path().join("transfer");
    let (c, _, e) = infoasym(&[
        "train",
        &exp2,
        "--out",
        out2.to_str().unwrap(),
        "--default",
        "ball-norm",
        "--default-mode",
        "frozen",
        "--registry",
        zoo_s,
    ]);
    assert_eq!(c, 0, "{e}");
    let info2 = infoasym::learn::run::folder::read_run_info(&out2).unwrap();
    assert_eq!(info2.default_normalization, Some(norm), "the frozen default read through its manifest's statistics");
    assert!(info2.policy_normalization.is_none(), "the new run's policy reads raw observations");
}

#[test]
fn a_default_needing_the_box_is_refused_on_a_task_without_one() {
    let tmp = tempfile::tempdir().unwrap();
    let zoo = tmp.path().join("zoo");
    let run = tmp.path().join("pre");
    let exp =
        experiment(tmp.path(), "pre.toml", "jumping_ball/move_box_to_k_targets.toml", "[\"proprio\", \"box\"]", "");
    let (c, _, e) = infoasym(&["train", &exp, "--out", run.to_str().unwrap()]);
    assert_eq!(c, 0, "{e}");
    let (c, _, e) = infoasym(&[
        "zoo",
        "publish",
        run.to_str().unwrap(),
        "--name",
        "ball-box",
        "--version",
        "0.1.0",
        "--to",
        zoo.to_str().unwrap(),
        "--eval-episodes",
        "1",
    ]);
    assert_eq!(c, 0, "{e}");
    let exp2 = experiment(tmp.path(), "gtt.toml", "jumping_ball/go_to_target_small.toml", "[\"proprio\"]", "");
    let (c, _, e) = infoasym(&[
        "train",
        &exp2,
        "--out",
        tmp.path().join("x").to_str().unwrap(),
        "--default",
        "ball-box",
        "--default-mode",
        "finetune",
        "--registry",
        zoo.to_str().unwrap(),
    ]);
    assert_eq!(c, 2);
    assert!(e.contains("needs box[22..31]") && e.contains("proprio[0..22]"), "{e}");
    assert!(!tmp.path().join("x/checkpoint.bin").exists(), "nothing trained");
}

#[test]
fn a_default_distilled_from_a_run_publishes_verifies_and_records_how_it_was_made() {
    let tmp = tempfile::tempdir().unwrap();
    let (zoo, run, student) = (tmp.path().join("zoo"), tmp.path().join("teacher"), tmp.path().join("student"));
    // The teacher learns with an entropy bonus: no default of its own, so the distilled one is
    // the only default in play.
    let extra = "";
    let exp = experiment(tmp.path(), "teacher.toml", "jumping_ball/move_box_to_k_targets.toml", "[\"proprio\"]", extra);
    let text =
        std::fs::read_to_string(&exp).unwrap().replace("[agent]\n", "[agent]\nregularization = \"entropy_bonus\"\n");
    std::fs::write(&exp, text).unwrap();
    let (c, _, e) = infoasym(&["train", &exp, "--out", run.to_str().unwrap()]);
    assert_eq!(c, 0, "{e}");
    let args = ["distil", run.to_str().unwrap(), "--info", "proprio,box", "--out", student.to_str().unwrap()];
    let (c, out, e) = infoasym(&[&args[..], &["--episodes", "2", "--updates", "400", "--batch-size", "64"]].concat());
    assert_eq!(c, 0, "{e}");
    // The KL to the teacher falls as π0 learns (first and last lines of the curve).
    let kls: Vec<f32> = out.lines().filter_map(|l| l.split("= ").nth(1)?.split(' ').next()?.parse().ok()).collect();
    assert!(kls.len() >= 2 && kls[kls.len() - 1] < 0.5 * kls[0], "{out}");
    let (c, _, e) = publish(&student, "ball-distilled", &zoo);
    assert_eq!(c, 0, "{e}");
    let (c, out, e) =
        infoasym(&["zoo", "verify", "ball-distilled@1.0.0", "--eval", "--registry", zoo.to_str().unwrap()]);
    assert_eq!(c, 0, "{out}{e}");
    let manifest = std::fs::read_to_string(zoo.join("ball-distilled/1.0.0/manifest.toml")).unwrap();
    assert!(manifest.contains("[provenance.distillation]") && manifest.contains("infoasym distil "), "{manifest}");
    assert!(manifest.contains("group = \"box\""), "the distilled default reads the box:\n{manifest}");
}

#[test]
fn a_default_that_reads_the_camera_publishes_verifies_and_infers_from_a_png() {
    let tmp = tempfile::tempdir().unwrap();
    let (zoo, run) = (tmp.path().join("zoo"), tmp.path().join("vision"));
    let task = tmp.path().join("corridor.toml");
    std::fs::write(
        &task,
        "walker = \"jumping_ball\"\n[task]\nkind = \"run_through_corridor\"\ncorridor_length = 10.0\n[timing]\ntime_limit = 3.0\n[camera]\nwidth = 8\nheight = 8\n",
    )
    .unwrap();
    let exp = tmp.path().join("vision.toml");
    std::fs::write(
        &exp,
        format!(
            "task = \"{}\"\nseeds = [0]\n[agent]\npolicy_info = [\"proprio\", \"egocentric_camera\"]\ndefault_info = [\"proprio\", \"egocentric_camera\"]\nactor_sizes = [16]\ncritic_sizes = [32]\ndefault_sizes = [16]\nbatch_size = 8\nunroll = 5\nlr_actor = 3e-4\nlr_critic = 3e-4\nlr_default = 3e-4\n[agent.encoders.egocentric_camera]\nchannels = [4, 4]\nblocks = 1\nfeatures = 8\n\n[run]\ntotal_env_steps = 600\nactors = 1\nenv_steps_per_update = 8\nmin_replay = 200\ncheckpoint_every = 100\n",
            task.display()
        ),
    )
    .unwrap();
    let (c, _, e) = infoasym(&["train", exp.to_str().unwrap(), "--out", run.to_str().unwrap()]);
    assert_eq!(c, 0, "{e}");
    let (c, out, e) = publish(&run, "ball-vision-test", &zoo);
    assert_eq!(c, 0, "{out}{e}");
    let zoo_s = zoo.to_str().unwrap();
    let (c, out, e) = infoasym(&["zoo", "verify", "ball-vision-test@^1", "--eval", "--registry", zoo_s]);
    assert_eq!(c, 0, "{out}{e}");
    let manifest = std::fs::read_to_string(zoo.join("ball-vision-test/1.0.0/manifest.toml")).unwrap();
    assert!(manifest.contains("image_encoder") && manifest.contains("max-pool 3x3 stride 2"), "{manifest}");

    // The image as a PNG, the rest as --obs; zoo infer (no burn) against the learner's actor.
    let info = infoasym::learn::run::folder::read_run_info(&run).unwrap();
    let arch = info.default_arch.unwrap();
    let (offset, shape) = arch.image().unwrap();
    assert_eq!((offset, shape.len()), (22, 8 * 8 * 3), "ball proprio, then the image");
    let pixels: Vec<u8> = (0..shape.len()).map(|i| ((i * 37) % 256) as u8).collect();
    let png_path = tmp.path().join("frame.png");
    write_rgb_png(&png_path, 8, &pixels);
    let proprio: Vec<f32> = (0..22).map(|i| ((i as f32) * 0.37).sin()).collect();
    let obs_json = serde_json::to_string(&proprio).unwrap();
    // `zoo infer` of the release on the proprio values and a PNG.
    let infer_with = |png: &Path| {
        infoasym(&[
            "zoo",
            "infer",
            "ball-vision-test",
            "--obs",
            &obs_json,
            "--image",
            png.to_str().unwrap(),
            "--registry",
            zoo_s,
        ])
    };
    let (c, out, e) = infer_with(&png_path);
    assert_eq!(c, 0, "{e}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let mean: Vec<f32> = serde_json::from_value(v["mean"].clone()).unwrap();
    let weights = std::fs::read(run.join("default.safetensors")).unwrap();
    let net =
        infoasym::learn::weights::load_policy(&arch, &weights, &infoasym::learn::networks::plain_device()).unwrap();
    let spec = infoasym::spec::ObservationSpec::from_groups(
        arch.layout.groups.iter().map(|g| (g.group, g.fields.clone())).collect(),
    )
    .with_image(infoasym::spec::ObsGroup::EgocentricCamera, shape);
    let actor = infoasym::learn::acting::Actor::new(&net, arch.layout.check_against(&spec).unwrap());
    let full: Vec<f32> = proprio.iter().copied().chain(pixels.iter().map(|&p| f32::from(p))).collect();
    let (m2, _) = actor.distribution(&[&full]).unwrap();
    for (a, b) in mean.iter().zip(&m2[0]) {
        assert!((a - b).abs() < 1e-4, "zoo infer {a} vs the learner's actor {b}");
    }
    // A PNG of the wrong size is refused, naming both sizes.
    let small = tmp.path().join("small.png");
    write_rgb_png(&small, 4, &[0u8; 48]);
    let (c, _, e) = infer_with(&small);
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("4×4") && e.contains("8×8"), "{e}");
}

/// Writes a square 8-bit RGB PNG of `side` pixels.
fn write_rgb_png(path: &Path, side: u32, rgb: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), side, side);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(rgb).unwrap();
}
