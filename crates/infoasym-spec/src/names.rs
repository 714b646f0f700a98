//! The one rule for names that become part of a path, a URL or a Redis key: comparison variants
//! (run folders `<variant>-seed<S>` under `--out`), remote run names and actor ids, zoo release
//! names and aliases.
//!
//! Why one rule: a name from someone else's spec must not be able to climb out of the folder it
//! is meant for (`../../escape`), hide itself (`.x`) or differ between the places it meets (a run
//! name is both a Redis key and a folder). 1–100 characters of `A-Z a-z 0-9 - _ .`, starting with
//! a letter or digit, and no `..` anywhere.

/// Checks `name` (described as `what` in the error, e.g. "variant name").
pub fn check_name(what: &str, name: &str) -> Result<(), String> {
    let bad = |why: &str| Err(format!("{what} `{}`: {why}", name.escape_default()));
    if name.is_empty() || name.len() > 100 {
        return bad("use 1 to 100 characters");
    }
    if !name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')) {
        return bad("use only A-Z a-z 0-9 - _ . (it becomes part of a path and a key)");
    }
    if !name.starts_with(|c: char| c.is_ascii_alphanumeric()) {
        return bad("start with a letter or a digit");
    }
    if name.contains("..") {
        return bad("must not contain `..`");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::check_name;

    #[test]
    fn names_that_could_leave_their_folder_are_refused() {
        for ok in ["baseline", "alpha-0.01", "gtt_frozen.v2", "A1", "run-2026.12.18"] {
            assert!(check_name("variant name", ok).is_ok(), "{ok}");
        }
        for bad in ["", "../../escape", "..", ".", ".hidden", "a/b", "a\\b", "x..y", "-dash", "sp ace", "tab\t", "é"] {
            let err = check_name("variant name", bad).expect_err(bad);
            assert!(err.starts_with("variant name `"), "{err}");
        }
        assert!(check_name("run", &"a".repeat(101)).is_err());
    }
}
