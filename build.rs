//! Records the commit this binary is built from, and whether tracked files differed from it, so
//! that a run and the manifest made from it name the code that actually ran — not whatever
//! checkout the binary happened to be started in (a long run started after a later commit would
//! otherwise record a commit whose code it does not run).

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
        .map_or_else(|| "unknown".to_string(), |s| (!s.is_empty()).to_string());
    let date = git(&["log", "-1", "--format=%cI"]).unwrap_or_default();
    println!("cargo:rustc-env=INFOASYM_BUILD_COMMIT={commit}");
    println!("cargo:rustc-env=INFOASYM_BUILD_DIRTY={dirty}");
    println!("cargo:rustc-env=INFOASYM_BUILD_COMMIT_DATE={date}");
    // Re-run when HEAD moves (checkout, commit) or a source changes (the dirty flag). Only
    // paths that exist are named: cargo re-runs a build script on every build for a missing one.
    let mut watch: Vec<String> = ["cli", "crates", "tasks", "Cargo.toml", "Cargo.lock"].map(String::from).to_vec();
    if let (Some(git_dir), Some(common)) = (git(&["rev-parse", "--git-dir"]), git(&["rev-parse", "--git-common-dir"])) {
        watch.push(format!("{git_dir}/HEAD"));
        watch.push(format!("{common}/packed-refs"));
        if let Some(head_ref) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watch.push(format!("{common}/{head_ref}"));
        }
    }
    for path in watch.iter().filter(|p| std::path::Path::new(p).exists()) {
        println!("cargo:rerun-if-changed={path}");
    }
}
