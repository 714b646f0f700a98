//! Observation normalisation in front of a network: x' = clip((x − shift) · scale, −clip, clip),
//! per input, in f32, on the *selected* observation (the network's own layout).
//!
//! Why a per-network record rather than a global env wrapper: a default policy trained in one
//! run and loaded into another must keep the statistics it was trained with, while the new run's
//! policy normalises with its own. So the normalisation travels with the network (a run's
//! `run.json`, a release manifest), and `Affine::select` cuts a run's full-observation statistics
//! down to what each network reads.

use crate::{Selector, SpecError};
use serde::{Deserialize, Serialize};

/// A frozen per-input affine normalisation with symmetric clipping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Affine {
    /// Subtracted from each input (the running mean).
    pub shift: Vec<f32>,
    /// Multiplied after the shift (1 / running standard deviation).
    pub scale: Vec<f32>,
    /// Normalised inputs are clipped to [−clip, clip].
    pub clip: f32,
}

impl Affine {
    /// Width it applies to.
    pub fn dim(&self) -> usize {
        self.shift.len()
    }

    /// Checks widths and values: `dim` inputs, finite shifts, finite positive scales and clip.
    pub fn validate(&self, dim: usize) -> Result<(), String> {
        if self.shift.len() != dim || self.scale.len() != dim {
            return Err(format!(
                "shift has {} and scale {} values; the input layout has {dim}",
                self.shift.len(),
                self.scale.len()
            ));
        }
        if let Some(i) = self.shift.iter().position(|v| !v.is_finite()) {
            return Err(format!("shift[{i}] = {} is not finite", self.shift[i]));
        }
        if let Some(i) = self.scale.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(format!("scale[{i}] = {} is not a finite number > 0", self.scale[i]));
        }
        if !(self.clip.is_finite() && self.clip > 0.0) {
            return Err(format!("clip = {} is not a finite number > 0", self.clip));
        }
        Ok(())
    }

    /// Normalises `x` in place (`x.len()` must equal [`Affine::dim`]).
    pub fn apply(&self, x: &mut [f32]) {
        debug_assert_eq!(x.len(), self.dim());
        for ((v, s), k) in x.iter_mut().zip(&self.shift).zip(&self.scale) {
            *v = ((*v - s) * k).clamp(-self.clip, self.clip);
        }
    }

    /// The inputs `selector` reads, from an affine over the full observation.
    pub fn select(&self, selector: &Selector) -> Result<Affine, SpecError> {
        Ok(Affine { shift: selector.select(&self.shift)?, scale: selector.select(&self.scale)?, clip: self.clip })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{InfoSet, ObsGroup, ObservationSpec};

    #[test]
    fn shifts_scales_and_clips() {
        let a = Affine { shift: vec![1.0, -2.0], scale: vec![0.5, 10.0], clip: 5.0 };
        let mut x = [3.0, 0.0];
        a.apply(&mut x);
        assert_eq!(x, [1.0, 5.0]);
    }

    #[test]
    fn select_keeps_the_groups_a_network_reads() {
        let spec = ObservationSpec::from_groups(vec![
            (ObsGroup::Proprio, vec![("q".into(), 2)]),
            (ObsGroup::Task, vec![("target".into(), 1)]),
        ]);
        let full = Affine { shift: vec![1.0, 2.0, 3.0], scale: vec![4.0, 5.0, 6.0], clip: 10.0 };
        let sel = InfoSet::new([ObsGroup::Task]).unwrap().resolve(&spec).unwrap();
        let cut = full.select(&sel).unwrap();
        let task_offset = spec.group(ObsGroup::Task).unwrap().offset;
        assert_eq!(cut.shift, vec![full.shift[task_offset]]);
        assert_eq!(cut.scale, vec![full.scale[task_offset]]);
        assert!(cut.validate(1).is_ok());
    }

    #[test]
    fn validate_refuses_bad_records() {
        let ok = Affine { shift: vec![0.0], scale: vec![1.0], clip: 10.0 };
        assert!(ok.validate(2).unwrap_err().contains("layout has 2"));
        assert!(Affine { scale: vec![0.0], ..ok.clone() }.validate(1).unwrap_err().contains("scale[0]"));
        assert!(Affine { shift: vec![f32::NAN], ..ok.clone() }.validate(1).unwrap_err().contains("shift[0]"));
        assert!(Affine { clip: f32::INFINITY, ..ok }.validate(1).unwrap_err().contains("clip"));
    }
}
