//! Observation groups declared once. Each field of a group is one [`ObsField`]: its name, its
//! width and the code that writes its values, side by side — the layout a network is checked
//! against ([`layout`]) and the values it reads ([`write_group`]) come from the same
//! declaration, and every write is checked against its declared width in release builds too.

use super::StepContext;

/// The writer of one field's values.
type WriteFn<'a> = Box<dyn Fn(&StepContext<'_>, &mut Vec<f32>) + Send + Sync + 'a>;

/// One named field of an observation group.
pub struct ObsField<'a> {
    /// Field name, as the manifest's layout records it (`target_positions`).
    pub name: &'static str,
    /// Number of values.
    pub dim: usize,
    write: WriteFn<'a>,
}

impl<'a> ObsField<'a> {
    /// A field of `dim` values written by `write`.
    pub fn new(
        name: &'static str,
        dim: usize,
        write: impl Fn(&StepContext<'_>, &mut Vec<f32>) + Send + Sync + 'a,
    ) -> Self {
        ObsField { name, dim, write: Box::new(write) }
    }
}

/// The group's layout: `(name, width)` per field, in order.
pub fn layout(fields: &[ObsField<'_>]) -> Vec<(String, usize)> {
    fields.iter().map(|f| (f.name.to_string(), f.dim)).collect()
}

/// Appends every field's values to `out`.
///
/// # Panics
/// When a field writes a different number of values than it declares: a bug in that task's
/// declaration, not bad input. Every environment observes once when it is built, so a wrong
/// declaration fails at construction, naming group and field, in any build profile.
pub fn write_group(group: &str, fields: &[ObsField<'_>], ctx: &StepContext<'_>, out: &mut Vec<f32>) {
    for f in fields {
        let start = out.len();
        (f.write)(ctx, out);
        let written = out.len() - start;
        assert!(written == f.dim, "observation field {group}.{} declares {} values but wrote {written}", f.name, f.dim);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walkers::WalkerKind;
    use crate::walkers::{Walker, definition};
    use crate::world::{PhysicsSettings, World};
    use rapier3d::prelude::Pose;

    fn with_context(check: impl FnOnce(&StepContext<'_>)) {
        let mut world = World::new(PhysicsSettings { dt: 0.005, solver_iterations: 1, pgs_iterations: 4 });
        let walker = Walker::build(&definition(WalkerKind::JumpingBall), &mut world, Pose::IDENTITY);
        check(&StepContext { world: &world, walker: &walker, time: 0.0, time_limit: 1.0 });
    }

    #[test]
    fn layout_and_values_come_from_one_declaration() {
        let fields = vec![
            ObsField::new("a", 2, |_, out| out.extend_from_slice(&[1.0, 2.0])),
            ObsField::new("b", 1, |_, out| out.push(3.0)),
        ];
        assert_eq!(layout(&fields), vec![("a".to_string(), 2), ("b".to_string(), 1)]);
        with_context(|ctx| {
            let mut out = vec![0.0];
            write_group("task", &fields, ctx, &mut out);
            assert_eq!(out, vec![0.0, 1.0, 2.0, 3.0]);
        });
    }

    #[test]
    #[should_panic(expected = "observation field task.command declares 3 values but wrote 2")]
    fn a_field_that_writes_a_different_width_is_caught_in_any_build() {
        let fields = vec![ObsField::new("command", 3, |_, out| out.extend_from_slice(&[0.0, 1.0]))];
        with_context(|ctx| write_group("task", &fields, ctx, &mut Vec::new()));
    }
}
