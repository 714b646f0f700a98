//! Action specification and validation: wrong length or non-finite values are errors,
//! out-of-range values are clipped to [-1, 1].

use crate::SpecError;
use serde::{Deserialize, Serialize};

/// Named actuators; every action component lives in [-1, 1] and is scaled by the actuator's gear.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionSpec {
    /// Actuator names in action order.
    pub names: Vec<String>,
}

impl ActionSpec {
    /// Number of action components.
    pub fn dim(&self) -> usize {
        self.names.len()
    }

    /// Checks length and finiteness, then returns the action clipped to [-1, 1].
    pub fn validate(&self, action: &[f32]) -> Result<Vec<f32>, SpecError> {
        if action.len() != self.dim() {
            return Err(SpecError::ActionLength {
                got: action.len(),
                expected: self.dim(),
                names: self.names.join(", "),
            });
        }
        action
            .iter()
            .enumerate()
            .map(|(index, &value)| {
                if value.is_finite() {
                    Ok(value.clamp(-1.0, 1.0))
                } else {
                    Err(SpecError::ActionNotFinite { index, name: self.names[index].clone(), value })
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> ActionSpec {
        ActionSpec { names: vec!["a".into(), "b".into()] }
    }

    #[test]
    fn clips_out_of_range() {
        assert_eq!(spec().validate(&[2.0, -3.0]).unwrap(), vec![1.0, -1.0]);
    }

    #[test]
    fn rejects_wrong_length_and_nan() {
        assert!(matches!(spec().validate(&[0.0]), Err(SpecError::ActionLength { got: 1, expected: 2, .. })));
        assert!(matches!(spec().validate(&[0.0, f32::NAN]), Err(SpecError::ActionNotFinite { index: 1, .. })));
        assert!(spec().validate(&[f32::INFINITY, 0.0]).is_err());
    }
}
