//! Information sets: which observation groups a network reads.
//!
//! This is the one place where the paper's information asymmetry lives. The policy and critic
//! read, say, `proprio + task`; the default policy π0 reads `proprio` only (x^D in eq. 3). An
//! [`InfoSet`] is resolved against an environment's [`ObservationSpec`] into a [`Selector`] that
//! copies exactly those groups, in canonical order, into a network's input vector. The selected
//! layout ([`InfoLayout`]) is what a saved default policy records, and what is checked — by group
//! name, width and field names, never by total size alone — when it is loaded for a new task.

use crate::obs::ImageShape;
use crate::{GroupLayout, ObsGroup, ObservationSpec, SpecError};
use serde::{Deserialize, Serialize};
use std::fmt;

/// An ordered, duplicate-free list of observation groups. Empty means "state-independent".
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(try_from = "Vec<String>", into = "Vec<String>")]
pub struct InfoSet {
    groups: Vec<ObsGroup>,
}

impl InfoSet {
    /// Builds an information set; groups are put in canonical order, duplicates are an error.
    pub fn new(groups: impl IntoIterator<Item = ObsGroup>) -> Result<Self, SpecError> {
        let mut out: Vec<ObsGroup> = Vec::new();
        for g in groups {
            if out.contains(&g) {
                return Err(SpecError::DuplicateGroup(g.to_string()));
            }
            out.push(g);
        }
        out.sort();
        Ok(InfoSet { groups: out })
    }

    /// The empty information set: a state-independent default policy.
    pub fn empty() -> Self {
        InfoSet { groups: Vec::new() }
    }

    /// Parses `"proprio+box"`, `"proprio,task"` or `""` (empty).
    pub fn parse(text: &str) -> Result<Self, SpecError> {
        let names = text.split(['+', ',']).map(str::trim).filter(|s| !s.is_empty());
        InfoSet::new(names.map(ObsGroup::parse).collect::<Result<Vec<_>, _>>()?)
    }

    /// Groups in canonical order.
    pub fn groups(&self) -> &[ObsGroup] {
        &self.groups
    }

    /// True when the set reads no observation at all.
    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }

    /// True when `group` is in the set.
    pub fn contains(&self, group: ObsGroup) -> bool {
        self.groups.contains(&group)
    }

    /// Resolves the set against an environment, failing if a group is missing.
    pub fn resolve(&self, spec: &ObservationSpec) -> Result<Selector, SpecError> {
        let mut slices = Vec::with_capacity(self.groups.len());
        let mut offset = 0;
        for &g in &self.groups {
            let layout = spec
                .group(g)
                .ok_or_else(|| SpecError::MissingGroup { group: g.to_string(), provided: spec.describe() })?;
            slices.push(SelectedGroup { source_offset: layout.offset, slice: input_slice(layout, offset) });
            offset += layout.dim;
        }
        Ok(Selector { slices, dim: offset })
    }
}

impl TryFrom<Vec<String>> for InfoSet {
    type Error = SpecError;
    fn try_from(names: Vec<String>) -> Result<Self, SpecError> {
        InfoSet::new(names.iter().map(|n| ObsGroup::parse(n)).collect::<Result<Vec<_>, _>>()?)
    }
}

impl From<InfoSet> for Vec<String> {
    fn from(set: InfoSet) -> Self {
        set.groups.iter().map(|g| g.to_string()).collect()
    }
}

impl fmt::Display for InfoSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.groups.is_empty() {
            return f.write_str("(empty)");
        }
        let names: Vec<_> = self.groups.iter().map(|g| g.name()).collect();
        f.write_str(&names.join("+"))
    }
}

/// A group's place in a network's input: the environment's [`GroupLayout`] with the offset
/// moved to where the group sits in the selected vector.
fn input_slice(layout: &GroupLayout, offset: usize) -> GroupLayout {
    GroupLayout { offset, ..layout.clone() }
}

fn describe(g: &GroupLayout) -> String {
    format!("{}[{}..{}]", g.group, g.offset, g.offset + g.dim)
}

