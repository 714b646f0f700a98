//! Range checks shared by the task files: every error names the file and the field. Its own
//! module so each task file (`tasks/*.rs`) and the shared task spec can use it without
//! importing each other.

use crate::EnvError;
use std::path::Path;

/// Range checks for task files; every error names the file and the field (`task.num_targets`).
pub struct Checks<'a> {
    path: Option<&'a Path>,
}

impl<'a> Checks<'a> {
    /// Checks for the task file at `path` (`None`: a spec built in code or parsed from text).
    pub fn for_file(path: Option<&'a Path>) -> Self {
        Checks { path }
    }

    /// An error for `field`.
    pub fn invalid(&self, field: &str, message: String) -> EnvError {
        EnvError::Invalid { path: self.path.map(Path::to_path_buf), field: field.to_string(), message }
    }

    /// `v` is a finite positive number.
    pub fn positive(&self, field: &str, v: f32) -> Result<(), EnvError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(field, format!("must be a positive number, got {v}")))
        }
    }

    /// `v` is a finite number ≥ 0.
    pub fn non_negative(&self, field: &str, v: f32) -> Result<(), EnvError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.invalid(field, format!("must be a number ≥ 0, got {v}")))
        }
    }

    /// A count of targets in `min..=16`.
    pub fn count(&self, field: &str, k: usize, min: usize) -> Result<(), EnvError> {
        if (min..=16).contains(&k) {
            Ok(())
        } else {
            Err(self.invalid(field, format!("must be in {min}..=16, got {k}")))
        }
    }
}
