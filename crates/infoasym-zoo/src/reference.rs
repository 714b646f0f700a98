//! Names and references: `name`, `name@1.2.0` (exact), `name@^1` (semver range),
//! `name@latest` or any alias.

use crate::ZooError;
use std::fmt;

/// What a reference asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Selector {
    /// The highest version.
    Latest,
    /// Exactly this version.
    Exact(semver::Version),
    /// The highest version matching a requirement.
    Range(semver::VersionReq),
    /// A movable alias (`paper`, `latest` when set explicitly).
    Alias(String),
}

/// A parsed reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Release name.
    pub name: String,
    /// Version selector.
    pub selector: Selector,
}

/// Names: the workspace's rule for names in paths ([`infoasym_spec::names::check_name`]), and
/// for a registry's URLs also lowercase and at most 64 characters.
pub fn validate_name(name: &str) -> Result<(), ZooError> {
    let bad = |why: &str| ZooError::Invalid { what: "name", value: name.escape_default().to_string(), why: why.into() };
    infoasym_spec::names::check_name("name", name).map_err(|e| bad(&e))?;
    if name.is_empty() || name.len() > 64 {
        return Err(bad("must be 1 to 64 characters"));
    }
    if name.contains("..") || name.contains('/') || name.contains('\\') {
        return Err(bad("must not contain `/`, `\\` or `..`"));
    }
    if name.chars().any(|c| c.is_control()) {
        return Err(bad("must not contain control characters"));
    }
    if !name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || matches!(c, '-' | '_' | '.')) {
        return Err(bad("use lowercase letters, digits, `-`, `_` and `.` only"));
    }
    if !name.chars().next().is_some_and(|c| c.is_ascii_alphanumeric()) {
        return Err(bad("must start with a letter or digit"));
    }
    Ok(())
}

/// Parses a semantic version, with a clear error.
pub fn parse_version(v: &str) -> Result<semver::Version, ZooError> {
    semver::Version::parse(v).map_err(|e| ZooError::Invalid {
        what: "version",
        value: v.into(),
        why: format!("{e} (use MAJOR.MINOR.PATCH, e.g. 1.0.0)"),
    })
}

impl Reference {
    /// Parses `name[@selector]`.
    pub fn parse(text: &str) -> Result<Self, ZooError> {
        let (name, sel) = match text.split_once('@') {
            Some((n, s)) => (n, Some(s)),
            None => (text, None),
        };
        validate_name(name)?;
        let selector = match sel {
            None | Some("") => Selector::Latest,
            Some(s) if s.chars().next().is_some_and(|c| c.is_ascii_digit()) && semver::Version::parse(s).is_ok() => {
                Selector::Exact(parse_version(s)?)
            }
            Some(s) if s.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) => {
                validate_name(s).map_err(|_| ZooError::Invalid {
                    what: "alias",
                    value: s.into(),
                    why: "aliases use [a-z0-9._-]".into(),
                })?;
                Selector::Alias(s.to_string())
            }
            Some(s) => Selector::Range(semver::VersionReq::parse(s).map_err(|e| ZooError::Invalid {
                what: "reference",
                value: text.into(),
                why: format!("{e} (use name, name@1.2.0, name@^1 or name@alias)"),
            })?),
        };
        Ok(Reference { name: name.to_string(), selector })
    }
}

impl fmt::Display for Reference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.selector {
            Selector::Latest => write!(f, "{}", self.name),
            Selector::Exact(v) => write!(f, "{}@{v}", self.name),
            Selector::Range(r) => write!(f, "{}@{r}", self.name),
            Selector::Alias(a) => write!(f, "{}@{a}", self.name),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_references() {
        assert_eq!(Reference::parse("mb-box").unwrap().selector, Selector::Latest);
        assert!(matches!(Reference::parse("mb-box@1.2.0").unwrap().selector, Selector::Exact(_)));
        assert!(matches!(Reference::parse("mb-box@^1").unwrap().selector, Selector::Range(_)));
        assert!(matches!(Reference::parse("mb-box@paper").unwrap().selector, Selector::Alias(_)));
        assert_eq!(Reference::parse("mb-box@^1").unwrap().to_string(), "mb-box@^1");
    }

    #[test]
    fn rejects_hostile_names_and_bad_versions() {
        for bad in ["../etc", "a/b", "x\u{7}y", "", "UPPER", "-lead", "a..b"] {
            assert!(Reference::parse(bad).is_err(), "{bad:?} must be refused");
        }
        assert!(Reference::parse("ok@1.x.y.z").is_err());
        assert!(parse_version("1.0").is_err());
    }
}