/// The exact input layout a network was trained with (recorded in zoo manifests).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InfoLayout {
    /// Groups in input order, each offset within the network's input.
    pub groups: Vec<GroupLayout>,
}

impl InfoLayout {
    /// Checks the layout is self-consistent: groups distinct, each at least one value wide,
    /// packed from offset 0 in order, and its field widths summing to its width.
    pub fn validate(&self) -> Result<(), String> {
        let mut offset = 0;
        for (i, g) in self.groups.iter().enumerate() {
            if self.groups[..i].iter().any(|h| h.group == g.group) {
                return Err(format!("groups[{i}].group: `{}` appears twice", g.group.name()));
            }
            if g.dim == 0 {
                return Err(format!("groups[{i}].dim: `{}` must be at least 1 value wide", g.group.name()));
            }
            if g.offset != offset {
                return Err(format!("groups[{i}].offset: {} but the groups before it end at {offset}", g.offset));
            }
            let fields: usize = g.fields.iter().map(|(_, w)| w).sum();
            if fields != g.dim {
                return Err(format!("groups[{i}].fields: widths sum to {fields}, the group is {} wide", g.dim));
            }
            if let Some(shape) = g.image
                && (shape.is_empty() || shape.len() != g.dim)
            {
                return Err(format!("groups[{i}].image: a {shape} image is not {} values", g.dim));
            }
            offset += g.dim;
        }
        Ok(())
    }

    /// Input width.
    pub fn dim(&self) -> usize {
        self.groups.iter().map(|g| g.dim).sum()
    }

    /// `(offset, shape)` of every image group in the input, in order.
    pub fn images(&self) -> Vec<(usize, ImageShape)> {
        self.groups.iter().filter_map(|g| g.image.map(|s| (g.offset, s))).collect()
    }

    /// The information set this layout reads.
    pub fn info_set(&self) -> Result<InfoSet, SpecError> {
        InfoSet::new(self.groups.iter().map(|g| g.group))
    }

    /// Checks that `spec` provides exactly this layout and returns the selector that feeds it.
    ///
    /// Every difference is listed (missing group, different width, different fields), e.g.
    /// `needs box[44..53]; the task provides proprio[0..44], task[44..47] only`. Never reshapes.
    pub fn check_against(&self, spec: &ObservationSpec) -> Result<Selector, SpecError> {
        let mut diffs = Vec::new();
        for need in &self.groups {
            match spec.group(need.group) {
                None => diffs.push(format!("needs {}; the task provides {} only", describe(need), spec.describe())),
                Some(have) if have.dim != need.dim || have.fields != need.fields => diffs.push(format!(
                    "{} differs: needs {} values {:?}, the task provides {} values {:?}",
                    need.group, need.dim, need.fields, have.dim, have.fields
                )),
                Some(have) if have.image != need.image => diffs.push(format!(
                    "{} differs: needs {}, the task provides {}",
                    need.group,
                    need.image.map_or("a vector".to_string(), |s| format!("a {s} image")),
                    have.image.map_or("a vector".to_string(), |s| format!("a {s} image")),
                )),
                Some(_) => {}
            }
        }
        if !diffs.is_empty() {
            return Err(SpecError::Incompatible(diffs));
        }
        let selector = self.info_set()?.resolve(spec)?;
        debug_assert_eq!(&selector.layout(), self);
        Ok(selector)
    }
}

#[derive(Debug, Clone, PartialEq)]
struct SelectedGroup {
    source_offset: usize,
    slice: GroupLayout,
}

/// Copies an information set's groups out of full observation vectors.
#[derive(Debug, Clone, PartialEq)]
pub struct Selector {
    slices: Vec<SelectedGroup>,
    dim: usize,
}

impl Selector {
    /// Width of the selected vector (0 for the empty set).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The layout of the selected vector.
    pub fn layout(&self) -> InfoLayout {
        InfoLayout { groups: self.slices.iter().map(|s| s.slice.clone()).collect() }
    }

