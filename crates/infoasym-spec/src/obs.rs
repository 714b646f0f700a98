//! Observation groups and the layout of a full observation vector.
//!
//! An environment emits one flat `f32` vector per step. The [`ObservationSpec`] says which named
//! groups it is made of, in which order, at which offsets, and what each field inside a group
//! means. Groups always appear in the canonical order of [`ObsGroup::ALL`], so two environments
//! with the same walker and the same groups have the same layout.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A named observation group (dm_control's observable groups, acme's prior keys).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObsGroup {
    /// Body-only information: joint angles and velocities, body height, end effectors in the body
    /// frame, world z-axis in the body frame, body-frame velocity, gyro, accelerometer.
    Proprio,
    /// Task information: egocentric target positions and the command (one-hot).
    Task,
    /// Egocentric box position and orientation (box tasks only).
    Box,
    /// Absolute position and orientation of the walker root (never given to networks by default).
    Global,
    /// The image of the camera the walker carries (dm_control's `egocentric_camera`): pixels
    /// `height × width × channels` row-major, each an integer 0–255 (RGB, then depth if enabled).
    #[serde(rename = "egocentric_camera")]
    EgocentricCamera,
    /// The action taken on the previous step, one-hot over a discrete action set (all zero at
    /// an episode's first step): what IMPALA's agent and the paper's feed-forward and LSTM
    /// defaults read besides (or instead of) the frame.
    #[serde(rename = "previous_action")]
    PreviousAction,
    /// The reward of the previous step, clipped to [−1, 1] (IMPALA's agent input; 0 at an
    /// episode's first step).
    #[serde(rename = "previous_reward")]
    PreviousReward,
}

impl ObsGroup {
    /// Every group, in the canonical concatenation order.
    pub const ALL: [ObsGroup; 7] = [
        ObsGroup::Proprio,
        ObsGroup::Task,
        ObsGroup::Box,
        ObsGroup::Global,
        ObsGroup::EgocentricCamera,
        ObsGroup::PreviousAction,
        ObsGroup::PreviousReward,
    ];

    /// The group's name as written in specs and manifests.
    pub fn name(self) -> &'static str {
        match self {
            ObsGroup::Proprio => "proprio",
            ObsGroup::Task => "task",
            ObsGroup::Box => "box",
            ObsGroup::Global => "global",
            ObsGroup::EgocentricCamera => "egocentric_camera",
            ObsGroup::PreviousAction => "previous_action",
            ObsGroup::PreviousReward => "previous_reward",
        }
    }

    /// Parses a group name.
    pub fn parse(name: &str) -> Result<Self, crate::SpecError> {
        ObsGroup::ALL
            .into_iter()
            .find(|g| g.name() == name)
            .ok_or_else(|| crate::SpecError::UnknownGroup(name.to_string()))
    }
}

impl fmt::Display for ObsGroup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The shape of an image group: `height × width × channels` values, row-major (HWC), each an
/// integer 0–255 — which is why replay stores them as bytes and image encoders divide by 255.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageShape {
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// Values per pixel (3: RGB; 4: RGB and depth).
    pub channels: usize,
}

impl ImageShape {
    /// Values in one image.
    pub fn len(&self) -> usize {
        self.height * self.width * self.channels
    }

    /// True for a zero-sized image (never valid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl fmt::Display for ImageShape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}×{}×{}", self.height, self.width, self.channels)
    }
}

/// One group's place in a vector, with its documented fields: in the full observation
/// ([`ObservationSpec`]) or in a network's input ([`crate::InfoLayout`], as manifests record it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupLayout {
    /// Which group.
    pub group: ObsGroup,
    /// Offset of the group's first value in that vector.
    pub offset: usize,
    /// Number of values.
    pub dim: usize,
    /// `(field name, width)` in order; widths sum to `dim`. E.g. `("joints_pos", 8)`.
    pub fields: Vec<(String, usize)>,
    /// For an image group, its shape (`dim` = its length); absent for vector groups.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<ImageShape>,
}

