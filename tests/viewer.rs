//! The replay viewer: a page for every task of every walker, and one opened in a real browser
//! (headless Chromium): the first frame is drawn, the console shows no error, and the walker's
//! colour is on the screen. The browser part is skipped, saying so, only where no Chromium is
//! installed (`.ci/run` installs Debian's `chromium`).

#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The replay data embedded in a page.
fn replay(page: &Path) -> serde_json::Value {
    let html = std::fs::read_to_string(page).unwrap();
    let json = html
        .split("<script type=\"application/json\" id=\"replay\">")
        .nth(1)
        .unwrap()
        .split("</script>")
        .next()
        .unwrap();
    serde_json::from_str(&json.replace("<\\/", "</")).unwrap()
}

#[test]
fn every_task_of_every_walker_replays_with_a_pose_for_every_collider_at_every_step() {
    let dir = tempfile::tempdir().unwrap();
    let mut pages = 0;
    for walker in ["quadruped", "humanoid", "jumping_ball"] {
        for entry in std::fs::read_dir(format!("{ROOT}/tasks/{walker}")).unwrap() {
            let task = entry.unwrap().path();
            let page = dir.path().join(format!("{walker}-{}.html", task.file_stem().unwrap().to_string_lossy()));
            let args = ["env", "rollout", task.to_str().unwrap(), "--episodes", "1", "--html", page.to_str().unwrap()];
            let (code, out, err) = common::infoasym(&args);
            assert_eq!(code, 0, "{}: {out}{err}", task.display());
            let data = replay(&page);
            let shapes = data["shapes"].as_array().unwrap();
            assert!(shapes.iter().any(|s| s["role"] == "walker"), "{}: no walker body", task.display());
            assert!(shapes.iter().any(|s| s["role"] == "static"), "{}: no ground", task.display());
            let episode = &data["episodes"][0];
            let steps = episode["poses"].as_array().unwrap();
            assert!(!steps.is_empty());
            for step in steps {
                assert_eq!(step.as_array().unwrap().len(), 7 * shapes.len(), "{}", task.display());
            }
            assert_eq!(episode["root"].as_array().unwrap().len(), 3 * steps.len());
            if task.file_stem().unwrap().to_string_lossy().starts_with("go_to_k_targets") {
                assert!(episode["command"][0].is_u64(), "{}: the commanded target is not recorded", task.display());
            }
            if task.to_string_lossy().contains("move_box") {
                assert!(shapes.iter().any(|s| s["role"] == "prop"), "{}: the box is missing", task.display());
            }
            pages += 1;
        }
    }
    assert!(pages >= 20, "{pages} pages");
}

#[test]
fn ten_quadruped_episodes_of_400_steps_stay_under_5_mb() {
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("ten.html");
    // 20 s at 0.05 s per step: 400 steps per episode.
    let task = dir.path().join("long.toml");
    std::fs::write(&task, "walker = \"quadruped\"\n[task]\nkind = \"go_to_k_targets\"\nnum_targets = 1\n[timing]\ntime_limit = 20.0\ncontrol_dt = 0.05\n").unwrap();
    let task = task.display().to_string();
    let (code, _, err) =
        common::infoasym(&["env", "rollout", &task, "--episodes", "10", "--html", page.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let steps: usize =
        replay(&page)["episodes"].as_array().unwrap().iter().map(|e| e["poses"].as_array().unwrap().len()).sum();
    let bytes = std::fs::metadata(&page).unwrap().len();
    assert_eq!(steps, 4000, "10 episodes of 400 steps");
    assert!(bytes < 5_000_000, "{bytes} bytes for {steps} steps");
}

fn chromium() -> Option<PathBuf> {
    let candidates = [
        std::env::var("CHROMIUM").unwrap_or_default(),
        "chromium".into(),
        "chromium-browser".into(),
        "google-chrome".into(),
    ];
    candidates.into_iter().filter(|c| !c.is_empty()).find_map(|c| {
        let ok = Command::new(&c).arg("--version").output().is_ok_and(|o| o.status.success());
        ok.then(|| PathBuf::from(c))
    })
}

#[test]
fn a_replay_page_draws_the_walker_in_headless_chromium_without_a_console_error() {
    let Some(browser) = chromium() else {
        // CI installs Chromium (.ci/run): there a missing browser is a failure, not a skip.
        assert!(
            std::env::var_os("CI").is_none(),
            "no Chromium found under CI: .ci/run installs Debian's `chromium` (or set CHROMIUM=/path/to/chrome)"
        );
        eprintln!("SKIPPED: no Chromium found (install Debian's `chromium`, or set CHROMIUM=/path/to/chrome)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("replay.html");
    let shot = dir.path().join("shot.png");
    let (code, _, err) = common::infoasym(&[
        "zoo",
        "behaviour",
        "quadruped-gtt-proprio@2.0.0",
        "--episodes",
        "1",
        "--html",
        page.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let out = Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=800,600",
            "--virtual-time-budget=6000",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.iter().any(|l| l.contains("viewer: first frame drawn")), "no first frame:\n{log}");
    for l in &console {
        assert!(
            !l.contains(":ERROR:CONSOLE") && !l.contains("viewer error") && !l.contains("Uncaught"),
            "console error: {l}"
        );
    }
    // The walker is drawn orange (#ff7f0e, shaded): count orange pixels in the screenshot.
    let decoder = png::Decoder::new(std::fs::File::open(&shot).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf).unwrap();
    let channels = frame.color_type.samples();
    let pixels = &buf[..frame.buffer_size()];
    let orange = pixels.chunks(channels).filter(|p| p[0] > 140 && (50..150).contains(&p[1]) && p[2] < 60).count();
    let total = pixels.len() / channels;
    assert!(orange > total / 200, "{orange} of {total} pixels are the walker's orange");
    let distinct: std::collections::HashSet<&[u8]> = pixels.chunks(channels).collect();
    assert!(distinct.len() > 50, "the scene is blank ({} colours)", distinct.len());
}