    /// Appends the selected groups of `obs` to `out`.
    ///
    /// `obs` must be a full observation of the spec this selector was resolved against; a
    /// too-short vector is an error, not a panic.
    pub fn select_into(&self, obs: &[f32], out: &mut Vec<f32>) -> Result<(), SpecError> {
        for s in &self.slices {
            let src = obs
                .get(s.source_offset..s.source_offset + s.slice.dim)
                .ok_or(SpecError::ObservationLength { got: obs.len(), expected: s.source_offset + s.slice.dim })?;
            out.extend_from_slice(src);
        }
        Ok(())
    }

    /// The selected groups of `obs` as a new vector.
    pub fn select(&self, obs: &[f32]) -> Result<Vec<f32>, SpecError> {
        let mut out = Vec::with_capacity(self.dim);
        self.select_into(obs, &mut out)?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> ObservationSpec {
        ObservationSpec::from_groups(vec![
            (ObsGroup::Task, vec![("target".into(), 3)]),
            (ObsGroup::Proprio, vec![("joints_pos".into(), 2), ("joints_vel".into(), 2)]),
            (ObsGroup::Global, vec![("position".into(), 3)]),
        ])
    }

    #[test]
    fn canonical_order_and_offsets() {
        let s = spec();
        assert_eq!(s.describe(), "proprio[0..4], task[4..7], global[7..10]");
        assert_eq!(s.dim(), 10);
    }

    #[test]
    fn selects_only_its_groups_in_canonical_order() {
        let obs: Vec<f32> = (0..10).map(|i| i as f32).collect();
        let sel = InfoSet::parse("task+proprio").unwrap().resolve(&spec()).unwrap();
        assert_eq!(sel.select(&obs).unwrap(), vec![0., 1., 2., 3., 4., 5., 6.]);
        let sel = InfoSet::parse("task").unwrap().resolve(&spec()).unwrap();
        assert_eq!(sel.select(&obs).unwrap(), vec![4., 5., 6.]);
        let empty = InfoSet::empty().resolve(&spec()).unwrap();
        assert_eq!(empty.dim(), 0);
        assert!(empty.select(&obs).unwrap().is_empty());
    }

    #[test]
    fn bad_sets_are_errors() {
        assert_eq!(InfoSet::parse("proprio+proprio"), Err(SpecError::DuplicateGroup("proprio".into())));
        assert_eq!(InfoSet::parse("vision"), Err(SpecError::UnknownGroup("vision".into())));
        let err = InfoSet::parse("box").unwrap().resolve(&spec()).unwrap_err();
        assert!(err.to_string().contains("needs group `box`"), "{err}");
        let short = InfoSet::parse("task").unwrap().resolve(&spec()).unwrap();
        assert!(short.select(&[0.0; 5]).is_err());
    }

    #[test]
    fn layout_check_names_the_difference() {
        let with_box = ObservationSpec::from_groups(vec![
            (ObsGroup::Proprio, vec![("joints_pos".into(), 2), ("joints_vel".into(), 2)]),
            (ObsGroup::Box, vec![("box_pos".into(), 3)]),
        ]);
        let layout = InfoSet::parse("proprio+box").unwrap().resolve(&with_box).unwrap().layout();
        assert!(layout.check_against(&with_box).is_ok());
        let err = layout.check_against(&spec()).unwrap_err().to_string();
        assert!(
            err.contains("needs box[4..7]; the task provides proprio[0..4], task[4..7], global[7..10] only"),
            "{err}"
        );
        let wider = ObservationSpec::from_groups(vec![
            (ObsGroup::Proprio, vec![("joints_pos".into(), 3), ("joints_vel".into(), 3)]),
            (ObsGroup::Box, vec![("box_pos".into(), 3)]),
        ]);
        let err = layout.check_against(&wider).unwrap_err().to_string();
        assert!(err.contains("proprio differs: needs 4 values"), "{err}");
    }

    #[test]
    fn serde_round_trip_as_names() {
        let set = InfoSet::parse("box+proprio").unwrap();
        let json = serde_json::to_string(&set).unwrap();
        assert_eq!(json, r#"["proprio","box"]"#);
        assert_eq!(serde_json::from_str::<InfoSet>(&json).unwrap(), set);
        assert!(serde_json::from_str::<InfoSet>(r#"["proprio","nope"]"#).is_err());
    }
}