/// The layout of an environment's observation vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservationSpec {
    /// Groups in canonical order; offsets are contiguous from 0.
    pub groups: Vec<GroupLayout>,
}

impl ObservationSpec {
    /// Builds a spec from `(group, fields)` pairs, sorting groups canonically and assigning offsets.
    pub fn from_groups(mut groups: Vec<(ObsGroup, Vec<(String, usize)>)>) -> Self {
        groups.sort_by_key(|(g, _)| *g);
        let mut offset = 0;
        let groups = groups
            .into_iter()
            .map(|(group, fields)| {
                let dim = fields.iter().map(|(_, w)| w).sum();
                let layout = GroupLayout { group, offset, dim, fields, image: None };
                offset += dim;
                layout
            })
            .collect();
        ObservationSpec { groups }
    }

    /// Declares `group` an image of `shape` (its width must already be `shape.len()`).
    ///
    /// # Panics
    /// When the group is missing or its width differs: a bug in an environment's declaration.
    pub fn with_image(mut self, group: ObsGroup, shape: ImageShape) -> Self {
        let layout = self.groups.iter_mut().find(|g| g.group == group);
        let layout = layout.unwrap_or_else(|| panic!("image group {group} is not in the layout"));
        assert_eq!(layout.dim, shape.len(), "image group {group}: {} values declared for a {shape} image", layout.dim);
        layout.image = Some(shape);
        self
    }

    /// `(offset, shape)` of every image group, in layout order.
    pub fn images(&self) -> Vec<(usize, ImageShape)> {
        self.groups.iter().filter_map(|g| g.image.map(|s| (g.offset, s))).collect()
    }

    /// Total number of values per observation.
    pub fn dim(&self) -> usize {
        self.groups.iter().map(|g| g.dim).sum()
    }

    /// The layout of one group, if the environment provides it.
    pub fn group(&self, group: ObsGroup) -> Option<&GroupLayout> {
        self.groups.iter().find(|g| g.group == group)
    }

    /// A short description such as `proprio[0..41], task[41..53]`, for error messages.
    pub fn describe(&self) -> String {
        self.groups
            .iter()
            .map(|g| format!("{}[{}..{}]", g.group, g.offset, g.offset + g.dim))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The slice of `obs` that belongs to `group`.
    pub fn slice<'a>(&self, obs: &'a [f32], group: ObsGroup) -> Option<&'a [f32]> {
        let g = self.group(group)?;
        obs.get(g.offset..g.offset + g.dim)
    }

    /// The slice of `obs` that holds field `name` of `group` (e.g. the task's `command`).
    pub fn field<'a>(&self, obs: &'a [f32], group: ObsGroup, name: &str) -> Option<&'a [f32]> {
        let g = self.group(group)?;
        let mut offset = g.offset;
        for (field, width) in &g.fields {
            if field == name {
                return obs.get(offset..offset + width);
            }
            offset += width;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_field_is_found_inside_its_group_and_nowhere_else() {
        let spec = ObservationSpec {
            groups: vec![
                GroupLayout {
                    group: ObsGroup::Proprio,
                    offset: 0,
                    dim: 2,
                    fields: vec![("joints".into(), 2)],
                    image: None,
                },
                GroupLayout {
                    group: ObsGroup::Task,
                    offset: 2,
                    dim: 5,
                    fields: vec![("target_positions".into(), 3), ("command".into(), 2)],
                    image: None,
                },
            ],
        };
        let obs = [0.1, 0.2, 1.0, 2.0, 3.0, 0.0, 1.0];
        assert_eq!(spec.field(&obs, ObsGroup::Task, "command"), Some(&[0.0, 1.0][..]));
        assert_eq!(spec.field(&obs, ObsGroup::Task, "target_positions"), Some(&[1.0, 2.0, 3.0][..]));
        assert_eq!(spec.field(&obs, ObsGroup::Proprio, "command"), None);
        assert_eq!(spec.field(&obs, ObsGroup::Box, "command"), None);
        assert_eq!(spec.field(&obs[..5], ObsGroup::Task, "command"), None, "a short observation has no such slice");
    }
}
